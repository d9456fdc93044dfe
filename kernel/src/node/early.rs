//! Frames of the next tick that come before its Sync.
//!
//! On one CAN bus every station sees the frames in one order, and a node's
//! answer to a Sync comes after the Sync for everybody. Buses built in
//! software do not promise that: on SocketCAN's vcan and on UDP multicast
//! the kernel hands a frame to its receivers one after another, on the
//! sending CPU, so a neighbour that got the Sync first can step and send on
//! another CPU before the Sync reaches this node. Its Replan of round 0 (sent
//! on the Sync, before any Measurement) is the likeliest to overtake. Taken
//! for a frame of the tick before, such a frame is refused (its tick leads),
//! the node waits for it until the deadline, and the run differs from the
//! same run on one bus.
//!
//! So the first Reference of the next tick from each potential neighbour,
//! the first Replan of it from each re-plan source, and the node's own
//! Measurement of it are held and handed to the node once the next Sync has
//! started that tick (a Sync of a later tick, after a lost one, hands them on
//! as well, to be judged then). A second early frame of one stream is
//! refused as before (the deadline path, with its alarms). The Recovery is
//! not held: it comes from the Sync's own sender, right after it. With the
//! frames in one order nothing is ever held.

use super::*;
use crate::frames::{Frame, Measurement, Reference, Replan};

/// The held frames: a Reference per potential neighbour (in the order of
/// `potential_neighbors`), a Replan per re-plan source (in the order of
/// `replan_hood`) and the own Measurement.
#[derive(Debug, Clone)]
pub(super) struct Early<const NX: usize, const NU: usize, const NB: usize, const NH: usize> {
    references: [Option<(Reference<NX, NU>, Dims)>; NB],
    replans: [Option<(Replan<NX, NU>, Dims)>; NH],
    measurement: Option<(Measurement<NX>, Dims)>,
}

impl<const NX: usize, const NU: usize, const NB: usize, const NH: usize> Early<NX, NU, NB, NH> {
    pub const fn new() -> Self {
        Early {
            references: [None; NB],
            replans: [None; NH],
            measurement: None,
        }
    }
}

impl<
        't,
        T: Real,
        const NX: usize,
        const NU: usize,
        const NB: usize,
        const NZ: usize,
        const NK: usize,
        const NH: usize,
    > Node<'t, T, NX, NU, NB, NZ, NK, NH>
{
    /// Hold `frame` if it belongs to the tick after the current one and its
    /// slot is free; true if it was held.
    pub(super) fn hold_early(&mut self, frame: &Frame<NX, NU>) -> bool {
        let Some(now) = self.tick else {
            return false; // before the first Sync there is no order to keep
        };
        let next = now.wrapping_add(1) as u16;
        let held = match *frame {
            Frame::Measurement { frame, dims } if frame.node == self.node && frame.tick == next => {
                self.early.measurement.is_none() && {
                    self.early.measurement = Some((frame, dims));
                    true
                }
            }
            Frame::Reference { frame, dims } if frame.tick == next => hold(
                self.neighbour_slot(usize::from(frame.node))
                    .and_then(|k| self.early.references.get_mut(k)),
                (frame, dims),
            ),
            Frame::Replan { frame, dims } if frame.tick == next => hold(
                self.source_slot(usize::from(frame.node))
                    .and_then(|k| self.early.replans.get_mut(k)),
                (frame, dims),
            ),
            _ => false,
        };
        if held {
            self.stats.early = self.stats.early.saturating_add(1);
        }
        held
    }

    /// Hand the held frames to the node (after a Sync), the Measurement
    /// first; they are judged as if they came now.
    pub(super) fn release_early(&mut self) {
        if let Some((frame, dims)) = self.early.measurement.take() {
            let e = self.dispatch(Frame::Measurement { frame, dims });
            self.count(e);
        }
        for k in 0..NB {
            if let Some((frame, dims)) = self.early.references.get_mut(k).and_then(Option::take) {
                let e = self.dispatch(Frame::Reference { frame, dims });
                self.count(e);
            }
        }
        for k in 0..NH {
            if let Some((frame, dims)) = self.early.replans.get_mut(k).and_then(Option::take) {
                let e = self.dispatch(Frame::Replan { frame, dims });
                self.count(e);
            }
        }
    }
}

/// Put `frame` into a free `slot`; true if it was held.
fn hold<F>(slot: Option<&mut Option<F>>, frame: F) -> bool {
    match slot {
        Some(slot @ None) => {
            *slot = Some(frame);
            true
        }
        _ => false,
    }
}
