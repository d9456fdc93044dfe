//! The frame codec (`dswmpc_kernel::frames`): round trips, golden byte layouts,
//! integrity (CRC, lengths, padding, floats, ids), dispatch through `Frame`,
//! counter and tick verdicts, and the fuzz property on random input.

use dswmpc_kernel::frames::*;
use dswmpc_kernel::tables::{PlantTable, SubsystemTable, TablesDigest};
use proptest::prelude::*;

// ---------------------------------------------------------------------------
// An independent CRC (bitwise, from the catalogue parameters) and helpers

fn crc8_autosar(data: &[u8]) -> u8 {
    let mut c: u8 = 0xFF;
    for &b in data {
        c ^= b;
        for _ in 0..8 {
            c = if c & 0x80 != 0 {
                (c << 1) ^ 0x2F
            } else {
                c << 1
            };
        }
    }
    c ^ 0xFF
}

fn crc16_ibm3740(data: &[u8]) -> u16 {
    let mut c: u16 = 0xFFFF;
    for &b in data {
        c ^= u16::from(b) << 8;
        for _ in 0..8 {
            c = if c & 0x8000 != 0 {
                (c << 1) ^ 0x1021
            } else {
                c << 1
            };
        }
    }
    c
}

/// Rewrite the CRC of a payload (after a deliberate change) as the spec says:
/// classic (<= 8 bytes) CRC-8 in the last byte, else CRC-16 LE in the last two,
/// over the id (2 bytes LE) and every byte before the CRC.
fn reseal(id: u16, p: &mut [u8]) {
    let n = p.len();
    let mut input = id.to_le_bytes().to_vec();
    if n <= 8 {
        input.extend_from_slice(&p[..n - 1]);
        p[n - 1] = crc8_autosar(&input);
    } else {
        input.extend_from_slice(&p[..n - 2]);
        p[n - 2..].copy_from_slice(&crc16_ibm3740(&input).to_le_bytes());
    }
}

fn enc<F: Fn(&mut [u8; 64]) -> Result<usize, FrameError>>(f: F) -> Vec<u8> {
    let mut buf = [0xAAu8; 64];
    let n = f(&mut buf).expect("encode");
    assert!(
        buf[n..].iter().all(|&b| b == 0),
        "bytes past the payload zeroed"
    );
    buf[..n].to_vec()
}

const PAPER: Dims = Dims { nx: 2, nu: 1 };

// ---------------------------------------------------------------------------
// Golden frames: the exact bytes, written out (docs/frames.md has the layouts)

fn golden_sync() -> (SyncFrame, u16, Vec<u8>) {
    let f = SyncFrame {
        tick: 0x1234,
        topology: 2,
        flags: 0x01,
        counter: 7,
    };
    (f, 0x080, vec![0x34, 0x12, 0x02, 0x00, 0x01, 0x07, 0x4A])
}

fn golden_heartbeat() -> (Heartbeat, u16, Vec<u8>) {
    let f = Heartbeat {
        node: 3,
        tick: 0xBEEF,
        state: 2,
        counter: 200,
        digest: TablesDigest([0x12, 0x34, 0x56]),
    };
    (
        f,
        0x703,
        vec![0xEF, 0xBE, 0x02, 0xC8, 0x12, 0x34, 0x56, 0x5B],
    )
}

fn golden_measurement() -> (Measurement<2>, u16, Vec<u8>) {
    let f = Measurement {
        node: 1,
        tick: 14,
        counter: 5,
        x: [1.5, -0.25],
    };
    #[rustfmt::skip]
    let bytes = vec![
        0x0E, 0x00, // tick 14
        0x05, // counter
        0x00, 0x00, 0xC0, 0x3F, // x[0] = 1.5
        0x00, 0x00, 0x80, 0xBE, // x[1] = -0.25
        0x00, 0x00, 0x00, // padding to 16
        0x20, 0x84, // CRC-16/IBM-3740 over 81 01 + bytes 0..14
    ];
    (f, 0x181, bytes)
}

fn golden_measurement_classic() -> (Measurement<1>, u16, Vec<u8>) {
    let f = Measurement {
        node: 1,
        tick: 14,
        counter: 5,
        x: [1.5],
    };
    (
        f,
        0x181,
        vec![0x0E, 0x00, 0x05, 0x00, 0x00, 0xC0, 0x3F, 0xA6],
    )
}

fn golden_actuation() -> (Actuation<1>, u16, Vec<u8>) {
    let f = Actuation {
        node: 2,
        tick: 14,
        status: 0,
        iterations: 3,
        counter: 9,
        u: [0.125],
        offset: [-0.5],
    };
    #[rustfmt::skip]
    let bytes = vec![
        0x0E, 0x00, // tick echo 14
        0x00, // status
        0x03, // iterations
        0x09, // counter
        0x00, 0x00, 0x00, 0x3E, // u[0] = 0.125
        0x00, 0x00, 0x00, 0xBF, // offset[0] = -0.5
        0x00, // padding to 16
        0x7B, 0x98, // CRC-16
    ];
    (f, 0x102, bytes)
}

