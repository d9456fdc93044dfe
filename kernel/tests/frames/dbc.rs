use super::*;

// ---------------------------------------------------------------------------
// docs/dswmpc.dbc describes exactly these layouts (the paper's four nodes)

pub(crate) struct DbcSignal {
    pub(crate) name: String,
    pub(crate) start: usize,
    pub(crate) len: usize,
    pub(crate) float: bool,
}

pub(crate) struct DbcMessage {
    pub(crate) id: u16,
    pub(crate) len: usize,
    pub(crate) signals: Vec<DbcSignal>,
}

pub(crate) fn read_dbc() -> Vec<DbcMessage> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/dswmpc.dbc");
    let text = std::fs::read_to_string(path).expect("docs/dswmpc.dbc");
    let mut msgs: Vec<DbcMessage> = Vec::new();
    let mut floats = Vec::new();
    for line in text.lines() {
        let t: Vec<&str> = line.split_whitespace().collect();
        match t.as_slice() {
            ["BO_", id, _name, len, _sender] => msgs.push(DbcMessage {
                id: id.parse().unwrap(),
                len: len.parse().unwrap(),
                signals: Vec::new(),
            }),
            ["SG_", name, ":", pos, ..] => {
                // start|len@1+ (little-endian, Intel byte order)
                let (start, rest) = pos.split_once('|').unwrap();
                let (len, order) = rest.split_once('@').unwrap();
                assert!(order.starts_with('1'), "little-endian: {line}");
                msgs.last_mut().unwrap().signals.push(DbcSignal {
                    name: name.to_string(),
                    start: start.parse().unwrap(),
                    len: len.parse().unwrap(),
                    float: false,
                });
            }
            ["SIG_VALTYPE_", id, name, ":", "1;"] => {
                floats.push((id.parse::<u16>().unwrap(), name.to_string()))
            }
            _ => {}
        }
    }
    for (id, name) in floats {
        let m = msgs.iter_mut().find(|m| m.id == id).unwrap();
        let s = m.signals.iter_mut().find(|s| s.name == name).unwrap();
        assert_eq!(s.len, 32);
        s.float = true;
    }
    msgs
}

/// A signal's raw bits, little-endian from `start`.
pub(crate) fn extract(bytes: &[u8], start: usize, len: usize) -> u64 {
    (0..len).fold(0u64, |acc, k| {
        let bit = start + k;
        acc | (u64::from((bytes[bit / 8] >> (bit % 8)) & 1) << k)
    })
}

#[test]
fn dbc_matches_the_codec() {
    let msgs = read_dbc();
    assert_eq!(
        msgs.len(),
        22,
        "Sync + Recovery + 4 x (actuation, measurement, reference, replan, heartbeat)"
    );
    let mut buf = [0u8; 64];
    for m in &msgs {
        let (kind, node) = FrameKind::classify(u32::from(m.id)).unwrap();
        assert!(node < 4);
        let (n, expect) = dbc_sample(kind, node, &mut buf);
        assert_eq!(m.len, n, "length of {:#x}", m.id);
        let bytes = &buf[..n];
        assert_eq!(m.signals.len(), expect.len() + 1, "signals of {:#x}", m.id);
        for (name, value) in expect {
            let s = m.signals.iter().find(|s| s.name == name).unwrap();
            assert_eq!(
                extract(bytes, s.start, s.len),
                value,
                "{name} of {:#x}",
                m.id
            );
            assert_eq!(
                s.float,
                name.contains('X') || name.contains('U') || name.starts_with("Offset")
            );
        }
        // The CRC is the last signal and ends the payload.
        let crc = m.signals.iter().find(|s| s.name == "Crc").unwrap();
        assert_eq!(crc.start + crc.len, 8 * n);
        assert_eq!(crc.len, if n <= 8 { 8 } else { 16 });
        let c = extract(bytes, crc.start, crc.len);
        let mut input = m.id.to_le_bytes().to_vec();
        input.extend_from_slice(&bytes[..crc.start / 8]);
        let expect = if n <= 8 {
            u64::from(crc8_autosar(&input))
        } else {
            u64::from(crc16_ibm3740(&input))
        };
        assert_eq!(c, expect);
    }
}

