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
//!
//! At the first tick tau of a new topology (a Sync whose topology differs
//! from the one of the node's last step) the node re-plans before it steps
//! (docs/notes.md, "The re-plan lemma"; docs/frames.md, "Re-plan at a
//! switch"): it forgets the references for tau and later, sends
//! Replan_i(tau) with y_i(0) = x^_i(1|tau-1), and once the Replan frames of
//! its sources are in ([`crate::replan`]), runs the coupled terminal-law
//! system of the new topology for y(0..N-1) of itself and its neighbours.
//! The samples become the windows x~(tau..tau+N-1); the step then runs as
//! usual, and the re-plan is its fallback plan. A re-plan still
//! incomplete at the deadline, a switch inside the dwell time, and a re-plan
//! without a plan to start from are alarms ([`ALARM_REPLAN_LATE`],
//! [`ALARM_INADMISSIBLE`], [`ALARM_NO_PLAN`]), sent in the Heartbeat's state.

use crate::controller::{Controller, Settings, SetupError, StepOutput, StepStatus};
use crate::frames::{
    Actuation, Dims, Frame, FrameError, Heartbeat, RejoinGrant, Replan, RxPolicy, RxState,
    TxCounter, MAX_PAYLOAD, SYNC_FLAG_END, SYNC_FLAG_RECOVERY, SYNC_FLAG_RUNNING,
    SYNC_FLAG_START_PLAN, SYNC_FLAG_WINDOW_AGAIN,
};
use crate::qp::QpSolver;
use crate::real::Real;
use crate::replan::Sources;
use crate::tables::{PlantTable, SubsystemTable};
use core::mem::MaybeUninit;

mod early;
mod recovery;
mod replan;
mod rx;
mod stats;
mod tx;

use crate::linalg::to_f32;
use replan::ReplanProgress;
pub use stats::{NodeStats, RxEvent};
use tx::{emit, ReferenceStream};

/// Heartbeat state bit: the re-plan at this tick's switch was incomplete at
/// the deadline; the step ran on what had arrived (a fallback, not covered
/// by the re-plan lemma).
pub const ALARM_REPLAN_LATE: u8 = 0x10;
/// Heartbeat state bit: the topology switched while the remaining dwell time
/// was above 1 (Eq. 24), a switch the guarantees do not cover.
pub const ALARM_INADMISSIBLE: u8 = 0x20;
/// Heartbeat state bit: the re-plan started from the measured state, as the
/// node had no plan of the previous tick.
pub const ALARM_NO_PLAN: u8 = 0x40;
/// Heartbeat state bit: a fault the single-fault rules do not cover (docs/notes.md,
/// "Single faults"): the Recovery frame a Sync announced did not come by the
/// deadline, the node could not take the shifted plan the plant applied, or
/// it missed the Sync of a switch tick.
pub const ALARM_UNRECOVERED: u8 = 0x80;
/// The low bits of the Heartbeat state: the step's [`StepStatus`].
pub const STATE_STATUS_MASK: u8 = 0x0F;
/// Heartbeat state, in the low bits in place of a step's status: the node
/// restarted without a plan while the others run on one
/// ([`SYNC_FLAG_RUNNING`]); it did not step and asks to rejoin
/// (docs/notes.md, "A restarted node").
pub const STATE_REJOIN: u8 = 0x0F;

/// Where a restarted node stands in rejoining the others' plans.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Rejoin {
    /// Not rejoining: started, or starting on a start plan or alone.
    No,
    /// A Sync with [`SYNC_FLAG_RUNNING`] came before any plan: no step this
    /// tick; the Heartbeat asks (`asked` once sent).
    Asking { asked: bool },
    /// The tick after: the Recovery that grants it is awaited (without a
    /// grant the node starts alone, as before a coordinated plan).
    Awaiting,
    /// Granted: the plan the plant followed at `before` (in `topology`) is
    /// rebuilt from the windows that follow the Recovery.
    Granted {
        before: u32,
        topology: usize,
        grant: RejoinGrant,
    },
}

