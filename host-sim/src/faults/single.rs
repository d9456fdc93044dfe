//! `dswmpc-sim faults SPEC --single`: the exhaustive single-loss runs. The
//! closed loop of the spec's x0 under its own switching signal (or `run`'s
//! random one of the same seed) runs once
//! clean, to count the frames of each kind, and then once per frame of the
//! run with exactly that one frame lost (the k-th frame of its kind that the
//! in-process bus would deliver). Each row of the table is a frame kind: how
//! many of its single losses broke a constraint, left a QP infeasible,
//! stepped on a fallback or raised an alarm.
//!
//! Each frame is also tried late: held back past the deadline of the tick
//! that uses it and delivered after a later Sync (the next one; for a
//! Reference, whose sample is first used at the next tick, the one after),
//! as a frame retransmitted past its deadline would be. Beside the frames,
//! every node is restarted (its memory lost) before every tick but the
//! first, once per run (docs/notes.md, "A restarted node", Lemma 5): away
//! from a topology switch the node rejoins from the windows the plant
//! keeps; at a switch tick or just before it, it also starts that re-plan
//! from the nearest point of T. Both rows count in
//! [`SingleReport::guarantees_hold`], and so does a node left silent at the
//! end of any run.

use super::Target;
use crate::app::{iteration_bound, AppError};
use crate::bus::{Bus, CanFrame, InProcessBus};
use crate::output::summarize;
use crate::plant::Plant;
use crate::record::{RowQp, RowStatus, Run};
use crate::sim::LoopSetup;
use dswmpc_kernel::real::Real;
use serde::Serialize;
use std::fmt::Write as _;

/// The frame kinds a single loss is tried on, in the table's order.
pub const KINDS: [Target; 5] = [
    Target::Sync,
    Target::Measurement,
    Target::Actuation,
    Target::Reference,
    Target::Replan,
];

/// What happens to the one frame a run is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Fault {
    /// Never delivered.
    Lost,
    /// Delivered after the deadline of the tick that uses it: after the next
    /// Sync (a Reference: the Sync after that).
    Late,
    /// Not a frame: one node loses its memory before a tick (a fresh node in
    /// its place), neither a switch tick nor the tick before one.
    Restart,
    /// The same before a switch tick or the tick before one (the node's
    /// re-plan starts from the nearest point of T, not from the plan it lost).
    RestartAtSwitch,
}

impl Fault {
    pub const ALL: [Fault; 2] = [Fault::Lost, Fault::Late];

    pub fn name(self) -> &'static str {
        match self {
            Fault::Lost => "lost",
            Fault::Late => "late",
            Fault::Restart => "restart",
            Fault::RestartAtSwitch => "restart at a switch",
        }
    }
}

/// The in-process bus that loses, or delays past the deadline, the
/// `index`-th delivered frame of `target` (`None`: nothing, and counts the
/// frames of each kind).
pub struct OneLossBus {
    inner: InProcessBus,
    target: Target,
    index: Option<u64>,
    fault: Fault,
    /// The late frame, and the Syncs still to pass before it comes.
    held: Option<CanFrame>,
    syncs_left: usize,
    /// Frames of each of [`KINDS`] delivered or lost so far.
    pub seen: [u64; KINDS.len()],
    /// The id of the frame lost (or delayed), once it was.
    pub lost: Option<u32>,
}

impl OneLossBus {
    pub fn new(target: Target, index: Option<u64>) -> Self {
        Self::with_fault(target, index, Fault::Lost)
    }

    pub fn with_fault(target: Target, index: Option<u64>, fault: Fault) -> Self {
        OneLossBus {
            inner: InProcessBus::new(),
            target,
            index,
            fault,
            held: None,
            syncs_left: 0,
            seen: [0; KINDS.len()],
            lost: None,
        }
    }
}

impl Bus for OneLossBus {
    fn send(&mut self, frame: CanFrame) {
        self.inner.send(frame);
    }

    fn deliver(&mut self) -> Vec<CanFrame> {
        let mut out = Vec::new();
        let mut just_held = false;
        for f in self.inner.deliver() {
            let mut keep = true;
            for (k, kind) in KINDS.iter().enumerate() {
                if kind.hits(f.id) {
                    if *kind == self.target && Some(self.seen[k]) == self.index {
                        keep = false;
                        self.lost = Some(f.id);
                        if self.fault == Fault::Late {
                            self.held = Some(f.clone());
                            self.syncs_left = if *kind == Target::Reference { 2 } else { 1 };
                            just_held = true;
                        }
                    }
                    self.seen[k] += 1;
                }
            }
            if keep {
                out.push(f);
            }
        }
        if self.held.is_some() && !just_held {
            let syncs = out.iter().filter(|f| Target::Sync.hits(f.id)).count();
            self.syncs_left = self.syncs_left.saturating_sub(syncs);
            if self.syncs_left == 0 {
                out.extend(self.held.take());
            }
        }
        out
    }
}

