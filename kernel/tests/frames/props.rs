use super::*;

// ---------------------------------------------------------------------------
// Properties (proptest) and the fuzz body on stable

pub(crate) fn finite() -> impl Strategy<Value = f32> {
    any::<f32>().prop_filter("finite", |v| v.is_finite())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn prop_roundtrip_paper_dims(
        node in 0u8..=0x7F, tick: u16, counter: u8, status: u8, iterations: u8,
        x in proptest::array::uniform2(finite()), u in proptest::array::uniform1(finite()),
    ) {
        let m = Measurement { node, tick, counter, x };
        prop_assert_eq!(Measurement::<2>::decode(m.can_id().unwrap(), &enc(|b| m.encode(b))), Ok(m));
        let a = Actuation { node, tick, status, iterations, counter, u, offset: u };
        prop_assert_eq!(Actuation::<1>::decode(a.can_id().unwrap(), &enc(|b| a.encode(b))), Ok(a));
        let r = Reference { node, tick, counter, x_ref: x, u_ref: u };
        let bytes = enc(|b| r.encode(b));
        prop_assert_eq!(Reference::<2, 1>::decode(r.can_id().unwrap(), &bytes), Ok(r));
        prop_assert_eq!(
            Frame::<2, 1>::decode(r.can_id().unwrap(), &bytes, &PAPER),
            Ok(Frame::Reference { frame: r, dims: PAPER })
        );
        // The layout is the concatenation of the fields, little-endian.
        prop_assert_eq!(&bytes[0..2], &tick.to_le_bytes());
        prop_assert_eq!(bytes[2], counter);
        prop_assert_eq!(&bytes[3..7], &x[0].to_le_bytes());
        prop_assert_eq!(&bytes[11..15], &u[0].to_le_bytes());
    }

    #[test]
    fn prop_roundtrip_other_dims(
        node in 0u8..=0x7F, tick: u16, counter: u8,
        x in proptest::array::uniform5(finite()), u in proptest::array::uniform3(finite()),
    ) {
        let r = Reference { node, tick, counter, x_ref: x, u_ref: u };
        let bytes = enc(|b| r.encode(b));
        prop_assert_eq!(bytes.len(), 48);
        prop_assert_eq!(Reference::<5, 3>::decode(r.can_id().unwrap(), &bytes), Ok(r));
        let m = Measurement { node, tick, counter, x };
        prop_assert_eq!(Measurement::<5>::decode(m.can_id().unwrap(), &enc(|b| m.encode(b))), Ok(m));
        let a = Actuation { node, tick, status: 1, iterations: 2, counter, u, offset: u };
        prop_assert_eq!(Actuation::<3>::decode(a.can_id().unwrap(), &enc(|b| a.encode(b))), Ok(a));
    }

    #[test]
    fn prop_crc_matches_the_independent_one(id in 0u16..0x800, data in proptest::collection::vec(any::<u8>(), 0..64)) {
        let mut input = id.to_le_bytes().to_vec();
        input.extend_from_slice(&data);
        prop_assert_eq!(CrcKind::Crc8Autosar.compute(id, &data), [crc8_autosar(&input), 0]);
        prop_assert_eq!(CrcKind::Crc16Ibm3740.compute(id, &data), crc16_ibm3740(&input).to_le_bytes());
    }
}

/// Ids worth hitting: every base, nodes at the edges, neighbours of the ranges, anything.
pub(crate) fn interesting_id() -> impl Strategy<Value = u16> {
    prop_oneof![
        Just(0x080u16),
        (0u16..4).prop_map(|i| 0x100 + i),
        (0u16..4).prop_map(|i| 0x180 + i),
        (0u16..4).prop_map(|i| 0x200 + i),
        (0u16..4).prop_map(|i| 0x700 + i),
        prop::sample::select(vec![
            0x07Fu16, 0x081, 0x0FF, 0x17F, 0x1FF, 0x27F, 0x280, 0x6FF, 0x77F, 0x780, 0x7FF, 0x800,
            0xFFFF
        ]),
        any::<u16>(),
    ]
}

