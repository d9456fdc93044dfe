//! What the plant keeps so that a restarted node can rejoin (docs/notes.md,
//! "A restarted node"): every station's copy of each node's reference window,
//! the streams' counters, each node's dwell count, and the frames that send
//! them back to the node.

use super::Coordinator;
use crate::frames::{Frame, NodeMask, Reference, Replan};
use crate::real::Real;

/// One entry x~_i(s), u~_i(s) of a node's reference window as the stations
/// hold it (the wire's f32), with the counter of the frame that carried it
/// (`None`: one of the coordinator's plan frames, whose stream is not the
/// node's) and whether that was a Replan frame (else a Reference).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct HeldEntry<const NX: usize, const NU: usize> {
    pub(super) sample: u16,
    pub(super) counter: Option<u8>,
    pub(super) replan: bool,
    pub(super) x: [f32; NX],
    pub(super) u: [f32; NU],
}

/// How held entries go on the bus again ([`Coordinator::send_held`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum HeldAs {
    /// Reference frames, plan tick s - N.
    Reference,
    /// Replan frames of the re-plan at this tick (its y(0), s = tick).
    Replan(u16),
}

/// The next counters of a node's streams, as the plant saw them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(super) struct StreamCounters {
    pub(super) actuation: u8,
    pub(super) reference: u8,
    pub(super) replan: u8,
    pub(super) heartbeat: u8,
}

