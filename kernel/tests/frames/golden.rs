use super::*;

// ---------------------------------------------------------------------------
// Golden frames: the exact bytes, written out (docs/frames.md has the layouts)

pub(crate) fn golden_sync() -> (SyncFrame, u16, Vec<u8>) {
    let f = SyncFrame {
        tick: 0x1234,
        topology: 2,
        flags: 0x01,
        counter: 7,
    };
    (f, 0x080, vec![0x34, 0x12, 0x02, 0x00, 0x01, 0x07, 0x4A])
}

pub(crate) fn golden_heartbeat() -> (Heartbeat, u16, Vec<u8>) {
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

pub(crate) fn golden_measurement() -> (Measurement<2>, u16, Vec<u8>) {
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

pub(crate) fn golden_measurement_classic() -> (Measurement<1>, u16, Vec<u8>) {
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

pub(crate) fn golden_actuation() -> (Actuation<1>, u16, Vec<u8>) {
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

pub(crate) fn golden_reference() -> (Reference<2, 1>, u16, Vec<u8>) {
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
pub(crate) fn golden_replan() -> (Replan<2, 1>, u16, Vec<u8>) {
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
pub(crate) type Decoder = fn(u16, &[u8]) -> Result<(), FrameError>;

/// One golden frame: id, bytes, its typed decoder, its subsystem's dimensions.
pub(crate) struct Golden {
    pub(crate) id: u16,
    pub(crate) bytes: Vec<u8>,
    pub(crate) decode: Decoder,
    pub(crate) dims: Dims,
}

/// Every golden frame.
pub(crate) fn goldens() -> Vec<Golden> {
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