/// One row of the table: the single losses of one frame kind.
#[derive(Debug, Clone, Serialize)]
pub struct KindRow {
    pub kind: Target,
    pub fault: Fault,
    /// Runs: one per frame of this kind in the clean run.
    pub runs: usize,
    /// Runs with a state or input outside X or U, and the violations in all.
    pub runs_violated: usize,
    pub violations: usize,
    /// Runs with an infeasible QP, and such steps in all.
    pub runs_infeasible: usize,
    pub infeasible: usize,
    /// Runs with a step that was not Optimal (a fallback, or no actuation:
    /// the tick whose frame was lost counts).
    pub runs_fallback: usize,
    /// Runs with a Heartbeat alarm.
    pub runs_alarmed: usize,
    /// Runs in which some node was silent at the end ([`Outcome::silent`]).
    pub runs_silent: usize,
    /// The first losses that broke a constraint: (index of the frame of its
    /// kind, CAN id).
    pub violating: Vec<(u64, u32)>,
}

impl KindRow {
    fn empty(kind: Target, fault: Fault) -> Self {
        KindRow {
            kind,
            fault,
            runs: 0,
            runs_violated: 0,
            violations: 0,
            runs_infeasible: 0,
            infeasible: 0,
            runs_fallback: 0,
            runs_alarmed: 0,
            runs_silent: 0,
            violating: Vec::new(),
        }
    }

    /// One run's outcome; `what` names it in the list of violating runs.
    fn add(&mut self, o: Outcome, what: (u64, u32)) {
        self.runs += 1;
        self.violations += o.violations;
        self.runs_violated += usize::from(o.violations > 0);
        self.infeasible += o.infeasible;
        self.runs_infeasible += usize::from(o.infeasible > 0);
        self.runs_fallback += usize::from(o.fallbacks > 0);
        self.runs_alarmed += usize::from(o.alarms > 0);
        self.runs_silent += usize::from(o.silent);
        if o.violations > 0 && self.violating.len() < LISTED {
            self.violating.push(what);
        }
    }
}

/// What one run of the campaign came to.
#[derive(Debug, Clone, Copy)]
struct Outcome {
    violations: usize,
    infeasible: usize,
    fallbacks: usize,
    alarms: usize,
    /// Some node sent no Actuation at either of the last two ticks: it
    /// never came back (a fault that is not recovered, alarmed or not).
    silent: bool,
}

impl Outcome {
    fn of(run: &Run, plant: &Plant, bound: u16) -> Self {
        let sm = summarize(run, plant, bound);
        let infeasible = run
            .rows
            .iter()
            .filter(|r| r.qp_status == RowQp::Infeasible)
            .count();
        let last = run.rows.iter().map(|r| r.t).max().unwrap_or(0);
        let missing = |t: usize, i: usize| {
            run.rows
                .iter()
                .any(|r| r.t == t && r.subsystem == i && r.status == RowStatus::NoActuation)
        };
        let silent =
            last >= 1 && (0..run.dims.len()).any(|i| missing(last, i) && missing(last - 1, i));
        Outcome {
            violations: sm.violations,
            infeasible,
            fallbacks: sm.fallbacks,
            alarms: sm.alarms,
            silent,
        }
    }
}

/// The report of `faults --single`.
#[derive(Debug, Clone, Serialize)]
pub struct SingleReport {
    pub spec: String,
    pub steps: usize,
    pub rows: Vec<KindRow>,
    /// One node restarted before one tick, for every node and tick: away
    /// from the switches ([`Fault::Restart`]), then at a switch tick or the
    /// tick before ([`Fault::RestartAtSwitch`]); the first violating runs
    /// list (tick, node).
    pub restarts: Vec<KindRow>,
    /// Runs of the first restart row with a tick after the restart's (a
    /// restart before the last tick has none to rejoin at), and those in
    /// which the restarted node rejoined from the windows.
    pub rejoin_due: usize,
    pub rejoined: usize,
    /// Restart runs (both rows) in which the plant restarted every node
    /// from a new plan (the restarted node was not let back in).
    pub replanned_all: usize,
}

