//! The node's re-plan rounds at a switch tick (docs/frames.md, "Re-plan at
//! a switch").

use super::*;
use crate::linalg::to_f32;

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
    /// The re-plan rounds of a switch tick, as far as the neighbours' samples
    /// allow. True when the step may go on: no re-plan due, the re-plan
    /// complete, or the deadline (then [`ALARM_REPLAN_LATE`]).
    pub(super) fn replan_rounds(
        &mut self,
        tick: u32,
        deadline: bool,
        tx: &mut impl FnMut(u16, &[u8]),
    ) -> bool {
        let Some(mut rp) = self.replan.filter(|r| r.tick == tick && !r.done) else {
            return true;
        };
        let n = self.ctrl.plant().horizon;
        let nx = self.ctrl.subsystem().nx.min(NX);
        if rp.sent == 0 {
            let x = self.measured;
            match self.ctrl.replan_begin(tick, x.as_ref().map(|x| &x[..nx])) {
                Some(origin) => {
                    self.stats.replans = self.stats.replans.saturating_add(1);
                    if !origin.admissible {
                        self.alarm |= ALARM_INADMISSIBLE;
                        self.stats.inadmissible = self.stats.inadmissible.saturating_add(1);
                    }
                    if !origin.from_plan {
                        self.alarm |= ALARM_NO_PLAN;
                    }
                    self.send_replan(tick, 0, tx);
                    rp.sent = 1;
                }
                // no plan and no measurement yet: wait for the measurement
                None if !deadline => return false,
                None => {}
            }
        }
        while rp.sent > 0 && rp.sent < n {
            if !self.ctrl.replan_advance(tick, self.topology, rp.sent - 1) {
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
            return true;
        }
        if deadline {
            self.alarm |= ALARM_REPLAN_LATE;
            self.stats.replans_late = self.stats.replans_late.saturating_add(1);
            rp.done = true;
            self.replan = Some(rp);
            return true;
        }
        false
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
