//! The protocol tools: the DBC generator (`dswmpc-sim dbc`) against the
//! kernel's codec, the committed docs/dswmpc.dbc against the generator, and
//! the bus-load figures (`dswmpc-sim busload`) against hand-computed frame
//! bit counts and response times.

use dswmpc_kernel::frames::*;
use dswmpc_sim::protocol::busload::*;
use dswmpc_sim::protocol::dbc::{dbc, dbc_command};
use dswmpc_sim::protocol::BusPlant;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::{Path, PathBuf};

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/..");

/// A fresh directory of this test process.
fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dswmpc-protocol-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

// ---------------------------------------------------------------------------
// The DBC

#[test]
fn committed_dbc_is_the_generated_one() {
    let spec = Path::new(ROOT).join("examples/paper/example1.toml");
    let plant = BusPlant::read(&spec)
        .map_err(|e| e.message().to_string())
        .unwrap();
    let committed = std::fs::read_to_string(Path::new(ROOT).join("docs/dswmpc.dbc")).unwrap();
    assert!(
        committed == dbc(&plant),
        "docs/dswmpc.dbc is stale: regenerate it with\n  cargo run --release -p dswmpc-sim -- dbc examples/paper/example1.toml --out docs/dswmpc.dbc"
    );
}

/// `rows x cols` as a TOML matrix: `diag` on the diagonal, `off` elsewhere.
fn matrix(rows: usize, cols: usize, diag: f64, off: f64) -> String {
    let r: Vec<String> = (0..rows)
        .map(|i| {
            let c: Vec<String> = (0..cols)
                .map(|j| format!("{:?}", if i == j { diag } else { off }))
                .collect();
            format!("[{}]", c.join(", "))
        })
        .collect();
    format!("[{}]", r.join(", "))
}

/// Four subsystems of unequal dimensions (NX, NU) and two topologies.
const DIMS: [(usize, usize); 4] = [(3, 1), (6, 3), (1, 1), (10, 4)];
/// Node i's neighbours in each topology (0-based).
const TOPOLOGIES: [[&[usize]; 4]; 2] = [[&[1], &[0, 2], &[], &[0]], [&[3], &[], &[1], &[]]];

fn unequal_spec() -> String {
    let mut s = String::from(
        "name = \"unequal\"\nhorizon = 4\ndwell_time = 2\nnext_topology = \"known\"\ntransitions = \"any\"\n\n",
    );
    for (nx, nu) in DIMS {
        let ones = |n: usize, v: f64| vec![format!("{v:?}"); n].join(", ");
        let _ = writeln!(
            s,
            "[[subsystem]]\nA = {}\nB = {}",
            matrix(nx, nx, 0.9, 0.0),
            matrix(nx, nu, 1.0, 0.0)
        );
        let _ = writeln!(
            s,
            "X = {{ min = [{}], max = [{}] }}",
            ones(nx, -1.0),
            ones(nx, 1.0)
        );
        let _ = writeln!(
            s,
            "U = {{ min = [{}], max = [{}] }}\n",
            ones(nu, -1.0),
            ones(nu, 1.0)
        );
    }
    let mut pairs = std::collections::BTreeSet::new();
    for t in &TOPOLOGIES {
        for (i, n) in t.iter().enumerate() {
            for &j in n.iter() {
                pairs.insert((i, j));
            }
        }
    }
    for (i, j) in pairs {
        let a = matrix(DIMS[i].0, DIMS[j].0, 0.01, 0.0);
        let _ = writeln!(
            s,
            "[[coupling]]\nto = {}\nfrom = {}\nA = {a}\n",
            i + 1,
            j + 1
        );
    }
    for (k, t) in TOPOLOGIES.iter().enumerate() {
        let e: Vec<String> = t
            .iter()
            .enumerate()
            .map(|(i, n)| {
                let l: Vec<String> = n.iter().map(|j| (j + 1).to_string()).collect();
                format!("{} = [{}]", i + 1, l.join(", "))
            })
            .collect();
        let _ = writeln!(
            s,
            "[[topology]]\nname = \"T{k}\"\nneighbors = {{ {} }}\n",
            e.join(", ")
        );
    }
    s
}

struct Signal {
    start: usize,
    len: usize,
    float: bool,
}

struct Message {
    len: usize,
    sender: String,
    receivers: String,
    signals: BTreeMap<String, Signal>,
    format: Option<u8>,
    brs: Option<u8>,
}

