//! Encoding and sending a node's frames; what cannot be encoded is counted.

use crate::frames::{Dims, Frame, Reference, TxCounter, MAX_PAYLOAD};
use crate::linalg::to_f32;
use crate::real::Real;

/// Encode and send one Reference frame (plan tick `plan`: the samples are for plan + N).
#[allow(clippy::too_many_arguments)]
pub(super) fn send_reference<T: Real, const NX: usize, const NU: usize>(
    node: u8,
    dims: Dims,
    plan: u16,
    counter: &mut TxCounter,
    x: &[T; NX],
    u: &[T; NU],
    buf: &mut [u8; MAX_PAYLOAD],
    tx: &mut impl FnMut(u16, &[u8]),
    unencodable: &mut u32,
) {
    let frame = Reference::<NX, NU> {
        node,
        tick: plan,
        counter: counter.next_value(),
        x_ref: to_f32(x),
        u_ref: to_f32(u),
    };
    let frame = Frame::<NX, NU>::Reference { frame, dims };
    emit(&frame, buf, tx, unencodable);
}

/// Encode `frame` and hand it to `tx`; a frame that does not encode (a
/// dimension beyond the frame format) is counted in `unencodable`, never
/// dropped silently.
pub(super) fn emit<const NX: usize, const NU: usize>(
    frame: &Frame<NX, NU>,
    buf: &mut [u8; MAX_PAYLOAD],
    tx: &mut impl FnMut(u16, &[u8]),
    unencodable: &mut u32,
) {
    match (frame.can_id(), frame.encode(buf)) {
        (Ok(id), Ok(len)) => tx(id, buf.get(..len).unwrap_or(&[])),
        _ => *unencodable = unencodable.saturating_add(1),
    }
}
