//! What a closed-loop run records: one row per step and subsystem, and the
//! summary of the run (the paper's Tables 2 and 3 are sums of these rows).

use dswmpc_kernel::controller::StepStatus;
use dswmpc_kernel::qp::QpStatus;
use serde::{Deserialize, Serialize};

/// What became of one subsystem's step, as the plant saw it: the
/// controller's step status, or why there was none.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum RowStatus {
    Optimal,
    FallbackQp,
    FallbackReference,
    NoPlan,
    BadInput,
    /// The node did not step in this tick.
    NoStep,
    /// The node stepped, but its Actuation did not reach the plant by the deadline.
    NoActuation,
}

impl RowStatus {
    /// The name written in trajectory.csv.
    pub fn as_str(self) -> &'static str {
        match self {
            RowStatus::Optimal => "Optimal",
            RowStatus::FallbackQp => "FallbackQp",
            RowStatus::FallbackReference => "FallbackReference",
            RowStatus::NoPlan => "NoPlan",
            RowStatus::BadInput => "BadInput",
            RowStatus::NoStep => "NoStep",
            RowStatus::NoActuation => "NoActuation",
        }
    }
}

impl RowStatus {
    /// The status byte of an Actuation frame (`StepStatus as u8`); an unknown
    /// value reads as `BadInput`.
    pub fn from_wire(byte: u8) -> RowStatus {
        match byte {
            0 => RowStatus::Optimal,
            1 => RowStatus::FallbackQp,
            2 => RowStatus::FallbackReference,
            3 => RowStatus::NoPlan,
            _ => RowStatus::BadInput,
        }
    }
}

impl From<StepStatus> for RowStatus {
    fn from(s: StepStatus) -> Self {
        match s {
            StepStatus::Optimal => RowStatus::Optimal,
            StepStatus::FallbackQp => RowStatus::FallbackQp,
            StepStatus::FallbackReference => RowStatus::FallbackReference,
            StepStatus::NoPlan => RowStatus::NoPlan,
            StepStatus::BadInput => RowStatus::BadInput,
        }
    }
}

/// The QP's status in a row; `None` when the step solved no QP.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum RowQp {
    Optimal,
    IterationCap,
    Infeasible,
    BadInput,
    None,
}

impl RowQp {
    /// The name written in trajectory.csv.
    pub fn as_str(self) -> &'static str {
        match self {
            RowQp::Optimal => "Optimal",
            RowQp::IterationCap => "IterationCap",
            RowQp::Infeasible => "Infeasible",
            RowQp::BadInput => "BadInput",
            RowQp::None => "None",
        }
    }
}

impl RowQp {
    /// The QP status a row shows for a step of `status`: the QP's own when
    /// the step used the QP (optimal, or its fallback after the QP), else
    /// `None` (the step had no QP to speak of).
    pub fn of_step(status: RowStatus, qp: RowQp) -> RowQp {
        if matches!(status, RowStatus::Optimal | RowStatus::FallbackQp) {
            qp
        } else {
            RowQp::None
        }
    }
}

impl From<QpStatus> for RowQp {
    fn from(s: QpStatus) -> Self {
        match s {
            QpStatus::Optimal => RowQp::Optimal,
            QpStatus::IterationCap => RowQp::IterationCap,
            QpStatus::Infeasible => RowQp::Infeasible,
            QpStatus::BadInput => RowQp::BadInput,
        }
    }
}

/// One step of one subsystem.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    pub t: usize,
    /// 0-based subsystem index (written 1-based).
    pub subsystem: usize,
    /// Topology in force at t (index into the spec's topologies).
    pub topology: usize,
    /// State at t.
    pub x: Vec<f64>,
    /// Input applied at t.
    pub u: Vec<f64>,
    /// Nominal state x^(0|t) of the controller (empty for CSwMPC).
    pub x_nominal: Vec<f64>,
    /// The controller's step status, or why there was none.
    pub status: RowStatus,
    /// The QP's status.
    pub qp_status: RowQp,
    pub iterations: u16,
    /// Wall time of the QP solve (CSwMPC) or of the whole node step (nodes).
    pub solve_ns: u64,
    /// The node re-planned at this tick's switch (its Replan frames were on
    /// the bus; docs/frames.md, "Re-plan at a switch").
    pub replanned: bool,
    /// Alarm bits of the node's Heartbeat at t (`dswmpc_kernel::node::ALARM_*`;
    /// 0 if none, and for CSwMPC).
    pub alarm: u8,
}

/// A whole run.
#[derive(Debug, Clone)]
pub struct Run {
    /// `dswmpc`, `cswmpc` or `deswmpc`.
    pub controller: String,
    /// How the nodes got their first references: `coordinated` (the host's
    /// start-up plan), `local` (each node alone) or `none` (CSwMPC).
    pub startup: String,
    pub spec_name: String,
    pub topology_names: Vec<String>,
    /// Per subsystem: state and input dimensions.
    pub dims: Vec<(usize, usize)>,
    /// Rows ordered by t, then subsystem.
    pub rows: Vec<Row>,
    /// State at the end (t = steps), per subsystem.
    pub final_x: Vec<Vec<f64>>,
    /// Wall time of each tick, from its Sync to the plant's step, in
    /// nanoseconds (empty for CSwMPC, which has no bus).
    pub tick_ns: Vec<u64>,
    /// What the stations of a real bus counted (bus.json); `None` in-process.
    pub bus: Option<BusReport>,
    /// The stability witness of the nodes' plan costs (`crate::stability`);
    /// `None` where the plans are not at hand (CSwMPC, nodes as processes).
    pub stability: Option<crate::stability::Stability>,
}