/// The DBC's messages by id: what a DBC tool reads of them.
fn read_dbc(text: &str) -> BTreeMap<u16, Message> {
    let mut msgs: BTreeMap<u16, Message> = BTreeMap::new();
    let mut last = 0;
    for line in text.lines() {
        let t: Vec<&str> = line.split_whitespace().collect();
        match t.as_slice() {
            ["BO_", id, _name, len, sender] => {
                last = id.parse().unwrap();
                let m = Message {
                    len: len.parse().unwrap(),
                    sender: sender.to_string(),
                    receivers: String::new(),
                    signals: BTreeMap::new(),
                    format: None,
                    brs: None,
                };
                assert!(msgs.insert(last, m).is_none(), "{line}");
            }
            ["SG_", name, ":", pos, _scale, _range, _unit, rx] => {
                let (start, rest) = pos.split_once('|').unwrap();
                let (len, order) = rest.split_once('@').unwrap();
                assert!(order.starts_with('1'), "little-endian: {line}");
                let m = msgs.get_mut(&last).unwrap();
                m.receivers = rx.to_string();
                let s = Signal {
                    start: start.parse().unwrap(),
                    len: len.parse().unwrap(),
                    float: false,
                };
                assert!(m.signals.insert(name.to_string(), s).is_none(), "{line}");
            }
            ["BA_", attr, "BO_", id, v] => {
                let m = msgs.get_mut(&id.parse().unwrap()).unwrap();
                let v = v.trim_end_matches(';').parse().unwrap();
                match *attr {
                    "\"VFrameFormat\"" => m.format = Some(v),
                    "\"CANFD_BRS\"" => m.brs = Some(v),
                    _ => panic!("{line}"),
                }
            }
            ["SIG_VALTYPE_", id, name, ":", "1;"] => {
                let s = msgs
                    .get_mut(&id.parse().unwrap())
                    .unwrap()
                    .signals
                    .get_mut(*name)
                    .unwrap();
                assert_eq!(s.len, 32, "{line}");
                s.float = true;
            }
            _ => {}
        }
    }
    msgs
}

/// A signal's raw bits, little-endian (Intel) from `start`.
fn extract(bytes: &[u8], s: &Signal) -> u64 {
    (0..s.len).fold(0u64, |acc, k| {
        let bit = s.start + k;
        acc | (u64::from((bytes[bit / 8] >> (bit % 8)) & 1) << k)
    })
}

