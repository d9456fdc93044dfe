//! Encoding and sending a node's frames; what cannot be encoded is counted.

use crate::frames::{Dims, Frame, Reference, TxCounter, MAX_PAYLOAD};
use crate::linalg::to_f32;
use crate::real::Real;

/// A node's Reference stream: who sends it, with which dimensions and
/// counter, and where frames that do not encode are counted.
pub(super) struct ReferenceStream<'a> {
    pub node: u8,
    pub dims: Dims,
    pub counter: &'a mut TxCounter,
    pub unencodable: &'a mut u32,
}

impl ReferenceStream<'_> {
    /// Encode and send one Reference frame (plan tick `plan`: the samples are for plan + N).
    pub fn send<T: Real, const NX: usize, const NU: usize>(
        &mut self,
        plan: u16,
        x: &[T; NX],
        u: &[T; NU],
        buf: &mut [u8; MAX_PAYLOAD],
        tx: &mut impl FnMut(u16, &[u8]),
    ) {
        let frame = Reference::<NX, NU> {
            node: self.node,
            tick: plan,
            counter: self.counter.next_value(),
            x_ref: to_f32(x),
            u_ref: to_f32(u),
        };
        let frame = Frame::<NX, NU>::Reference {
            frame,
            dims: self.dims,
        };
        emit(&frame, buf, tx, self.unencodable);
    }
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
