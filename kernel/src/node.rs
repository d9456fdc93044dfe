//! One node of the bus: the controller of one subsystem behind the frame codec.
//!
//! Sans-IO, like the controller: the transport hands every received frame to
//! [`Node::receive`] (id and payload bytes) and calls [`Node::poll`], which
//! writes the frames to send through a callback. The node owns no clock: the
//! plant's Sync frame starts each tick, and the transport says when the tick's
//! deadline has passed (`poll(true, ..)`). The same code runs in the firmware
//! and in the host simulator.
//!
//! One tick t of the loop (docs/frames.md):
//! 1. the plant sends Sync(t, topology) and Measurement_i(t) for every node;
//! 2. at the first tick t0 each node needs its start-up references
//!    x~_i(t0..t0+N-1). If the Sync carries [`SYNC_FLAG_START_PLAN`], a
//!    coordinator sends them, for every node, as Reference frames on the
//!    node's own id with plan ticks t0-N..t0-1 (a coupled plan, feasible for
//!    every node's first QP); the node stores its own and its neighbours' and
//!    continues the counter of its Reference stream from the coordinator's.
//!    Without the flag, or if its own plan is still incomplete at the
//!    deadline, the node starts alone: it publishes the local terminal-law
//!    trajectory ([`Controller::start`]) with the same plan ticks;
//! 3. a node steps as soon as it has the tick's Sync and Measurement and every
//!    reference its QP reads, or when the deadline passes (then the controller
//!    falls back on its shifted plan and says so): it sends Actuation_i(t) and
//!    Reference_i(t) with x~_i(t+N), u~_i(t+N), and a Heartbeat.

use crate::controller::{Controller, Settings, SetupError, StepOutput, StepStatus};
use crate::frames::{
    Actuation, Dims, Frame, FrameError, Heartbeat, Reference, RxPolicy, RxState, TxCounter,
    MAX_PAYLOAD, SYNC_FLAG_START_PLAN,
};
use crate::qp::QpSolver;
use crate::real::Real;
use crate::tables::{PlantTable, SubsystemTable};
use core::mem::MaybeUninit;

/// What became of a received frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RxEvent {
    /// Used: a new tick, the own measurement, or a neighbour's reference.
    Used,
    /// Valid but not for this node (another node's measurement, an actuation,
    /// a heartbeat, a reference of a subsystem that is never a neighbour).
    Ignored,
    /// Valid, but a repetition or out of date (counter or tick verdict).
    Stale,
    /// Malformed: the codec's reason.
    Rejected(FrameError),
}

/// Counters of a node's reception, for diagnostics.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct NodeStats {
    pub used: u32,
    pub ignored: u32,
    pub stale: u32,
    pub rejected: u32,
    /// Steps taken on the deadline with inputs missing.
    pub forced: u32,
    pub last_error: Option<FrameError>,
}

/// The node of subsystem `index`.
#[derive(Debug, Clone)]
pub struct Node<
    T: Real,
    const NX: usize,
    const NU: usize,
    const NB: usize,
    const NZ: usize,
    const NK: usize,
> {
    ctrl: Controller<T, NX, NU, NB, NZ, NK>,
    node: u8,
    /// The current tick (unwrapped from the 16-bit ticks of the frames) and topology.
    tick: Option<u32>,
    topology: usize,
    measured: Option<[T; NX]>,
    stepped: bool,
    started: bool,
    /// The first tick's Sync announced a coordinator's start-up plan.
    plan_announced: bool,
    rx_sync: RxState,
    rx_meas: RxState,
    /// The coordinator's start-up plan on the node's own Reference id.
    rx_own: RxState,
    rx_ref: [RxState; NB],
    tx_act: TxCounter,
    tx_ref: TxCounter,
    tx_beat: TxCounter,
    last: Option<StepOutput<T, NX, NU>>,
    stats: NodeStats,
}

/// `b - a` as a signed tick difference of 16-bit ticks.
fn diff16(b: u16, a: u16) -> i32 {
    i32::from(b.wrapping_sub(a) as i16)
}

