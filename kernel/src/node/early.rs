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
//! So the first frame of the next tick from each re-plan source (a
//! Reference of a potential neighbour, every one of which is a source, or a
//! Replan), and the node's own Measurement of it, are held and handed to the
//! node once the next Sync has started that tick (a Sync of a later tick,
//! after a lost one, hands them on as well, to be judged then). A second
//! early frame of one source is refused as before (the deadline path, with
//! its alarms): a neighbour's Reference of a tick follows its step, which
//! waits for this node's own Replan at a switch. The Recovery is not held:
//! it comes from the Sync's own sender, right after it. With the frames in
//! one order nothing is ever held.

use super::*;
use crate::frames::{Frame, Measurement, Reference, Replan, SenderDims};

/// A source's held frame: its kind and payload (the sender is the slot's
/// source, and a Replan's round 0).
#[derive(Debug, Clone, Copy)]
struct Held<const NX: usize, const NU: usize> {
    kind: HeldKind,
    tick: u16,
    counter: u8,
    x: [f32; NX],
    u: [f32; NU],
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum HeldKind {
    Reference,
    Replan,
}

/// The held frames: one per re-plan source (in the order of `replan_hood`)
/// and the own Measurement. (Their dimensions are their senders', from the
/// tables, again on release: not kept, so that a node's RAM does not hold
/// them twice.)
#[derive(Debug, Clone)]
pub(super) struct Early<const NX: usize, const NU: usize, const NH: usize> {
    from: [Option<Held<NX, NU>>; NH],
    measurement: Option<Measurement<NX>>,
}

impl<const NX: usize, const NU: usize, const NH: usize> Early<NX, NU, NH> {
    pub const fn new() -> Self {
        Early {
            from: [None; NH],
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
            Frame::Measurement { frame, .. } if frame.node == self.node && frame.tick == next => {
                self.early.measurement.is_none() && {
                    self.early.measurement = Some(frame);
                    true
                }
            }
            Frame::Reference { frame, .. }
                if frame.tick == next && self.neighbour_slot(usize::from(frame.node)).is_some() =>
            {
                let held = Held {
                    kind: HeldKind::Reference,
                    tick: frame.tick,
                    counter: frame.counter,
                    x: frame.x_ref,
                    u: frame.u_ref,
                };
                self.hold_from(frame.node, held)
            }
            Frame::Replan { frame, .. } if frame.tick == next && frame.round == 0 => {
                let held = Held {
                    kind: HeldKind::Replan,
                    tick: frame.tick,
                    counter: frame.counter,
                    x: frame.x,
                    u: frame.u,
                };
                self.hold_from(frame.node, held)
            }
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
        let plant = self.ctrl.plant();
        let dims = |node: u8| SenderDims::dims(plant, node);
        if let Some(frame) = self.early.measurement.take() {
            if let Some(dims) = dims(frame.node) {
                let e = self.dispatch(Frame::Measurement { frame, dims });
                self.count(e);
            }
        }
        let hood = self.ctrl.subsystem().replan_hood;
        for k in 0..NH {
            let Some(h) = self.early.from.get_mut(k).and_then(Option::take) else {
                continue;
            };
            let Some((node, dims)) = hood.get(k).and_then(|&n| Some((n, dims(n)?))) else {
                continue;
            };
            let frame = match h.kind {
                HeldKind::Reference => Frame::Reference {
                    frame: Reference {
                        node,
                        tick: h.tick,
                        counter: h.counter,
                        x_ref: h.x,
                        u_ref: h.u,
                    },
                    dims,
                },
                HeldKind::Replan => Frame::Replan {
                    frame: Replan {
                        node,
                        tick: h.tick,
                        round: 0,
                        counter: h.counter,
                        x: h.x,
                        u: h.u,
                    },
                    dims,
                },
            };
            let e = self.dispatch(frame);
            self.count(e);
        }
    }

    /// Hold `frame` of `node` in its source's slot if that is free.
    fn hold_from(&mut self, node: u8, frame: Held<NX, NU>) -> bool {
        let k = self.source_slot(usize::from(node));
        match k.and_then(|k| self.early.from.get_mut(k)) {
            Some(slot @ None) => {
                *slot = Some(frame);
                true
            }
            _ => false,
        }
    }
}
