//! The plant side of the bus protocol (docs/frames.md), sans-IO: what the
//! time master sends each tick and what it reads back. One coordinator serves
//! the firmware self-test, the host simulator and a plant process on a real
//! bus; the caller owns the clock, the transport and the plant itself.
//!
//! One tick:
//! 1. [`Coordinator::begin`]: Sync (with [`SYNC_FLAG_START_PLAN`] when a start
//!    plan follows) and one Measurement per subsystem;
//! 2. at t0, [`Coordinator::send_start_table`] or [`Coordinator::send_plan_entry`]:
//!    every node's start-up window as Reference frames on the node's own id
//!    (plan tick t + k - N, counter k; docs/frames.md, "Start-up");
//! 3. [`Coordinator::receive`] for every frame on the bus: the Actuations of
//!    this tick, the nodes' Heartbeat alarm bits, their Replan frames;
//! 4. [`Coordinator::deadline`], then [`Coordinator::input`] for each node:
//!    its Actuation's input, or, when that did not come, the input of the
//!    node's shifted plan from the packet of its Actuation before (packetized
//!    actuation, docs/notes.md, "Single faults"). What the deadline found
//!    missing is announced at the next tick: a Sync with
//!    [`SYNC_FLAG_RECOVERY`] and a [`RecoveryFrame`].
//!
//! The coordinator also keeps what every station holds of each node's
//! reference window (every Reference and Replan sample it sees, and the plans
//! it sends), and the remaining dwell time each node counts: a node that
//! restarted and asks to rejoin gets both back at the next tick (docs/notes.md,
//! "A restarted node"). Hence the capacity `NK` of window entries per node.
//!
//! The files: this one has the tick (begin, deadline, input); `plan.rs` the
//! start-up plans, `rx.rs` what is read from the bus, `held.rs` what a rejoin
//! needs, `plant.rs` the plant step of a coordinator that simulates it.
//!
//! Nothing here panics on any frame (the lints of [`crate::frames`] apply to
//! the codec; here indexing goes through `get`).

use crate::frames::{
    Dims, Frame, Measurement, NodeMask, RecoveryFrame, RejectCounts, RejoinGrant, SyncFrame,
    TxCounter, MAX_PAYLOAD, SYNC_FLAG_END, SYNC_FLAG_RECOVERY, SYNC_FLAG_RUNNING,
    SYNC_FLAG_START_PLAN, SYNC_FLAG_WINDOW_AGAIN,
};
use crate::real::Real;
use crate::tables::PlantTable;

mod held;
mod plan;
mod plant;
mod rx;
use held::{HeldEntry, StreamCounters};
pub use plant::plant_step;

/// What the coordinator counted since it was built.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CoordinatorStats {
    /// Ticks begun.
    pub ticks: u32,
    /// Actuations that had not arrived at a deadline.
    pub missing: u32,
    /// Actuations that arrived for an earlier tick (too late to apply).
    pub late: u32,
    /// A second Actuation of the same node and tick (the first is kept).
    pub duplicates: u32,
    /// Frames that did not decode (bad CRC, length, id, non-finite value).
    pub rejected: u32,
    /// The same, by reason.
    pub rejects: RejectCounts,
    /// Frames of ids that are none of the protocol's (another system's
    /// traffic, a flood): ignored, counted.
    pub unknown_ids: u32,
    /// Frames the coordinator could not encode (a dimension beyond the
    /// capacity or the frame format): never sent, counted here.
    pub encode_errors: u32,
    /// Heartbeats that announced tables other than the coordinator's (a
    /// node of another design): the plant side refuses such a node.
    pub foreign_tables: u32,
    /// Inputs taken from a packet (the shifted plan's) in place of a
    /// missing Actuation, and inputs with no packet to take (the terminal
    /// law scaled into U: a second fault in a row, not covered).
    pub replaced: u32,
    pub unrecovered: u32,
    /// References of the tick's plan that the plant did not see (their
    /// senders were asked to send them again).
    pub references_missing: u32,
    /// Recovery frames sent.
    pub recoveries: u32,
    /// Restarted nodes let back in with their windows, and those that asked
    /// but could not be (their windows or packet were not complete: a
    /// longer outage; they start alone and the plant restarts every node).
    pub rejoins: u32,
    pub rejoins_refused: u32,
}

/// Where the input the plant applies comes from ([`Coordinator::input`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputSource {
    /// The node's Actuation of this tick.
    Actuation,
    /// The packet of the node's Actuation before: the shifted plan's tube
    /// input v + K x (at a switch of the topology, the re-plan's candidate
    /// input K x).
    Packet,
    /// No packet (no plan known, or the Actuation before was missing too):
    /// the terminal law scaled into U.
    TerminalLaw,
}

