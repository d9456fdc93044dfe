//! `dswmpc-sim replay`: re-run a `candump -L` log of a bus run through fresh
//! kernel nodes and report where their outputs differ from the logged ones.
//!
//! Each subsystem gets a fresh [`SimNode`] built from the tables. The log is
//! the bus as one station saw it (the in-process bus, or the plant of a real
//! bus, which hears every frame). Every logged frame is classified by sender:
//! the plant's (Sync, Measurements, and the coordinator's start-up plan on a
//! node's own Reference id) or a node's (by id). A replayed node gets, in log
//! order, every frame its acceptance filter takes except its own (in the real
//! run a node never receives its own frames: the replayed node produces
//! them); after each it is polled without the deadline, as a node process
//! does. Each node is thus replayed open-loop against the log: its
//! neighbours' frames are the logged ones, not the replayed ones, so one
//! diverging node does not drag the others along.
//!
//! What each replayed node emits is compared with what the log shows from
//! that node, per id and tick, in order: byte-equal payloads match; anything
//! else is a mismatch, and frames on one side only are missing (logged, not
//! replayed) or extra (replayed, not logged). Every logged frame is also
//! decoded with the kernel's codec and the rejects counted by reason.
//!
//! [`Replayer`] is sans-IO and deterministic (frames in, report out);
//! [`replay_command`] reads the files.

use crate::app::{AppError, TablesSource};
use crate::bus::candump::{parse_line, LogLine};
use crate::bus::Received;
use crate::sim::SimNode;
use dswmpc_host::capacity::HOST_CAPACITY;
use dswmpc_kernel::controller::Settings;
use dswmpc_kernel::frames::{Frame, FrameKind, SYNC_FLAG_END, SYNC_FLAG_START_PLAN};
use dswmpc_kernel::real::Real;
use dswmpc_kernel::tables::PlantTable;
use std::collections::BTreeMap;
use std::io::BufRead;
use std::path::{Path, PathBuf};

/// The codec at the simulator's node capacities (any plant a host tool designs).
type HostFrame = Frame<{ HOST_CAPACITY.nx }, { HOST_CAPACITY.nu }>;

mod report;
pub use report::*;

/// How many ticks a node's frame may be logged after the tick it belongs to
/// before its tick is compared and forgotten (a node forced past the plant's
/// deadline answers after the next Sync). Bounds the memory of a long log.
const LATE_TICKS: i64 = 2;

/// Who sent a logged frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Sender {
    Plant,
    Node(usize),
    Unknown,
}

/// The frames of one (id, tick) of one node, both sides, in order.
#[derive(Debug, Default)]
struct Slot {
    logged: Vec<(usize, Vec<u8>)>,
    replayed: Vec<Vec<u8>>,
}

/// `b - a` as a signed difference of 16-bit ticks.
fn diff16(b: u16, a: u16) -> i64 {
    i64::from(b.wrapping_sub(a) as i16)
}

/// The tick of a 16-bit tick field nearest to `near`.
fn unwrap_tick(t16: u16, near: Option<i64>) -> i64 {
    match near {
        // `near as u16`: its low 16 bits, the wrapped tick it unwraps to
        Some(n) => n.saturating_add(diff16(t16, n as u16)),
        None => i64::from(t16),
    }
}

fn hex(data: &[u8]) -> String {
    data.iter().map(|b| format!("{b:02X}")).collect()
}

fn kind_name(id: u32) -> &'static str {
    match FrameKind::classify(id) {
        Ok((FrameKind::Sync, _)) => "Sync",
        Ok((FrameKind::Recovery, _)) => "Recovery",
        Ok((FrameKind::Actuation, _)) => "Actuation",
        Ok((FrameKind::Measurement, _)) => "Measurement",
        Ok((FrameKind::Reference, _)) => "Reference",
        Ok((FrameKind::Replan, _)) => "Replan",
        Ok((FrameKind::Heartbeat, _)) => "Heartbeat",
        Err(_) => "unknown",
    }
}

/// The replay, one logged line at a time (sans-IO).
pub struct Replayer<'t, T: Real> {
    tables: &'t PlantTable<'t, T>,
    nodes: Vec<SimNode<'t, T>>,
    /// The log's tick (from its last Sync, unwrapped).
    tick: Option<i64>,
    /// Per node: start-up plan frames of the coordinator still expected on
    /// its own Reference id (N after a Sync that announces a plan, at t0 or
    /// at a restart, until the node's Actuation of that tick).
    start_left: Vec<usize>,
    /// Per node: its Actuation of the last plan's tick is in the log.
    acted: Vec<bool>,
    slots: Vec<BTreeMap<(i64, u32), Slot>>,
    out: Vec<(u16, Vec<u8>)>,
    report: Report,
}