/// A valid frame of some type and dimensions, as fuzz input (id LE + payload).
pub(crate) fn valid_frame() -> impl Strategy<Value = Vec<u8>> {
    (
        0u8..4,
        any::<u16>(),
        any::<u8>(),
        proptest::array::uniform4(finite()),
        0usize..7,
    )
        .prop_map(|(node, tick, counter, v, which)| {
            let mut buf = [0u8; 64];
            let (id, n) = match which {
                0 => {
                    let f = SyncFrame {
                        tick,
                        topology: u16::from(counter),
                        flags: node,
                        counter,
                    };
                    (f.can_id().unwrap(), f.encode(&mut buf).unwrap())
                }
                1 => {
                    let f = Heartbeat {
                        node,
                        tick,
                        state: 1,
                        counter,
                        digest: TablesDigest([1, 2, 3]),
                    };
                    (f.can_id().unwrap(), f.encode(&mut buf).unwrap())
                }
                2 => {
                    let f = Measurement {
                        node,
                        tick,
                        counter,
                        x: [v[0], v[1]],
                    };
                    (f.can_id().unwrap(), f.encode(&mut buf).unwrap())
                }
                3 => {
                    let f = Measurement {
                        node,
                        tick,
                        counter,
                        x: [v[0]],
                    };
                    (f.can_id().unwrap(), f.encode(&mut buf).unwrap())
                }
                4 => {
                    let f = Actuation {
                        node,
                        tick,
                        status: 0,
                        iterations: 4,
                        counter,
                        u: [v[2]],
                        offset: [v[1]],
                    };
                    (f.can_id().unwrap(), f.encode(&mut buf).unwrap())
                }
                5 => {
                    let f = Reference {
                        node,
                        tick,
                        counter,
                        x_ref: [v[0], v[1]],
                        u_ref: [v[3]],
                    };
                    (f.can_id().unwrap(), f.encode(&mut buf).unwrap())
                }
                _ => {
                    let f = Reference {
                        node,
                        tick,
                        counter,
                        x_ref: v,
                        u_ref: [v[1], v[2]],
                    };
                    (f.can_id().unwrap(), f.encode(&mut buf).unwrap())
                }
            };
            let mut data = id.to_le_bytes().to_vec();
            data.extend_from_slice(&buf[..n]);
            data
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16384))]

    /// Arbitrary ids and bytes: nothing panics, anything accepted re-encodes identically.
    #[test]
    fn prop_fuzz_arbitrary_bytes(id in interesting_id(), bytes in proptest::collection::vec(any::<u8>(), 0..72)) {
        let mut data = id.to_le_bytes().to_vec();
        data.extend_from_slice(&bytes);
        prop_assert!(fuzz_decode(&data).is_ok());
        let _ = Frame::<2, 1>::decode(id, &bytes, &PAPER);
        let _ = Frame::<4, 2>::decode(u32::from(id) | 0x1000_0000, &bytes, &PAPER);
    }

    /// Valid frames are accepted by some decoder; mutated ones (a byte changed,
    /// cut, extended, or the id changed) are fine too or rejected, never a panic.
    #[test]
    fn prop_fuzz_valid_and_mutated_frames(
        data in valid_frame(), at: prop::sample::Index, byte: u8, cut in 0usize..4, grow in 0usize..4, id_xor in 0u16..0x800,
    ) {
        prop_assert!(fuzz_decode(&data).unwrap() >= 1, "a valid frame is accepted");
        let mut m = data.clone();
        let k = at.index(m.len());
        m[k] ^= byte;
        prop_assert!(fuzz_decode(&m).is_ok());
        let mut m = data.clone();
        m.truncate(m.len().saturating_sub(cut));
        prop_assert!(fuzz_decode(&m).is_ok());
        let mut m = data.clone();
        m.extend(std::iter::repeat_n(byte, grow));
        prop_assert!(fuzz_decode(&m).is_ok());
        let mut m = data.clone();
        m[0] ^= id_xor.to_le_bytes()[0];
        m[1] ^= id_xor.to_le_bytes()[1];
        prop_assert!(fuzz_decode(&m).is_ok());
    }
}

#[test]
fn fuzz_decode_accepts_the_goldens() {
    for Golden { id, bytes, .. } in goldens() {
        let mut data = id.to_le_bytes().to_vec();
        data.extend_from_slice(&bytes);
        assert!(fuzz_decode(&data).unwrap() >= 1, "id {id:#x}");
    }
    assert_eq!(fuzz_decode(&[]), Ok(0));
    assert_eq!(fuzz_decode(&[0x80]), Ok(0));
}