impl<'t, T: Real, const NX: usize, const NU: usize, const M: usize, const NK: usize>
    Coordinator<'t, T, NX, NU, M, NK>
{
    /// Keep entry `sample` of node i's window as the stations now hold it.
    pub(super) fn hold(
        &mut self,
        i: usize,
        sample: u16,
        counter: Option<u8>,
        replan: bool,
        x: &[f32; NX],
        u: &[f32; NU],
    ) {
        if NK == 0 {
            return;
        }
        if let Some(slot) = self
            .held
            .get_mut(i)
            .and_then(|w| w.get_mut(usize::from(sample) % NK))
        {
            *slot = Some(HeldEntry {
                sample,
                counter,
                replan,
                x: *x,
                u: *u,
            });
        }
    }

    /// Entry `sample` of node i's window as the stations hold it.
    pub(super) fn held(&self, i: usize, sample: u16) -> Option<&HeldEntry<NX, NU>> {
        if NK == 0 {
            return None;
        }
        self.held
            .get(i)
            .and_then(|w| w.get(usize::from(sample) % NK))
            .and_then(|e| e.as_ref())
            .filter(|e| e.sample == sample)
    }

    /// True if the plant holds what node i needs to rejoin at the next tick
    /// (this tick t): at a switch, nothing (the re-plan of t, which the
    /// others finish at the next tick, replaces every window; the plant
    /// applied K x, that re-plan's input for any y(0)); else its own
    /// x~(t+1..t+N-1) and every potential neighbour's x~(t+1..t+N) (the
    /// neighbours' References of this tick are in), and a packet it
    /// applied at this tick.
    pub(super) fn can_rejoin(&self, i: usize) -> bool {
        let (Some(sub), n) = (self.plant.subsystems.get(i), self.plant.horizon as u16) else {
            return false;
        };
        if self.topology_before.is_some_and(|b| b != self.topology) {
            return true;
        }
        let packet = self.packets.get(i).is_some_and(|p| p.is_some());
        let t = self.tick;
        packet
            && (1..n).all(|k| self.held(i, t.wrapping_add(k)).is_some())
            && sub
                .potential_neighbors
                .iter()
                .all(|&j| (1..=n).all(|k| self.held(usize::from(j), t.wrapping_add(k)).is_some()))
    }

    /// The windows a rejoining node i lost, after the Recovery that grants
    /// it (this tick t): its own x~(t..t+N-2) and every potential neighbour's
    /// x~(t..t+N-1), as Reference frames on the owners' ids with plan ticks
    /// s - N, in order. A frame that carried the entry is sent with its
    /// counter (a repetition, or stale, to every station that holds it); a
    /// re-plan sample, which had none, with the counter before the next
    /// entry's, so the node's fresh streams take each frame in turn and then
    /// the owner's next Reference.
    pub(super) fn send_rejoin_windows(&mut self, i: usize, tx: &mut impl FnMut(u16, &[u8])) {
        let Some(sub) = self.plant.subsystems.get(i) else {
            return;
        };
        let n = self.plant.horizon as u16;
        let t = self.tick;
        self.send_held(i, t, n.saturating_sub(1), HeldAs::Reference, tx);
        for &j in sub.potential_neighbors {
            self.send_held(usize::from(j), t, n, HeldAs::Reference, tx);
        }
    }

    /// The sources' part of a rejoin after a switch at the tick before (this
    /// tick t): their y(0) of the re-plan of t - 1, as Replan frames of that
    /// tick, from which the node runs the re-plan itself, and the
    /// neighbours' References of t - 1 (x~(t - 1 + N)); of the sources whose
    /// Replan the plant saw (not in `replanning`: the others send theirs
    /// again themselves). Those have no reason to send them again, and the
    /// node ignored them while it asked.
    pub(super) fn send_rejoin_replans(
        &mut self,
        i: usize,
        replanning: &NodeMask,
        tx: &mut impl FnMut(u16, &[u8]),
    ) {
        let Some(sub) = self.plant.subsystems.get(i) else {
            return;
        };
        let n = self.plant.horizon as u16;
        let before = self.tick.wrapping_sub(1);
        for &j in sub.replan_hood {
            let j = usize::from(j);
            if j != i && !replanning.contains(j) {
                self.send_held(j, before, 1, HeldAs::Replan(before), tx);
            }
        }
        for &j in sub.potential_neighbors {
            let j = usize::from(j);
            if !replanning.contains(j) {
                self.send_held(j, before.wrapping_add(n), 1, HeldAs::Reference, tx);
            }
        }
    }

    /// Node j's held entries `from .. from + count - 1` as frames again.
    pub(super) fn send_held(
        &mut self,
        j: usize,
        from: u16,
        count: u16,
        kind: HeldAs,
        tx: &mut impl FnMut(u16, &[u8]),
    ) {
        let n = self.plant.horizon as u16;
        let replan = matches!(kind, HeldAs::Replan(_));
        // counters from the last entry back: each entry's own (of a frame of
        // this kind), or one before the next entry's (the stream's next
        // counter after the last)
        let mut counters = [0u8; NK];
        let mut next = self
            .counters
            .get(j)
            .map_or(0, |c| if replan { c.replan } else { c.reference });
        for k in (0..count).rev() {
            let c = self
                .held(j, from.wrapping_add(k))
                .filter(|e| e.replan == replan)
                .and_then(|e| e.counter)
                .unwrap_or(next.wrapping_sub(1));
            if let Some(slot) = counters.get_mut(usize::from(k)) {
                *slot = c;
            }
            next = c;
        }
        for k in 0..count {
            let Some(e) = self.held(j, from.wrapping_add(k)).copied() else {
                continue;
            };
            let node = u8::try_from(j).unwrap_or(u8::MAX);
            let counter = counters.get(usize::from(k)).copied().unwrap_or(0);
            let dims = self.dims(j);
            let frame = match kind {
                HeldAs::Reference => Frame::Reference {
                    frame: Reference {
                        node,
                        tick: e.sample.wrapping_sub(n),
                        counter,
                        x_ref: e.x,
                        u_ref: e.u,
                    },
                    dims,
                },
                HeldAs::Replan(at) => Frame::Replan {
                    frame: Replan {
                        node,
                        tick: at,
                        round: u8::try_from(e.sample.wrapping_sub(at)).unwrap_or(u8::MAX),
                        counter,
                        x: e.x,
                        u: e.u,
                    },
                    dims,
                },
            };
            self.send(&frame, tx);
        }
    }

    /// Eq. 24's remaining dwell time of every node for its step at the tick
    /// begun in `topology`, as [`crate::controller::Controller`] counts it: d
    /// at the first tick and when its local mode changes, one less otherwise.
    pub(super) fn count_dwell(&mut self, topology: usize) {
        let first = self.stats.ticks <= 1;
        self.dwell_before = self.dwell;
        let d = u8::try_from(self.plant.dwell_time).unwrap_or(u8::MAX);
        for (i, sub) in self.plant.subsystems.iter().enumerate().take(M) {
            let m = sub.mode_of_topology.get(topology).copied().unwrap_or(0);
            if let (Some(dw), Some(mo)) = (self.dwell.get_mut(i), self.mode.get_mut(i)) {
                *dw = if first || m != *mo {
                    d
                } else {
                    dw.saturating_sub(1)
                };
                *mo = m;
            }
        }
    }
}
