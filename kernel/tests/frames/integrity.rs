use super::*;

// ---------------------------------------------------------------------------
// Integrity

#[test]
fn every_single_bit_flip_of_the_payload_is_rejected_by_the_crc() {
    let mut flips = 0;
    for Golden {
        id,
        bytes,
        decode,
        dims,
    } in goldens()
    {
        assert_eq!(decode(id, &bytes), Ok(()));
        assert!(Frame::<2, 1>::decode(id, &bytes, &dims).is_ok());
        for bit in 0..bytes.len() * 8 {
            let mut p = bytes.clone();
            p[bit / 8] ^= 1 << (bit % 8);
            assert_eq!(
                decode(id, &p),
                Err(FrameError::BadCrc),
                "id {id:#x} bit {bit}"
            );
            assert_eq!(
                Frame::<2, 1>::decode(id, &p, &dims),
                Err(FrameError::BadCrc)
            );
            flips += 1;
        }
    }
    assert_eq!(flips, 8 * (7 + 8 + 16 + 8 + 16 + 20));
}

#[test]
fn every_single_bit_flip_of_the_id_is_rejected() {
    // The id is inside the CRC: a frame moved to another node, or to another
    // message type of the same length, fails the CRC.
    for Golden {
        id,
        bytes,
        decode,
        dims,
    } in goldens()
    {
        for bit in 0..11 {
            let flipped = id ^ (1 << bit);
            assert!(
                Frame::<2, 1>::decode(flipped, &bytes, &dims).is_err(),
                "id {id:#x} -> {flipped:#x}"
            );
            assert!(decode(flipped, &bytes).is_err());
        }
    }
    // Moved to another node, same type: the CRC is what catches it.
    let (_, _, bytes) = golden_measurement();
    assert_eq!(
        Measurement::<2>::decode(0x182u16, &bytes),
        Err(FrameError::BadCrc)
    );
}

#[test]
fn truncated_and_extended_payloads_are_rejected() {
    for Golden {
        id,
        bytes,
        decode,
        dims,
    } in goldens()
    {
        for len in 0..=72 {
            if len == bytes.len() {
                continue;
            }
            let mut p = bytes.clone();
            p.resize(len, 0);
            assert_eq!(
                decode(id, &p),
                Err(FrameError::WrongLength),
                "id {id:#x} len {len}"
            );
            assert_eq!(
                Frame::<2, 1>::decode(id, &p, &dims),
                Err(FrameError::WrongLength)
            );
        }
        // Cut or extended to another DLC length with a resealed CRC: still the wrong length.
        for len in [bytes.len() - 1, fd_length(bytes.len() + 1).unwrap()] {
            let mut p = bytes.clone();
            p.resize(len, 0);
            reseal(id, &mut p);
            assert_eq!(decode(id, &p), Err(FrameError::WrongLength));
        }
    }
}

#[test]
fn non_finite_floats_are_rejected_on_both_sides() {
    let bad = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -f32::NAN];
    for v in bad {
        let mut buf = [0u8; 64];
        let mut m = golden_measurement().0;
        m.x[1] = v;
        assert_eq!(m.encode(&mut buf), Err(FrameError::NonFinite));
        let mut a = golden_actuation().0;
        a.u[0] = v;
        assert_eq!(a.encode(&mut buf), Err(FrameError::NonFinite));
        let mut r = golden_reference().0;
        r.u_ref[0] = v;
        assert_eq!(r.encode(&mut buf), Err(FrameError::NonFinite));
        r = golden_reference().0;
        r.x_ref[0] = v;
        assert_eq!(r.encode(&mut buf), Err(FrameError::NonFinite));
    }
    // Received: every float position of each golden frame, with a valid CRC.
    let offsets: [&[usize]; 6] = [&[], &[], &[3, 7], &[3], &[5], &[3, 7, 11]];
    for (g, offsets) in goldens().into_iter().zip(offsets) {
        for &off in offsets {
            for v in bad {
                let mut p = g.bytes.clone();
                p[off..off + 4].copy_from_slice(&v.to_le_bytes());
                reseal(g.id, &mut p);
                assert_eq!((g.decode)(g.id, &p), Err(FrameError::NonFinite));
                assert_eq!(
                    Frame::<2, 1>::decode(g.id, &p, &g.dims),
                    Err(FrameError::NonFinite)
                );
            }
        }
    }
}