fn golden_reference() -> (Reference<2, 1>, u16, Vec<u8>) {
    let f = Reference {
        node: 0,
        tick: 9,
        counter: 255,
        x_ref: [0.5, -1.0],
        u_ref: [-0.75],
    };
    #[rustfmt::skip]
    let bytes = vec![
        0x09, 0x00, // tick 9
        0xFF, // counter
        0x00, 0x00, 0x00, 0x3F, // x_ref[0] = 0.5
        0x00, 0x00, 0x80, 0xBF, // x_ref[1] = -1
        0x00, 0x00, 0x40, 0xBF, // u_ref[0] = -0.75
        0x00, 0x00, 0x00, // padding to 20
        0xCD, 0x60, // CRC-16
    ];
    (f, 0x200, bytes)
}

/// A Replan frame; the CRC computed outside the codec (a bitwise
/// CRC-16/IBM-3740 in Python over 81 02 and the 18 bytes before it).
fn golden_replan() -> (Replan<2, 1>, u16, Vec<u8>) {
    let f = Replan {
        node: 1,
        tick: 9,
        round: 2,
        counter: 7,
        x: [0.5, -1.0],
        u: [-0.75],
    };
    #[rustfmt::skip]
    let bytes = vec![
        0x09, 0x00, // tick 9
        0x02, // round
        0x07, // counter
        0x00, 0x00, 0x00, 0x3F, // x[0] = 0.5
        0x00, 0x00, 0x80, 0xBF, // x[1] = -1
        0x00, 0x00, 0x40, 0xBF, // u[0] = -0.75
        0x00, 0x00, // padding to 20
        0x75, 0x71, // CRC-16
    ];
    (f, 0x281, bytes)
}

#[test]
fn replan_golden_frame() {
    let (f, id, bytes) = golden_replan();
    let mut buf = [0u8; 64];
    assert_eq!(f.can_id(), Ok(id));
    assert_eq!(f.encode(&mut buf), Ok(bytes.len()));
    assert_eq!(&buf[..bytes.len()], &bytes[..]);
    assert_eq!(Replan::<2, 1>::decode(id, &bytes), Ok(f));
    assert_eq!(
        Frame::<2, 1>::decode(id, &bytes, &PAPER),
        Ok(Frame::Replan {
            frame: f,
            dims: PAPER
        })
    );
    // one flipped bit anywhere is caught
    for k in 0..bytes.len() * 8 {
        let mut b = bytes.clone();
        b[k / 8] ^= 1 << (k % 8);
        assert!(Replan::<2, 1>::decode(id, &b).is_err(), "bit {k}");
    }
    // a Reference id does not read as a Replan
    assert_eq!(
        Replan::<2, 1>::decode(0x201u16, &bytes),
        Err(FrameError::WrongId)
    );
}

/// The typed decoder of one golden frame (result reduced to Ok(())).
type Decoder = fn(u16, &[u8]) -> Result<(), FrameError>;

/// One golden frame: id, bytes, its typed decoder, its subsystem's dimensions.
struct Golden {
    id: u16,
    bytes: Vec<u8>,
    decode: Decoder,
    dims: Dims,
}

/// Every golden frame.
fn goldens() -> Vec<Golden> {
    let g = |(id, bytes): (u16, Vec<u8>), decode: Decoder, dims| Golden {
        id,
        bytes,
        decode,
        dims,
    };
    let one = Dims { nx: 1, nu: 1 };
    vec![
        g(
            (golden_sync().1, golden_sync().2),
            |id, b| SyncFrame::decode(id, b).map(drop),
            PAPER,
        ),
        g(
            (golden_heartbeat().1, golden_heartbeat().2),
            |id, b| Heartbeat::decode(id, b).map(drop),
            PAPER,
        ),
        g(
            (golden_measurement().1, golden_measurement().2),
            |id, b| Measurement::<2>::decode(id, b).map(drop),
            PAPER,
        ),
        g(
            (
                golden_measurement_classic().1,
                golden_measurement_classic().2,
            ),
            |id, b| Measurement::<1>::decode(id, b).map(drop),
            one,
        ),
        g(
            (golden_actuation().1, golden_actuation().2),
            |id, b| Actuation::<1>::decode(id, b).map(drop),
            PAPER,
        ),
        g(
            (golden_reference().1, golden_reference().2),
            |id, b| Reference::<2, 1>::decode(id, b).map(drop),
            PAPER,
        ),
    ]
}