impl SingleReport {
    /// The table printed by the command.
    pub fn lines(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "single faults on {}: the spec's x0 and switching signal, {} steps; one run per frame of the clean run and fault, that frame lost or late past the deadline",
            self.spec, self.steps
        );
        let _ = writeln!(
            s,
            "{:<17} {:>6} {:>14} {:>10} {:>15} {:>14} {:>13} {:>14}  first violating (index, id)",
            "frame",
            "runs",
            "runs violated",
            "violations",
            "runs infeasible",
            "not Optimal",
            "runs alarmed",
            "silent at end"
        );
        for r in self.rows.iter().chain(&self.restarts) {
            let first: Vec<String> = r
                .violating
                .iter()
                .map(|(k, id)| match r.fault {
                    Fault::Restart | Fault::RestartAtSwitch => format!("(t {k}, node {id})"),
                    _ => format!("({k}, {id:#05x})"),
                })
                .collect();
            let _ = writeln!(
                s,
                "{:<17} {:>6} {:>14} {:>10} {:>15} {:>14} {:>13} {:>14}  {}",
                match r.fault {
                    Fault::Restart => "node restarted".to_string(),
                    Fault::RestartAtSwitch => "restart by switch".to_string(),
                    _ => format!("{} {}", r.kind.name(), r.fault.name()),
                },
                r.runs,
                r.runs_violated,
                r.violations,
                r.runs_infeasible,
                r.runs_fallback,
                r.runs_alarmed,
                r.runs_silent,
                first.join(" ")
            );
        }
        if let Some(r) = self.restarts.first() {
            let _ = writeln!(
                s,
                "node restarted: rejoined from the plant's windows in {} of the {} runs with a tick after the restart ({} in all); every node restarted from a new plan in {} restart runs",
                self.rejoined, self.rejoin_due, r.runs, self.replanned_all
            );
        }
        s
    }

    /// True if no single lost or late frame and no restarted node broke a
    /// constraint, left a QP infeasible or left a node silent at the end.
    pub fn guarantees_hold(&self) -> bool {
        self.rows
            .iter()
            .chain(&self.restarts)
            .all(|r| r.violations == 0 && r.infeasible == 0 && r.runs_silent == 0)
    }
}

/// How many violating losses a row lists.
const LISTED: usize = 8;

/// The runs of one spec's closed loop (`tables` at f32 as the firmware runs
/// them), one per frame of the clean run, in parallel (`parallel::map_ordered`: the
/// table does not depend on the threads); progress on
/// stderr if asked.
pub fn single_losses<T: Real + Sync>(
    spec_name: &str,
    setup: LoopSetup<'_, '_, T>,
    progress: bool,
) -> Result<SingleReport, AppError> {
    let LoopSetup {
        tables,
        plant,
        signal,
        ..
    } = setup;
    let run_with =
        |target: Target, index: Option<u64>, fault: Fault| -> Result<(Run, OneLossBus), AppError> {
            let mut bus = OneLossBus::with_fault(target, index, fault);
            let run = crate::sim::run_nodes("dswmpc", setup, &mut bus, None)
                .map_err(|e| AppError::design(e.to_string()))?;
            Ok((run, bus))
        };
    let (_, clean) = run_with(Target::All, None, Fault::Lost)?;
    let bound = iteration_bound(tables);
    // rows in the table's order: each kind lost, then late
    let rows_of: Vec<(usize, Fault)> = (0..KINDS.len())
        .flat_map(|k| Fault::ALL.map(|f| (k, f)))
        .collect();
    let jobs: Vec<(usize, u64)> = rows_of
        .iter()
        .enumerate()
        .flat_map(|(r, &(k, _))| (0..clean.seen[k]).map(move |i| (r, i)))
        .collect();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results = dswmpc_host::parallel::map_ordered(&jobs, &|&(r, i)| {
        let (k, fault) = rows_of[r];
        let r = run_with(KINDS[k], Some(i), fault)
            .map(|(run, bus)| (Outcome::of(&run, plant, bound), bus.lost));
        let j = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        if progress && j.is_multiple_of(100) {
            eprintln!("faults --single: {j}/{} runs", jobs.len());
        }
        r
    });
    let mut rows: Vec<KindRow> = rows_of
        .iter()
        .map(|&(k, fault)| KindRow::empty(KINDS[k], fault))
        .collect();
    for (&(k, i), r) in jobs.iter().zip(results) {
        let (outcome, lost) = r?;
        rows[k].add(outcome, (i, lost.unwrap_or(0)));
    }
    let (restarts, rejoin_due, rejoined, replanned_all) = restart_runs(setup, bound)?;
    Ok(SingleReport {
        spec: spec_name.to_string(),
        steps: signal.len(),
        rows,
        restarts,
        rejoin_due,
        rejoined,
        replanned_all,
    })
}

