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
//! Nothing here panics on any frame (the lints of [`crate::frames`] apply to
//! the codec; here indexing goes through `get`).

use crate::frames::tick_diff;
use crate::frames::{
    Dims, Frame, FrameError, Measurement, NodeMask, RecoveryFrame, Reference, RejectCounts,
    RejoinGrant, SyncFrame, TxCounter, MAX_PAYLOAD, SYNC_FLAG_END, SYNC_FLAG_RECOVERY,
    SYNC_FLAG_RUNNING, SYNC_FLAG_START_PLAN, SYNC_FLAG_WINDOW_AGAIN,
};
use crate::linalg::mul_add;
use crate::node::{STATE_REJOIN, STATE_STATUS_MASK};
use crate::real::Real;
use crate::tables::{PlantTable, StartTable, StartWindow};

mod held;
use held::{HeldEntry, StreamCounters};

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
    /// True if the node sent a Replan frame during this tick.
    pub replanned: bool,
    /// The re-plan rounds of this tick seen from the node, one bit per round.
    pub rounds: u64,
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
        rounds: 0,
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

    /// One entry of node i's start-up window: x~_i(t+k), u~_i(t+k) as a
    /// Reference on the node's own id with plan tick t + k - N and counter k,
    /// t the tick begun.
    pub fn send_plan_entry(
        &mut self,
        node: usize,
        k: usize,
        x: impl IntoIterator<Item = f32>,
        u: impl IntoIterator<Item = f32>,
        tx: &mut impl FnMut(u16, &[u8]),
    ) {
        let (mut x_ref, mut u_ref) = ([0f32; NX], [0f32; NU]);
        for (d, v) in x_ref.iter_mut().zip(x) {
            *d = v;
        }
        for (d, v) in u_ref.iter_mut().zip(u) {
            *d = v;
        }
        self.plan_sent = true;
        self.plan_entry(node, k, k as u8, &x_ref, &u_ref, tx);
    }

    /// True if node i's Actuation was replaced at the tick before, at which
    /// a plan was sent: the node never started on it (a frame of its window
    /// was lost), and its window is to be sent again for this tick
    /// ([`Self::resend_plan_entry`]; docs/notes.md, "Single faults").
    pub fn plan_resend_due(&self, i: usize) -> bool {
        self.plan_sent_before && self.replaced_before.contains(i)
    }

    /// Entry k of node i's plan window for this tick, x~_i(t+k) and u~_i(t+k)
    /// (`None`: K_i x~_i(t+k), the reference convention of the window's
    /// last entry), sent again after [`Self::plan_resend_due`]: plan tick
    /// t + k - N, counter N + k (the plan stream of the tick before went up
    /// to N - 1).
    pub fn resend_plan_entry(
        &mut self,
        node: usize,
        k: usize,
        x: impl IntoIterator<Item = f32>,
        u: Option<&[f32]>,
        tx: &mut impl FnMut(u16, &[u8]),
    ) {
        let (mut x_ref, mut u_ref) = ([0f32; NX], [0f32; NU]);
        for (d, v) in x_ref.iter_mut().zip(x) {
            *d = v;
        }
        match u {
            Some(u) => {
                for (d, v) in u_ref.iter_mut().zip(u) {
                    *d = *v;
                }
            }
            None => {
                if let Some(sub) = self.plant.subsystems.get(node) {
                    let mut xs = [T::ZERO; NX];
                    for (d, v) in xs.iter_mut().zip(x_ref.iter()) {
                        *d = T::from_f64(f64::from(*v));
                    }
                    let mut ku = [T::ZERO; NU];
                    crate::linalg::matvec(sub.k, sub.nu.min(NU), sub.nx.min(NX), &xs, &mut ku);
                    for (d, v) in u_ref.iter_mut().zip(ku.iter()) {
                        *d = v.to_f64() as f32;
                    }
                }
            }
        }
        let n = self.plant.horizon;
        self.plan_entry(node, k, (n + k) as u8, &x_ref, &u_ref, tx);
    }

    fn plan_entry(
        &mut self,
        node: usize,
        k: usize,
        counter: u8,
        x_ref: &[f32; NX],
        u_ref: &[f32; NU],
        tx: &mut impl FnMut(u16, &[u8]),
    ) {
        let n = self.plant.horizon;
        if k == 0 {
            // the plan is the node's first plan: its candidate input at this
            // tick is u~ + K (x - x~), the packet u~ - K x~
            let packet = self.packet_of(node, x_ref, u_ref);
            if let Some(p) = self.packets.get_mut(node) {
                *p = packet;
            }
        }
        let sample = self.tick.wrapping_add(k as u16);
        // the stations hold this entry now; its counter is the plan stream's,
        // not the node's own Reference stream's
        self.hold(node, sample, None, false, x_ref, u_ref);
        let frame = Frame::Reference {
            frame: Reference {
                node: u8::try_from(node).unwrap_or(u8::MAX),
                // plan ticks t-N..t-1 of the tick begun (t0 = 0 at start-up,
                // later a restart's tick)
                tick: sample.wrapping_sub(n as u16),
                counter,
                x_ref: *x_ref,
                u_ref: *u_ref,
            },
            dims: self.dims(node),
        };
        self.send(&frame, tx);
        if let Some(c) = self.counters.get_mut(node) {
            c.reference = counter.wrapping_add(1);
        }
    }

    /// Node i's start-up window `w` (N entries).
    pub fn send_start_window(
        &mut self,
        node: usize,
        w: &StartWindow<'_, T>,
        tx: &mut impl FnMut(u16, &[u8]),
    ) {
        let (nx, nu) = (self.dims(node).nx, self.dims(node).nu);
        let f = |v: &T| v.to_f64() as f32; // the wire's f32
        for k in 0..self.plant.horizon {
            let x = w.x.get(k * nx..(k + 1) * nx).unwrap_or(&[]);
            let u = w.u.get(k * nu..(k + 1) * nu).unwrap_or(&[]);
            self.send_plan_entry(node, k, x.iter().map(f), u.iter().map(f), tx);
        }
    }

    /// Every node's start-up window of `start` (the tables' plan from x0).
    pub fn send_start_table(&mut self, start: &StartTable<'_, T>, tx: &mut impl FnMut(u16, &[u8])) {
        for (i, w) in start.windows.iter().enumerate() {
            self.send_start_window(i, w, tx);
        }
    }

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
                // sample y_i(round) is x~_i(tick + round) at every station
                let of = frame.tick;
                if i < self.plant.subsystems.len()
                    && (0..=1).contains(&tick_diff(tick, of))
                    && usize::from(frame.round) < self.plant.horizon
                {
                    let sample = of.wrapping_add(u16::from(frame.round));
                    let (x, u) = (frame.x, frame.u);
                    self.hold(i, sample, Some(frame.counter), true, &x, &u);
                }
                if frame.tick == tick {
                    if let Some(r) = self.reports.get_mut(i) {
                        r.replanned = true;
                        r.rounds |= 1u64.checked_shl(u32::from(frame.round)).unwrap_or(0);
                    }
                }
            }
            _ => {}
        }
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
        // at a topology switch every node sends the N rounds of its re-plan
        let switch = self.topology_before.is_some_and(|b| b != self.topology);
        let n = self.plant.horizon.min(64);
        let all_rounds = if n >= 64 { u64::MAX } else { (1u64 << n) - 1 };
        for (i, r) in self.reports.iter().enumerate().take(m) {
            if self.simulated.contains(i) {
                continue;
            }
            if switch && r.rounds & all_rounds != all_rounds {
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

/// One step of the coupled plant (Eqs. 10-11) on the tables, in topology
/// `top`: x_i+ = A_ii x_i + B_ii u_i + sum_{j in N_i} (A_ij x_j + B_ij u_j),
/// written to `next(i)`. The target's plant model (self-tests, the terminal-law
/// neighbours of a one-node image); the host simulator keeps its own f64 plant
/// built from the spec, independent of the designed tables it checks.
pub fn plant_step<T: Real, const NX: usize, const NU: usize, const M: usize>(
    plant: &PlantTable<'_, T>,
    top: usize,
    x: &[[T; NX]; M],
    u: &[[T; NU]; M],
) -> [[T; NX]; M] {
    let mut next = [[T::ZERO; NX]; M];
    for (i, (s, xn)) in plant.subsystems.iter().zip(next.iter_mut()).enumerate() {
        let (Some(xi), Some(ui)) = (x.get(i), u.get(i)) else {
            continue;
        };
        mul_add(s.a, s.nx, s.nx, xi, xn);
        mul_add(s.b, s.nx, s.nu, ui, xn);
        let mode = s
            .mode_of_topology
            .get(top)
            .and_then(|&m| s.modes.get(m as usize));
        for nb in mode.map_or(&[][..], |m| m.neighbors) {
            if let (Some(xj), Some(uj)) = (x.get(nb.index), u.get(nb.index)) {
                mul_add(nb.a, s.nx, nb.nx, xj, xn);
                mul_add(nb.b, s.nx, nb.nu, uj, xn);
            }
        }
    }
    next
}