#[test]
fn golden_bytes_of_every_type() {
    let (f, id, bytes) = golden_sync();
    assert_eq!(f.can_id(), Ok(id));
    assert_eq!(enc(|b| f.encode(b)), bytes);
    assert_eq!(SyncFrame::decode(id, &bytes), Ok(f));

    let (f, id, bytes) = golden_heartbeat();
    assert_eq!(f.can_id(), Ok(id));
    assert_eq!(enc(|b| f.encode(b)), bytes);
    assert_eq!(Heartbeat::decode(id, &bytes), Ok(f));

    let (f, id, bytes) = golden_measurement();
    assert_eq!(f.can_id(), Ok(id));
    assert_eq!(enc(|b| f.encode(b)), bytes);
    assert_eq!(Measurement::<2>::decode(id, &bytes), Ok(f));

    let (f, id, bytes) = golden_measurement_classic();
    assert_eq!(f.can_id(), Ok(id));
    assert_eq!(enc(|b| f.encode(b)), bytes);
    assert_eq!(Measurement::<1>::decode(id, &bytes), Ok(f));

    let (f, id, bytes) = golden_actuation();
    assert_eq!(f.can_id(), Ok(id));
    assert_eq!(enc(|b| f.encode(b)), bytes);
    assert_eq!(Actuation::<1>::decode(id, &bytes), Ok(f));

    let (f, id, bytes) = golden_reference();
    assert_eq!(f.can_id(), Ok(id));
    assert_eq!(enc(|b| f.encode(b)), bytes);
    assert_eq!(Reference::<2, 1>::decode(id, &bytes), Ok(f));
}

#[test]
fn golden_crcs_match_an_independent_crc() {
    assert_eq!(crc8_autosar(b"123456789"), 0xDF);
    assert_eq!(crc16_ibm3740(b"123456789"), 0x29B1);
    for Golden { id, bytes, .. } in goldens() {
        let mut resealed = bytes.clone();
        reseal(id, &mut resealed);
        assert_eq!(resealed, bytes, "id {id:#x}");
    }
}

#[test]
fn layouts_and_lengths() {
    assert_eq!(SyncFrame::LEN, 7);
    assert_eq!(Heartbeat::LEN, 8);
    assert!(SyncFrame::LAYOUT.is_classic() && Heartbeat::LAYOUT.is_classic());
    assert_eq!(SyncFrame::LAYOUT.crc, CrcKind::Crc8Autosar);
    // The paper's (2, 1).
    assert_eq!(
        Measurement::<2>::LAYOUT,
        Layout {
            body: 11,
            crc: CrcKind::Crc16Ibm3740,
            len: 16
        }
    );
    assert_eq!(Measurement::<2>::LAYOUT.padding(), 3);
    assert_eq!(
        Actuation::<1>::LAYOUT,
        Layout {
            body: 13,
            crc: CrcKind::Crc16Ibm3740,
            len: 16
        }
    );
    assert_eq!(RecoveryFrame::LEN, 64);
    assert_eq!(
        Reference::<2, 1>::LAYOUT,
        Layout {
            body: 15,
            crc: CrcKind::Crc16Ibm3740,
            len: 20
        }
    );
    // Classic when body + CRC-8 fits 8 bytes.
    assert!(Measurement::<1>::LAYOUT.is_classic());
    assert_eq!(Measurement::<1>::LEN, 8);
    assert!(!Actuation::<1>::LAYOUT.is_classic());
    // The largest that fit 64 bytes.
    assert_eq!(Measurement::<14>::LEN, 64);
    assert_eq!(Actuation::<7>::LEN, 64);
    assert_eq!(Reference::<7, 7>::LEN, 64);
    assert_eq!(Reference::<13, 1>::LEN, 64);
    // Every length is a DLC length.
    for l in [
        Measurement::<3>::LEN,
        Measurement::<5>::LEN,
        Actuation::<4>::LEN,
        Reference::<3, 2>::LEN,
        Reference::<5, 3>::LEN,
    ] {
        assert!(DLC_LENGTHS.contains(&l), "{l}");
    }
    assert_eq!(fd_length(9), Some(12));
    assert_eq!(fd_length(49), Some(64));
    assert_eq!(fd_length(65), None);
    assert_eq!(Layout::for_body(63), None);
    assert_eq!(Layout::for_body(62).map(|l| l.len), Some(64));
}

// ---------------------------------------------------------------------------
// Round trips

fn roundtrip_measurement<const NX: usize>(node: u8, tick: u16, counter: u8) {
    let mut x = [0.0f32; NX];
    for (k, v) in x.iter_mut().enumerate() {
        *v = (k as f32 + 1.0) * -0.37 + f32::EPSILON;
    }
    let f = Measurement {
        node,
        tick,
        counter,
        x,
    };
    let bytes = enc(|b| f.encode(b));
    assert_eq!(bytes.len(), Measurement::<NX>::LEN);
    let id = f.can_id().unwrap();
    assert_eq!(id, 0x180 + u16::from(node));
    assert_eq!(Measurement::<NX>::decode(id, &bytes), Ok(f));
}