/// The input the plant applies to one subsystem at the deadline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantInput<const NU: usize> {
    pub u: [f32; NU],
    pub source: InputSource,
}

/// What the coordinator read of node i during the current tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeReport<const NU: usize> {
    /// The input of this tick's Actuation, if it arrived.
    pub u: Option<[f32; NU]>,
    /// The node's step status (the Actuation's status byte).
    pub status: u8,
    /// The QP iterations the node reported.
    pub iterations: u8,
    /// The alarm bits of the node's Heartbeat of this tick (0 if none came).
    pub alarm: u8,
    /// True if the node sent its Replan frame (its y(0)) during this tick.
    pub replanned: bool,
    /// True once the node's Heartbeat of this tick arrived (its last frame
    /// of the tick: its Actuation and Reference were sent before it).
    pub heartbeat: bool,
    /// The digest of the tables the node announced in that Heartbeat, if it
    /// is not the coordinator's own: the node runs another design.
    pub foreign: Option<crate::tables::TablesDigest>,
    /// The packet of this tick's Actuation (for the next tick's input if the
    /// next Actuation does not come).
    pub offset: [f32; NU],
    /// True once the node's Reference of this tick's plan was seen.
    pub reference: bool,
    /// The node's Heartbeat of this tick asked to rejoin ([`STATE_REJOIN`]:
    /// it restarted and has no plan).
    pub rejoin: bool,
}

impl<const NU: usize> NodeReport<NU> {
    const EMPTY: Self = NodeReport {
        u: None,
        status: 0,
        iterations: 0,
        alarm: 0,
        replanned: false,
        heartbeat: false,
        foreign: None,
        offset: [0.0; NU],
        reference: false,
        rejoin: false,
    };
}

/// The plant side of the bus for at most M subsystems of at most NX states
/// and NU inputs, keeping NK window entries per node (at least the horizon
/// N + 1).
#[derive(Debug, Clone)]
pub struct Coordinator<
    't,
    T: Real,
    const NX: usize,
    const NU: usize,
    const M: usize,
    const NK: usize,
> {
    plant: &'t PlantTable<'t, T>,
    tick: u16,
    tx_sync: TxCounter,
    tx_meas: [TxCounter; M],
    reports: [NodeReport<NU>; M],
    stats: CoordinatorStats,
    /// A node stepped without a plan at the last deadline.
    restart: bool,
    /// The topology of this tick and of the tick before.
    topology: usize,
    topology_before: Option<usize>,
    /// Each node's packet for this tick's input (from its Actuation before,
    /// or from the start plan), and for the next tick's.
    packets: [Option<[f32; NU]>; M],
    next_packets: [Option<[f32; NU]>; M],
    /// What the last deadline found missing, to announce at the next tick.
    pending: Option<RecoveryFrame>,
    tx_recovery: TxCounter,
    /// Subsystems whose inputs the caller makes without the bus (the
    /// simulated neighbours of a one-node self-test): nothing is expected
    /// from them, nothing announced about them.
    simulated: NodeMask,
    /// A plan was sent at this tick, at the tick before; the nodes replaced
    /// at the tick before.
    plan_sent: bool,
    plan_sent_before: bool,
    replaced_before: NodeMask,
    /// A plan was sent at some tick before this one: the nodes run on
    /// coordinated plans ([`SYNC_FLAG_RUNNING`]).
    running: bool,
    /// What every station holds of each node's window, ring by sample tick.
    held: [[Option<HeldEntry<NX, NU>>; NK]; M],
    /// Each node's remaining dwell time after its step of the tick begun
    /// (Eq. 24, counted as the node counts it) and its local mode then.
    dwell: [u8; M],
    mode: [u8; M],
    /// The same after the tick before.
    dwell_before: [u8; M],
    counters: [StreamCounters; M],
}

/// Why a coordinator cannot be built for some tables.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CoordinatorError {
    /// More subsystems than M, a subsystem larger than NX or NU, or a
    /// horizon of NK or more.
    Capacity,
    /// A node's tables (another subsystem by its dimensions only): the plant
    /// side simulates every subsystem and needs the whole plant's tables.
    NotWhole,
}

impl core::fmt::Display for CoordinatorError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            CoordinatorError::Capacity => {
                f.write_str("the plant exceeds the coordinator's capacities")
            }
            CoordinatorError::NotWhole => f.write_str(
                "a node's tables, not the whole plant's: some subsystem has no model or modes",
            ),
        }
    }
}