/// The frame of `kind` and `node` with distinct values in every field, and
/// the raw value every DBC signal must read (floats as f32 bits).
fn sample(kind: FrameKind, node: u8, dims: Dims) -> (Frame<10, 4>, BTreeMap<String, u64>) {
    let x: [f32; 10] = std::array::from_fn(|k| 1.25 + k as f32 + 100.0 * f32::from(node));
    let u: [f32; 4] = std::array::from_fn(|k| -0.5 - k as f32 - 10.0 * f32::from(node));
    let (tick, counter) = (0xA1B2, 0x55);
    let mut want: BTreeMap<String, u64> = BTreeMap::new();
    want.insert("Tick".into(), u64::from(tick));
    want.insert("Counter".into(), u64::from(counter));
    let floats = |want: &mut BTreeMap<String, u64>, name: &str, v: &[f32]| {
        for (k, f) in v.iter().enumerate() {
            want.insert(format!("{name}{k}"), u64::from(f.to_bits()));
        }
    };
    let frame = match kind {
        FrameKind::Sync => {
            want.extend([("Topology".into(), 0x0302), ("Flags".into(), 0x44)]);
            Frame::Sync(SyncFrame {
                tick,
                topology: 0x0302,
                flags: 0x44,
                counter,
            })
        }
        FrameKind::Heartbeat => {
            want.insert("State".into(), 0x33);
            for (k, b) in [0xa5u8, 0x0f, 0x81].iter().enumerate() {
                want.insert(format!("Digest{k}"), u64::from(*b));
            }
            Frame::Heartbeat(Heartbeat {
                node,
                tick,
                state: 0x33,
                counter,
                digest: dswmpc_kernel::tables::TablesDigest([0xa5, 0x0f, 0x81]),
            })
        }
        FrameKind::Measurement => {
            floats(&mut want, "X", &x[..dims.nx]);
            Frame::Measurement {
                frame: Measurement {
                    node,
                    tick,
                    counter,
                    x,
                },
                dims,
            }
        }
        FrameKind::Recovery => {
            want.insert("Topology".into(), 0x0302);
            let mut replaced = NodeMask::default();
            let mut resend = NodeMask::default();
            let mut replan = NodeMask::default();
            for k in 0..16 {
                replaced.0[k] = 0x10 + k as u8;
                resend.0[k] = 0xC0 + k as u8;
                replan.0[k] = 0x60 + k as u8;
                want.insert(format!("Replaced{k}"), u64::from(replaced.0[k]));
                want.insert(format!("Resend{k}"), u64::from(resend.0[k]));
                want.insert(format!("Replan{k}"), u64::from(replan.0[k]));
            }
            let rejoin = RejoinGrant {
                node: 0x42,
                dwell: 0x03,
                topology: 0x0201,
                actuation: 0x91,
                reference: 0x92,
                replan: 0x93,
                heartbeat: 0x94,
            };
            want.extend([
                ("RejoinNode".into(), 0x42),
                ("RejoinDwell".into(), 0x03),
                ("RejoinTopology".into(), 0x0201),
                ("RejoinActuation".into(), 0x91),
                ("RejoinReference".into(), 0x92),
                ("RejoinReplan".into(), 0x93),
                ("RejoinHeartbeat".into(), 0x94),
            ]);
            Frame::Recovery(RecoveryFrame {
                tick,
                topology: 0x0302,
                counter,
                replaced,
                resend,
                replan,
                rejoin,
            })
        }
        FrameKind::Actuation => {
            want.extend([("Status".into(), 0x11), ("Iterations".into(), 0x22)]);
            floats(&mut want, "U", &u[..dims.nu]);
            let offset: [f32; 4] =
                std::array::from_fn(|k| 0.75 + k as f32 + 10.0 * f32::from(node));
            floats(&mut want, "Offset", &offset[..dims.nu]);
            let frame = Actuation {
                node,
                tick,
                status: 0x11,
                iterations: 0x22,
                counter,
                u,
                offset,
            };
            Frame::Actuation { frame, dims }
        }
        FrameKind::Reference => {
            floats(&mut want, "XRef", &x[..dims.nx]);
            floats(&mut want, "URef", &u[..dims.nu]);
            Frame::Reference {
                frame: Reference {
                    node,
                    tick,
                    counter,
                    x_ref: x,
                    u_ref: u,
                },
                dims,
            }
        }
        FrameKind::Replan => {
            want.insert("Round".into(), 0x03);
            floats(&mut want, "X", &x[..dims.nx]);
            floats(&mut want, "U", &u[..dims.nu]);
            Frame::Replan {
                frame: Replan {
                    node,
                    tick,
                    round: 0x03,
                    counter,
                    x,
                    u,
                },
                dims,
            }
        }
    };
    (frame, want)
}

