use super::*;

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
pub(crate) fn matrix(rows: usize, cols: usize, diag: f64, off: f64) -> String {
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
pub(crate) const DIMS: [(usize, usize); 4] = [(3, 1), (6, 3), (1, 1), (10, 4)];
/// Node i's neighbours in each topology (0-based).
pub(crate) const TOPOLOGIES: [[&[usize]; 4]; 2] =
    [[&[1], &[0, 2], &[], &[0]], [&[3], &[], &[1], &[]]];

pub(crate) fn unequal_spec() -> String {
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

pub(crate) struct Signal {
    pub(crate) start: usize,
    pub(crate) len: usize,
    pub(crate) float: bool,
}

pub(crate) struct Message {
    pub(crate) len: usize,
    pub(crate) sender: String,
    pub(crate) receivers: String,
    pub(crate) signals: BTreeMap<String, Signal>,
    pub(crate) format: Option<u8>,
    pub(crate) brs: Option<u8>,
}

/// The DBC's messages by id: what a DBC tool reads of them.
pub(crate) fn read_dbc(text: &str) -> BTreeMap<u16, Message> {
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
pub(crate) fn extract(bytes: &[u8], s: &Signal) -> u64 {
    (0..s.len).fold(0u64, |acc, k| {
        let bit = s.start + k;
        acc | (u64::from((bytes[bit / 8] >> (bit % 8)) & 1) << k)
    })
}

/// The frame of `kind` and `node` with distinct values in every field, and
/// the raw value every DBC signal must read (floats as f32 bits).
pub(crate) fn sample(
    kind: FrameKind,
    node: u8,
    dims: Dims,
) -> (Frame<10, 4>, BTreeMap<String, u64>) {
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
        FrameKind::Recovery => sample_recovery(tick, counter, &mut want),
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

/// A Recovery frame with distinct values in every field (its masks and its
/// rejoin grant), and what every DBC signal must read.
fn sample_recovery(tick: u16, counter: u8, want: &mut BTreeMap<String, u64>) -> Frame<10, 4> {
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
        // j takes `node`'s Reference if `node` is a potential neighbour of
        // j, its Replan if `node` is within N = 4 hops of j along them
        let potential = |j: usize, k: usize| TOPOLOGIES.iter().any(|t| t[j].contains(&k));
        let within = |j: usize, hops: usize| {
            let mut reach = vec![j];
            for _ in 0..hops {
                let next: Vec<usize> = (0..DIMS.len())
                    .filter(|&k| reach.iter().any(|&r| r == k || potential(r, k)))
                    .collect();
                reach = next;
            }
            reach.contains(&usize::from(node))
        };
        let expect_rx = match kind {
            FrameKind::Reference | FrameKind::Replan => {
                let subs: Vec<String> = (0..DIMS.len())
                    .filter(|&j| match kind {
                        FrameKind::Reference => potential(j, usize::from(node)),
                        _ => j != usize::from(node) && within(j, 4),
                    })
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