impl core::error::Error for CoordinatorError {}

impl<'t, T: Real, const NX: usize, const NU: usize, const M: usize, const NK: usize>
    Coordinator<'t, T, NX, NU, M, NK>
{
    /// The coordinator of `plant`'s subsystems.
    pub fn new(plant: &'t PlantTable<'t, T>) -> Result<Self, CoordinatorError> {
        if plant.subsystems.len() > M
            || plant.subsystems.iter().any(|s| s.nx > NX || s.nu > NU)
            || plant.horizon >= NK
        {
            return Err(CoordinatorError::Capacity);
        }
        if !plant.is_whole() {
            return Err(CoordinatorError::NotWhole);
        }
        Ok(Coordinator {
            plant,
            tick: 0,
            tx_sync: TxCounter::default(),
            tx_meas: [TxCounter::default(); M],
            reports: [NodeReport::EMPTY; M],
            stats: CoordinatorStats::default(),
            restart: false,
            topology: 0,
            topology_before: None,
            packets: [None; M],
            next_packets: [None; M],
            pending: None,
            tx_recovery: TxCounter::default(),
            simulated: NodeMask::default(),
            plan_sent: false,
            plan_sent_before: false,
            replaced_before: NodeMask::default(),
            running: false,
            held: [[None; NK]; M],
            dwell: [0; M],
            mode: [0; M],
            dwell_before: [0; M],
            counters: [StreamCounters::default(); M],
        })
    }

    /// Subsystem i's inputs are made by the caller, not a node on the bus
    /// (a one-node self-test's simulated neighbours): its missing Actuations
    /// and References are neither counted nor announced.
    pub fn simulate(&mut self, i: usize) {
        self.simulated.insert(i);
    }

    /// What was counted so far.
    pub fn stats(&self) -> CoordinatorStats {
        self.stats
    }

    /// The tables the coordinator reads the dimensions from.
    pub fn plant(&self) -> &'t PlantTable<'t, T> {
        self.plant
    }

    fn dims(&self, i: usize) -> Dims {
        self.plant
            .subsystems
            .get(i)
            .map_or(Dims { nx: 0, nu: 0 }, |s| Dims { nx: s.nx, nu: s.nu })
    }

    fn send(&mut self, frame: &Frame<NX, NU>, tx: &mut impl FnMut(u16, &[u8])) {
        let mut buf = [0u8; MAX_PAYLOAD];
        match (frame.can_id(), frame.encode(&mut buf)) {
            (Ok(id), Ok(len)) => tx(id, buf.get(..len).unwrap_or(&[])),
            _ => self.stats.encode_errors = self.stats.encode_errors.saturating_add(1),
        }
    }

    /// Begin tick `tick` in `topology`: Sync, then every Measurement, the
    /// state of subsystem i written by `x(i, buf)` (its first nx entries; the
    /// wire carries f32). `start_plan` sets the Sync's start-plan flag (the
    /// plan frames follow through [`Self::send_start_table`]).
    pub fn begin(
        &mut self,
        tick: u16,
        topology: usize,
        start_plan: bool,
        x: impl Fn(usize, &mut [f32; NX]),
        tx: &mut impl FnMut(u16, &[u8]),
    ) {
        self.tick = tick;
        self.reports = [NodeReport::EMPTY; M];
        self.topology_before = (self.stats.ticks > 0).then_some(self.topology);
        self.stats.ticks = self.stats.ticks.saturating_add(1);
        self.topology = topology;
        let (grant, replanning) = self
            .pending
            .map_or((RejoinGrant::default(), NodeMask::default()), |r| {
                (r.rejoin, r.replan)
            });
        // the grant carries the dwell after the tick before; then this tick's
        self.count_dwell(topology);
        self.packets = self.next_packets;
        self.next_packets = [None; M];
        let recovery = self.pending.take();
        self.plan_sent_before = core::mem::take(&mut self.plan_sent);
        self.replaced_before = recovery.map_or(NodeMask::default(), |r| r.replaced);
        let mut flags = if start_plan { SYNC_FLAG_START_PLAN } else { 0 };
        if recovery.is_some() {
            flags |= SYNC_FLAG_RECOVERY;
        }
        if self.plan_sent_before && !self.replaced_before.is_empty() {
            flags |= SYNC_FLAG_WINDOW_AGAIN;
        }
        if self.running && !start_plan {
            flags |= SYNC_FLAG_RUNNING;
        }
        self.running |= start_plan;
        let sync = SyncFrame {
            tick,
            topology: u16::try_from(topology).unwrap_or(u16::MAX),
            flags,
            counter: self.tx_sync.next_value(),
        };
        self.send(&Frame::Sync(sync), tx);
        if let Some(mut r) = recovery {
            r.tick = tick;
            r.counter = self.tx_recovery.next_value();
            self.stats.recoveries = self.stats.recoveries.saturating_add(1);
            self.send(&Frame::Recovery(r), tx);
        }
        if let Some(i) = grant.node() {
            // after a switch the re-plan of that tick replaces the windows
            let switched = self.topology_before.map(|t| t as u16) != Some(grant.topology);
            if switched {
                self.send_rejoin_replans(i, &replanning, tx);
            } else {
                self.send_rejoin_windows(i, tx);
            }
            self.stats.rejoins = self.stats.rejoins.saturating_add(1);
        }
        for i in 0..self.plant.subsystems.len().min(M) {
            let mut xs = [0f32; NX];
            x(i, &mut xs);
            let counter = self.tx_meas.get_mut(i).map_or(0, |c| c.next_value());
            let frame = Frame::Measurement {
                frame: Measurement {
                    node: i as u8,
                    tick,
                    counter,
                    x: xs,
                },
                dims: self.dims(i),
            };
            self.send(&frame, tx);
        }
    }

    /// The end of the run: a Sync with [`SYNC_FLAG_END`] and the tick that
    /// would have come next. Nodes start no tick on it.
    pub fn end(&mut self, tx: &mut impl FnMut(u16, &[u8])) {
        let sync = SyncFrame {
            tick: self.tick.wrapping_add(1),
            topology: 0,
            flags: SYNC_FLAG_END,
            counter: self.tx_sync.next_value(),
        };
        self.send(&Frame::Sync(sync), tx);
    }

    /// True if a node stepped without a plan at the last deadline (it was
    /// restarted, or lost its plan): the next tick should restart every node
    /// from a coordinated plan of the state then ([`Self::begin`] with
    /// `start_plan`, the plan's windows through [`Self::send_plan_entry`]);
    /// a node alone cannot rejoin its neighbours' plans.
    pub fn restart_requested(&self) -> bool {
        self.restart
    }

    /// True once every node's Actuation and Heartbeat of this tick are in:
    /// nothing more of this tick is to come, the plant may go on before the
    /// deadline.
    pub fn complete(&self) -> bool {
        let m = self.plant.subsystems.len().min(M);
        self.reports
            .iter()
            .take(m)
            .all(|r| r.u.is_some() && r.heartbeat)
    }

    /// What node i reported during this tick so far.
    pub fn report(&self, i: usize) -> NodeReport<NU> {
        self.reports.get(i).copied().unwrap_or(NodeReport::EMPTY)
    }

    /// The deadline of this tick: every node's report, the missing inputs
    /// counted, what is missing kept for the next tick's Recovery. Call once
    /// per tick, before [`Self::input`].
    pub fn deadline(&mut self) -> [NodeReport<NU>; M] {
        let m = self.plant.subsystems.len().min(M);
        let mut replaced = NodeMask::default();
        let mut resend = NodeMask::default();
        let mut replan = NodeMask::default();
        // at a topology switch every node sends its re-plan's y(0)
        let switch = self.topology_before.is_some_and(|b| b != self.topology);
        for (i, r) in self.reports.iter().enumerate().take(m) {
            if self.simulated.contains(i) {
                continue;
            }
            if switch && !r.replanned {
                replan.insert(i);
            }
            let planless = r.status == crate::controller::StepStatus::NoPlan as u8
                || r.status == crate::controller::StepStatus::BadInput as u8;
            match r.u {
                None => {
                    self.stats.missing = self.stats.missing.saturating_add(1);
                    replaced.insert(i);
                    resend.insert(i);
                }
                Some(_) => {
                    // the packet for the next tick; a node with no plan sends
                    // no Reference and its offset is 0 (the terminal law)
                    if let Some(p) = self.next_packets.get_mut(i) {
                        *p = Some(r.offset);
                    }
                    if !r.reference && !planless {
                        self.stats.references_missing =
                            self.stats.references_missing.saturating_add(1);
                        resend.insert(i);
                    }
                }
            }
        }
        // one restarted node let back in per tick (a single fault); one that
        // cannot be (a longer outage) starts alone at the next tick
        let mut rejoin = RejoinGrant::default();
        for (i, r) in self.reports.iter().enumerate().take(m) {
            if !r.rejoin || r.u.is_some() || self.simulated.contains(i) {
                continue;
            }
            if rejoin.node().is_none() && self.can_rejoin(i) {
                let c = self.counters.get(i).copied().unwrap_or_default();
                rejoin = RejoinGrant {
                    node: u8::try_from(i).unwrap_or(RejoinGrant::NONE),
                    dwell: self.dwell_before.get(i).copied().unwrap_or(0),
                    topology: self
                        .topology_before
                        .map_or(u16::MAX, |t| u16::try_from(t).unwrap_or(u16::MAX)),
                    actuation: c.actuation,
                    reference: c.reference,
                    replan: c.replan,
                    heartbeat: c.heartbeat,
                };
            } else {
                self.stats.rejoins_refused = self.stats.rejoins_refused.saturating_add(1);
            }
        }
        self.pending = (!resend.is_empty() || !replan.is_empty()).then_some(RecoveryFrame {
            tick: 0,
            topology: u16::try_from(self.topology).unwrap_or(u16::MAX),
            counter: 0,
            replaced,
            resend,
            replan,
            rejoin,
        });
        self.restart = self
            .reports
            .iter()
            .take(m)
            .any(|r| r.u.is_some() && r.status == crate::controller::StepStatus::NoPlan as u8);
        self.reports
    }

    /// The input the plant applies to subsystem i at this tick's deadline,
    /// with `x` its measured state (as sent in its Measurement):
    /// - its Actuation's input if it came;
    /// - else the input of the node's shifted plan, v + K_i x with v the
    ///   packet of its Actuation before; at a switch of the topology, the
    ///   re-plan's candidate input K_i x (docs/notes.md, "Single faults");
    /// - else (no packet) the terminal law scaled into U_i.
    ///
    /// Counts the replaced inputs. Never panics; a node index past the plant
    /// gets a zero input.
    pub fn input(&mut self, i: usize, x: &[f32]) -> PlantInput<NU> {
        let mut out = PlantInput {
            u: [0.0; NU],
            source: InputSource::TerminalLaw,
        };
        let (Some(report), Some(sub)) = (self.reports.get(i), self.plant.subsystems.get(i)) else {
            return out;
        };
        if let Some(u) = report.u {
            out.u = u;
            out.source = InputSource::Actuation;
            return out;
        }
        let (nx, nu) = (sub.nx.min(NX), sub.nu.min(NU));
        let mut xs = [T::ZERO; NX];
        for (d, v) in xs.iter_mut().zip(x).take(nx) {
            *d = T::from_f64(f64::from(*v));
        }
        // every node re-plans at a switch of the topology (its local mode
        // changed or not): the re-plan's candidate input is K x
        let switched = self.topology_before.is_some_and(|b| b != self.topology);
        let packet = self.packets.get(i).copied().flatten();
        let mut u = [T::ZERO; NU];
        match packet {
            Some(v) => {
                crate::linalg::matvec(sub.k, nu, nx, &xs, &mut u);
                if !switched {
                    for (d, p) in u.iter_mut().zip(v.iter()).take(nu) {
                        *d += T::from_f64(f64::from(*p));
                    }
                }
                out.source = InputSource::Packet;
                self.stats.replaced = self.stats.replaced.saturating_add(1);
            }
            None => {
                sub.terminal_law_in_u(&xs, &mut u);
                self.stats.unrecovered = self.stats.unrecovered.saturating_add(1);
            }
        }
        for (d, v) in out.u.iter_mut().zip(u.iter()) {
            *d = v.to_f64() as f32;
        }
        out
    }

    /// The packet u~ - K_i x~ of a plan entry of node i (None past the plant).
    fn packet_of(&self, i: usize, x: &[f32; NX], u: &[f32; NU]) -> Option<[f32; NU]> {
        let sub = self.plant.subsystems.get(i)?;
        let (nx, nu) = (sub.nx.min(NX), sub.nu.min(NU));
        let mut xs = [T::ZERO; NX];
        for (d, v) in xs.iter_mut().zip(x).take(nx) {
            *d = T::from_f64(f64::from(*v));
        }
        let mut kx = [T::ZERO; NU];
        crate::linalg::matvec(sub.k, nu, nx, &xs, &mut kx);
        let mut p = [0f32; NU];
        for ((d, uv), k) in p.iter_mut().zip(u).zip(kx.iter()).take(nu) {
            *d = (T::from_f64(f64::from(*uv)) - *k).to_f64() as f32;
        }
        Some(p)
    }
}
