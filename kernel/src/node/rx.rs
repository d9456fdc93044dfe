//! What a node does with a received frame: its acceptance filter, the counter
//! and tick checks, and the frame's effect on the controller.

use super::*;
use crate::frames::{Measurement, Reference, SyncFrame};
use crate::linalg::widen;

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
    /// The 32-bit tick of a 16-bit frame tick, nearest to the current tick.
    fn unwrap(&self, t16: u16) -> i64 {
        match self.tick {
            Some(now) => i64::from(now) + i64::from(diff16(t16, now as u16)),
            None => i64::from(t16),
        }
    }

    pub(super) fn count(&mut self, e: RxEvent) -> RxEvent {
        match e {
            RxEvent::Used => self.stats.used = self.stats.used.saturating_add(1),
            RxEvent::Ignored => self.stats.ignored = self.stats.ignored.saturating_add(1),
            RxEvent::Stale => self.stats.stale = self.stats.stale.saturating_add(1),
            RxEvent::Early => {} // counted when held, and again when used
            RxEvent::Rejected(err) => {
                self.stats.rejected = self.stats.rejected.saturating_add(1);
                self.stats.rejects.count(err);
                self.stats.last_error = Some(err);
            }
        }
        e
    }

    /// The acceptance filter of the node, as a CAN controller's hardware
    /// filters would hold it: true for the ids whose frames the node uses
    /// (Sync, Recovery, its own Measurement, the Reference of every potential
    /// neighbour, the Replan of every other re-plan source, and its own
    /// Reference id, which carries a coordinator's start-up plan).
    /// A transport may drop every other frame before [`Node::receive`]; the
    /// node would ignore them anyway.
    pub fn accepts(&self, id: u32) -> bool {
        use crate::frames::{MEASUREMENT_BASE, RECOVERY_ID, REFERENCE_BASE, REPLAN_BASE, SYNC_ID};
        let node = u32::from(self.node);
        id == u32::from(SYNC_ID)
            || id == u32::from(RECOVERY_ID)
            || id == u32::from(MEASUREMENT_BASE) + node
            || id == u32::from(REFERENCE_BASE) + node
            || self
                .ctrl
                .subsystem()
                .potential_neighbors
                .iter()
                .any(|&j| id == u32::from(REFERENCE_BASE) + u32::from(j))
            || id
                .checked_sub(u32::from(REPLAN_BASE))
                .is_some_and(|j| j != node && self.sources.contains(j as usize))
    }

    /// Hand a received frame to the node. Never panics.
    pub fn receive(&mut self, id: u32, data: &[u8]) -> RxEvent {
        let tick = self.tick;
        let e = self.receive_inner(id, data);
        let e = self.count(e);
        if self.tick != tick {
            self.release_early();
        }
        e
    }

    fn receive_inner(&mut self, id: u32, data: &[u8]) -> RxEvent {
        let plant = self.ctrl.plant();
        let frame = match Frame::<NX, NU>::decode(id, data, plant) {
            Ok(f) => f,
            Err(e) => return RxEvent::Rejected(e),
        };
        if self.hold_early(&frame) {
            return RxEvent::Early;
        }
        self.dispatch(frame)
    }

    /// A decoded frame's effect.
    pub(super) fn dispatch(&mut self, frame: Frame<NX, NU>) -> RxEvent {
        match frame {
            Frame::Sync(s) => self.on_sync(s),
            Frame::Recovery(r) => self.on_recovery(r),
            Frame::Measurement { frame, dims } => self.on_measurement(&frame, dims),
            Frame::Reference { frame, dims } => self.on_reference(&frame, dims),
            Frame::Replan { frame, dims } => self.on_replan(&frame, dims),
            Frame::Actuation { .. } | Frame::Heartbeat(_) => RxEvent::Ignored,
        }
    }

    /// A Sync starts a tick: the tick checks, then what the node keeps of
    /// the tick before, a coordinator's restart, the rejoin state, the
    /// tick's fresh state, and the switch check.
    fn on_sync(&mut self, s: SyncFrame) -> RxEvent {
        if s.flags & SYNC_FLAG_END != 0 {
            // no tick follows: nothing of the current tick changes
            self.ended = true;
            return RxEvent::Used;
        }
        self.ended = false;
        let Some(tick) = self.sync_tick(&s) else {
            return RxEvent::Stale;
        };
        self.remember_tick_before();
        self.measured_before = self.tick.zip(self.measured);
        self.tick = Some(tick);
        self.topology = usize::from(s.topology);
        let plan = s.flags & SYNC_FLAG_START_PLAN != 0;
        if plan && self.started {
            self.restart_on_plan(tick);
        }
        if !self.started {
            self.plan_announced = plan;
        }
        self.rejoin = self.next_rejoin(s.flags, plan);
        self.clear_tick_state();
        self.window_again = s.flags & SYNC_FLAG_WINDOW_AGAIN != 0;
        if s.flags & SYNC_FLAG_RECOVERY != 0 {
            // a switch check waits for the Recovery: a replaced step
            // changes the plan a re-plan starts from
            self.recovery_pending = true;
        } else {
            self.recovery_pending = false;
            self.switch_check(tick);
        }
        RxEvent::Used
    }

    /// The Sync's 32-bit tick, if its counter is fresh and it comes after
    /// the current tick.
    fn sync_tick(&mut self, s: &SyncFrame) -> Option<u32> {
        let now = self.tick.map_or(s.tick, |t| t as u16);
        let policy = RxPolicy {
            max_age: 0,
            max_lead: u16::MAX / 2,
        };
        if !self
            .rx_sync
            .check(s.counter, s.tick, now, policy)
            .accepted()
        {
            return None;
        }
        let next = self.unwrap(s.tick);
        let fresh = match self.tick {
            None => true,
            Some(now) => next > i64::from(now),
        };
        if !fresh {
            return None;
        }
        u32::try_from(next).ok()
    }

    /// What a Recovery about the tick before will ask about.
    fn remember_tick_before(&mut self) {
        self.prev = match self.tick {
            Some(t) => PrevTick {
                seen: true,
                tick: t,
                topology: self.topology,
                replanned: self.replan.is_some_and(|r| r.done),
                replan: self.replan,
            },
            None => PrevTick::default(),
        };
    }

    /// A coordinator restarts every node from a new plan (a node rejoined
    /// without one): the windows from `tick` on and every reference stream's
    /// history are forgotten, the plan's frames (plan ticks t-N..t-1)
    /// replace them.
    fn restart_on_plan(&mut self, tick: u32) {
        self.started = false;
        self.ctrl.replan_forget(tick);
        self.rx_own = RxState::new();
        self.rx_ref = [RxState::new(); NB];
        self.rx_replan = [RxState::new(); NH];
        self.last_topology = None;
        self.reference_floor = None;
        self.stats.restarts = self.stats.restarts.saturating_add(1);
    }

    /// A node without a plan while the others run on one (it restarted)
    /// asks to rejoin, then awaits the grant; not one whose start window
    /// comes again (it missed the plan's tick).
    fn next_rejoin(&self, flags: u8, plan: bool) -> Rejoin {
        let again = flags & SYNC_FLAG_WINDOW_AGAIN != 0;
        let running = flags & SYNC_FLAG_RUNNING != 0;
        match self.rejoin {
            _ if self.started || plan => Rejoin::No,
            Rejoin::No if running && !again && self.plan_wait.is_none() => {
                Rejoin::Asking { asked: false }
            }
            Rejoin::Asking { .. } => Rejoin::Awaiting,
            _ => Rejoin::No,
        }
    }

    /// Nothing of a new tick is in yet.
    fn clear_tick_state(&mut self) {
        self.measured = None;
        self.stepped = false;
        self.alarm = 0;
        self.replan = None;
        self.resend = None;
        self.replan_again = None;
        self.adopt = None;
    }

    /// The own Measurement of the current tick, before the step.
    fn on_measurement(&mut self, frame: &Measurement<NX>, dims: Dims) -> RxEvent {
        if frame.node != self.node {
            return RxEvent::Ignored;
        }
        let Some(now) = self.tick else {
            return RxEvent::Stale;
        };
        let policy = RxPolicy {
            max_age: 0,
            max_lead: 0,
        };
        if self.stepped
            || !self
                .rx_meas
                .check(frame.counter, frame.tick, now as u16, policy)
                .accepted()
        {
            return RxEvent::Stale;
        }
        self.measured = Some(widen(&frame.x, dims.nx));
        RxEvent::Used
    }

    /// A neighbour's Reference (its sample for plan tick + N), or, on the
    /// own id, the coordinator's start-up plan.
    fn on_reference(&mut self, frame: &Reference<NX, NU>, dims: Dims) -> RxEvent {
        let owner = usize::from(frame.node);
        let own = frame.node == self.node;
        // the own id carries the coordinator's start-up plan, and only
        // before the node's first step (after it, the node is the sender)
        if own && self.started {
            return RxEvent::Ignored;
        }
        let rx = if own {
            Some(&mut self.rx_own)
        } else {
            self.neighbour_slot(owner)
                .and_then(|k| self.rx_ref.get_mut(k))
        };
        let Some(rx) = rx else {
            return RxEvent::Ignored;
        };
        // a sample's tick is relative to the tick in force: none before the first Sync
        let Some(now) = self.tick else {
            return RxEvent::Stale;
        };
        let n = self.ctrl.plant().horizon as i64;
        // start-up frames carry plan ticks t0-N..t0-1: allow N + 1 ticks of age
        let policy = RxPolicy {
            max_age: (n as u16).saturating_add(1),
            max_lead: 0,
        };
        if !rx
            .check(frame.counter, frame.tick, now as u16, policy)
            .accepted()
        {
            return RxEvent::Stale;
        }
        let plan_tick = self.unwrap(frame.tick);
        if self
            .reference_floor
            .is_some_and(|f| plan_tick < i64::from(f))
        {
            return RxEvent::Stale; // a late sample of the old topology
        }
        if own {
            // the node's own Reference stream goes on from the coordinator's counter
            self.tx_ref = TxCounter(frame.counter.wrapping_add(1));
        }
        let Ok(sample) = u32::try_from(plan_tick + n) else {
            return RxEvent::Stale;
        };
        self.store_sample(owner, sample, (&frame.x_ref, &frame.u_ref), dims)
    }

    /// A source's y(0) of the re-plan at a switch (its only round, 0).
    fn on_replan(&mut self, frame: &Replan<NX, NU>, dims: Dims) -> RxEvent {
        let owner = usize::from(frame.node);
        let Some(k) = self.source_slot(owner) else {
            return RxEvent::Ignored;
        };
        let Some(now) = self.tick else {
            return RxEvent::Stale;
        };
        // the re-plan this node runs (of now, or of the tick before
        // when it finishes late), or, once its own is done, the
        // sources' samples of the switch at the tick before that
        // come late (docs/notes.md, "Single faults")
        let at = self
            .replan
            .map(|r| r.tick)
            .or(self.reference_floor.filter(|&f| f == now.wrapping_sub(1)));
        let Some(at) = at else {
            return RxEvent::Ignored; // a re-plan this node takes no part in
        };
        let policy = RxPolicy {
            max_age: 1,
            max_lead: 0,
        };
        let of_at = self.unwrap(frame.tick) == i64::from(at);
        let stepped = self.stepped;
        let Some(rx) = self.rx_replan.get_mut(k) else {
            return RxEvent::Ignored;
        };
        if !of_at
            || stepped
            || frame.round != 0
            || !rx
                .check(frame.counter, frame.tick, now as u16, policy)
                .accepted()
        {
            return RxEvent::Stale;
        }
        let (x, u) = (widen(&frame.x, dims.nx), widen(&frame.u, dims.nu));
        if !self.sources_of(at).set(owner, &x, &u) {
            return RxEvent::Rejected(FrameError::NonFinite);
        }
        let topology = if at == now {
            self.topology
        } else {
            self.prev.topology
        };
        match self.replan {
            // the last sample of a re-plan begun: it runs now, on the
            // frame that completes it (the step's poll then only steps)
            Some(r) if r.tick == at && r.sent && !r.done && self.sources.complete() => {
                self.replan_run(at, topology);
            }
            // still waiting: it runs once complete, or at the deadline
            Some(r) if !r.done => {}
            // a late sample of a re-plan already done: what it determines
            // goes into the windows now
            _ => {
                self.ctrl.replan_run(at, topology, &self.sources);
            }
        }
        RxEvent::Used
    }

    /// Store a neighbour's (or the own plan's) sample x~, u~ for `sample`,
    /// as far as the sender's dimensions go.
    fn store_sample(
        &mut self,
        owner: usize,
        sample: u32,
        (xs, us): (&[f32; NX], &[f32; NU]),
        dims: Dims,
    ) -> RxEvent {
        let (nx, nu) = (dims.nx.min(NX), dims.nu.min(NU));
        let x: [T; NX] = widen(xs, nx);
        let u: [T; NU] = widen(us, nu);
        if self.ctrl.set_reference(owner, sample, &x[..nx], &u[..nu]) {
            RxEvent::Used
        } else {
            RxEvent::Rejected(FrameError::NonFinite)
        }
    }
}
