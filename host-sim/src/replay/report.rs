//! The replay's report: what each logged and replayed frame decodes to, the
//! differences, the codec's rejects, per node and in all.

use super::HostFrame;
use dswmpc_kernel::frames::Frame;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// Differences and rejected frames listed in full in the report; beyond it
/// only counted (a log of a million ticks that diverges early would
/// otherwise list every frame after the divergence).
pub const LIST_CAP: usize = 10_000;

/// Differences printed on stdout.
pub(super) const PRINT_CAP: usize = 8;

/// A frame's payload, decoded by the kernel's codec.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Decoded {
    Sync {
        tick: u16,
        topology: u16,
        flags: u8,
        counter: u8,
    },
    Measurement {
        tick: u16,
        counter: u8,
        x: Vec<f32>,
    },
    Recovery {
        tick: u16,
        topology: u16,
        counter: u8,
        replaced: Vec<usize>,
        resend: Vec<usize>,
        replan: Vec<usize>,
    },
    Actuation {
        tick: u16,
        status: u8,
        iterations: u8,
        counter: u8,
        u: Vec<f32>,
        offset: Vec<f32>,
    },
    Reference {
        tick: u16,
        counter: u8,
        x: Vec<f32>,
        u: Vec<f32>,
    },
    Replan {
        tick: u16,
        round: u8,
        counter: u8,
        x: Vec<f32>,
        u: Vec<f32>,
    },
    Heartbeat {
        tick: u16,
        state: u8,
        counter: u8,
    },
    /// The codec refused the payload: its reason.
    Rejected {
        reason: String,
    },
}

impl Decoded {
    pub(super) fn of(frame: &Result<HostFrame, dswmpc_kernel::frames::FrameError>) -> Decoded {
        let f = match frame {
            Ok(f) => f,
            Err(e) => {
                return Decoded::Rejected {
                    reason: e.to_string(),
                }
            }
        };
        let (x, u) = (f.x().to_vec(), f.u().to_vec());
        match f {
            Frame::Sync(s) => Decoded::Sync {
                tick: s.tick,
                topology: s.topology,
                flags: s.flags,
                counter: s.counter,
            },
            Frame::Measurement { frame, .. } => Decoded::Measurement {
                tick: frame.tick,
                counter: frame.counter,
                x,
            },
            Frame::Recovery(r) => {
                let nodes = |m: &dswmpc_kernel::frames::NodeMask| {
                    (0..=usize::from(dswmpc_kernel::frames::MAX_NODE))
                        .filter(|&i| m.contains(i))
                        .collect()
                };
                Decoded::Recovery {
                    tick: r.tick,
                    topology: r.topology,
                    counter: r.counter,
                    replaced: nodes(&r.replaced),
                    resend: nodes(&r.resend),
                    replan: nodes(&r.replan),
                }
            }
            Frame::Actuation { frame, dims } => Decoded::Actuation {
                tick: frame.tick,
                status: frame.status,
                iterations: frame.iterations,
                counter: frame.counter,
                u,
                offset: frame.offset[..dims.nu.min(frame.offset.len())].to_vec(),
            },
            Frame::Reference { frame, .. } => Decoded::Reference {
                tick: frame.tick,
                counter: frame.counter,
                x,
                u,
            },
            Frame::Replan { frame, .. } => Decoded::Replan {
                tick: frame.tick,
                round: frame.round,
                counter: frame.counter,
                x,
                u,
            },
            Frame::Heartbeat(h) => Decoded::Heartbeat {
                tick: h.tick,
                state: h.state,
                counter: h.counter,
            },
        }
    }
}

impl std::fmt::Display for Decoded {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Decoded::Sync {
                tick,
                topology,
                flags,
                counter,
            } => write!(
                f,
                "tick {tick} topology {topology} flags {flags:#04x} counter {counter}"
            ),
            Decoded::Measurement { tick, counter, x } => {
                write!(f, "tick {tick} counter {counter} x {x:?}")
            }
            Decoded::Recovery {
                tick,
                topology,
                counter,
                replaced,
                resend,
                replan,
            } => write!(
                f,
                "replaced {replaced:?} resend {resend:?} replan {replan:?} (tick {tick} topology before {topology} counter {counter})"
            ),
            Decoded::Actuation {
                tick,
                status,
                iterations,
                counter,
                u,
                offset,
            } => write!(
                f,
                "u {u:?} offset {offset:?} status {status} iterations {iterations} (tick {tick} counter {counter})"
            ),
            Decoded::Reference {
                tick,
                counter,
                x,
                u,
            } => {
                write!(f, "x {x:?} u {u:?} (plan tick {tick} counter {counter})")
            }
            Decoded::Replan {
                tick,
                round,
                counter,
                x,
                u,
            } => write!(
                f,
                "x {x:?} u {u:?} (tick {tick} round {round} counter {counter})"
            ),
            Decoded::Heartbeat {
                tick,
                state,
                counter,
            } => write!(f, "state {state:#04x} (tick {tick} counter {counter})"),
            Decoded::Rejected { reason } => write!(f, "rejected: {reason}"),
        }
    }
}

/// One side of a compared frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameView {
    /// The line of the log (1-based), for a logged frame.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub line: Option<usize>,
    /// The payload in hex, as candump writes it.
    pub data: String,
    pub decoded: Decoded,
}

