//! What a node reports of its reception: the verdict on each frame and the
//! counters of its diagnostics.

use crate::frames::{FrameError, RejectCounts};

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
    /// Of the next tick, before its Sync: held, and used once the Sync is in
    /// (the first such frame of each neighbour, and the own Measurement).
    Early,
    /// Malformed: the codec's reason.
    Rejected(FrameError),
}

/// Counters of a node's reception, for diagnostics.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct NodeStats {
    pub used: u32,
    pub ignored: u32,
    pub stale: u32,
    /// Frames of the next tick held until its Sync came (a bus that does
    /// not keep one order for every station).
    pub early: u32,
    pub rejected: u32,
    /// The rejected frames by the codec's reason.
    pub rejects: RejectCounts,
    /// Steps taken on the deadline with inputs missing.
    pub forced: u32,
    /// Re-plans at a switch begun, and those incomplete at the deadline.
    pub replans: u32,
    pub replans_late: u32,
    /// Ticks whose Actuation the plant replaced by the shifted plan's input
    /// (the node took that plan), and own References sent again on request.
    pub replaced: u32,
    pub resent: u32,
    /// Restarts from a coordinator's plan announced after the first tick
    /// (a node rejoined; docs/frames.md, "Start-up").
    pub restarts: u32,
    /// Rejoins after a restart from the windows the plant sent
    /// (docs/notes.md, "A restarted node").
    pub rejoins: u32,
    /// Switches inside the dwell time ([`ALARM_INADMISSIBLE`](super::ALARM_INADMISSIBLE)).
    pub inadmissible: u32,
    /// Frames the node could not encode (never sent).
    pub unencodable: u32,
    pub last_error: Option<FrameError>,
}
