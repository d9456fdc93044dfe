//! The stations of a real bus, one per process: a node ([`node`]: one
//! subsystem's kernel `Node`; or [`pil`]: the firmware image on the emulated
//! core, bridged to the bus), the plant ([`plant`]: the plant, the switching
//! signal and the kernel's coordinator, the time master), and the run of a
//! whole plant over a bus ([`run`]: the plant here, one process per node).
//!
//! The stations are thin: the kernel's sans-IO node and coordinator do the
//! protocol; a station owns the clock (deadlines), the transport
//! ([`crate::bus::Transport`]) and the records.

pub mod node;
pub mod pil;
pub mod plant;
pub mod run;

use crate::record::{RowQp, RowStatus};
use serde::{Deserialize, Serialize};

/// What a node process records of each of its steps (JSON lines, `--record`):
/// what the plant cannot see on the bus, merged into the run's rows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    pub t: usize,
    pub status: RowStatus,
    pub qp_status: RowQp,
    pub iterations: u16,
    /// Wall time of the node's step (poll to poll), in nanoseconds.
    pub solve_ns: u64,
    pub x_nominal: Vec<f64>,
    /// The step ran on the deadline with references missing.
    pub forced: bool,
}

/// The line a node process prints on stdout once its socket is open and its
/// filter set: a run starts the plant only when every node has said it.
pub const READY_LINE: &str = "dswmpc-node ready";

/// The prefix of the line a node process prints on stdout at its end, with
/// its counters as JSON ([`crate::record::StationCounts`]).
pub const STATS_PREFIX: &str = "dswmpc-node stats ";

/// A node's counters as the run's bus report holds them.
pub fn node_counts(id: usize, s: &node::NodeSummary) -> crate::record::StationCounts {
    let n = s.node;
    crate::record::StationCounts {
        station: format!("node {id}"),
        frames_sent: s.transport.sent,
        frames_received: s.transport.received,
        rejected: n.rejected,
        rejected_by_reason: crate::record::reasons(&n.rejects),
        stale: n.stale,
        error_frames: s.transport.error_frames,
        malformed: s.transport.malformed,
        dropped: s.transport.dropped,
        send_errors: s.send_errors,
        steps: s.steps,
        forced: n.forced,
        replans: n.replans,
        replans_late: n.replans_late,
        restarts: n.restarts,
        missed_ticks: s.missed_ticks,
        ..Default::default()
    }
}

/// The plant's counters as the run's bus report holds them.
pub fn plant_counts(s: &plant::PlantStats) -> crate::record::StationCounts {
    let c = s.coordinator;
    crate::record::StationCounts {
        station: "plant".into(),
        frames_sent: s.transport.sent,
        frames_received: s.transport.received,
        rejected: c.rejected,
        rejected_by_reason: crate::record::reasons(&c.rejects),
        unknown_ids: c.unknown_ids,
        error_frames: s.transport.error_frames,
        malformed: s.transport.malformed,
        dropped: s.transport.dropped,
        missing: c.missing,
        late: c.late,
        duplicates: c.duplicates,
        deadline_ticks: s.deadline_ticks,
        restarts: s.restarts,
        restarts_failed: s.restarts_failed,
        ..Default::default()
    }
}