/// Where a node stands in the re-plan of a switch tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct ReplanState {
    tick: u32,
    /// The own y(0) is sent.
    sent: bool,
    done: bool,
}

/// What a node knew of the tick before the current one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
struct PrevTick {
    /// That tick's Sync came (its tick and topology below).
    seen: bool,
    tick: u32,
    topology: usize,
    /// The node re-planned a switch at that tick (all rounds in).
    replanned: bool,
    /// Where its re-plan of that tick stood.
    replan: Option<ReplanState>,
}

/// The node of subsystem `index`.
#[derive(Debug, Clone)]
pub struct Node<
    't,
    T: Real,
    const NX: usize,
    const NU: usize,
    const NB: usize,
    const NZ: usize,
    const NK: usize,
    const NH: usize,
> {
    ctrl: Controller<'t, T, NX, NU, NB, NZ, NK>,
    node: u8,
    /// The current tick (unwrapped from the 16-bit ticks of the frames) and topology.
    tick: Option<u32>,
    topology: usize,
    measured: Option<[T; NX]>,
    /// The measurement of the tick before, and that tick (a re-plan of it
    /// finished late starts from it when there is no plan).
    measured_before: Option<(u32, [T; NX])>,
    stepped: bool,
    started: bool,
    /// The first tick's Sync announced a coordinator's start-up plan.
    plan_announced: bool,
    /// The tick at whose deadline the announced plan was incomplete: the
    /// node did not step and waits for the window to be sent again.
    plan_wait: Option<u32>,
    /// This tick's Sync said the coordinator sends start windows again
    /// ([`SYNC_FLAG_WINDOW_AGAIN`]).
    window_again: bool,
    rx_sync: RxState,
    rx_recovery: RxState,
    rx_meas: RxState,
    /// The coordinator's start-up plan on the node's own Reference id.
    rx_own: RxState,
    rx_ref: [RxState; NB],
    /// The Replan streams of the re-plan's sources, by source.
    rx_replan: [RxState; NH],
    /// The re-plan's sources and their samples y(0) (`crate::replan`).
    sources: Sources<T, NX, NU, NH>,
    tx_act: TxCounter,
    tx_ref: TxCounter,
    tx_replan: TxCounter,
    tx_beat: TxCounter,
    /// The tables' identity, announced in every Heartbeat.
    digest: crate::tables::TablesDigest,
    /// The topology of the last step, and the re-plan of the current tick.
    last_topology: Option<usize>,
    replan: Option<ReplanState>,
    /// References of plan ticks before this one belong to an old topology.
    reference_floor: Option<u32>,
    /// Frames of the next tick that came before its Sync.
    early: early::Early<NX, NU, NH>,
    /// Alarm bits of the current tick (ALARM_*).
    alarm: u8,
    /// The Sync of this tick announced a Recovery frame, not yet read: the
    /// node does not step before it (or the deadline).
    recovery_pending: bool,
    /// Where a restarted node stands in rejoining.
    rejoin: Rejoin,
    /// The tick and topology of the last Sync before the current one, and
    /// whether the node stepped or re-planned at it (what a Recovery about
    /// that tick needs to know).
    prev: PrevTick,
    /// The plan tick of an own Reference to send again (a Recovery asked).
    resend: Option<u32>,
    /// The tick whose own re-plan samples to send again (a Recovery asked).
    replan_again: Option<u32>,
    /// The tick (and its topology) whose plan the plant replaced: the node
    /// takes the shifted plan once it can (after a re-plan of that tick
    /// finished late, and with the neighbours' samples its last step needs).
    adopt: Option<(u32, usize)>,
    last: Option<StepOutput<T, NX, NU>>,
    stats: NodeStats,
    /// A Sync with [`SYNC_FLAG_END`] came after the last tick.
    ended: bool,
}