impl<
        T: Real,
        const NX: usize,
        const NU: usize,
        const NB: usize,
        const NZ: usize,
        const NK: usize,
    > Node<T, NX, NU, NB, NZ, NK>
{
    /// The node of subsystem `index` (0-based; node id = index).
    pub fn new(
        plant: &'static PlantTable<T>,
        index: usize,
        settings: Settings,
    ) -> Result<Self, SetupError> {
        let (sub, qp) = Self::prepare(plant, index)?;
        Ok(Self::build(plant, index, sub, settings, qp))
    }

    /// [`Node::new`] into `slot`, built in place (see [`Controller::new_in`]).
    pub fn new_in<'s>(
        slot: &'s mut MaybeUninit<Self>,
        plant: &'static PlantTable<T>,
        index: usize,
        settings: Settings,
    ) -> Result<&'s mut Self, SetupError> {
        let (sub, qp) = Self::prepare(plant, index)?;
        Ok(slot.write(Self::build(plant, index, sub, settings, qp)))
    }

    #[allow(clippy::type_complexity)]
    fn prepare(
        plant: &'static PlantTable<T>,
        index: usize,
    ) -> Result<(&'static SubsystemTable<T>, QpSolver<T, NZ>), SetupError> {
        if index > usize::from(crate::frames::MAX_NODE) {
            return Err(SetupError::Capacity);
        }
        Controller::<T, NX, NU, NB, NZ, NK>::prepare(plant, index)
    }

    /// The construction proper, without early exits (see `Controller::build`).
    #[inline(never)]
    fn build(
        plant: &'static PlantTable<T>,
        index: usize,
        sub: &'static SubsystemTable<T>,
        settings: Settings,
        qp: QpSolver<T, NZ>,
    ) -> Self {
        Node {
            ctrl: Controller::build(plant, sub, settings, qp),
            node: index as u8,
            tick: None,
            topology: 0,
            measured: None,
            stepped: false,
            started: false,
            plan_announced: false,
            rx_sync: RxState::new(),
            rx_meas: RxState::new(),
            rx_own: RxState::new(),
            rx_ref: [RxState::new(); NB],
            tx_act: TxCounter::default(),
            tx_ref: TxCounter::default(),
            tx_beat: TxCounter::default(),
            last: None,
            stats: NodeStats::default(),
        }
    }

    pub fn index(&self) -> u8 {
        self.node
    }

    pub fn controller(&self) -> &Controller<T, NX, NU, NB, NZ, NK> {
        &self.ctrl
    }

    /// The output of the last step.
    pub fn last_output(&self) -> Option<&StepOutput<T, NX, NU>> {
        self.last.as_ref()
    }

    pub fn stats(&self) -> NodeStats {
        self.stats
    }

    /// The current tick (from the last accepted Sync), if any.
    pub fn tick(&self) -> Option<u32> {
        self.tick
    }

    /// True once this tick's step has run.
    pub fn stepped(&self) -> bool {
        self.stepped
    }

    /// The subsystem's dimensions (the layout of its frames).
    fn dims(&self) -> Dims {
        let sub = self.ctrl.subsystem();
        Dims {
            nx: sub.nx,
            nu: sub.nu,
        }
    }

    /// The 32-bit tick of a 16-bit frame tick, nearest to the current tick.
    fn unwrap(&self, t16: u16) -> i64 {
        match self.tick {
            Some(now) => i64::from(now) + i64::from(diff16(t16, now as u16)),
            None => i64::from(t16),
        }
    }

    fn count(&mut self, e: RxEvent) -> RxEvent {
        match e {
            RxEvent::Used => self.stats.used = self.stats.used.saturating_add(1),
            RxEvent::Ignored => self.stats.ignored = self.stats.ignored.saturating_add(1),
            RxEvent::Stale => self.stats.stale = self.stats.stale.saturating_add(1),
            RxEvent::Rejected(err) => {
                self.stats.rejected = self.stats.rejected.saturating_add(1);
                self.stats.last_error = Some(err);
            }
        }
        e
    }

    /// The acceptance filter of the node, as a CAN controller's hardware
    /// filters would hold it: true for the ids whose frames the node uses
    /// (Sync, its own Measurement, the Reference of every potential neighbour,
    /// and its own Reference id, which carries a coordinator's start-up plan).
    /// A transport may drop every other frame before [`Node::receive`]; the
    /// node would ignore them anyway.
    pub fn accepts(&self, id: u32) -> bool {
        use crate::frames::{MEASUREMENT_BASE, REFERENCE_BASE, SYNC_ID};
        let node = u32::from(self.node);
        id == u32::from(SYNC_ID)
            || id == u32::from(MEASUREMENT_BASE) + node
            || id == u32::from(REFERENCE_BASE) + node
            || self
                .ctrl
                .subsystem()
                .potential_neighbors
                .iter()
                .any(|&j| id == u32::from(REFERENCE_BASE) + u32::from(j))
    }

    /// Hand a received frame to the node. Never panics.
    pub fn receive(&mut self, id: u32, data: &[u8]) -> RxEvent {
        let e = self.receive_inner(id, data);
        self.count(e)
    }

    fn receive_inner(&mut self, id: u32, data: &[u8]) -> RxEvent {
        let plant = self.ctrl.plant();
        let frame = match Frame::<NX, NU>::decode(id, data, plant) {
            Ok(f) => f,
            Err(e) => return RxEvent::Rejected(e),
        };
        match frame {
            Frame::Sync(s) => {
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
                    return RxEvent::Stale;
                }
                let next = self.unwrap(s.tick);
                let fresh = match self.tick {
                    None => true,
                    Some(now) => next > i64::from(now),
                };
                if !fresh || next < 0 || next > i64::from(u32::MAX) {
                    return RxEvent::Stale;
                }
                self.tick = Some(next as u32);
                self.topology = usize::from(s.topology);
                if !self.started {
                    self.plan_announced = s.flags & SYNC_FLAG_START_PLAN != 0;
                }
                self.measured = None;
                self.stepped = false;
                RxEvent::Used
            }
            Frame::Measurement { frame, dims } => {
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
                let mut x = [T::ZERO; NX];
                for (d, v) in x.iter_mut().zip(frame.x.iter()).take(dims.nx) {
                    *d = T::from_f64(f64::from(*v));
                }
                self.measured = Some(x);
                RxEvent::Used
            }
            Frame::Reference { frame, dims } => {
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
                    self.ctrl
                        .subsystem()
                        .potential_neighbors
                        .iter()
                        .position(|&j| usize::from(j) == owner)
                        .and_then(|k| self.rx_ref.get_mut(k))
                };
                let Some(rx) = rx else {
                    return RxEvent::Ignored;
                };
                // a sample's tick is relative to the tick in force: none before the first Sync
                let Some(now) = self.tick else {
                    return RxEvent::Stale;
                };
                let n = plant.horizon as i64;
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
                if own {
                    // the node's own Reference stream goes on from the coordinator's counter
                    self.tx_ref = TxCounter(frame.counter.wrapping_add(1));
                }
                let sample = self.unwrap(frame.tick) + n;
                if sample < 0 || sample > i64::from(u32::MAX) {
                    return RxEvent::Stale;
                }
                let mut x = [T::ZERO; NX];
                let mut u = [T::ZERO; NU];
                for (d, v) in x.iter_mut().zip(frame.x_ref.iter()).take(dims.nx) {
                    *d = T::from_f64(f64::from(*v));
                }
                for (d, v) in u.iter_mut().zip(frame.u_ref.iter()).take(dims.nu) {
                    *d = T::from_f64(f64::from(*v));
                }
                let (nx, nu) = (dims.nx.min(NX), dims.nu.min(NU));
                if self
                    .ctrl
                    .set_reference(owner, sample as u32, &x[..nx], &u[..nu])
                {
                    RxEvent::Used
                } else {
                    RxEvent::Rejected(FrameError::NonFinite)
                }
            }
            Frame::Actuation { .. } | Frame::Heartbeat(_) => RxEvent::Ignored,
        }
    }

    /// Run what is due: the start-up references on the first tick, and the
    /// step once its inputs are in (or, with `deadline`, with whatever is in).
    /// Frames to send go to `tx(id, payload)`. Returns the step's output if a
    /// step ran. Never panics.
    pub fn poll(
        &mut self,
        deadline: bool,
        tx: &mut impl FnMut(u16, &[u8]),
    ) -> Option<StepOutput<T, NX, NU>> {
        let tick = self.tick?;
        if self.stepped {
            return None;
        }
        let x = self.measured?;
        let nx = self.ctrl.subsystem().nx.min(NX);
        let n = self.ctrl.plant().horizon as u32;
        if !self.started && self.plan_announced {
            if !deadline && !self.ctrl.references_ready(tick, self.topology) {
                return None; // the coordinator's plan is still arriving
            }
            // with the own plan in, the node starts on it; without, alone (below)
            self.started = self.ctrl.own_ready(tick);
        }
        if !self.started {
            self.started = true;
            let (node, dims) = (self.node, self.dims());
            let mut buf = [0u8; MAX_PAYLOAD];
            let counter = &mut self.tx_ref;
            self.ctrl.start(tick, &x[..nx], &mut |t, xr, ur| {
                let plan = t.wrapping_sub(n) as u16;
                send_reference(node, dims, plan, counter, xr, ur, &mut buf, tx);
            });
        }
        let ready = self.ctrl.references_ready(tick, self.topology);
        if !ready && !deadline {
            return None;
        }
        if !ready {
            self.stats.forced = self.stats.forced.saturating_add(1);
        }
        let out = self.ctrl.step(tick, self.topology, &x[..nx]);
        self.stepped = true;
        self.last = Some(out);
        let mut buf = [0u8; MAX_PAYLOAD];
        let mut u = [0f32; NU];
        for (d, v) in u.iter_mut().zip(out.u.iter()) {
            *d = v.to_f64() as f32;
        }
        let act = Actuation::<NU> {
            node: self.node,
            tick: tick as u16,
            status: out.status as u8,
            iterations: out.qp.iterations.min(255) as u8,
            counter: self.tx_act.next_value(),
            u,
        };
        let dims = self.dims();
        let act = Frame::<NX, NU>::Actuation { frame: act, dims };
        if let (Ok(id), Ok(len)) = (act.can_id(), act.encode(&mut buf)) {
            tx(id, buf.get(..len).unwrap_or(&[]));
        }
        if !matches!(out.status, StepStatus::NoPlan | StepStatus::BadInput) {
            send_reference(
                self.node,
                dims,
                tick as u16,
                &mut self.tx_ref,
                &out.x_ref,
                &out.u_ref,
                &mut buf,
                tx,
            );
        }
        let beat = Heartbeat {
            node: self.node,
            tick: tick as u16,
            state: out.status as u8,
            counter: self.tx_beat.next_value(),
        };
        if let (Ok(id), Ok(len)) = (beat.can_id(), beat.encode(&mut buf)) {
            tx(id, buf.get(..len).unwrap_or(&[]));
        }
        Some(out)
    }
}

/// Encode and send one Reference frame (plan tick `plan`: the samples are for plan + N).
#[allow(clippy::too_many_arguments)]
fn send_reference<T: Real, const NX: usize, const NU: usize>(
    node: u8,
    dims: Dims,
    plan: u16,
    counter: &mut TxCounter,
    x: &[T; NX],
    u: &[T; NU],
    buf: &mut [u8; MAX_PAYLOAD],
    tx: &mut impl FnMut(u16, &[u8]),
) {
    let mut xr = [0f32; NX];
    let mut ur = [0f32; NU];
    for (d, v) in xr.iter_mut().zip(x) {
        *d = v.to_f64() as f32;
    }
    for (d, v) in ur.iter_mut().zip(u) {
        *d = v.to_f64() as f32;
    }
    let frame = Reference::<NX, NU> {
        node,
        tick: plan,
        counter: counter.next_value(),
        x_ref: xr,
        u_ref: ur,
    };
    let frame = Frame::<NX, NU>::Reference { frame, dims };
    if let (Ok(id), Ok(len)) = (frame.can_id(), frame.encode(buf)) {
        tx(id, buf.get(..len).unwrap_or(&[]));
    }
}