/// The signals a DBC message must read: name and raw value.
type Expect = Vec<(&'static str, u64)>;

/// A frame of `kind` from `node` with distinct values per field, encoded
/// into `buf`: its length and what each DBC signal must read.
fn dbc_sample(kind: FrameKind, node: u8, buf: &mut [u8; 64]) -> (usize, Expect) {
    match kind {
        FrameKind::Sync => dbc_sync(buf),
        FrameKind::Recovery => dbc_recovery(buf),
        FrameKind::Heartbeat => dbc_heartbeat(node, buf),
        _ => dbc_stream(kind, node, buf),
    }
}

/// The Sync of [`dbc_sample`].
fn dbc_sync(buf: &mut [u8; 64]) -> (usize, Expect) {
    let f = SyncFrame {
        tick: 0xA1B2,
        topology: 0x0302,
        flags: 0x44,
        counter: 0x55,
    };
    let n = f.encode(buf).unwrap();
    let v = vec![
        ("Tick", 0xA1B2),
        ("Topology", 0x0302),
        ("Flags", 0x44),
        ("Counter", 0x55),
    ];
    (n, v)
}

/// The Recovery of [`dbc_sample`].
fn dbc_recovery(buf: &mut [u8; 64]) -> (usize, Expect) {
    let mut replaced = NodeMask::default();
    let mut resend = NodeMask::default();
    replaced.insert(1);
    resend.insert(1);
    resend.insert(3);
    let f = RecoveryFrame {
        tick: 0xA1B2,
        topology: 0x0302,
        counter: 0x55,
        replaced,
        resend,
        replan: NodeMask::default(),
        rejoin: RejoinGrant {
            node: 2,
            dwell: 1,
            topology: 0x0403,
            actuation: 0x11,
            reference: 0x22,
            replan: 0x33,
            heartbeat: 0x44,
        },
    };
    let n = f.encode(buf).unwrap();
    const NAMES: [[&str; 16]; 3] = [
        [
            "Replaced0",
            "Replaced1",
            "Replaced2",
            "Replaced3",
            "Replaced4",
            "Replaced5",
            "Replaced6",
            "Replaced7",
            "Replaced8",
            "Replaced9",
            "Replaced10",
            "Replaced11",
            "Replaced12",
            "Replaced13",
            "Replaced14",
            "Replaced15",
        ],
        [
            "Resend0", "Resend1", "Resend2", "Resend3", "Resend4", "Resend5", "Resend6", "Resend7",
            "Resend8", "Resend9", "Resend10", "Resend11", "Resend12", "Resend13", "Resend14",
            "Resend15",
        ],
        [
            "Replan0", "Replan1", "Replan2", "Replan3", "Replan4", "Replan5", "Replan6", "Replan7",
            "Replan8", "Replan9", "Replan10", "Replan11", "Replan12", "Replan13", "Replan14",
            "Replan15",
        ],
    ];
    let mut v = vec![("Tick", 0xA1B2), ("Topology", 0x0302), ("Counter", 0x55)];
    for (k, ((a, b), c)) in NAMES[0].iter().zip(NAMES[1]).zip(NAMES[2]).enumerate() {
        v.push((a, u64::from(replaced.0[k])));
        v.push((b, u64::from(resend.0[k])));
        v.push((c, 0));
    }
    v.extend([
        ("RejoinNode", 2),
        ("RejoinDwell", 1),
        ("RejoinTopology", 0x0403),
        ("RejoinActuation", 0x11),
        ("RejoinReference", 0x22),
        ("RejoinReplan", 0x33),
        ("RejoinHeartbeat", 0x44),
    ]);
    (n, v)
}

/// The Heartbeat of [`dbc_sample`].
fn dbc_heartbeat(node: u8, buf: &mut [u8; 64]) -> (usize, Expect) {
    let f = Heartbeat {
        node,
        tick: 0xA1B2,
        state: 0x33,
        counter: 0x55,
        digest: TablesDigest([0xa5, 0x0f, 0x81]),
    };
    let n = f.encode(buf).unwrap();
    (
        n,
        vec![
            ("Tick", 0xA1B2),
            ("State", 0x33),
            ("Counter", 0x55),
            ("Digest0", 0xa5),
            ("Digest1", 0x0f),
            ("Digest2", 0x81),
        ],
    )
}

/// The Actuation, Measurement, Reference or Replan of [`dbc_sample`].
fn dbc_stream(kind: FrameKind, node: u8, buf: &mut [u8; 64]) -> (usize, Expect) {
    let (x, u) = (
        [1.25f32 + f32::from(node), -3.5],
        [0.0625f32 * f32::from(node + 1)],
    );
    match kind {
        FrameKind::Actuation => {
            let f = Actuation {
                node,
                tick: 0xA1B2,
                status: 0x11,
                iterations: 0x22,
                counter: 0x55,
                u,
                offset: u.map(|v| v + 0.5),
            };
            let n = f.encode(buf).unwrap();
            let v = vec![
                ("Tick", 0xA1B2),
                ("Status", 0x11),
                ("Iterations", 0x22),
                ("Counter", 0x55),
                ("U0", u64::from(u[0].to_bits())),
                ("Offset0", u64::from((u[0] + 0.5).to_bits())),
            ];
            (n, v)
        }
        FrameKind::Measurement => {
            let f = Measurement {
                node,
                tick: 0xA1B2,
                counter: 0x55,
                x,
            };
            let n = f.encode(buf).unwrap();
            let v = vec![
                ("Tick", 0xA1B2),
                ("Counter", 0x55),
                ("X0", u64::from(x[0].to_bits())),
                ("X1", u64::from(x[1].to_bits())),
            ];
            (n, v)
        }
        FrameKind::Reference => {
            let f = Reference {
                node,
                tick: 0xA1B2,
                counter: 0x55,
                x_ref: x,
                u_ref: u,
            };
            let n = f.encode(buf).unwrap();
            let v = vec![
                ("Tick", 0xA1B2),
                ("Counter", 0x55),
                ("XRef0", u64::from(x[0].to_bits())),
                ("XRef1", u64::from(x[1].to_bits())),
                ("URef0", u64::from(u[0].to_bits())),
            ];
            (n, v)
        }
        FrameKind::Replan => {
            let f = Replan {
                node,
                tick: 0xA1B2,
                round: 0x44,
                counter: 0x55,
                x,
                u,
            };
            let n = f.encode(buf).unwrap();
            let v = vec![
                ("Tick", 0xA1B2),
                ("Round", 0x44),
                ("Counter", 0x55),
                ("X0", u64::from(x[0].to_bits())),
                ("X1", u64::from(x[1].to_bits())),
                ("U0", u64::from(u[0].to_bits())),
            ];
            (n, v)
        }
        other => unreachable!("{other:?} is no stream of a node's samples"),
    }
}

/// The public field table (`FrameKind::wire_fields`, what the DBC generator
/// describes) matches what `encode()` writes: for several dimensions, every
/// field read at its offset with its type is the struct's value, the fields
/// tile the body from byte 0 without gaps, and `FrameKind::layout` is the
/// encoded length.
#[test]
fn field_offsets_match_the_codec() {
    let mut buf = [0u8; 64];
    for (nx, nu) in [
        (1, 1),
        (2, 1),
        (3, 1),
        (6, 3),
        (10, 4),
        (0, 0),
        (1, 0),
        (0, 2),
    ] {
        let dims = Dims { nx, nu };
        let mut x = [0.0f32; MX];
        let mut u = [0.0f32; MU];
        for (k, v) in x.iter_mut().enumerate() {
            *v = 1.5 + k as f32;
        }
        for (k, v) in u.iter_mut().enumerate() {
            *v = -0.25 - k as f32;
        }
        for kind in FrameKind::ALL {
            let frame = offset_sample(kind, dims, &x, &u);
            let n = frame.encode(&mut buf).unwrap();
            let layout = kind.layout(dims).unwrap();
            assert_eq!(layout.len, n, "{kind:?} {dims:?}");
            let mut end = 0;
            for f in kind.wire_fields(dims) {
                assert_eq!(f.offset, end, "{kind:?} {dims:?} {}: no gap", f.name);
                end += f.ty.size();
                let at = &buf[f.offset..end];
                let got = match f.ty {
                    FieldType::U8 => u64::from(at[0]),
                    FieldType::U16 => u64::from(u16::from_le_bytes([at[0], at[1]])),
                    FieldType::F32 => u64::from(u32::from_le_bytes([at[0], at[1], at[2], at[3]])),
                };
                let k = f.element.unwrap_or(0);
                let want = expected_field(kind, f.name, k, &x, &u);
                assert_eq!(got, want, "{kind:?} {dims:?} {}[{k}]", f.name);
                assert_eq!(
                    f.element.is_some(),
                    f.ty == FieldType::F32
                        || matches!(f.name, "digest" | "replaced" | "resend" | "replan")
                );
            }
            assert_eq!(
                end, layout.body,
                "{kind:?} {dims:?}: the fields are the body"
            );
        }
    }
}

/// The largest dimensions the field-offset test encodes.
const MX: usize = 10;
const MU: usize = 4;
/// The node, tick and counter of the field-offset test's frames.
const NODE: u8 = 5;
const TICK: u16 = 0xA1B2;
const COUNTER: u8 = 0x55;

/// A frame of `kind` with a distinct value in every field (the field-offset
/// test's).
fn offset_sample(kind: FrameKind, dims: Dims, x: &[f32; MX], u: &[f32; MU]) -> Frame<MX, MU> {
    let (node, tick, counter, x, u) = (NODE, TICK, COUNTER, *x, *u);
    match kind {
        FrameKind::Sync => Frame::Sync(SyncFrame {
            tick,
            topology: 0x0302,
            flags: 0x44,
            counter,
        }),
        FrameKind::Recovery => Frame::Recovery(RecoveryFrame {
            tick,
            topology: 0x0302,
            counter,
            replaced: NodeMask([0x5A; MASK_BYTES]),
            resend: NodeMask([0xA5; MASK_BYTES]),
            replan: NodeMask([0x3C; MASK_BYTES]),
            rejoin: RejoinGrant {
                node: 0x05,
                dwell: 0x06,
                topology: 0x0B0C,
                actuation: 0x07,
                reference: 0x08,
                replan: 0x09,
                heartbeat: 0x0A,
            },
        }),
        FrameKind::Heartbeat => Frame::Heartbeat(Heartbeat {
            node,
            tick,
            state: 0x33,
            counter,
            digest: TablesDigest([0xa5, 0x0f, 0x81]),
        }),
        FrameKind::Measurement => Frame::Measurement {
            frame: Measurement {
                node,
                tick,
                counter,
                x,
            },
            dims,
        },
        FrameKind::Actuation => Frame::Actuation {
            frame: Actuation {
                node,
                tick,
                status: 0x11,
                iterations: 0x22,
                counter,
                u,
                offset: u,
            },
            dims,
        },
        FrameKind::Reference => Frame::Reference {
            frame: Reference {
                node,
                tick,
                counter,
                x_ref: x,
                u_ref: u,
            },
            dims,
        },
        FrameKind::Replan => Frame::Replan {
            frame: Replan {
                node,
                tick,
                round: 0x44,
                counter,
                x,
                u,
            },
            dims,
        },
    }
}

/// The value field `name` (element `k`) of [`offset_sample`]'s frame must
/// read, as raw bits.
fn expected_field(kind: FrameKind, name: &str, k: usize, x: &[f32; MX], u: &[f32; MU]) -> u64 {
    match (kind, name) {
        (_, "tick") => u64::from(TICK),
        (_, "counter") => u64::from(COUNTER),
        (_, "topology") => 0x0302,
        (_, "flags" | "round") => 0x44,
        (_, "state") => 0x33,
        (_, "status") => 0x11,
        (_, "iterations") => 0x22,
        (_, "x" | "x_ref") => u64::from(x[k].to_bits()),
        (_, "u" | "u_ref") => u64::from(u[k].to_bits()),
        (FrameKind::Actuation, "offset") => u64::from(u[k].to_bits()),
        (FrameKind::Recovery, "replaced") => 0x5A,
        (FrameKind::Recovery, "resend") => 0xA5,
        (FrameKind::Recovery, "replan") => 0x3C,
        (FrameKind::Recovery, "rejoin_node") => 0x05,
        (FrameKind::Recovery, "rejoin_dwell") => 0x06,
        (FrameKind::Recovery, "rejoin_topology") => 0x0B0C,
        (FrameKind::Recovery, "rejoin_actuation") => 0x07,
        (FrameKind::Recovery, "rejoin_reference") => 0x08,
        (FrameKind::Recovery, "rejoin_replan") => 0x09,
        (FrameKind::Recovery, "rejoin_heartbeat") => 0x0A,
        (_, "digest") => u64::from([0xa5u8, 0x0f, 0x81][k]),
        (_, other) => panic!("{kind:?}: field {other} not checked"),
    }
}
