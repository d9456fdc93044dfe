//! The node's re-plan rounds at a switch tick (docs/frames.md, "Re-plan at
//! a switch").

use super::*;
use crate::linalg::to_f32;

/// Where a re-plan stands ([`Node::replan_rounds`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum ReplanProgress {
    /// No re-plan at that tick.
    NotDue,
    /// Every round is in: the re-plan is the plan to fall back on.
    Done,
    /// A neighbour's sample (or the measurement) is still to come.
    Waiting,
    /// Incomplete at the deadline.
    Late,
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
    /// The re-plan rounds of the switch at `tick` (the current tick, or the
    /// tick before for a re-plan finished late) in `topology`, as far as the
    /// neighbours' samples allow.
    pub(super) fn replan_rounds(
        &mut self,
        tick: u32,
        topology: usize,
        deadline: bool,
        tx: &mut impl FnMut(u16, &[u8]),
    ) -> ReplanProgress {
        let Some(mut rp) = self.replan.filter(|r| r.tick == tick) else {
            return ReplanProgress::NotDue;
        };
        if rp.done {
            return ReplanProgress::Done;
        }
        let n = self.ctrl.plant().horizon;
        let nx = self.ctrl.subsystem().nx.min(NX);
        if rp.sent == 0 {
            // the measurement of the re-plan's tick (it is the tick before
            // when the re-plan finishes late)
            let x = if self.tick == Some(tick) {
                self.measured
            } else {
                self.measured_before
                    .filter(|(t, _)| *t == tick)
                    .map(|(_, x)| x)
            };
            match self.ctrl.replan_begin(tick, x.as_ref().map(|x| &x[..nx])) {
                Some(origin) => {
                    self.stats.replans = self.stats.replans.saturating_add(1);
                    if !origin.admissible {
                        self.alarm |= ALARM_INADMISSIBLE;
                        self.stats.inadmissible = self.stats.inadmissible.saturating_add(1);
                    }
                    if !origin.from_plan && !origin.projected {
                        self.alarm |= ALARM_NO_PLAN;
                    }
                    self.send_replan(tick, 0, tx);
                    rp.sent = 1;
                }
                // no plan and no measurement yet: wait for the measurement
                None if !deadline => return ReplanProgress::Waiting,
                None => {}
            }
        }
        while rp.sent > 0 && rp.sent < n {
            if !self.ctrl.replan_advance(tick, topology, rp.sent - 1) {
                break;
            }
            self.send_replan(tick, rp.sent, tx);
            rp.sent += 1;
        }
        if rp.sent >= n && self.ctrl.replan_finish(tick) {
            rp.done = true;
        }
        self.replan = Some(rp);
        if rp.done {
            ReplanProgress::Done
        } else if deadline {
            ReplanProgress::Late
        } else {
            ReplanProgress::Waiting
        }
    }

    /// Send the own samples of the re-plan at `tick` again (a Recovery
    /// asked: the plant did not see them all): the rounds sent so far.
    #[inline(never)]
    pub(super) fn send_replan_again(&mut self, tick: u32, tx: &mut impl FnMut(u16, &[u8])) {
        let n = self.ctrl.plant().horizon;
        let sent = match self.replan.filter(|r| r.tick == tick) {
            Some(r) if r.done => n,
            Some(r) => r.sent,
            None => 0,
        };
        for l in 0..sent {
            self.send_replan(tick, l, tx);
        }
    }

    /// Send the own re-plan sample y(l) (x~(tick + l) in the own window).
    fn send_replan(&mut self, tick: u32, l: usize, tx: &mut impl FnMut(u16, &[u8])) {
        let Some((x, u)) = self.ctrl.own_reference(tick.wrapping_add(l as u32)) else {
            return;
        };
        let frame = Replan::<NX, NU> {
            node: self.node,
            tick: tick as u16,
            round: l.min(255) as u8,
            counter: self.tx_replan.next_value(),
            x: to_f32(x),
            u: to_f32(u),
        };
        let frame = Frame::<NX, NU>::Replan {
            frame,
            dims: self.dims(),
        };
        let mut buf = [0u8; MAX_PAYLOAD];
        emit(&frame, &mut buf, tx, &mut self.stats.unencodable);
    }
}
