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
//! So a frame whose tick is the one after the current tick, of a kind the
//! node uses, is held (up to [`EARLY_FRAMES`]) and handed to the node once
//! the next Sync has started that tick (a Sync of a later tick, after a lost
//! one, hands them on as well, to be judged then).
//! With the frames in one order nothing is ever held. A frame beyond the
//! capacity is refused as before (the deadline path, with its alarms).

use super::*;
use crate::frames::Frame;

/// Frames of the next tick a node holds: more than a node's neighbours send
/// before their first frame needs this node's own (a Replan of round 0 or a
/// Reference each, the node's Measurement, the Recovery).
pub const EARLY_FRAMES: usize = 8;

/// One held frame, as received.
#[derive(Debug, Clone, Copy)]
pub(super) struct EarlyFrame {
    id: u16,
    len: u8,
    data: [u8; MAX_PAYLOAD],
}

impl EarlyFrame {
    fn bytes(&self) -> &[u8] {
        self.data.get(..usize::from(self.len)).unwrap_or(&[])
    }
}

/// The held frames, in the order they came.
#[derive(Debug, Clone)]
pub(super) struct Early {
    frames: [EarlyFrame; EARLY_FRAMES],
    len: usize,
}

impl Early {
    pub const fn new() -> Self {
        Early {
            frames: [EarlyFrame {
                id: 0,
                len: 0,
                data: [0; MAX_PAYLOAD],
            }; EARLY_FRAMES],
            len: 0,
        }
    }

    /// Hold a frame; false if there is no room (or it is no bus frame).
    fn hold(&mut self, id: u32, data: &[u8]) -> bool {
        let (Ok(id), Ok(len)) = (u16::try_from(id), u8::try_from(data.len())) else {
            return false;
        };
        let Some(slot) = self.frames.get_mut(self.len) else {
            return false;
        };
        let Some(dst) = slot.data.get_mut(..data.len()) else {
            return false;
        };
        dst.copy_from_slice(data);
        slot.id = id;
        slot.len = len;
        self.len += 1;
        true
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
    > Node<'t, T, NX, NU, NB, NZ, NK>
{
    /// Hold `frame` if it belongs to the tick after the current one; true
    /// if it was held.
    pub(super) fn hold_early(&mut self, frame: &Frame<NX, NU>, id: u32, data: &[u8]) -> bool {
        let Some(now) = self.tick else {
            return false; // before the first Sync there is no order to keep
        };
        let tick = match frame {
            Frame::Recovery(r) => r.tick,
            Frame::Measurement { frame, .. } if frame.node == self.node => frame.tick,
            Frame::Reference { frame, .. } => frame.tick,
            Frame::Replan { frame, .. } => frame.tick,
            _ => return false,
        };
        if tick != now.wrapping_add(1) as u16 || !self.accepts(id) {
            return false;
        }
        let held = self.early.hold(id, data);
        if held {
            self.stats.early = self.stats.early.saturating_add(1);
        }
        held
    }

    /// Hand the held frames to the node, in the order they came (after a
    /// Sync); they are judged as if they came now.
    pub(super) fn release_early(&mut self) {
        let n = self.early.len;
        self.early.len = 0;
        for k in 0..n {
            let Some(f) = self.early.frames.get(k).copied() else {
                break;
            };
            let e = match Frame::<NX, NU>::decode(u32::from(f.id), f.bytes(), self.ctrl.plant()) {
                Ok(frame) => self.dispatch(frame),
                Err(e) => RxEvent::Rejected(e),
            };
            self.count(e);
        }
    }
}