/// What kind of difference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DiffKind {
    /// Both sides have the frame, with different payloads.
    Mismatch,
    /// The log has the frame, the replayed node did not send it.
    Missing,
    /// The replayed node sent the frame, the log does not have it.
    Extra,
}

/// A frame of a node where the replay and the log differ.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Difference {
    pub what: DiffKind,
    /// The frame's tick (its tick field, unwrapped; the plan tick of a Reference).
    pub tick: i64,
    /// The node index (0-based, as in the ids: subsystem node + 1).
    pub node: usize,
    /// The CAN id, `0x101`.
    pub id: String,
    pub kind: String,
    pub logged: Option<FrameView>,
    pub replayed: Option<FrameView>,
}

/// A logged frame the codec refused.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RejectedFrame {
    pub line: usize,
    pub id: String,
    pub reason: String,
}

/// What the replay of one node found.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct NodeReport {
    pub node: usize,
    pub subsystem: usize,
    /// Steps the replayed node ran.
    pub steps: usize,
    /// Of them, steps run on a poll with the deadline (the log showed the
    /// node's Actuation, or the next Sync, before the replayed node was ready).
    pub deadline_steps: usize,
    /// Steps the kernel counted as forced (references missing at the deadline).
    pub forced: u32,
    pub replans: u32,
    pub replans_late: u32,
    /// Frames the replayed node received: used, ignored, stale, rejected.
    pub rx_used: u32,
    pub rx_ignored: u32,
    pub rx_stale: u32,
    pub rx_rejected: u32,
    /// Frames the log shows from this node, and that the replay sent.
    pub logged: u64,
    pub replayed: u64,
    pub matches: u64,
    pub mismatches: u64,
    pub missing: u64,
    pub extra: u64,
}

/// The replay of a log.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Report {
    pub log: String,
    pub plant: String,
    pub precision: String,
    /// Lines read (blank lines included).
    pub lines: usize,
    pub frames: u64,
    pub error_frames: u64,
    /// Frames of the plant: Syncs, Measurements, start-up plan References.
    pub plant_frames: u64,
    pub start_plan_frames: u64,
    /// Frames from no node of the tables (unknown ids, nodes beyond the plant).
    pub unknown_frames: u64,
    /// Syncs that started a tick, and whether the end-of-run Sync came.
    pub ticks: u64,
    pub ended: bool,
    pub nodes: Vec<NodeReport>,
    /// Logged frames the codec refused, by reason.
    pub rejected: BTreeMap<String, u64>,
    /// The first [`LIST_CAP`] of them.
    pub rejected_frames: Vec<RejectedFrame>,
    pub differences_total: u64,
    /// The first [`LIST_CAP`] differences, in tick order within each tick's flush.
    pub differences: Vec<Difference>,
}

impl Report {
    /// True when every node's outputs are the logged ones.
    pub fn all_match(&self) -> bool {
        self.differences_total == 0
    }

    /// The summary for stdout.
    pub fn lines(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "replay of {}: {} lines, {} frames ({} of the plant, {} start-up plan; {} of unknown senders), {} error frames, {} ticks{}; plant {} in {}",
            self.log,
            self.lines,
            self.frames,
            self.plant_frames,
            self.start_plan_frames,
            self.unknown_frames,
            self.error_frames,
            self.ticks,
            if self.ended { ", ended" } else { ", no end-of-run Sync" },
            self.plant,
            self.precision
        );
        for n in &self.nodes {
            let _ = writeln!(
                s,
                "node {} (subsystem {}): {} steps ({} on the deadline, {} forced), re-plans {} ({} late); frames logged {} replayed {}: {} match, {} mismatch, {} missing, {} extra",
                n.node,
                n.subsystem,
                n.steps,
                n.deadline_steps,
                n.forced,
                n.replans,
                n.replans_late,
                n.logged,
                n.replayed,
                n.matches,
                n.mismatches,
                n.missing,
                n.extra
            );
        }
        let total: u64 = self.rejected.values().sum();
        if total == 0 {
            let _ = writeln!(s, "logged frames rejected by the codec: 0");
        } else {
            let by: Vec<String> = self
                .rejected
                .iter()
                .map(|(r, c)| format!("{r}: {c}"))
                .collect();
            let _ = writeln!(
                s,
                "logged frames rejected by the codec: {total} ({})",
                by.join(", ")
            );
            for r in self.rejected_frames.iter().take(PRINT_CAP) {
                let _ = writeln!(s, "  line {}: {} {}", r.line, r.id, r.reason);
            }
        }
        if self.all_match() {
            let _ = write!(s, "every replayed output matches the log");
        } else {
            let _ = writeln!(s, "differences: {}", self.differences_total);
            for d in self.differences.iter().take(PRINT_CAP) {
                let side = |v: &Option<FrameView>| match v {
                    Some(v) => match v.line {
                        Some(l) => format!("{} (line {l})", v.decoded),
                        None => v.decoded.to_string(),
                    },
                    None => "-".into(),
                };
                let _ = writeln!(
                    s,
                    "  tick {} node {} {} {} {:?}: logged {} | replayed {}",
                    d.tick,
                    d.node,
                    d.kind,
                    d.id,
                    d.what,
                    side(&d.logged),
                    side(&d.replayed)
                );
            }
            let _ = write!(s, "the replayed outputs differ from the log");
        }
        s
    }
}
