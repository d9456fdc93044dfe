//! `dswmpc-sim faults`: the fault campaign. The closed loop of the kernel
//! nodes on the in-process bus with frames of one kind dropped, corrupted
//! (one payload bit flipped: the CRC must catch it) or duplicated, each with
//! probability p, independently per frame and seeded; for each kind, fault
//! and rate, the same runs (common random numbers: each run's switching signal
//! and start state are those of `montecarlo`'s run of the same seed), counted
//! as `montecarlo` counts them.
//!
//! It measures the fault model of docs/bus.md: which losses the guarantees
//! survive (the fallbacks of the kernel and the plant keep every constraint)
//! and from which rate they break. The in-process bus has no clock: a frame
//! lost is late for good, the nodes step on the deadline (after the rounds
//! of delivery), as a node process does on its timer.

pub mod single;

use crate::app::{iteration_bound, AppError};
use crate::bus::{Bus, CanFrame, InProcessBus};
use crate::montecarlo::{campaign_seed, draw_start};
use crate::output::summarize;
use crate::plant::Plant;
use crate::record::RowStatus;
use crate::signal::Signal;
use dswmpc_host::startup::StartPlan;
use dswmpc_kernel::frames::FrameKind;
use dswmpc_kernel::real::Real;
use dswmpc_kernel::tables::PlantTable;
use nalgebra::DVector;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Which frames a fault hits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Target {
    Sync,
    Measurement,
    Actuation,
    Reference,
    Replan,
    /// Every frame.
    All,
}

impl Target {
    pub const ALL: [Target; 6] = [
        Target::Sync,
        Target::Measurement,
        Target::Actuation,
        Target::Reference,
        Target::Replan,
        Target::All,
    ];

    pub(crate) fn hits(self, id: u32) -> bool {
        let Ok((kind, _)) = FrameKind::classify(id) else {
            return false;
        };
        match self {
            Target::All => true,
            Target::Sync => kind == FrameKind::Sync,
            Target::Measurement => kind == FrameKind::Measurement,
            Target::Actuation => kind == FrameKind::Actuation,
            Target::Reference => kind == FrameKind::Reference,
            Target::Replan => kind == FrameKind::Replan,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Target::Sync => "Sync",
            Target::Measurement => "Measurement",
            Target::Actuation => "Actuation",
            Target::Reference => "Reference",
            Target::Replan => "Replan",
            Target::All => "all frames",
        }
    }
}

/// What happens to a frame that is hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Fault {
    Drop,
    /// One payload bit flipped.
    Corrupt,
    /// Delivered twice.
    Duplicate,
}

impl Fault {
    pub const ALL: [Fault; 3] = [Fault::Drop, Fault::Corrupt, Fault::Duplicate];

    pub fn name(self) -> &'static str {
        match self {
            Fault::Drop => "drop",
            Fault::Corrupt => "corrupt",
            Fault::Duplicate => "duplicate",
        }
    }
}

/// The in-process bus with one fault injected at a rate.
pub struct FaultyBus {
    inner: InProcessBus,
    rng: Pcg64,
    target: Target,
    fault: Fault,
    rate: f64,
    /// Frames the fault hit.
    pub hit: u64,
}

impl FaultyBus {
    pub fn new(target: Target, fault: Fault, rate: f64, seed: u64) -> Self {
        FaultyBus {
            inner: InProcessBus::new(),
            rng: Pcg64::seed_from_u64(seed),
            target,
            fault,
            rate,
            hit: 0,
        }
    }
}

impl Bus for FaultyBus {
    fn send(&mut self, frame: CanFrame) {
        self.inner.send(frame);
    }

    fn deliver(&mut self) -> Vec<CanFrame> {
        let mut out = Vec::new();
        for mut f in self.inner.deliver() {
            if !self.target.hits(f.id) || self.rng.random::<f64>() >= self.rate {
                out.push(f);
                continue;
            }
            self.hit += 1;
            match self.fault {
                Fault::Drop => {}
                Fault::Corrupt => {
                    if !f.data.is_empty() {
                        let bit = self.rng.random_range(0..f.data.len() * 8);
                        f.data[bit / 8] ^= 1 << (bit % 8);
                    }
                    out.push(f);
                }
                Fault::Duplicate => {
                    out.push(f.clone());
                    out.push(f);
                }
            }
        }
        out
    }
}

/// Options of `faults`.
#[derive(Debug, Clone)]
pub struct FaultOptions {
    pub spec: PathBuf,
    pub runs: usize,
    pub seed: u64,
    pub steps: usize,
    pub rates: Vec<f64>,
    pub targets: Vec<Target>,
    pub faults: Vec<Fault>,
    pub threads: usize,
    pub progress: bool,
}

/// One cell of the campaign: a target, a fault, a rate, over every run.
#[derive(Debug, Clone, Serialize)]
pub struct Cell {
    pub target: Target,
    pub fault: Fault,
    pub rate: f64,
    pub runs: usize,
    pub frames_hit: u64,
    /// Runs with a state or input outside X or U, and the violations in all.
    pub runs_violated: usize,
    pub violations: usize,
    /// Steps that were not Optimal (fallbacks, no actuation), in all.
    pub fallback_steps: usize,
    /// Steps whose Actuation did not reach the plant (the plant replaced the
    /// input from the node's packet, docs/notes.md, "Single faults").
    pub missing_inputs: usize,
    pub steps: usize,
}