fn roundtrip_actuation<const NU: usize>(node: u8, tick: u16, counter: u8) {
    let mut u = [0.0f32; NU];
    for (k, v) in u.iter_mut().enumerate() {
        *v = 1.0e-3 * (k as f32) - 2.5e6;
    }
    let f = Actuation {
        node,
        tick,
        status: 0x5A,
        iterations: 255,
        counter,
        u,
        offset: u.map(|v| -v),
    };
    let bytes = enc(|b| f.encode(b));
    assert_eq!(bytes.len(), Actuation::<NU>::LEN);
    let id = f.can_id().unwrap();
    assert_eq!(id, 0x100 + u16::from(node));
    assert_eq!(Actuation::<NU>::decode(id, &bytes), Ok(f));
}

fn roundtrip_reference<const NX: usize, const NU: usize>(node: u8, tick: u16, counter: u8) {
    let mut x_ref = [0.0f32; NX];
    let mut u_ref = [0.0f32; NU];
    for (k, v) in x_ref.iter_mut().enumerate() {
        *v = f32::MAX / (k as f32 + 1.0);
    }
    for (k, v) in u_ref.iter_mut().enumerate() {
        *v = -f32::MIN_POSITIVE * (k as f32 + 1.0);
    }
    let f = Reference {
        node,
        tick,
        counter,
        x_ref,
        u_ref,
    };
    let bytes = enc(|b| f.encode(b));
    assert_eq!(bytes.len(), Reference::<NX, NU>::LEN);
    let id = f.can_id().unwrap();
    assert_eq!(id, 0x200 + u16::from(node));
    assert_eq!(Reference::<NX, NU>::decode(id, &bytes), Ok(f));
}

#[test]
fn roundtrip_every_type_and_several_dims() {
    for (node, tick, counter) in [(0u8, 0u16, 0u8), (3, 14, 1), (0x7F, 0xFFFF, 0xFF)] {
        let s = SyncFrame {
            tick,
            topology: u16::from(node) * 300,
            flags: node,
            counter,
        };
        assert_eq!(SyncFrame::decode(0x080u16, &enc(|b| s.encode(b))), Ok(s));
        let h = Heartbeat {
            node,
            tick,
            state: counter ^ 0x55,
            counter,
            digest: TablesDigest([counter, node, 0x77]),
        };
        let id = h.can_id().unwrap();
        assert_eq!(id, 0x700 + u16::from(node));
        assert_eq!(Heartbeat::decode(id, &enc(|b| h.encode(b))), Ok(h));

        roundtrip_measurement::<1>(node, tick, counter);
        roundtrip_measurement::<2>(node, tick, counter);
        roundtrip_measurement::<3>(node, tick, counter);
        roundtrip_measurement::<6>(node, tick, counter);
        roundtrip_measurement::<14>(node, tick, counter);
        roundtrip_actuation::<1>(node, tick, counter);
        roundtrip_actuation::<2>(node, tick, counter);
        roundtrip_actuation::<7>(node, tick, counter);
        roundtrip_reference::<2, 1>(node, tick, counter);
        roundtrip_reference::<1, 1>(node, tick, counter);
        roundtrip_reference::<3, 2>(node, tick, counter);
        roundtrip_reference::<4, 0>(node, tick, counter);
        roundtrip_reference::<7, 7>(node, tick, counter);
    }
}

#[test]
fn negative_zero_and_subnormals_survive_bit_exactly() {
    let f = Reference::<2, 1> {
        node: 5,
        tick: 1,
        counter: 2,
        x_ref: [-0.0, f32::from_bits(1)],
        u_ref: [f32::MIN],
    };
    let bytes = enc(|b| f.encode(b));
    let g = Reference::<2, 1>::decode(f.can_id().unwrap(), &bytes).unwrap();
    assert_eq!(g.x_ref[0].to_bits(), (-0.0f32).to_bits());
    assert_eq!(g.x_ref[1].to_bits(), 1);
    assert_eq!(g.u_ref[0], f32::MIN);
}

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

// ---------------------------------------------------------------------------
// Frame: dispatch on the id