/// The loop once per (tick, node) with that node restarted before that tick:
/// the rows away from the switches and by them, how many runs of the first
/// had a tick to rejoin at and rejoined, and how many runs restarted every
/// node from a new plan.
fn restart_runs<T: Real + Sync>(
    setup: LoopSetup<'_, '_, T>,
    bound: u16,
) -> Result<(Vec<KindRow>, usize, usize, usize), AppError> {
    let LoopSetup {
        tables,
        plant,
        signal,
        ..
    } = setup;
    let m = tables.subsystems.len();
    let jobs: Vec<(usize, usize)> = (1..signal.len())
        .flat_map(|t| (0..m).map(move |i| (t, i)))
        .collect();
    let results = dswmpc_host::parallel::map_ordered(&jobs, &|&(tick, node)| {
        let mut lp = crate::sim::NodeLoop::of(
            "dswmpc",
            setup,
            dswmpc_kernel::controller::Settings::default(),
        )
        .map_err(|e| AppError::design(e.to_string()))?;
        let mut bus = InProcessBus::new();
        for t in 0..signal.len() {
            if t == tick {
                lp.restart_node(node)
                    .map_err(|e| AppError::design(e.to_string()))?;
            }
            lp.step(signal.at(t), &mut bus, &mut None)
                .map_err(|e| AppError::design(e.to_string()))?;
        }
        let rejoined = lp.node(node).is_some_and(|n| n.stats().rejoins > 0);
        let all = (0..m).any(|i| lp.node(i).is_some_and(|n| n.stats().restarts > 0));
        let run = lp.finish();
        Ok::<_, AppError>((Outcome::of(&run, plant, bound), rejoined, all))
    });
    let mut away = KindRow::empty(Target::All, Fault::Restart);
    let mut by = KindRow::empty(Target::All, Fault::RestartAtSwitch);
    let (mut due, mut rejoins, mut replanned) = (0, 0, 0);
    let switch_at = |t: usize| t > 0 && t < signal.len() && signal.at(t) != signal.at(t - 1);
    for (&(tick, node), r) in jobs.iter().zip(results) {
        let (outcome, rejoined, all) = r?;
        replanned += usize::from(all);
        let row = if switch_at(tick) || switch_at(tick + 1) {
            &mut by
        } else {
            due += usize::from(tick + 1 < signal.len());
            rejoins += usize::from(rejoined);
            &mut away
        };
        row.add(outcome, (tick as u64, node as u32 + 1));
    }
    Ok((vec![away, by], due, rejoins, replanned))
}

/// `dswmpc-sim faults SPEC --single`: the spec's x0 (a spec without one is
/// refused) under its own switching signal, or else the random one that
/// `run --seed SEED` draws, for `steps` steps.
pub fn single_command(
    spec_path: &std::path::Path,
    steps: usize,
    seed: u64,
    progress: bool,
) -> Result<SingleReport, AppError> {
    // the spec, signal and x0 exactly as `run` reads them
    let mut o = crate::app::RunOptions::new(spec_path, std::path::PathBuf::new());
    o.steps = steps;
    o.seed = seed;
    let crate::app::Inputs { spec, signal, x0 } = crate::app::read_inputs(&o)?;
    let data = crate::app::design(&spec, progress)?.lowered.plant;
    let arena = bumpalo::Bump::new();
    let tables = data.tables_in::<f32>(&arena);
    let plan =
        dswmpc_host::startup::plan(tables, signal.at(0), &x0, tables.dwell_time).map_err(|e| {
            AppError::design(format!(
                "{}: the spec's x0 has no start-up plan: {e}",
                spec_path.display()
            ))
        })?;
    let plant = Plant::new(&spec);
    let setup = LoopSetup {
        tables,
        plant: &plant,
        signal: &signal,
        x0: &x0,
        start: Some(&plan),
    };
    single_losses(&spec.name, setup, progress)
}
