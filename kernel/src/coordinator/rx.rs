//! What the coordinator reads from the bus: the Actuations of the tick, the
//! nodes' Heartbeats and their Replan and Reference frames (the held windows
//! of a rejoin).

use super::Coordinator;
use crate::frames::{tick_diff, Frame, FrameError};
use crate::linalg::{to_f32, widen};
use crate::node::{STATE_REJOIN, STATE_STATUS_MASK};
use crate::real::Real;
use crate::replan::Sources;

impl<'t, T: Real, const NX: usize, const NU: usize, const M: usize, const NK: usize>
    Coordinator<'t, T, NX, NU, M, NK>
{
    /// Read one frame of the bus. Frames of other kinds (Sync, Measurement,
    /// Reference) are the coordinator's own or the nodes' business.
    pub fn receive(&mut self, id: impl Into<u32>, data: &[u8]) {
        let frame = match Frame::<NX, NU>::decode(id, data, self.plant) {
            Ok(f) => f,
            Err(FrameError::UnknownId) => {
                self.stats.unknown_ids = self.stats.unknown_ids.saturating_add(1);
                return;
            }
            Err(e) => {
                self.stats.rejected = self.stats.rejected.saturating_add(1);
                self.stats.rejects.count(e);
                return;
            }
        };
        let tick = self.tick;
        match frame {
            Frame::Actuation { frame, .. } => {
                let Some(r) = self.reports.get_mut(usize::from(frame.node)) else {
                    return;
                };
                if frame.tick != tick {
                    self.stats.late = self.stats.late.saturating_add(1);
                } else if r.u.is_some() {
                    self.stats.duplicates = self.stats.duplicates.saturating_add(1);
                } else {
                    r.u = Some(frame.u);
                    r.offset = frame.offset;
                    r.status = frame.status;
                    r.iterations = frame.iterations;
                }
                if let Some(c) = self.counters.get_mut(usize::from(frame.node)) {
                    c.actuation = frame.counter.wrapping_add(1);
                }
            }
            Frame::Reference { frame, .. } => {
                let i = usize::from(frame.node);
                if frame.tick == tick {
                    if let Some(r) = self.reports.get_mut(i) {
                        r.reference = true;
                    }
                }
                // of this tick or sent again for the tick before: what the
                // stations hold of x~_i(tick + N) from now on
                if i < self.plant.subsystems.len() && (0..=1).contains(&tick_diff(tick, frame.tick))
                {
                    let sample = frame.tick.wrapping_add(self.plant.horizon as u16);
                    let (x, u) = (frame.x_ref, frame.u_ref);
                    self.hold(i, sample, Some(frame.counter), false, &x, &u);
                    if let Some(c) = self.counters.get_mut(i) {
                        c.reference = frame.counter.wrapping_add(1);
                    }
                }
            }
            // the Heartbeat's layout has no dimensions: the codec takes any node
            Frame::Heartbeat(h) if usize::from(h.node) >= self.plant.subsystems.len() => {
                self.stats.rejected = self.stats.rejected.saturating_add(1);
                self.stats.rejects.count(FrameError::UnknownNode);
            }
            Frame::Heartbeat(h) if h.tick == tick => {
                if let Some(c) = self.counters.get_mut(usize::from(h.node)) {
                    c.heartbeat = h.counter.wrapping_add(1);
                }
                if let Some(r) = self.reports.get_mut(usize::from(h.node)) {
                    r.alarm = h.state & !STATE_STATUS_MASK;
                    r.rejoin = h.state & STATE_STATUS_MASK == STATE_REJOIN;
                    r.heartbeat = true;
                    if h.digest != self.plant.digest {
                        r.foreign = Some(h.digest);
                        self.stats.foreign_tables = self.stats.foreign_tables.saturating_add(1);
                    }
                }
            }
            Frame::Replan { frame, .. } => {
                let i = usize::from(frame.node);
                if let Some(c) = self.counters.get_mut(i) {
                    c.replan = frame.counter.wrapping_add(1);
                }
                // a re-plan of this tick (or finished at the next): its
                // y_i(0) is x~_i(tick) at every station, and with the other
                // sources' it determines the rest of every window
                let of = frame.tick;
                if i < self.plant.subsystems.len()
                    && (0..=1).contains(&tick_diff(tick, of))
                    && frame.round == 0
                {
                    let (x, u) = (frame.x, frame.u);
                    self.hold(i, of, Some(frame.counter), true, &x, &u);
                    self.replan_source(of);
                }
                if frame.tick == tick && frame.round == 0 {
                    if let Some(r) = self.reports.get_mut(i) {
                        r.replanned = true;
                    }
                }
            }
            _ => {}
        }
    }

    /// Source i's y(0) of the re-plan at `of` came: the coordinator runs the
    /// re-plan as the nodes do ([`crate::replan`]) from the y(0) it holds of
    /// every node for `of`, and holds every y_j(1..N-1) it determines, as the
    /// stations hold them.
    fn replan_source(&mut self, of: u16) {
        let Ok(mut sources) = Sources::<T, NX, NU, M>::all(self.plant.subsystems.len()) else {
            return;
        };
        sources.begin(u32::from(of));
        for j in 0..self.plant.subsystems.len() {
            let Some(e) = self.held(j, of).filter(|e| e.replan && e.counter.is_some()) else {
                continue;
            };
            let dims = self.dims(j);
            sources.set(j, &widen(&e.x, dims.nx), &widen(&e.u, dims.nu));
        }
        let topology = if of == self.tick {
            self.topology
        } else {
            self.topology_before.unwrap_or(self.topology)
        };
        sources.run(self.plant, topology, |j, l, y, u| {
            if l > 0 {
                let sample = of.wrapping_add(l as u16);
                self.hold(j, sample, None, true, &to_f32(y), &to_f32(u));
            }
        });
    }
}
