//! The node's part of single-fault recovery (docs/notes.md, "Single faults"):
//! the Recovery frame that follows a flagged Sync, the shifted plan taken when
//! the plant replaced the node's input, own References sent again, and the
//! switch check that waits for both.

use super::*;
use crate::frames::RecoveryFrame;
use replan::ReplanProgress;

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
    /// The Recovery frame about tick `now - 1`:
    /// - replaced: the plant applied the packet of this node's Actuation of
    ///   now - 2, the shifted plan's input, at now - 1; the node takes the
    ///   shifted plan as its plan of now - 1 and sends its terminal state
    ///   again as x~(now - 1 + N);
    /// - resend: a neighbour's x~_j(now - 1 + N) is dropped (it was never
    ///   seen, or belongs to the plan its plant did not apply) and awaited
    ///   again; the node's own is sent again;
    /// - replan: the node's samples of the re-plan at now - 1 are sent again;
    /// - with [`SYNC_FLAG_WINDOW_AGAIN`], the replaced nodes' start windows
    ///   come again, and their streams start afresh.
    ///
    /// What needs sending or waiting is done by [`Node::recover`] in `poll`.
    #[inline(never)]
    pub(super) fn on_recovery(&mut self, r: RecoveryFrame) -> RxEvent {
        let Some(now) = self.tick else {
            return RxEvent::Stale;
        };
        let policy = RxPolicy {
            max_age: 0,
            max_lead: 0,
        };
        if !self.recovery_pending
            || !self
                .rx_recovery
                .check(r.counter, r.tick, now as u16, policy)
                .accepted()
        {
            return RxEvent::Stale;
        }
        self.recovery_pending = false;
        let before = now.wrapping_sub(1);
        let me = usize::from(self.node);
        let topology = usize::from(r.topology);
        if self.window_again {
            // the coordinator sends the windows of the replaced nodes again,
            // plan ticks from before + 1 - N on: older than the stream's last
            // accepted frame, so each such stream starts afresh
            for i in (0..=usize::from(crate::frames::MAX_NODE)).filter(|&i| r.replaced.contains(i))
            {
                if i == me {
                    self.rx_own = RxState::new();
                } else if let Some(k) = self.neighbour_slot(i) {
                    if let Some(rx) = self.rx_ref.get_mut(k) {
                        *rx = RxState::new();
                    }
                }
            }
        }
        if !self.started && self.rejoin == Rejoin::Awaiting && r.rejoin.node() == Some(me) {
            // let back in: the windows it lost follow, from plan ticks
            // before + 1 - N on, older than what its streams may have taken
            // while it asked; they start afresh
            self.rx_own = RxState::new();
            self.rx_ref = [RxState::new(); NB];
            self.rx_replan = [RxState::new(); NH];
            self.rejoin = Rejoin::Granted {
                before,
                topology,
                grant: r.rejoin,
            };
            if usize::from(r.rejoin.topology) != topology {
                // after a switch nothing is awaited: the re-plan of `before`
                // is set up now, as the neighbours' samples may come first
                self.rejoin_now(now, true);
            }
            return RxEvent::Used;
        }
        if !self.started {
            // a node that did not start on the plan of `before` (a frame of
            // it was lost, or the Sync): the plant applied the plan's input
            // at `before`, and the window for now comes again
            if r.replaced.contains(me) && self.window_again {
                self.plan_announced = true;
                self.ctrl.skip_tick(topology);
            }
            return RxEvent::Used;
        }
        // where the re-plan of `before` stood, if there was one
        let prev = (self.prev.seen && self.prev.tick == before)
            .then_some(self.prev.replan)
            .flatten()
            .filter(|r| r.tick == before);
        if r.replan.contains(me) {
            self.replan_again = Some(before);
        }
        if r.replaced.contains(me) {
            // the plan the plant followed at `before` is the shift of the plan
            // of before - 1 in `before`'s topology; at a switch at `before`,
            // of the re-plan, finished now if it was not then (a lost Sync,
            // Replan sample or Measurement)
            if self.last_topology != Some(topology) {
                self.replan = Some(prev.unwrap_or_else(|| {
                    self.ctrl.replan_forget(before);
                    self.reference_floor = Some(before);
                    ReplanState {
                        tick: before,
                        sent: false,
                        done: false,
                    }
                }));
            }
            self.adopt = Some((before, topology));
        } else {
            if r.resend.contains(me) {
                self.resend = Some(before);
            }
            // its samples to send again, and the neighbours' late ones to take
            self.replan = prev;
        }
        let n = self.ctrl.plant().horizon as u32;
        for &j in self.ctrl.subsystem().potential_neighbors {
            if r.resend.contains(usize::from(j)) {
                self.ctrl
                    .forget_reference(usize::from(j), before.wrapping_add(n));
            }
        }
        if self.adopt.is_none() {
            self.switch_check(now);
        }
        RxEvent::Used
    }

    /// What a Recovery asked of this node at tick `now`, in order: its
    /// re-plan samples of the tick before once more; a re-plan of that tick
    /// finished; the shifted plan the plant applied taken as its plan of that
    /// tick (once the neighbours' samples its last step reads are in), its
    /// terminal state to send again; then the switch check of `now`. False
    /// while something is still to come (before the deadline).
    #[inline(never)]
    pub(super) fn recover(
        &mut self,
        now: u32,
        deadline: bool,
        tx: &mut impl FnMut(u16, &[u8]),
    ) -> bool {
        if let Some(b) = self.replan_again.take() {
            self.send_replan_again(b, tx);
        }
        let Some((before, topology)) = self.adopt else {
            return true;
        };
        match self.replan_rounds(before, topology, deadline, tx) {
            ReplanProgress::Waiting => return false,
            ReplanProgress::Late => {
                // not covered: the old topology's plan stays, the switch
                // check of `now` starts a re-plan of its own
                self.alarm |= ALARM_UNRECOVERED;
                self.adopt = None;
                self.replan = None;
                self.switch_check(now);
                return true;
            }
            ReplanProgress::NotDue | ReplanProgress::Done => {}
        }
        if !deadline && !self.ctrl.shift_ready(before, topology) {
            return false;
        }
        match self.ctrl.adopt_shifted(before, topology) {
            Some(_) => {
                self.last_topology = Some(topology);
                self.stats.replaced = self.stats.replaced.saturating_add(1);
                self.resend = Some(before);
            }
            None => self.alarm |= ALARM_UNRECOVERED,
        }
        self.adopt = None;
        self.replan = None;
        self.switch_check(now);
        true
    }

    /// At a Sync whose topology differs from the one of the node's last step:
    /// the re-plan begins (the references for `tick` and later are the old
    /// topology's; forget them before any re-plan sample arrives).
    #[inline(never)]
    pub(super) fn switch_check(&mut self, tick: u32) {
        if self.started && self.last_topology.is_some_and(|p| p != self.topology) {
            self.ctrl.replan_forget(tick);
            self.reference_floor = Some(tick);
            self.replan = Some(ReplanState {
                tick,
                sent: false,
                done: false,
            });
        }
    }

    /// A restarted node's Heartbeat that asks to rejoin ([`STATE_REJOIN`]),
    /// once per tick; it carries the tables' digest like every Heartbeat.
    #[inline(never)]
    pub(super) fn ask_rejoin(&mut self, tick: u32, tx: &mut impl FnMut(u16, &[u8])) {
        if self.rejoin != (Rejoin::Asking { asked: false }) {
            return;
        }
        self.rejoin = Rejoin::Asking { asked: true };
        let beat = Heartbeat {
            node: self.node,
            tick: tick as u16,
            state: STATE_REJOIN | self.alarm,
            counter: self.tx_beat.next_value(),
            digest: self.digest,
        };
        let mut buf = [0u8; MAX_PAYLOAD];
        emit(
            &Frame::<NX, NU>::Heartbeat(beat),
            &mut buf,
            tx,
            &mut self.stats.unencodable,
        );
    }

    /// A granted rejoin (docs/notes.md, "A restarted node"). The node takes
    /// the grant's dwell time and topology of `before - 1` and its counters.
    /// - `before` was no switch: once the windows are in, the plan the plant
    ///   followed at `before` (the shifted candidate of the plan the node
    ///   lost) gives the terminal state to send again
    ///   ([`Controller::rejoin`]); the node steps at `now` on a QP with no
    ///   candidate to fall back on.
    /// - `before` was a switch (the node restarted just before it, and its
    ///   neighbours' re-plans waited for it): the node finishes the re-plan
    ///   of `before` like a replaced node, from the point of T with x - y(0)
    ///   in Z nearest to its measurement of `before`, and takes its shift.
    ///
    /// False while the windows are still arriving; at the deadline without
    /// them, not covered: the node starts alone.
    #[inline(never)]
    pub(super) fn rejoin_now(&mut self, now: u32, deadline: bool) -> bool {
        let Rejoin::Granted {
            before,
            topology,
            grant,
        } = self.rejoin
        else {
            return true;
        };
        let prior = usize::from(grant.topology);
        let switched = prior != topology;
        if !switched && !deadline && !self.ctrl.rejoin_ready(before, topology) {
            return false;
        }
        self.rejoin = Rejoin::No;
        let taken = self.ctrl.rejoin_state(prior, usize::from(grant.dwell))
            && (switched || self.ctrl.rejoin(before, topology).is_some());
        if !taken {
            self.alarm |= ALARM_UNRECOVERED;
            return true;
        }
        self.started = true;
        self.plan_announced = false;
        self.tx_act = TxCounter(grant.actuation);
        self.tx_ref = TxCounter(grant.reference);
        self.tx_replan = TxCounter(grant.replan);
        self.tx_beat = TxCounter(grant.heartbeat);
        self.stats.rejoins = self.stats.rejoins.saturating_add(1);
        if switched {
            // as a replaced node at a switch whose Sync it missed
            self.last_topology = Some(prior);
            self.ctrl.replan_forget(before);
            self.reference_floor = Some(before);
            self.replan = Some(ReplanState {
                tick: before,
                sent: false,
                done: false,
            });
            self.adopt = Some((before, topology));
        } else {
            self.last_topology = Some(topology);
            self.resend = Some(before);
            self.switch_check(now);
        }
        true
    }

    /// Send the own Reference a Recovery asked for, once.
    #[inline(never)]
    pub(super) fn send_again(&mut self, tx: &mut impl FnMut(u16, &[u8])) {
        let Some(plan) = self.resend.take() else {
            return;
        };
        let n = self.ctrl.plant().horizon as u32;
        let Some((x, u)) = self
            .ctrl
            .own_reference(plan.wrapping_add(n))
            .map(|(x, u)| (*x, *u))
        else {
            return;
        };
        let mut stream = ReferenceStream {
            node: self.node,
            dims: self.dims(),
            counter: &mut self.tx_ref,
            unencodable: &mut self.stats.unencodable,
        };
        let mut buf = [0u8; MAX_PAYLOAD];
        stream.send(plan as u16, &x, &u, &mut buf, tx);
        self.stats.resent = self.stats.resent.saturating_add(1);
    }
}