/// The generator on a spec of unequal dimensions: every frame the kernel
/// encodes decodes, by the DBC's signal definitions alone, to its values.
#[test]
fn dbc_of_unequal_dims_decodes_every_frame() {
    let dir = temp_dir("unequal");
    let spec = dir.join("unequal.toml");
    std::fs::write(&spec, unequal_spec()).unwrap();
    let out = dir.join("unequal.dbc");
    dbc_command(&spec, &out)
        .map_err(|e| e.message().to_string())
        .unwrap();
    let text = std::fs::read_to_string(&out).unwrap();
    let msgs = read_dbc(&text);
    assert_eq!(msgs.len(), 2 + 5 * DIMS.len());
    let mut buf = [0u8; 64];
    let mut kinds = BTreeMap::new();
    for (&id, m) in &msgs {
        let (kind, node) = FrameKind::classify(u32::from(id)).unwrap();
        *kinds.entry(format!("{kind:?}")).or_insert(0) += 1;
        let (nx, nu) = DIMS[usize::from(node)];
        let dims = Dims { nx, nu };
        let (frame, want) = sample(kind, node, dims);
        let n = frame.encode(&mut buf).unwrap();
        assert_eq!(frame.can_id().unwrap(), id);
        let bytes = &buf[..n];
        assert_eq!(m.len, n, "length of {id:#x}");
        let fd = n > 8;
        assert_eq!(
            m.format,
            Some(if fd { 14 } else { 0 }),
            "VFrameFormat of {id:#x}"
        );
        assert_eq!(m.brs, Some(u8::from(fd)), "CANFD_BRS of {id:#x}");
        assert_eq!(
            m.signals.len(),
            want.len() + 1,
            "signals of {id:#x}: {:?}",
            m.signals.keys()
        );
        for (name, value) in &want {
            let s = m
                .signals
                .get(name)
                .unwrap_or_else(|| panic!("{name} of {id:#x}"));
            assert_eq!(extract(bytes, s), *value, "{name} of {id:#x}");
            let float =
                name.starts_with('X') || name.starts_with('U') || name.starts_with("Offset");
            assert_eq!(s.float, float, "{name} of {id:#x}");
        }
        // the CRC ends the payload and reads the codec's CRC bytes
        let crc = &m.signals["Crc"];
        assert_eq!(crc.start + crc.len, 8 * n, "{id:#x}");
        assert_eq!(crc.len, if fd { 16 } else { 8 });
        let at = crc.start / 8;
        let raw = bytes[at..]
            .iter()
            .rev()
            .fold(0u64, |a, b| a << 8 | u64::from(*b));
        assert_eq!(extract(bytes, crc), raw);
        // who sends and receives
        let name = |i: usize| format!("NODE{i}");
        let expect_rx = match kind {
            FrameKind::Reference | FrameKind::Replan => {
                let subs: Vec<String> = (0..DIMS.len())
                    .filter(|&j| TOPOLOGIES.iter().any(|t| t[j].contains(&usize::from(node))))
                    .map(name)
                    .collect();
                if subs.is_empty() {
                    "Vector__XXX".to_string()
                } else {
                    subs.join(",")
                }
            }
            FrameKind::Actuation => "PLANT".into(),
            FrameKind::Measurement => name(usize::from(node)),
            FrameKind::Sync | FrameKind::Recovery => {
                (0..DIMS.len()).map(name).collect::<Vec<_>>().join(",")
            }
            FrameKind::Heartbeat => std::iter::once("PLANT".to_string())
                .chain(
                    (0..DIMS.len())
                        .filter(|&j| j != usize::from(node))
                        .map(name),
                )
                .collect::<Vec<_>>()
                .join(","),
        };
        assert_eq!(m.receivers, expect_rx, "receivers of {id:#x}");
        let sender = if matches!(
            kind,
            FrameKind::Sync | FrameKind::Recovery | FrameKind::Measurement
        ) {
            "PLANT".into()
        } else {
            name(usize::from(node))
        };
        assert_eq!(m.sender, sender, "sender of {id:#x}");
    }
    assert_eq!(
        kinds.values().copied().collect::<Vec<_>>(),
        vec![4, 4, 4, 1, 4, 4, 1]
    );
    // some of each: classic and FD, CRC-17 and CRC-21 sizes, 64 bytes
    let lens: Vec<usize> = msgs.values().map(|m| m.len).collect();
    for len in [7, 8, 16, 20, 24, 32, 48, 64] {
        assert!(lens.contains(&len), "a {len}-byte frame in {lens:?}");
    }
    // deterministic bytes
    let again = dir.join("again.dbc");
    dbc_command(&spec, &again)
        .map_err(|e| e.message().to_string())
        .unwrap();
    assert_eq!(std::fs::read(&again).unwrap(), text.as_bytes());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn dbc_errors_name_the_file() {
    let dir = temp_dir("errors");
    let missing = dir.join("missing.toml");
    let e = dbc_command(&missing, &dir.join("a.dbc")).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(e.message().contains("missing.toml"), "{}", e.message());
    // a frame over 64 bytes: NX + NU = 15
    let big = "name = \"big\"\nhorizon = 2\ndwell_time = 1\nnext_topology = \"known\"\ntransitions = \"any\"\n\n[[subsystem]]\n"
        .to_string()
        + &format!(
            "A = {}\nB = {}\nX = {{ min = [{}], max = [{}] }}\nU = {{ min = [-1.0], max = [1.0] }}\n\n[[topology]]\nname = \"T\"\nneighbors = {{ 1 = [] }}\n",
            matrix(14, 14, 0.9, 0.0),
            matrix(14, 1, 1.0, 0.0),
            vec!["-1.0"; 14].join(", "),
            vec!["1.0"; 14].join(", ")
        );
    let spec = dir.join("big.toml");
    std::fs::write(&spec, big).unwrap();
    let e = dbc_command(&spec, &dir.join("b.dbc")).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(
        e.message().contains("big.toml") && e.message().contains("subsystem 1"),
        "{}",
        e.message()
    );
    // an output directory that does not exist: nothing written, the file named
    let spec1 = Path::new(ROOT).join("examples/paper/example1.toml");
    let out = dir.join("no/such/dir/x.dbc");
    let e = dbc_command(&spec1, &out).unwrap_err();
    assert_eq!(e.exit_code(), 4);
    assert!(e.message().contains("x.dbc"), "{}", e.message());
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------
// Response-time analysis

#[test]
fn response_time_of_a_tiny_example() {
    // three frames, one period of 10 us; C = 1, 2, 3 us
    let f = |id, c| RtaFrame {
        id,
        c_ns: c,
        period_ns: 10_000,
    };
    let frames = [f(1, 1_000), f(2, 2_000), f(3, 3_000)];
    // lowest: no blocking, both others interfere once: 1 + 2 + 3 = 6 us
    assert_eq!(response_time(&frames, 2, 2), Some(6_000));
    // highest: blocked by the longest lower frame (3 us), then itself
    assert_eq!(response_time(&frames, 0, 2), Some(4_000));
    // middle: blocked 3, the highest once, itself 2
    assert_eq!(response_time(&frames, 1, 2), Some(6_000));
    // a frame of the same id queued earlier interferes
    let same = [f(5, 1_000), f(5, 1_000)];
    assert_eq!(response_time(&same, 1, 2), Some(2_000));
    assert_eq!(response_time(&same, 0, 2), Some(1_000));
    // over 100% utilisation: no bound
    let over = [f(1, 6_000), f(2, 6_000)];
    assert_eq!(response_time(&over, 1, 2), None);
}

#[test]
fn response_time_of_the_refuted_example() {
    // Davis et al. (2007), the example that refutes the original analysis:
    // three frames of 1 ms (125 kbit/s, tau_bit = 8 us), periods 2.5, 3.5 and
    // 3.5 ms. The lowest's busy period is 7 ms, 2 instances; the first
    // responds in 3 ms (all the original analysis sees), the second in
    // w = 6 ms - 3.5 ms + 1 ms = 3.5 ms.
    let ms = 1_000_000;
    let frames = [
        RtaFrame {
            id: 1,
            c_ns: ms,
            period_ns: 2_500_000,
        },
        RtaFrame {
            id: 2,
            c_ns: ms,
            period_ns: 3_500_000,
        },
        RtaFrame {
            id: 3,
            c_ns: ms,
            period_ns: 3_500_000,
        },
    ];
    assert_eq!(response_time(&frames, 2, 8_000), Some(3_500_000));
}

// ---------------------------------------------------------------------------
// Bus load of a tick

#[test]
fn busload_of_example1() {
    let plant = BusPlant::read(&Path::new(ROOT).join("examples/paper/example1.toml"))
        .map_err(|e| e.message().to_string())
        .unwrap();
    let steady = tick_frames(&plant, TickKind::Steady);
    assert_eq!(steady.len(), 1 + 4 * 4);
    assert_eq!(tick_frames(&plant, TickKind::Switch).len(), 17 + 4 * 5);
    assert_eq!(tick_frames(&plant, TickKind::Start).len(), 17 + 4 * 5);
    // the Recovery frame, the re-plan and every Reference sent again
    assert_eq!(
        tick_frames(&plant, TickKind::Recovery).len(),
        1 + 17 + 4 * 5 + 4
    );
    let period = 10_000_000;
    let l = tick_load(&plant, TickKind::Steady, false, period);
    // Sync 7, and per node Measurement 16, Actuation 16, Reference 20, Heartbeat 8
    assert_eq!(l.payload_bytes, 7 + 4 * (16 + 16 + 20 + 8));
    let c = |len: usize| FrameBits::of(len).max_ns(BitRates::FD_500K_2M);
    let total = c(7) + 4 * (c(16) + c(16) + c(20) + c(8));
    assert_eq!(l.ns_max, total);
    // the lowest frame, nothing blocks it, everything else once: the whole tick
    assert_eq!(l.lowest_response_ns, Some(total));
    // classic only: 16 -> 2, 16 -> 2, 20 -> 3 frames
    let k = tick_load(&plant, TickKind::Steady, true, period);
    assert_eq!(k.frames, 1 + 4 * (2 + 2 + 3 + 1));
    assert_eq!(k.payload_bytes, l.payload_bytes);
    let text = busload_command(&BusloadOptions {
        specs: vec![],
        rings: vec![8],
        period_ms: None,
    })
    .map_err(|e| e.message().to_string())
    .unwrap();
    assert!(
        text.contains("ring-8")
            && text.contains("CAN FD 500k/2M steady")
            && text.contains("errors"),
        "{text}"
    );
}

/// The error term of the response-time analysis: three frames of 1 ms, a
/// 10 ms period, a bit time of 1 us. The lowest frame waits for the other
/// two, so R = 3 ms, and each error adds the error frame (31 bits) and one
/// retransmission of the longest frame: R = 3 + 1.031 k ms, so 6 errors are
/// the most that keep R within 10 ms.
#[test]
fn each_bus_error_costs_an_error_frame_and_a_retransmission() {
    let ms = 1_000_000;
    let frames: Vec<RtaFrame> = (1..=3)
        .map(|id| RtaFrame {
            id,
            c_ns: ms,
            period_ns: 10 * ms,
        })
        .collect();
    assert_eq!(response_time(&frames, 2, 1_000), Some(3 * ms));
    for k in 0..=6 {
        assert_eq!(
            response_time_with_errors(&frames, 2, 1_000, k),
            Some(3 * ms + k * (31_000 + ms)),
            "{k} errors"
        );
    }
    assert!(response_time_with_errors(&frames, 2, 1_000, 7).unwrap() > 10 * ms);
}

/// The burst that Example 1's ticks survive: every frame of the tick meets
/// the period with that many errors, and the lowest-priority frame misses
/// it with one more; faster rates survive more.
#[test]
fn the_error_burst_each_tick_survives() {
    let plant = BusPlant::read(&Path::new(ROOT).join("examples/paper/example1.toml"))
        .map_err(|e| e.message().to_string())
        .unwrap();
    let period = 10_000_000;
    let mut seen = Vec::new();
    for rates in [BitRates::FD_500K_2M, BitRates::FD_1M_5M] {
        for tick in [TickKind::Steady, TickKind::Switch, TickKind::Recovery] {
            let l = tick_load_at(&plant, tick, false, rates, period);
            let k = l.errors_survived.expect("the tick fits without errors");
            let rta: Vec<RtaFrame> = tick_frames(&plant, tick)
                .iter()
                .map(|f| RtaFrame {
                    id: u32::from(f.id),
                    c_ns: FrameBits::of(f.len).max_ns(rates),
                    period_ns: period,
                })
                .collect();
            let r =
                |m: usize, e: u64| response_time_with_errors(&rta, m, rates.nominal_bit_ns(), e);
            for m in 0..rta.len() {
                assert!(
                    r(m, k).is_some_and(|r| r <= period),
                    "{rates:?} {tick:?} frame {m}"
                );
            }
            let worst_next = (0..rta.len()).filter_map(|m| r(m, k + 1)).max().unwrap();
            assert!(
                worst_next > period,
                "{rates:?} {tick:?}: {} errors fit too",
                k + 1
            );
            seen.push(k);
        }
    }
    println!(
        "errors survived (500k/2M steady, switch, recovery; 1M/5M steady, switch, recovery): {seen:?}"
    );
    assert!(
        seen[0] > seen[1] && seen[1] > seen[2] && seen[3] > seen[0] && seen[5] > seen[2],
        "{seen:?}"
    );
    assert!(
        seen[2] >= 1,
        "the recovery tick at 500k/2M survives no error"
    );
}

/// The tick after a restart away from a switch (the Recovery and the windows
/// of the node with the most) is within the recovery tick in bits, on the
/// paper's examples, so the timing plans that have the recovery tick (the
/// board's) cover it (docs/notes.md, "A restarted node").
#[test]
fn the_rejoin_tick_is_within_the_recovery_tick() {
    for e in 1..=3 {
        let plant =
            BusPlant::read(&Path::new(ROOT).join(format!("examples/paper/example{e}.toml")))
                .map_err(|e| e.message().to_string())
                .unwrap();
        let (m, n) = (plant.dims.len(), plant.horizon);
        let rejoin = tick_frames(&plant, TickKind::Rejoin);
        let steady = tick_frames(&plant, TickKind::Steady).len();
        // the Recovery, N - 1 own entries and N per potential neighbour
        let extra = rejoin.len() - steady - 1;
        assert!(extra >= n - 1 && extra < n * m, "example {e}: {extra}");
        assert_eq!((extra - (n - 1)) % n, 0, "example {e}: {extra}");
        let period = 10_000_000;
        let r = tick_load(&plant, TickKind::Rejoin, false, period);
        let c = tick_load(&plant, TickKind::Recovery, false, period);
        assert!(
            r.ns_max <= c.ns_max,
            "example {e}: {} > {}",
            r.ns_max,
            c.ns_max
        );
        assert!(r.ns_max > tick_load(&plant, TickKind::Steady, false, period).ns_max);
    }
}