impl<'t, T: Real> Replayer<'t, T> {
    /// Fresh nodes for every subsystem of `tables`, as a run starts them.
    pub fn new(tables: &'t PlantTable<'t, T>, settings: Settings) -> Result<Self, String> {
        let m = tables.subsystems.len();
        let nodes = (0..m)
            .map(|i| {
                SimNode::<T>::new(tables, i, settings)
                    .map_err(|e| format!("subsystem {}: the node cannot be set up: {e}", i + 1))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let report = Report {
            plant: tables.name.to_string(),
            precision: std::any::type_name::<T>().to_string(),
            nodes: (0..m)
                .map(|i| NodeReport {
                    node: i,
                    subsystem: i + 1,
                    ..NodeReport::default()
                })
                .collect(),
            ..Report::default()
        };
        Ok(Replayer {
            tables,
            nodes,
            tick: None,
            start_left: vec![0; m],
            acted: vec![false; m],
            slots: (0..m).map(|_| BTreeMap::new()).collect(),
            out: Vec::new(),
            report,
        })
    }

    /// Who sent a frame with this id, by the protocol's ids. Advances the
    /// start-up plan bookkeeping (so call it once per frame).
    fn sender(&mut self, id: u32) -> Sender {
        let m = self.nodes.len();
        let Ok((kind, node)) = FrameKind::classify(id) else {
            return Sender::Unknown;
        };
        let i = usize::from(node);
        match kind {
            FrameKind::Sync | FrameKind::Recovery | FrameKind::Measurement => Sender::Plant,
            _ if i >= m => Sender::Unknown,
            FrameKind::Reference => match self.start_left.get_mut(i) {
                // the coordinator's plan on the node's own id, before its first
                // step; the node's own stream continues it afterwards
                Some(left) if *left > 0 && !self.acted.get(i).copied().unwrap_or(true) => {
                    *left -= 1;
                    self.report.start_plan_frames += 1;
                    Sender::Plant
                }
                _ => Sender::Node(i),
            },
            FrameKind::Actuation => {
                if let Some(a) = self.acted.get_mut(i) {
                    *a = true;
                }
                Sender::Node(i)
            }
            FrameKind::Replan | FrameKind::Heartbeat => Sender::Node(i),
        }
    }

    /// Poll node `i`, keep what it sent for the comparison.
    fn poll(&mut self, i: usize, deadline: bool) {
        let Some(node) = self.nodes.get_mut(i) else {
            return;
        };
        let out = &mut self.out;
        let stepped = node
            .poll(deadline, &mut |id, data| out.push((id, data.to_vec())))
            .is_some();
        let near = node.tick().map(i64::from);
        if let Some(r) = self.report.nodes.get_mut(i) {
            if stepped {
                r.steps += 1;
                if deadline {
                    r.deadline_steps += 1;
                }
            }
            r.replayed += self.out.len() as u64;
        }
        let tables = self.tables;
        for (id, data) in self.out.drain(..) {
            let id = u32::from(id);
            let tick = match HostFrame::decode(id, &data, tables) {
                Ok(f) => unwrap_tick(f.tick(), near),
                Err(_) => near.unwrap_or(0),
            };
            if let Some(slots) = self.slots.get_mut(i) {
                slots.entry((tick, id)).or_default().replayed.push(data);
            }
        }
    }

    /// The deadline of the tick for every node that has not stepped in it:
    /// the original run's nodes stepped on their deadline before the next
    /// Sync (or the end).
    fn deadline_all(&mut self) {
        for i in 0..self.nodes.len() {
            if self.nodes.get(i).is_some_and(|n| !n.stepped()) {
                self.poll(i, true);
            }
        }
    }

    /// Hand one logged line (1-based `line`) to the replay.
    pub fn feed(&mut self, line: usize, l: &LogLine) {
        self.report.lines = self.report.lines.max(line);
        let f = match &l.frame {
            Received::Frame(f) => f,
            Received::Error(_) => {
                self.report.error_frames += 1;
                return;
            }
        };
        self.report.frames += 1;
        let decoded = HostFrame::decode(f.id, &f.data, self.tables);
        if let Err(e) = &decoded {
            let reason = e.to_string();
            *self.report.rejected.entry(reason.clone()).or_insert(0) += 1;
            if self.report.rejected_frames.len() < LIST_CAP {
                self.report.rejected_frames.push(RejectedFrame {
                    line,
                    id: format!("{:#05x}", f.id),
                    reason,
                });
            }
        }
        let sender = self.sender(f.id);
        match sender {
            Sender::Plant => self.report.plant_frames += 1,
            Sender::Unknown => self.report.unknown_frames += 1,
            Sender::Node(_) => {}
        }
        // A Sync (a valid one: a corrupt Sync started no tick in the run
        // either) closes the tick: the nodes that have not stepped passed
        // their deadline in the original run before it.
        if let Ok(Frame::Sync(s)) = &decoded {
            self.deadline_all();
            if s.flags & SYNC_FLAG_END != 0 {
                self.report.ended = true;
            } else {
                let next = unwrap_tick(s.tick, self.tick);
                if self.tick.is_none_or(|t| next > t) {
                    self.tick = Some(next);
                    self.report.ticks += 1;
                    self.flush(next.saturating_sub(LATE_TICKS));
                }
                if s.flags & SYNC_FLAG_START_PLAN != 0 {
                    let n = self.tables.horizon;
                    // at t0, or a restart later (docs/frames.md, "Start-up"):
                    // the plan frames come before each node's Actuation of this tick
                    for (left, acted) in self.start_left.iter_mut().zip(self.acted.iter_mut()) {
                        *left = n;
                        *acted = false;
                    }
                }
            }
        }
        if let Sender::Node(i) = sender {
            // The node's Actuation on the bus is its step: if the replayed
            // node has not stepped by now, the original stepped on its
            // deadline (with what it had then, not with what came later).
            if let (Ok(Frame::Actuation { frame, .. }), Some(node)) = (&decoded, self.nodes.get(i))
            {
                let same_tick = node.tick().is_some_and(|t| t as u16 == frame.tick);
                if same_tick && !node.stepped() {
                    self.poll(i, true);
                }
            }
            // the tick field; an undecodable frame's raw one (every frame
            // starts with its tick), else the log's tick
            let tick = match &decoded {
                Ok(fr) => unwrap_tick(fr.tick(), self.tick),
                Err(_) => match f.data.get(..2) {
                    Some(&[a, b]) => unwrap_tick(u16::from_le_bytes([a, b]), self.tick),
                    _ => self.tick.unwrap_or(0),
                },
            };
            if let Some(r) = self.report.nodes.get_mut(i) {
                r.logged += 1;
            }
            if let Some(slots) = self.slots.get_mut(i) {
                slots
                    .entry((tick, f.id))
                    .or_default()
                    .logged
                    .push((line, f.data.clone()));
            }
        }
        for i in 0..self.nodes.len() {
            // a node never hears its own frames: the replay produces them
            if sender == Sender::Node(i) {
                continue;
            }
            let Some(node) = self.nodes.get_mut(i) else {
                continue;
            };
            if node.accepts(f.id) {
                node.receive(f.id, &f.data);
                self.poll(i, false);
            }
        }
    }

    /// Compare and forget every slot of a tick below `below`.
    fn flush(&mut self, below: i64) {
        let mut diffs: Vec<Difference> = Vec::new();
        for (i, slots) in self.slots.iter_mut().enumerate() {
            let keep = slots.split_off(&(below, 0));
            let done = std::mem::replace(slots, keep);
            let Some(r) = self.report.nodes.get_mut(i) else {
                continue;
            };
            for ((tick, id), slot) in done {
                let view = |line: Option<usize>, data: &[u8]| FrameView {
                    line,
                    data: hex(data),
                    decoded: Decoded::of(&HostFrame::decode(id, data, self.tables)),
                };
                let n = slot.logged.len().max(slot.replayed.len());
                for k in 0..n {
                    let logged = slot.logged.get(k);
                    let replayed = slot.replayed.get(k);
                    let what = match (logged, replayed) {
                        (Some((_, a)), Some(b)) if a == b => {
                            r.matches += 1;
                            continue;
                        }
                        (Some(_), Some(_)) => {
                            r.mismatches += 1;
                            DiffKind::Mismatch
                        }
                        (Some(_), None) => {
                            r.missing += 1;
                            DiffKind::Missing
                        }
                        (None, Some(_)) => {
                            r.extra += 1;
                            DiffKind::Extra
                        }
                        (None, None) => continue,
                    };
                    diffs.push(Difference {
                        what,
                        tick,
                        node: i,
                        id: format!("{id:#05x}"),
                        kind: kind_name(id).to_string(),
                        logged: logged.map(|(l, d)| view(Some(*l), d)),
                        replayed: replayed.map(|d| view(None, d)),
                    });
                }
            }
        }
        diffs.sort_by(|a, b| (a.tick, a.node, &a.id).cmp(&(b.tick, b.node, &b.id)));
        self.report.differences_total += diffs.len() as u64;
        let room = LIST_CAP.saturating_sub(self.report.differences.len());
        self.report.differences.extend(diffs.into_iter().take(room));
    }

    /// The end of the log: the last tick's deadline, every slot compared.
    pub fn finish(mut self) -> Report {
        self.deadline_all();
        self.flush(i64::MAX);
        for (r, n) in self.report.nodes.iter_mut().zip(&self.nodes) {
            let s = n.stats();
            r.forced = s.forced;
            r.replans = s.replans;
            r.replans_late = s.replans_late;
            r.rx_used = s.used;
            r.rx_ignored = s.ignored;
            r.rx_stale = s.stale;
            r.rx_rejected = s.rejected;
        }
        self.report
    }
}

/// Options of `dswmpc-sim replay`.
#[derive(Debug, Clone)]
pub struct ReplayOptions {
    pub log: PathBuf,
    pub tables: TablesSource,
    /// The nodes in f64 (as a run with `--f64`); default f32.
    pub f64: bool,
    /// Write the full report as JSON (atomically).
    pub out: Option<PathBuf>,
}

/// Replay the log at `path` through `r`; an unreadable or unparseable line is
/// an input error naming the file and the line (`LOG:17: ...`).
fn replay_file<T: Real>(path: &Path, r: &mut Replayer<'_, T>) -> Result<(), AppError> {
    let name = path.display();
    let file = std::fs::File::open(path).map_err(|e| AppError::input(format!("{name}: {e}")))?;
    let mut reader = std::io::BufReader::new(file);
    let mut buf = Vec::new();
    let mut line = 0usize;
    loop {
        buf.clear();
        let n = reader
            .read_until(b'\n', &mut buf)
            .map_err(|e| AppError::io(format!("{name}:{}: {e}", line + 1)))?;
        if n == 0 {
            break;
        }
        line += 1;
        let text = std::str::from_utf8(&buf)
            .map_err(|_| AppError::input(format!("{name}:{line}: not UTF-8 text")))?;
        let text = text.trim();
        if text.is_empty() {
            r.report.lines = line;
            continue;
        }
        let l = parse_line(text).map_err(|e| AppError::input(format!("{name}:{line}: {e}")))?;
        r.feed(line, &l);
    }
    r.report.lines = line;
    Ok(())
}

fn run<T: Real>(
    o: &ReplayOptions,
    tables: &PlantTable<'_, T>,
    precision: &str,
) -> Result<Report, AppError> {
    let mut r = Replayer::new(tables, Settings::default()).map_err(AppError::input)?;
    r.report.log = o.log.display().to_string();
    r.report.precision = precision.to_string();
    replay_file(&o.log, &mut r)?;
    let report = r.finish();
    // nothing replayed would "match" vacuously: a log without a tick is not a run's
    if report.ticks == 0 {
        return Err(AppError::input(format!(
            "{}: no Sync frame in {} lines: not the log of a run",
            o.log.display(),
            report.lines
        )));
    }
    Ok(report)
}

/// `dswmpc-sim replay`: the report (its [`Report::lines`] for stdout; its
/// [`Report::all_match`] decides the exit code).
pub fn replay_command(o: &ReplayOptions) -> Result<Report, AppError> {
    let data = TablesSource::load(&o.tables)?;
    let arena = bumpalo::Bump::new();
    let report = if o.f64 {
        run(o, data.tables_in::<f64>(&arena), "f64")?
    } else {
        run(o, data.tables_in::<f32>(&arena), "f32")?
    };
    if let Some(out) = &o.out {
        let json = serde_json::to_string_pretty(&report)
            .map_err(|e| AppError::io(format!("{}: {e}", out.display())))?;
        crate::paper::write_atomic(out, &format!("{json}\n"))?;
    }
    Ok(report)
}