/// `b - a` as a signed tick difference of 16-bit ticks.
fn diff16(b: u16, a: u16) -> i32 {
    i32::from(b.wrapping_sub(a) as i16)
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
    /// The node of subsystem `index` (0-based; node id = index).
    pub fn new(
        plant: &'t PlantTable<'t, T>,
        index: usize,
        settings: Settings,
    ) -> Result<Self, SetupError> {
        let (sub, qp) = Self::prepare(plant, index)?;
        Ok(Self::build(plant, index, sub, settings, qp))
    }

    /// [`Node::new`] into `slot`, built in place (see [`Controller::new_in`]).
    pub fn new_in<'s>(
        slot: &'s mut MaybeUninit<Self>,
        plant: &'t PlantTable<'t, T>,
        index: usize,
        settings: Settings,
    ) -> Result<&'s mut Self, SetupError> {
        let (sub, qp) = Self::prepare(plant, index)?;
        Ok(slot.write(Self::build(plant, index, sub, settings, qp)))
    }

    /// The checks of [`Node::new`]: the controller's, and the re-plan's
    /// sources, which hold the node and every potential neighbour and fit NH.
    #[allow(clippy::type_complexity)]
    fn prepare(
        plant: &'t PlantTable<'t, T>,
        index: usize,
    ) -> Result<(&'t SubsystemTable<'t, T>, QpSolver<T, NZ>), SetupError> {
        if index > usize::from(crate::frames::MAX_NODE) {
            return Err(SetupError::Capacity);
        }
        // the sources first, so that the controller's QP set-up is returned
        // as it is made (a QP solver moved once more is a KiB of stack)
        let sub = plant
            .subsystems
            .get(index)
            .ok_or(SetupError::NoSuchSubsystem)?;
        let sources =
            Sources::<T, NX, NU, NH>::new(sub.replan_hood).map_err(|_| SetupError::Capacity)?;
        let covered = core::iter::once(index)
            .chain(sub.potential_neighbors.iter().map(|&j| usize::from(j)))
            .all(|j| sources.contains(j));
        if !covered {
            return Err(SetupError::Tables);
        }
        Controller::<T, NX, NU, NB, NZ, NK>::prepare(plant, index)
    }

    /// The construction proper, without early exits (see `Controller::build`).
    #[inline(never)]
    fn build(
        plant: &'t PlantTable<'t, T>,
        index: usize,
        sub: &'t SubsystemTable<'t, T>,
        settings: Settings,
        qp: QpSolver<T, NZ>,
    ) -> Self {
        // `prepare` checked the sources (built again here, not moved: a
        // node is built in place, and its parts are best not copied)
        let sources = Sources::new(sub.replan_hood).unwrap_or_else(|_| Sources::none());
        Node {
            ctrl: Controller::build(plant, sub, settings, qp),
            node: index as u8,
            tick: None,
            topology: 0,
            measured: None,
            measured_before: None,
            stepped: false,
            started: false,
            plan_announced: false,
            plan_wait: None,
            window_again: false,
            rx_sync: RxState::new(),
            rx_recovery: RxState::new(),
            rx_meas: RxState::new(),
            rx_own: RxState::new(),
            rx_ref: [RxState::new(); NB],
            rx_replan: [RxState::new(); NH],
            sources,
            tx_act: TxCounter::default(),
            tx_ref: TxCounter::default(),
            tx_replan: TxCounter::default(),
            tx_beat: TxCounter::default(),
            digest: plant.digest,
            last_topology: None,
            replan: None,
            reference_floor: None,
            early: early::Early::new(),
            alarm: 0,
            recovery_pending: false,
            rejoin: Rejoin::No,
            prev: PrevTick::default(),
            resend: None,
            replan_again: None,
            adopt: None,
            last: None,
            stats: NodeStats::default(),
            ended: false,
        }
    }

    pub fn index(&self) -> u8 {
        self.node
    }

    pub fn controller(&self) -> &Controller<'t, T, NX, NU, NB, NZ, NK> {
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

    /// The alarm bits of the current tick (ALARM_*).
    pub fn alarm(&self) -> u8 {
        self.alarm
    }

    /// True once the plant announced the end of the run ([`SYNC_FLAG_END`]);
    /// a later Sync without the flag starts a tick again.
    pub fn ended(&self) -> bool {
        self.ended
    }

    /// True once this tick's step has run.
    pub fn stepped(&self) -> bool {
        self.stepped
    }

    /// The slot of node `owner` among the subsystem's potential neighbours
    /// (the index of its reference stream, `rx_ref`, and of its held early
    /// frame); `None` if it is not one.
    fn neighbour_slot(&self, owner: usize) -> Option<usize> {
        self.ctrl
            .subsystem()
            .potential_neighbors
            .iter()
            .position(|&j| usize::from(j) == owner)
    }

    /// Where the Replan stream of source `owner` is kept (not the own).
    fn source_slot(&self, owner: usize) -> Option<usize> {
        if owner == usize::from(self.node) {
            return None;
        }
        let hood = self.ctrl.subsystem().replan_hood;
        hood.iter()
            .position(|&j| usize::from(j) == owner)
            .filter(|&k| k < NH)
    }

    /// The subsystem's dimensions (the layout of its frames).
    fn dims(&self) -> Dims {
        let sub = self.ctrl.subsystem();
        Dims {
            nx: sub.nx,
            nu: sub.nu,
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
        if !self.faults_settled(tick, deadline, tx) || !self.replan_settled(tick, deadline, tx) {
            return None;
        }
        if !self.start_settled(tick, deadline) {
            return None;
        }
        let x = self.measured?;
        let nx = self.ctrl.subsystem().nx.min(NX);
        if !self.started {
            self.start_alone(tick, &x[..nx], tx);
        }
        if !self.references_settled(tick, deadline) {
            return None;
        }
        let out = self.ctrl.step(tick, self.topology, &x[..nx]);
        self.stepped = true;
        self.last_topology = Some(self.topology);
        self.last = Some(out);
        self.publish(tick, &out, tx);
        Some(out)
    }

    /// The single-fault rules before a step: the Recovery a Sync announced,
    /// a rejoin, what a Recovery asked. False while the node waits (or does
    /// not step this tick).
    fn faults_settled(
        &mut self,
        tick: u32,
        deadline: bool,
        tx: &mut impl FnMut(u16, &[u8]),
    ) -> bool {
        if self.recovery_pending {
            if !deadline {
                return false; // the Recovery frame the Sync announced is still to come
            }
            self.recovery_pending = false;
            self.alarm |= ALARM_UNRECOVERED;
        }
        match self.rejoin {
            Rejoin::No => {}
            Rejoin::Asking { .. } => {
                self.ask_rejoin(tick, tx);
                return false; // no plan: the plant applies the lost plan's packet
            }
            // no grant came: the node starts alone
            Rejoin::Awaiting => self.rejoin = Rejoin::No,
            Rejoin::Granted { .. } => {
                if !self.rejoin_now(tick, deadline) {
                    return false; // the windows are still arriving
                }
            }
        }
        if !self.recover(tick, deadline, tx) {
            return false; // the plan of the tick before is still to be taken
        }
        self.send_again(tx);
        !self.stepped
    }

    /// The re-plan at a switch (Section 4 of docs/notes.md): false while its
    /// rounds are still running, or when it was late.
    fn replan_settled(
        &mut self,
        tick: u32,
        deadline: bool,
        tx: &mut impl FnMut(u16, &[u8]),
    ) -> bool {
        match self.replan_rounds(tick, self.topology, deadline, tx) {
            ReplanProgress::Waiting => false, // the neighbours' samples are still arriving
            ReplanProgress::Late => {
                // no step on an incomplete re-plan: the plant applies the
                // re-plan's candidate input, and the re-plan finishes at the
                // next tick (docs/notes.md, "Single faults")
                if self.alarm & ALARM_REPLAN_LATE == 0 {
                    self.stats.replans_late = self.stats.replans_late.saturating_add(1);
                }
                self.alarm |= ALARM_REPLAN_LATE;
                false
            }
            ReplanProgress::NotDue | ReplanProgress::Done => true,
        }
    }

    /// The first step on a coordinator's start-up plan: false while the plan
    /// is still arriving, or when a frame of it was lost (once).
    fn start_settled(&mut self, tick: u32, deadline: bool) -> bool {
        if self.started || !self.plan_announced {
            return true;
        }
        if !deadline && !self.ctrl.references_ready(tick, self.topology) {
            return false; // the coordinator's plan is still arriving
        }
        // with the own plan in, the node starts on it (the plan is also
        // the one to fall back on, and the one the plant applies if this
        // first Actuation is lost); without, alone (below)
        self.started = self.ctrl.own_ready(tick) && self.ctrl.replan_finish(tick);
        if self.started {
            self.last_topology = Some(self.topology);
        } else if self.plan_wait.is_none_or(|w| w == tick) {
            // a frame of the own plan was lost: no step this tick (the
            // plant applies the plan's input) and the coordinator sends
            // the window again at the next; a second miss starts alone
            self.plan_wait = Some(tick);
            return false;
        }
        true
    }

    /// Start alone: publish the local terminal-law trajectory as the plan
    /// (plan ticks t-N..t-1).
    fn start_alone(&mut self, tick: u32, x: &[T], tx: &mut impl FnMut(u16, &[u8])) {
        self.started = true;
        let n = self.ctrl.plant().horizon as u32;
        let mut stream = ReferenceStream {
            node: self.node,
            dims: self.dims(),
            counter: &mut self.tx_ref,
            unencodable: &mut self.stats.unencodable,
        };
        let mut buf = [0u8; MAX_PAYLOAD];
        self.ctrl.start(tick, x, &mut |t, xr, ur| {
            stream.send(t.wrapping_sub(n) as u16, xr, ur, &mut buf, tx);
        });
    }

    /// The neighbours' references the step reads: true when they are in, or
    /// at the deadline (a forced step), except at a switch tick with a
    /// re-plan sample missing (no step; the samples come at the next tick).
    fn references_settled(&mut self, tick: u32, deadline: bool) -> bool {
        let ready = self.ctrl.references_ready(tick, self.topology);
        if ready {
            return true;
        }
        if !deadline || self.replan.is_some_and(|r| r.tick == tick) {
            return false;
        }
        self.stats.forced = self.stats.forced.saturating_add(1);
        true
    }

    /// The step's frames: Actuation, the Reference of plan + N (unless the
    /// step had no plan or no valid input), and the Heartbeat.
    fn publish(&mut self, tick: u32, out: &StepOutput<T, NX, NU>, tx: &mut impl FnMut(u16, &[u8])) {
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
            offset: to_f32(&out.offset),
        };
        let dims = self.dims();
        let act = Frame::<NX, NU>::Actuation { frame: act, dims };
        emit(&act, &mut buf, tx, &mut self.stats.unencodable);
        if !matches!(out.status, StepStatus::NoPlan | StepStatus::BadInput) {
            let mut stream = ReferenceStream {
                node: self.node,
                dims,
                counter: &mut self.tx_ref,
                unencodable: &mut self.stats.unencodable,
            };
            stream.send(tick as u16, &out.x_ref, &out.u_ref, &mut buf, tx);
        }
        let beat = Heartbeat {
            node: self.node,
            tick: tick as u16,
            state: (out.status as u8 & STATE_STATUS_MASK) | self.alarm,
            counter: self.tx_beat.next_value(),
            digest: self.digest,
        };
        emit(
            &Frame::<NX, NU>::Heartbeat(beat),
            &mut buf,
            tx,
            &mut self.stats.unencodable,
        );
    }
}