/// What the stations of a run on a real bus counted: every frame the plant
/// or a node rejected, by reason, and what each did about it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct BusReport {
    pub bus: String,
    pub plant: StationCounts,
    pub nodes: Vec<StationCounts>,
}

/// One station's counters (plant or node).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StationCounts {
    /// `plant` or `node I`.
    pub station: String,
    pub frames_sent: u64,
    pub frames_received: u64,
    /// Frames the codec rejected, in all and by reason.
    pub rejected: u32,
    pub rejected_by_reason: std::collections::BTreeMap<String, u32>,
    /// Valid frames that were repetitions or out of date (counter, tick).
    pub stale: u32,
    /// Frames of ids outside the protocol.
    pub unknown_ids: u32,
    pub error_frames: u64,
    /// Datagrams or frames below the codec (remote frames, not python-can messages).
    pub malformed: u64,
    /// Frames lost in the station's full receive queue (the kernel's count).
    #[serde(default)]
    pub dropped: u64,
    pub send_errors: u64,
    /// The plant: Actuations missing at the deadline (input 0 applied), late,
    /// duplicated; ticks that ended on the deadline.
    pub missing: u32,
    pub late: u32,
    pub duplicates: u32,
    pub deadline_ticks: u64,
    /// A node: steps, steps forced on the deadline, re-plans (late).
    pub steps: usize,
    pub forced: u32,
    pub replans: u32,
    pub replans_late: u32,
    /// The plant: restarts of every node from a plan of the state then (a
    /// node rejoined), and those with no plan found; a node: restarts taken.
    pub restarts: u32,
    pub restarts_failed: u32,
    /// A node: ticks that ended before it stepped or reached its deadline
    /// (its deadline is past the plant's period).
    pub missed_ticks: u64,
    /// A PIL node: the instructions of its steps on the emulated core, the
    /// worst and the mean.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub instructions_worst: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub instructions_mean: Option<u64>,
}

/// The reasons of a kernel reject count, by name (the non-zero ones).
pub fn reasons(r: &dswmpc_kernel::frames::RejectCounts) -> std::collections::BTreeMap<String, u32> {
    [
        ("wrong_length", r.wrong_length),
        ("bad_crc", r.bad_crc),
        ("non_zero_padding", r.non_zero_padding),
        ("non_finite", r.non_finite),
        ("unknown_node", r.unknown_node),
        ("other", r.other),
    ]
    .into_iter()
    .filter(|(_, n)| *n != 0)
    .map(|(k, n)| (k.to_string(), n))
    .collect()
}

/// The summary of a run (summary.json).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub controller: String,
    pub spec: String,
    pub steps: usize,
    pub feasible_design: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// See [`Run::startup`].
    pub startup: String,
    pub sse: Sse,
    /// Steps at which a state or input left its constraint set (per subsystem-step).
    pub violations: usize,
    /// QPs the solver found infeasible.
    pub infeasible: usize,
    /// Steps that applied a fallback instead of a fresh QP solution.
    pub fallbacks: usize,
    /// Subsystem-steps at which a node re-planned at a switch.
    pub replans: usize,
    /// Subsystem-steps whose Heartbeat raised an alarm (a re-plan late at the
    /// deadline, a switch inside the dwell time, a re-plan without a plan).
    pub alarms: usize,
    /// Infinity norm of the whole state at the last step.
    pub final_norm: f64,
    pub max_iterations: u16,
    /// Largest QP iteration bound of the tables (0 for CSwMPC).
    pub iteration_bound: u16,
    pub mean_solve_ns: f64,
    pub max_solve_ns: u64,
    /// Wall time per tick (Sync to plant step): the bus, the nodes and the
    /// plant together; 0 for CSwMPC.
    pub mean_tick_us: f64,
    pub max_tick_us: u64,
    /// The stability witness (docs/notes.md, "Stability: what is proved"),
    /// where the run had the nodes' plans at hand.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stability: Option<crate::stability::Stability>,
}

/// Sum over the simulated steps of x(t)^2 (the paper's SSE).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sse {
    pub total: f64,
    /// Per subsystem, per state component.
    pub per_state: Vec<Vec<f64>>,
}

impl Sse {
    pub fn of(run: &Run) -> Sse {
        let mut per_state: Vec<Vec<f64>> = run.dims.iter().map(|&(nx, _)| vec![0.0; nx]).collect();
        for r in &run.rows {
            if let Some(p) = per_state.get_mut(r.subsystem) {
                for (s, v) in p.iter_mut().zip(&r.x) {
                    *s += v * v;
                }
            }
        }
        let total = per_state.iter().flatten().sum();
        Sse { total, per_state }
    }
}