/// The campaign's report.
#[derive(Debug, Clone, Serialize)]
pub struct FaultReport {
    pub spec: String,
    pub runs: usize,
    pub steps: usize,
    pub seed: u64,
    pub cells: Vec<Cell>,
}

impl FaultReport {
    /// The table printed by the command.
    pub fn lines(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "faults on {}: {} runs of {} steps per cell (seed {}; each run's signal and start as montecarlo's)",
            self.spec, self.runs, self.steps, self.seed
        );
        let _ = writeln!(
            s,
            "{:<12} {:<9} {:>6} {:>9} {:>13} {:>10} {:>11} {:>12}",
            "frames",
            "fault",
            "rate",
            "hit",
            "runs violated",
            "violations",
            "fallback %",
            "inputs replaced"
        );
        for c in &self.cells {
            let _ = writeln!(
                s,
                "{:<12} {:<9} {:>6.3} {:>9} {:>13} {:>10} {:>11.2} {:>12}",
                c.target.name(),
                c.fault.name(),
                c.rate,
                c.frames_hit,
                format!("{}/{}", c.runs_violated, c.runs),
                c.violations,
                100.0 * c.fallback_steps as f64 / c.steps.max(1) as f64,
                c.missing_inputs
            );
        }
        s
    }

    /// True if no cell broke a constraint.
    pub fn constraints_hold(&self) -> bool {
        self.cells.iter().all(|c| c.violations == 0)
    }
}

struct Case {
    signal: Signal,
    x0: Vec<DVector<f64>>,
    plan: StartPlan,
}

fn cell<T: Real>(
    tables: &PlantTable<'_, T>,
    plant: &Plant,
    cases: &[Case],
    (target, fault, rate): (Target, Fault, f64),
    seed: u64,
) -> Result<Cell, AppError> {
    let mut c = Cell {
        target,
        fault,
        rate,
        runs: cases.len(),
        frames_hit: 0,
        runs_violated: 0,
        violations: 0,
        fallback_steps: 0,
        missing_inputs: 0,
        steps: 0,
    };
    for (r, case) in cases.iter().enumerate() {
        let mut bus = FaultyBus::new(target, fault, rate, campaign_seed(seed ^ 0xFA17, r));
        let run = crate::sim::run_nodes(
            "dswmpc",
            crate::sim::LoopSetup {
                tables,
                plant,
                signal: &case.signal,
                x0: &case.x0,
                start: Some(&case.plan),
            },
            &mut bus,
            None,
        )
        .map_err(|e| AppError::design(e.to_string()))?;
        let s = summarize(&run, plant, iteration_bound(tables));
        c.frames_hit += bus.hit;
        c.violations += s.violations;
        c.runs_violated += usize::from(s.violations > 0);
        c.fallback_steps += s.fallbacks;
        c.missing_inputs += run
            .rows
            .iter()
            .filter(|r| r.status == RowStatus::NoActuation)
            .count();
        c.steps += run.rows.len();
    }
    Ok(c)
}

/// `dswmpc-sim faults`.
pub fn faults_command(o: &FaultOptions) -> Result<FaultReport, AppError> {
    if o.runs == 0 || o.steps == 0 {
        return Err(AppError::input("--runs and --steps must be at least 1"));
    }
    if let Some(r) = o.rates.iter().find(|r| !(0.0..=1.0).contains(*r)) {
        return Err(AppError::input(format!(
            "--rates: {r} is not a probability"
        )));
    }
    let spec =
        dswmpc_codegen::spec::read_spec(&o.spec).map_err(|e| AppError::input(e.to_string()))?;
    let data = crate::app::design(&spec, o.progress)?.lowered.plant;
    let arena = bumpalo::Bump::new();
    let tables = data.tables_in::<f32>(&arena);
    let plant = Plant::new(&spec);
    let cases: Vec<Case> = (0..o.runs)
        .map(|r| {
            let seed = campaign_seed(o.seed, r);
            let signal = Signal::random_with(&spec, o.steps, seed, None, 1.0);
            let (x0, plan, _) =
                draw_start(&spec, tables, signal.at(0), campaign_seed(seed, usize::MAX))
                    .map_err(AppError::design)?;
            Ok(Case { signal, x0, plan })
        })
        .collect::<Result<_, AppError>>()?;
    let mut jobs = Vec::new();
    for &t in &o.targets {
        for &f in &o.faults {
            for &p in &o.rates {
                jobs.push((t, f, p));
            }
        }
    }
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results = std::sync::Mutex::new((0..jobs.len()).map(|_| None).collect::<Vec<_>>());
    std::thread::scope(|s| {
        for _ in 0..o.threads.max(1) {
            s.spawn(|| loop {
                let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(&job) = jobs.get(k) else { break };
                let r = cell(tables, &plant, &cases, job, o.seed);
                if o.progress {
                    eprintln!(
                        "faults: {} {} at {} done ({}/{})",
                        job.0.name(),
                        job.1.name(),
                        job.2,
                        k + 1,
                        jobs.len()
                    );
                }
                if let Ok(mut v) = results.lock() {
                    v[k] = Some(r);
                }
            });
        }
    });
    let cells = results
        .into_inner()
        .map_err(|_| AppError::design("a worker of the campaign panicked"))?
        .into_iter()
        .map(|c| c.unwrap_or_else(|| Err(AppError::design("a cell of the campaign did not run"))))
        .collect::<Result<Vec<Cell>, AppError>>()?;
    Ok(FaultReport {
        spec: spec.name.clone(),
        runs: o.runs,
        steps: o.steps,
        seed: o.seed,
        cells,
    })
}
