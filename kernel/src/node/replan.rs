//! The node's re-plan rounds at a switch tick (docs/frames.md, "Re-plan at
//! a switch").

use super::*;
use crate::linalg::to_f32;
use crate::linalg::widen;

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
        const NH: usize,
    > Node<'t, T, NX, NU, NB, NZ, NK, NH>
{
    /// The re-plan of the switch at `tick` (the current tick, or the tick
    /// before for a re-plan finished late) in `topology`: the own y(0) sent,
    /// then, once every source's y(0) is in (or at the deadline, with what is
    /// in), the run of [`crate::replan`] and the fallback plan.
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
        if !rp.sent {
            match self.replan_origin(tick, tx) {
                Some(()) => rp.sent = true,
                // no plan and no measurement yet: wait for the measurement
                None if !deadline => return ReplanProgress::Waiting,
                None => {}
            }
        }
        self.replan = Some(rp);
        if rp.sent && (deadline || self.sources.complete()) {
            self.replan_run(tick, topology);
        }
        if self.replan.is_some_and(|r| r.done) {
            ReplanProgress::Done
        } else if deadline {
            ReplanProgress::Late
        } else {
            ReplanProgress::Waiting
        }
    }

    /// Run the re-plan of `tick` in `topology` from the sources' samples in
    /// ([`Controller::replan_run`]): every window entry they determine is
    /// set, and once the own y(0..N-1) are, the re-plan is the plan to fall
    /// back on and done.
    #[inline(never)]
    pub(super) fn replan_run(&mut self, tick: u32, topology: usize) {
        if self.ctrl.replan_run(tick, topology, &self.sources) && self.ctrl.replan_finish(tick) {
            if let Some(r) = self.replan.as_mut().filter(|r| r.tick == tick) {
                r.done = true;
            }
        }
    }

    /// The own y(0) of the re-plan at `tick` (`Controller::replan_begin`,
    /// from the plan of the tick before or the measurement), kept as the
    /// wire's value among the sources and sent. None while there is neither.
    fn replan_origin(&mut self, tick: u32, tx: &mut impl FnMut(u16, &[u8])) -> Option<()> {
        let nx = self.ctrl.subsystem().nx.min(NX);
        // the measurement of the re-plan's tick (it is the tick before
        // when the re-plan finishes late)
        let x = if self.tick == Some(tick) {
            self.measured
        } else {
            self.measured_before
                .filter(|(t, _)| *t == tick)
                .map(|(_, x)| x)
        };
        let origin = self.ctrl.replan_begin(tick, x.as_ref().map(|x| &x[..nx]))?;
        self.stats.replans = self.stats.replans.saturating_add(1);
        if !origin.admissible {
            self.alarm |= ALARM_INADMISSIBLE;
            self.stats.inadmissible = self.stats.inadmissible.saturating_add(1);
        }
        if !origin.from_plan && !origin.projected {
            self.alarm |= ALARM_NO_PLAN;
        }
        if let Some((x, u)) = self.ctrl.own_reference(tick) {
            let (x, u) = (to_f32(x), to_f32(u));
            let dims = self.dims();
            let me = usize::from(self.node);
            self.sources_of(tick)
                .set(me, &widen(&x, dims.nx), &widen(&u, dims.nu));
        }
        self.send_replan(tick, tx);
        Some(())
    }
    /// The sources of the re-plan at `tick`: their samples of an earlier
    /// re-plan are forgotten.
    pub(super) fn sources_of(&mut self, tick: u32) -> &mut Sources<T, NX, NU, NH> {
        if self.sources.tick() != Some(tick) {
            self.sources.begin(tick);
        }
        &mut self.sources
    }

    /// Send the own y(0) of the re-plan at `tick` again (a Recovery asked:
    /// the plant did not see it), if it was sent.
    #[inline(never)]
    pub(super) fn send_replan_again(&mut self, tick: u32, tx: &mut impl FnMut(u16, &[u8])) {
        if self.replan.is_some_and(|r| r.tick == tick && r.sent) {
            self.send_replan(tick, tx);
        }
    }

    /// Send the own re-plan sample y(0) (x~(tick) in the own window).
    fn send_replan(&mut self, tick: u32, tx: &mut impl FnMut(u16, &[u8])) {
        let Some((x, u)) = self.ctrl.own_reference(tick) else {
            return;
        };
        let frame = Replan::<NX, NU> {
            node: self.node,
            tick: tick as u16,
            round: 0,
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