#[test]
fn frame_dispatches_every_golden_frame() {
    let (s, id, b) = golden_sync();
    assert_eq!(Frame::<2, 1>::decode(id, &b, &PAPER), Ok(Frame::Sync(s)));
    let (h, id, b) = golden_heartbeat();
    assert_eq!(
        Frame::<2, 1>::decode(id, &b, &PAPER),
        Ok(Frame::Heartbeat(h))
    );
    let (m, id, b) = golden_measurement();
    let fr = Frame::<2, 1>::decode(id, &b, &PAPER).unwrap();
    assert_eq!(
        fr,
        Frame::Measurement {
            frame: m,
            dims: PAPER
        }
    );
    assert_eq!(
        (fr.kind(), fr.node(), fr.tick(), fr.counter()),
        (FrameKind::Measurement, Some(1), 14, 5)
    );
    assert_eq!(fr.x(), &[1.5, -0.25]);
    assert_eq!(fr.u(), &[] as &[f32]);
    let (a, id, b) = golden_actuation();
    let fr = Frame::<2, 1>::decode(id, &b, &PAPER).unwrap();
    assert_eq!(
        fr,
        Frame::Actuation {
            frame: a,
            dims: PAPER
        }
    );
    assert_eq!(fr.u(), &[0.125]);
    let (r, id, b) = golden_reference();
    let fr = Frame::<2, 1>::decode(id, &b, &PAPER).unwrap();
    assert_eq!(
        fr,
        Frame::Reference {
            frame: r,
            dims: PAPER
        }
    );
    assert_eq!((fr.x(), fr.u()), (&[0.5, -1.0][..], &[-0.75][..]));
    // And back.
    for Golden {
        id, bytes, dims, ..
    } in goldens()
    {
        let fr = Frame::<2, 1>::decode(id, &bytes, &dims).unwrap();
        assert_eq!(fr.can_id(), Ok(id));
        assert_eq!(enc(|buf| fr.encode(buf)), bytes);
    }
}

#[test]
fn frame_with_mixed_dimensions_widens_and_narrows() {
    // A plant with subsystems of different sizes; the receiver's capacity is (4, 2).
    let dims = |node: u8| match node {
        0 => Some(Dims { nx: 2, nu: 1 }),
        1 => Some(Dims { nx: 4, nu: 2 }),
        2 => Some(Dims { nx: 1, nu: 1 }),
        _ => None,
    };
    // Node 0's reference, typed with its own (2, 1): widened into Reference<4, 2>.
    let (r, id, bytes) = golden_reference();
    let fr = Frame::<4, 2>::decode(id, &bytes, &dims).unwrap();
    let Frame::Reference { frame, dims: d } = fr else {
        panic!("not a reference: {fr:?}")
    };
    assert_eq!(d, Dims { nx: 2, nu: 1 });
    assert_eq!(frame.x_ref, [0.5, -1.0, 0.0, 0.0]);
    assert_eq!(frame.u_ref, [-0.75, 0.0]);
    assert_eq!(
        (frame.node, frame.tick, frame.counter),
        (r.node, r.tick, r.counter)
    );
    assert_eq!(fr.x(), &r.x_ref);
    assert_eq!(enc(|b| fr.encode(b)), bytes);

    // Node 1 at full capacity; node 2 a classic 8-byte measurement.
    let r1 = Reference::<4, 2> {
        node: 1,
        tick: 77,
        counter: 3,
        x_ref: [1.0, 2.0, 3.0, 4.0],
        u_ref: [5.0, 6.0],
    };
    let b1 = enc(|b| r1.encode(b));
    assert_eq!(
        Frame::<4, 2>::decode(0x201u16, &b1, &dims),
        Ok(Frame::Reference {
            frame: r1,
            dims: Dims { nx: 4, nu: 2 }
        })
    );
    let m2 = Measurement::<1> {
        node: 2,
        tick: 8,
        counter: 1,
        x: [0.5],
    };
    let b2 = enc(|b| m2.encode(b));
    let fr = Frame::<4, 2>::decode(0x182u16, &b2, &dims).unwrap();
    assert_eq!(fr.x(), &[0.5]);
    assert_eq!(enc(|b| fr.encode(b)), b2);

    // A node the lookup does not know, and one larger than the capacity.
    assert_eq!(
        Frame::<4, 2>::decode(0x203u16, &bytes, &dims),
        Err(FrameError::UnknownNode)
    );
    assert_eq!(
        Frame::<2, 1>::decode(0x201u16, &b1, &dims),
        Err(FrameError::DimsTooLarge)
    );
    // Sync and heartbeats need no dimensions.
    let (_, id, b) = golden_heartbeat();
    assert!(Frame::<4, 2>::decode(id, &b, &dims).is_ok());
    // A frame sent with the wrong dimensions for its sender: wrong length.
    let (_, _, bm) = golden_measurement();
    assert_eq!(
        Frame::<4, 2>::decode(0x181u16, &bm, &dims),
        Err(FrameError::WrongLength)
    );
    // Encoding sends only the first dims entries; non-finite ones are refused.
    let mut wide = Frame::<4, 2>::Measurement {
        frame: Measurement {
            node: 0,
            tick: 1,
            counter: 1,
            x: [1.0, 2.0, f32::NAN, f32::NAN],
        },
        dims: Dims { nx: 2, nu: 1 },
    };
    let sent = enc(|b| wide.encode(b));
    assert_eq!(sent.len(), Measurement::<2>::LEN);
    assert_eq!(
        Measurement::<2>::decode(0x180u16, &sent).unwrap().x,
        [1.0, 2.0]
    );
    if let Frame::Measurement { frame, .. } = &mut wide {
        frame.x[1] = f32::INFINITY;
    }
    assert_eq!(wide.encode(&mut [0; 64]), Err(FrameError::NonFinite));
    if let Frame::Measurement { dims, .. } = &mut wide {
        dims.nx = 5;
    }
    assert_eq!(wide.encode(&mut [0; 64]), Err(FrameError::DimsTooLarge));
}