#[test]
fn non_zero_padding_is_rejected_even_with_a_valid_crc() {
    let pads = [0..0, 0..0, 11..14, 0..0, 13..14, 15..18];
    for (g, pad) in goldens().into_iter().zip(pads) {
        for k in pad {
            for byte in [0x01, 0x80, 0xFF] {
                let mut p = g.bytes.clone();
                p[k] = byte;
                reseal(g.id, &mut p);
                assert_eq!((g.decode)(g.id, &p), Err(FrameError::NonZeroPadding));
                assert_eq!(
                    Frame::<2, 1>::decode(g.id, &p, &g.dims),
                    Err(FrameError::NonZeroPadding)
                );
            }
        }
    }
}

#[test]
fn ids_are_checked() {
    let (_, _, bytes) = golden_measurement();
    // Another type's id.
    assert_eq!(
        Measurement::<2>::decode(0x101u16, &bytes),
        Err(FrameError::WrongId)
    );
    assert_eq!(
        Actuation::<1>::decode(0x181u16, &bytes),
        Err(FrameError::WrongId)
    );
    assert_eq!(
        SyncFrame::decode(0x700u16, &bytes),
        Err(FrameError::WrongId)
    );
    // Not a bus id at all, including extended ids.
    for id in [
        0u32,
        0x07F,
        0x082,
        0x0FF,
        0x300,
        0x6FF,
        0x780,
        0x7FF,
        0x800,
        0x1FFF_FFFF,
        u32::MAX,
    ] {
        assert_eq!(
            Measurement::<2>::decode(id, &bytes),
            Err(FrameError::UnknownId)
        );
        assert_eq!(
            Frame::<2, 1>::decode(id, &bytes, &PAPER),
            Err(FrameError::UnknownId)
        );
    }
    // Classification.
    assert_eq!(FrameKind::classify(0x080), Ok((FrameKind::Sync, 0)));
    assert_eq!(FrameKind::classify(0x17F), Ok((FrameKind::Actuation, 0x7F)));
    assert_eq!(FrameKind::classify(0x180), Ok((FrameKind::Measurement, 0)));
    assert_eq!(FrameKind::classify(0x27F), Ok((FrameKind::Reference, 0x7F)));
    assert_eq!(FrameKind::classify(0x283), Ok((FrameKind::Replan, 3)));
    assert_eq!(FrameKind::classify(0x2FF), Ok((FrameKind::Replan, 0x7F)));
    assert_eq!(FrameKind::classify(0x703), Ok((FrameKind::Heartbeat, 3)));
    // Node index out of range on the sending side.
    let mut buf = [0u8; 64];
    let mut m = golden_measurement().0;
    m.node = 0x80;
    assert_eq!(m.encode(&mut buf), Err(FrameError::NodeOutOfRange));
    assert_eq!(m.can_id(), Err(FrameError::NodeOutOfRange));
    let h = Heartbeat {
        node: 0xFF,
        ..Heartbeat::default()
    };
    assert_eq!(h.encode(&mut buf), Err(FrameError::NodeOutOfRange));
    assert_eq!(FrameKind::Reference.id(0x7F), Ok(0x27F));
    assert_eq!(FrameKind::Sync.id(0x99), Ok(0x080));
}

#[test]
fn errors_display_and_are_copy() {
    let e = FrameError::BadCrc;
    let f = e;
    assert_eq!(e, f);
    assert_eq!(e.to_string(), "CRC mismatch");
}
