//! The fuzz harness of the decoders (the cargo-fuzz target in `fuzz/` and the
//! kernel's own tests): every accepted frame must re-encode to the same bytes.
//! Compiled on hosted targets only, not into a firmware image.

use super::*;

// ---------------------------------------------------------------------------
// Fuzzing

/// A property that [`fuzz_decode`] found broken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FuzzFailure {
    /// The decoder whose accepted frame did not re-encode to the same bytes and id.
    pub decoder: &'static str,
    pub id: u16,
}

/// Decode with `T`; an accepted frame must re-encode to the same id and bytes.
pub(crate) fn fuzz_one<T: Wire>(
    name: &'static str,
    id: u16,
    bytes: &[u8],
) -> Result<bool, FuzzFailure> {
    let fail = FuzzFailure { decoder: name, id };
    match decode_wire::<T>(u32::from(id), bytes) {
        Err(_) => Ok(false),
        Ok(frame) => {
            let mut buf = [0u8; MAX_PAYLOAD];
            let n = encode_wire(&frame, &mut buf).map_err(|_| fail)?;
            if T::KIND.id(frame.node()) != Ok(id) || buf.get(..n) != Some(bytes) {
                return Err(fail);
            }
            Ok(true)
        }
    }
}

pub(crate) fn fuzz_frame<const MX: usize, const MU: usize>(
    name: &'static str,
    id: u16,
    bytes: &[u8],
    dims: &impl SenderDims,
) -> Result<bool, FuzzFailure> {
    let fail = FuzzFailure { decoder: name, id };
    match Frame::<MX, MU>::decode(id, bytes, dims) {
        Err(_) => Ok(false),
        Ok(frame) => {
            let mut buf = [0u8; MAX_PAYLOAD];
            let n = frame.encode(&mut buf).map_err(|_| fail)?;
            if frame.can_id() != Ok(id) || buf.get(..n) != Some(bytes) {
                return Err(fail);
            }
            Ok(true)
        }
    }
}

/// The body of the fuzz target `decode` (fuzz/fuzz_targets/decode.rs), a plain
/// function so that the property also runs on stable (kernel/tests/frames/props.rs).
///
/// `data` is a CAN id (2 bytes, little-endian) followed by the payload. Feeds it
/// to every decoder: the typed ones for several dimensions and [`Frame`] with
/// homogeneous and mixed dimensions. Nothing may panic, and every accepted frame
/// must re-encode to the same id and bytes. Returns how many decoders accepted it.
pub fn fuzz_decode(data: &[u8]) -> Result<usize, FuzzFailure> {
    let (id, bytes) = match data {
        [a, b, rest @ ..] => (u16::from_le_bytes([*a, *b]), rest),
        _ => return Ok(0),
    };
    let mixed = |node: u8| match node % 4 {
        0 => Some(Dims { nx: 2, nu: 1 }),
        1 => Some(Dims { nx: 1, nu: 1 }),
        2 => Some(Dims { nx: 4, nu: 2 }),
        _ => None,
    };
    let sync = fuzz_one::<SyncFrame>("SyncFrame", id, bytes)?;
    let recovery = fuzz_one::<RecoveryFrame>("RecoveryFrame", id, bytes)?;
    let heartbeat = fuzz_one::<Heartbeat>("Heartbeat", id, bytes)?;
    let m0 = fuzz_one::<Measurement<0>>("Measurement<0>", id, bytes)?;
    let m1 = fuzz_one::<Measurement<1>>("Measurement<1>", id, bytes)?;
    let m2 = fuzz_one::<Measurement<2>>("Measurement<2>", id, bytes)?;
    let m4 = fuzz_one::<Measurement<4>>("Measurement<4>", id, bytes)?;
    let m14 = fuzz_one::<Measurement<14>>("Measurement<14>", id, bytes)?;
    let a1 = fuzz_one::<Actuation<1>>("Actuation<1>", id, bytes)?;
    let a2 = fuzz_one::<Actuation<2>>("Actuation<2>", id, bytes)?;
    let a7 = fuzz_one::<Actuation<7>>("Actuation<7>", id, bytes)?;
    let r11 = fuzz_one::<Reference<1, 1>>("Reference<1, 1>", id, bytes)?;
    let r21 = fuzz_one::<Reference<2, 1>>("Reference<2, 1>", id, bytes)?;
    let r42 = fuzz_one::<Reference<4, 2>>("Reference<4, 2>", id, bytes)?;
    let r77 = fuzz_one::<Reference<7, 7>>("Reference<7, 7>", id, bytes)?;
    let p11 = fuzz_one::<Replan<1, 1>>("Replan<1, 1>", id, bytes)?;
    let p21 = fuzz_one::<Replan<2, 1>>("Replan<2, 1>", id, bytes)?;
    let p42 = fuzz_one::<Replan<4, 2>>("Replan<4, 2>", id, bytes)?;
    let p77 = fuzz_one::<Replan<7, 7>>("Replan<7, 7>", id, bytes)?;
    let paper = fuzz_frame::<2, 1>("Frame<2, 1>", id, bytes, &Dims { nx: 2, nu: 1 })?;
    let mixed42 = fuzz_frame::<4, 2>("Frame<4, 2> mixed", id, bytes, &mixed)?;
    let mixed122 = fuzz_frame::<12, 2>("Frame<12, 2> mixed", id, bytes, &mixed)?;

    // The dispatcher accepts exactly what the typed decoder of the sender's
    // dimensions accepts.
    let paper_typed = sync || recovery || heartbeat || m2 || a1 || r21 || p21;
    if paper != paper_typed {
        return Err(FuzzFailure {
            decoder: "Frame<2, 1> disagrees with the typed decoders",
            id,
        });
    }
    let node = (id & 0x7F) as u8;
    let mixed_typed = sync
        || recovery
        || heartbeat
        || match mixed(node) {
            Some(Dims { nx: 2, nu: 1 }) => m2 || a1 || r21 || p21,
            Some(Dims { nx: 1, nu: 1 }) => m1 || a1 || r11 || p11,
            Some(Dims { nx: 4, nu: 2 }) => m4 || a2 || r42 || p42,
            _ => false,
        };
    if mixed42 != mixed_typed || mixed122 != mixed_typed {
        return Err(FuzzFailure {
            decoder: "Frame with mixed dimensions disagrees with the typed decoders",
            id,
        });
    }
    let results = [
        sync, recovery, heartbeat, m0, m1, m2, m4, m14, a1, a2, a7, r11, r21, r42, r77, p11, p21,
        p42, p77, paper, mixed42, mixed122,
    ];
    Ok(results.iter().filter(|&&ok| ok).count())
}