static EMPTY: [f32; 0] = [];

fn subsystem(index: usize, nx: usize, nu: usize) -> SubsystemTable<'static, f32> {
    SubsystemTable {
        index,
        nx,
        nu,
        a: &EMPTY,
        b: &EMPTY,
        k: &EMPTY,
        q: &EMPTY,
        r: &EMPTY,
        p: &EMPTY,
        x_set: dswmpc_kernel::tables::SetTable {
            rows: 0,
            cols: nx,
            h_mat: &EMPTY,
            h: &EMPTY,
            pairs: 0,
        },
        u_set: dswmpc_kernel::tables::SetTable {
            rows: 0,
            cols: nu,
            h_mat: &EMPTY,
            h: &EMPTY,
            pairs: 0,
        },
        modes: &[],
        mode_of_topology: &[],
        transitions: &[],
        potential_neighbors: &[],
        nz: 0,
        prediction: &EMPTY,
        hessian: &EMPTY,
        hessian_chol: &EMPTY,
        f_map: &EMPTY,
        max_iterations: 0,
    }
}

#[test]
fn plant_tables_give_the_senders_dimensions() {
    let subsystems = &[subsystem(0, 2, 1), subsystem(1, 2, 1), subsystem(2, 3, 2)];
    let plant = PlantTable {
        name: "test",
        digest: TablesDigest::default(),
        horizon: 5,
        dwell_time: 3,
        next_known: true,
        topology_count: 0,
        topology_names: &[],
        subsystems,
        switching: &[],
    };
    assert_eq!(plant.dims(2), Some(Dims { nx: 3, nu: 2 }));
    assert_eq!(plant.dims(3), None);
    let (r, id, bytes) = golden_reference();
    assert_eq!(
        Frame::<3, 2>::decode(id, &bytes, &plant).map(|f| f.x().to_vec()),
        Ok(r.x_ref.to_vec())
    );
    assert_eq!(
        Frame::<3, 2>::decode(0x203u16, &bytes, &plant),
        Err(FrameError::UnknownNode)
    );
}

// ---------------------------------------------------------------------------
// Counter and tick verdicts

const P: RxPolicy = RxPolicy {
    max_age: 2,
    max_lead: 0,
};

#[test]
fn counter_verdicts() {
    let mut s = RxState::new();
    assert!(s.timed_out(0, 100));
    assert_eq!(s.check(10, 100, 100, P), Verdict::First);
    assert_eq!(s.last(), Some((10, 100)));
    assert_eq!(s.check(10, 100, 100, P), Verdict::Repeated);
    assert_eq!(s.check(11, 100, 100, P), Verdict::New);
    assert_eq!(s.check(14, 101, 101, P), Verdict::Skipped { missed: 2 });
    assert_eq!(s.last(), Some((14, 101)));
    // A repetition is not accepted: the state stays.
    assert_eq!(s.check(14, 101, 101, P), Verdict::Repeated);
    assert_eq!(s.last(), Some((14, 101)));
    // Counter wraps 255 -> 0.
    let mut s = RxState::new();
    assert_eq!(s.check(255, 5, 5, P), Verdict::First);
    assert_eq!(s.check(0, 5, 5, P), Verdict::New);
    assert_eq!(s.check(0, 6, 6, P), Verdict::Repeated);
    // Counter one behind (255 ahead): reported as 254 missed, tick decides staleness.
    assert_eq!(s.check(255, 6, 6, P), Verdict::Skipped { missed: 254 });
    assert!(Verdict::Skipped { missed: 0 }.accepted());
    assert!(Verdict::First.accepted() && Verdict::New.accepted());
    assert!(
        !Verdict::Repeated.accepted() && !Verdict::Stale.accepted() && !Verdict::Future.accepted()
    );
}

#[test]
fn tick_verdicts() {
    let mut s = RxState::new();
    // Too old against now (age 3 > max_age 2), then old enough.
    assert_eq!(s.check(0, 97, 100, P), Verdict::Stale);
    assert_eq!(s.last(), None);
    assert_eq!(s.check(0, 98, 100, P), Verdict::First);
    // From the future.
    assert_eq!(s.check(1, 101, 100, P), Verdict::Future);
    let lead = RxPolicy {
        max_age: 2,
        max_lead: 1,
    };
    assert_eq!(s.check(1, 101, 100, lead), Verdict::New);
    // Older than the last accepted frame, though young enough against now.
    assert_eq!(s.check(2, 100, 101, P), Verdict::Stale);
    assert_eq!(s.check(2, 101, 101, P), Verdict::New);
    // Ticks wrap at 2^16.
    let mut s = RxState::new();
    assert_eq!(s.check(0, 0xFFFF, 0xFFFF, P), Verdict::First);
    assert_eq!(s.check(1, 0x0000, 0x0000, P), Verdict::New);
    assert_eq!(s.check(2, 0xFFFF, 0x0001, P), Verdict::Stale);
    assert_eq!(s.check(2, 0x0001, 0x0001, P), Verdict::New);
    // Timeout counts from the receiver's time of the last acceptance.
    assert!(!s.timed_out(0x0003, 2));
    assert!(s.timed_out(0x0004, 2));
    s.reset();
    assert_eq!(s.check(9, 0x0001, 0x0001, P), Verdict::First);
}

#[test]
fn tracker_per_sender() {
    let mut t = RxTracker::<4>::new();
    assert_eq!(t.check(0, 1, 10, 10, P), Ok(Verdict::First));
    assert_eq!(t.check(1, 1, 10, 10, P), Ok(Verdict::First));
    assert_eq!(t.check(0, 2, 10, 10, P), Ok(Verdict::New));
    assert_eq!(t.check(1, 1, 10, 10, P), Ok(Verdict::Repeated));
    assert_eq!(t.check(4, 1, 10, 10, P), Err(FrameError::UnknownNode));
    assert_eq!(t.state(0).and_then(|s| s.last()), Some((2, 10)));
    t.state_mut(0).unwrap().reset();
    assert_eq!(t.check(0, 7, 10, 10, P), Ok(Verdict::First));
    let mut c = TxCounter(254);
    assert_eq!(
        [c.next_value(), c.next_value(), c.next_value()],
        [254, 255, 0]
    );
}

// ---------------------------------------------------------------------------
// Properties (proptest) and the fuzz body on stable

fn finite() -> impl Strategy<Value = f32> {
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
fn interesting_id() -> impl Strategy<Value = u16> {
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
fn valid_frame() -> impl Strategy<Value = Vec<u8>> {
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

// ---------------------------------------------------------------------------
// docs/dswmpc.dbc describes exactly these layouts (the paper's four nodes)

struct DbcSignal {
    name: String,
    start: usize,
    len: usize,
    float: bool,
}

struct DbcMessage {
    id: u16,
    len: usize,
    signals: Vec<DbcSignal>,
}

fn read_dbc() -> Vec<DbcMessage> {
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
fn extract(bytes: &[u8], start: usize, len: usize) -> u64 {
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
        let (x, u) = (
            [1.25f32 + f32::from(node), -3.5],
            [0.0625f32 * f32::from(node + 1)],
        );
        // Distinct values per field, and what each DBC signal must read.
        let (n, expect): (usize, Vec<(&str, u64)>) = match kind {
            FrameKind::Sync => {
                let f = SyncFrame {
                    tick: 0xA1B2,
                    topology: 0x0302,
                    flags: 0x44,
                    counter: 0x55,
                };
                let n = f.encode(&mut buf).unwrap();
                let v = vec![
                    ("Tick", 0xA1B2),
                    ("Topology", 0x0302),
                    ("Flags", 0x44),
                    ("Counter", 0x55),
                ];
                (n, v)
            }
            FrameKind::Recovery => {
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
                let n = f.encode(&mut buf).unwrap();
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
                        "Resend0", "Resend1", "Resend2", "Resend3", "Resend4", "Resend5",
                        "Resend6", "Resend7", "Resend8", "Resend9", "Resend10", "Resend11",
                        "Resend12", "Resend13", "Resend14", "Resend15",
                    ],
                    [
                        "Replan0", "Replan1", "Replan2", "Replan3", "Replan4", "Replan5",
                        "Replan6", "Replan7", "Replan8", "Replan9", "Replan10", "Replan11",
                        "Replan12", "Replan13", "Replan14", "Replan15",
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
                let n = f.encode(&mut buf).unwrap();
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
                let n = f.encode(&mut buf).unwrap();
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
                let n = f.encode(&mut buf).unwrap();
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
                let n = f.encode(&mut buf).unwrap();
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
            FrameKind::Heartbeat => {
                let f = Heartbeat {
                    node,
                    tick: 0xA1B2,
                    state: 0x33,
                    counter: 0x55,
                    digest: TablesDigest([0xa5, 0x0f, 0x81]),
                };
                let n = f.encode(&mut buf).unwrap();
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
        };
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

/// The public field table (`FrameKind::wire_fields`, what the DBC generator
/// describes) matches what `encode()` writes: for several dimensions, every
/// field read at its offset with its type is the struct's value, the fields
/// tile the body from byte 0 without gaps, and `FrameKind::layout` is the
/// encoded length.
#[test]
fn field_offsets_match_the_codec() {
    const MX: usize = 10;
    const MU: usize = 4;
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
        let node = 5;
        let (tick, counter) = (0xA1B2u16, 0x55u8);
        for kind in FrameKind::ALL {
            let frame: Frame<MX, MU> = match kind {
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
            };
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
                let want = match (kind, f.name) {
                    (_, "tick") => u64::from(tick),
                    (_, "counter") => u64::from(counter),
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
                };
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

// ---------------------------------------------------------------------------
// Seeds of the fuzz target (fuzz/seeds/decode): valid frames, so that the
// fuzzer starts past the CRC

fn fuzz_seeds() -> Vec<(&'static str, Vec<u8>)> {
    fn seed(id: u16, n: usize, buf: &[u8; 64]) -> Vec<u8> {
        let mut d = id.to_le_bytes().to_vec();
        d.extend_from_slice(&buf[..n]);
        d
    }
    let mut out = Vec::new();
    let mut buf = [0u8; 64];
    for Golden { id, bytes, .. } in goldens() {
        let name = match (id >> 7, bytes.len()) {
            (0x01, _) => "sync",
            (0x0E, _) => "heartbeat3",
            (0x03, 8) => "measurement1_nx1",
            (0x03, _) => "measurement1_nx2",
            (0x02, _) => "actuation2_nu1",
            _ => "reference0_nx2_nu1",
        };
        let mut d = id.to_le_bytes().to_vec();
        d.extend_from_slice(&bytes);
        out.push((name, d));
    }
    let m = Measurement::<4> {
        node: 0,
        tick: 3,
        counter: 1,
        x: [1.0, 2.0, 3.0, 4.0],
    };
    let n = m.encode(&mut buf).unwrap();
    out.push(("measurement0_nx4", seed(m.can_id().unwrap(), n, &buf)));
    let a = Actuation::<2> {
        node: 2,
        tick: 14,
        status: 0,
        iterations: 3,
        counter: 9,
        u: [0.125, -8.0],
        offset: [0.5, 2.0],
    };
    let n = a.encode(&mut buf).unwrap();
    out.push(("actuation2_nu2", seed(a.can_id().unwrap(), n, &buf)));
    let r = Reference::<1, 1> {
        node: 1,
        tick: 9,
        counter: 255,
        x_ref: [0.5],
        u_ref: [-1.0],
    };
    let n = r.encode(&mut buf).unwrap();
    out.push(("reference1_nx1_nu1", seed(r.can_id().unwrap(), n, &buf)));
    let r = Reference::<4, 2> {
        node: 2,
        tick: 9,
        counter: 1,
        x_ref: [1.0, 2.0, 3.0, 4.0],
        u_ref: [5.0, 6.0],
    };
    let n = r.encode(&mut buf).unwrap();
    out.push(("reference2_nx4_nu2", seed(r.can_id().unwrap(), n, &buf)));
    let mut x_ref = [0.0f32; 7];
    let mut u_ref = [0.0f32; 7];
    for k in 0..7 {
        x_ref[k] = k as f32;
        u_ref[k] = (k + 7) as f32;
    }
    let r = Reference::<7, 7> {
        node: 0,
        tick: 9,
        counter: 1,
        x_ref,
        u_ref,
    };
    let n = r.encode(&mut buf).unwrap();
    out.push(("reference0_nx7_nu7", seed(r.can_id().unwrap(), n, &buf)));
    let mut replaced = NodeMask::default();
    replaced.insert(1);
    let mut resend = replaced;
    resend.insert(2);
    let mut replan = NodeMask::default();
    replan.insert(127);
    let rc = RecoveryFrame {
        tick: 7,
        topology: 1,
        counter: 3,
        replaced,
        resend,
        replan,
        rejoin: RejoinGrant {
            node: 1,
            dwell: 2,
            topology: 1,
            actuation: 3,
            reference: 4,
            replan: 5,
            heartbeat: 6,
        },
    };
    let n = rc.encode(&mut buf).unwrap();
    out.push(("recovery", seed(rc.can_id().unwrap(), n, &buf)));
    out
}

const SEED_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../fuzz/seeds/decode");

/// The fuzz seeds in fuzz/seeds/decode are valid frames of the current layout.
/// After a layout change, rewrite them with
/// `DSWMPC_WRITE_SEEDS=1 cargo test -p dswmpc-kernel --test frames fuzz_seeds`.
#[test]
fn fuzz_seeds_are_current_and_accepted() {
    let write = std::env::var_os("DSWMPC_WRITE_SEEDS").is_some();
    if write {
        std::fs::create_dir_all(SEED_DIR).unwrap();
    }
    for (name, data) in fuzz_seeds() {
        assert!(fuzz_decode(&data).unwrap() >= 1, "{name}");
        let path = format!("{SEED_DIR}/{name}.bin");
        if write {
            std::fs::write(&path, &data).unwrap();
        }
        let stored = std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
        assert_eq!(stored, data, "{path} is stale: rewrite with DSWMPC_WRITE_SEEDS=1 cargo test -p dswmpc-kernel --test frames fuzz_seeds");
    }
}
