//! `dswmpc-sim montecarlo`: the guarantee runs. Many closed loops, each with a
//! seeded random admissible switching signal and a random initial state from
//! the set where DSwMPC can start, counting every constraint violation,
//! infeasible QP and fallback.
//!
//! Each run r draws from its own seed (derived from --seed and r, so a run is
//! reproducible alone and the report does not depend on the thread count):
//! - the switching signal, [`Signal::random_with`] over `steps` steps, with a
//!   switch probability past the dwell time of 1 (as often as allowed), 0.5
//!   or 0.2 in turn;
//! - x(0) uniformly in the product of the X_i, by rejection: a draw is kept if
//!   the coupled start-up plan ([`dswmpc_host::startup::plan`]) exists for it, i.e.
//!   if every node's first QP is feasible. The acceptance rate is reported.
//!
//! The nodes then run as in `dswmpc-sim run` (kernel nodes on the in-process
//! bus, f32 unless --f64). A failing run is written out (with --out) as an x0
//! file and a switching file that `dswmpc-sim run` replays.

use crate::app::{iteration_bound, AppError};
use crate::bus::InProcessBus;
use crate::output::summarize;
use crate::plant::Plant;
use crate::signal::Signal;
use crate::stability::Stability;
use dswmpc_codegen::spec::Spec;
use dswmpc_host::startup::StartPlan;
use dswmpc_kernel::real::Real;
use dswmpc_kernel::tables::PlantTable;
use nalgebra::DVector;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use serde::Serialize;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// A run converges if the infinity norm of the whole state at its last step
/// is below this.
pub const CONVERGED: f64 = 1e-2;

/// Draws of x(0) per run before giving up.
const MAX_DRAWS: usize = 100_000;

/// Switch probabilities past the dwell time, used in turn.
const SWITCH_P: [f64; 3] = [1.0, 0.5, 0.2];

/// Options of `montecarlo`.
#[derive(Debug, Clone)]
pub struct McOptions {
    pub spec: PathBuf,
    pub runs: usize,
    pub seed: u64,
    pub steps: usize,
    pub f64: bool,
    pub threads: usize,
    pub out: Option<PathBuf>,
    pub progress: bool,
    /// The nodes' QP iteration cap, below the tables' bound (`None`: the
    /// bound): how often the cap is hit and what it costs.
    pub max_iterations: Option<u16>,
    /// Every other run starts on the boundary of the start set.
    pub boundary: bool,
}

/// One run that broke a guarantee, with what replays it.
#[derive(Debug, Clone, Serialize)]
pub struct Failure {
    pub run: usize,
    pub violations: usize,
    pub infeasible: usize,
    pub fallbacks: usize,
    pub alarms: usize,
    /// Checks of the stability witness that failed (decrease and jump).
    pub stability_failed: usize,
    pub final_norm: f64,
    /// `subsystem,x1..xn` rows (the --x0 file of `dswmpc-sim run`).
    pub x0_csv: String,
    /// `t,mode` rows (the --switching file).
    pub switching_csv: String,
}

/// The figures of a Monte Carlo campaign (montecarlo.json).
#[derive(Debug, Clone, Serialize)]
pub struct McReport {
    pub spec: String,
    pub seed: u64,
    pub runs: usize,
    pub steps_per_run: usize,
    /// Subsystem-steps simulated.
    pub subsystem_steps: usize,
    /// Topology switches over all runs.
    pub switches: usize,
    /// Draws of x(0) made, and the fraction kept (the start set's share of X).
    pub x0_draws: usize,
    pub acceptance: f64,
    pub violations: usize,
    pub infeasible: usize,
    pub fallbacks: usize,
    /// Re-plans at switches (subsystem-steps), and Heartbeat alarms.
    pub replans: usize,
    pub alarms: usize,
    /// Runs with the final state's infinity norm below [`CONVERGED`].
    pub converged: usize,
    pub max_final_norm: f64,
    pub max_iterations: u16,
    pub iteration_bound: u16,
    /// The cap in force (the bound unless --max-iterations, which may also
    /// lie above it), and the subsystem-steps whose QP hit it.
    pub cap: u16,
    pub cap_hits: usize,
    /// The state square errors summed over every run (the closed loop's
    /// cost, as the paper's Table 2 counts it).
    pub sse: f64,
    /// The stability witness over every run (`crate::stability`).
    pub stability: Stability,
    pub seconds: f64,
    pub failures: Vec<Failure>,
}

impl McReport {
    /// True if no run violated a constraint, met an infeasible QP, fell back,
    /// raised an alarm or failed a check of the stability witness.
    pub fn guarantees_hold(&self) -> bool {
        if self.cap < self.iteration_bound {
            // a cap forced below the bound makes fallbacks (and what follows
            // from them) the thing measured: only the constraints are kept
            return self.violations == 0 && self.infeasible == 0;
        }
        self.violations == 0
            && self.infeasible == 0
            && self.fallbacks == 0
            && self.alarms == 0
            && self.stability.holds()
    }

    /// The report as lines to print.
    pub fn lines(&self) -> String {
        format!(
            "montecarlo {}: {} runs x {} steps (seed {}), {} topology switches\n\
             x(0) drawn uniformly in X, kept where the start-up plan exists: {} draws, {:.1}% kept\n\
             constraint violations {}  infeasible QPs {}  fallbacks {}  alarms {}  (re-plans {})\n\
             converged (final |x|inf < {CONVERGED:e}) {} of {}, largest final |x|inf {:.2e}\n\
             {}\n\
             max QP iterations {} (bound {}); cap {}: hit at {} of {} subsystem-steps; summed SSE {:.6}, {:.1} s",
            self.spec,
            self.runs,
            self.steps_per_run,
            self.seed,
            self.switches,
            self.x0_draws,
            100.0 * self.acceptance,
            self.violations,
            self.infeasible,
            self.fallbacks,
            self.alarms,
            self.replans,
            self.converged,
            self.runs,
            self.max_final_norm,
            self.stability.line(),
            self.max_iterations,
            self.iteration_bound,
            self.cap,
            self.cap_hits,
            self.subsystem_steps,
            self.sse,
            self.seconds
        )
    }
}

/// The seed of run r: a SplitMix64 step of (seed, r), so that neighbouring runs
/// get unrelated streams.
fn run_seed(seed: u64, r: usize) -> u64 {
    let mut z = seed ^ (r as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

struct Outcome {
    draws: usize,
    switches: usize,
    violations: usize,
    infeasible: usize,
    fallbacks: usize,
    replans: usize,
    alarms: usize,
    final_norm: f64,
    max_iterations: u16,
    cap_hits: usize,
    sse: f64,
    stability: Stability,
    failure: Option<Failure>,
}

fn one_run<'t, T: Real>(
    spec: &Spec,
    tables: &'t PlantTable<'t, T>,
    plant: &Plant,
    o: &McOptions,
    r: usize,
) -> Result<Outcome, AppError> {
    // two independent streams per run: the signal's and the initial states'
    let seed = run_seed(o.seed, r);
    let signal = Signal::random_with(spec, o.steps, seed, None, SWITCH_P[r % SWITCH_P.len()]);
    let (x0, start, draws) = draw_start(spec, tables, signal.at(0), run_seed(seed, usize::MAX))
        .map_err(|e| AppError::design(format!("run {r}: {e}")))?;
    // with --boundary, every other run starts at the edge of the start set
    let (x0, start) = if o.boundary && r % 2 == 1 {
        boundary_start(tables, signal.at(0), &x0).unwrap_or((x0, start))
    } else {
        (x0, start)
    };
    let mut bus = InProcessBus::new();
    let settings = dswmpc_kernel::controller::Settings {
        max_iterations: o.max_iterations,
        ..Default::default()
    };
    let run = crate::sim::run_nodes_with(
        "dswmpc",
        crate::sim::LoopSetup {
            tables,
            plant,
            signal: &signal,
            x0: &x0,
            start: Some(&start),
        },
        &mut bus,
        None,
        settings,
    )
    .map_err(AppError::design)?;
    let s = summarize(&run, plant, iteration_bound(tables));
    let cap_hits = run
        .rows
        .iter()
        .filter(|row| row.qp_status == crate::record::RowQp::IterationCap)
        .count();
    let stability = run.stability.clone().unwrap_or_default();
    let stability_failed = stability.decrease_failed + stability.jumps_failed;
    let broke = s.violations + s.infeasible + s.fallbacks + s.alarms + stability_failed > 0;
    let failure = broke.then(|| Failure {
        run: r,
        violations: s.violations,
        infeasible: s.infeasible,
        fallbacks: s.fallbacks,
        alarms: s.alarms,
        stability_failed,
        final_norm: s.final_norm,
        x0_csv: crate::inputs::x0_csv(&x0),
        switching_csv: signal.to_csv(spec),
    });
    Ok(Outcome {
        draws,
        // switches() lists the initial topology at t = 0 too
        switches: signal.switches().len().saturating_sub(1),
        violations: s.violations,
        infeasible: s.infeasible,
        fallbacks: s.fallbacks,
        replans: s.replans,
        alarms: s.alarms,
        final_norm: s.final_norm,
        max_iterations: s.max_iterations,
        cap_hits,
        sse: s.sse.total,
        stability,
        failure,
    })
}

/// x(0) drawn uniformly in the product of the X_i (seeded) until the coupled
/// start-up plan in `topology` exists for it: the state, its plan, the draws.
pub fn draw_start<T: Real>(
    spec: &Spec,
    tables: &PlantTable<T>,
    topology: usize,
    seed: u64,
) -> Result<(Vec<DVector<f64>>, StartPlan, usize), String> {
    let mut rng = Pcg64::seed_from_u64(seed);
    let boxes = dswmpc_codegen::startup::StateBoxes::of(spec);
    for draws in 1..=MAX_DRAWS {
        let x0 = boxes.point(|| rng.random::<f64>());
        if let Ok(p) = dswmpc_host::startup::plan(tables, topology, &x0, tables.dwell_time) {
            return Ok((x0, p, draws));
        }
    }
    Err(format!(
        "{}: no initial state in {MAX_DRAWS} draws from which DSwMPC can start (the start set is empty or tiny)",
        spec.file
    ))
}

/// The seed of run r of a campaign seeded with `seed` (see [`run_seed`]).
pub fn campaign_seed(seed: u64, r: usize) -> u64 {
    run_seed(seed, r)
}

/// The edge of the start set along the ray of `x0` (a point with a start-up
/// plan in `topology`): x(0) pushed out along its ray from the origin by
/// bisection, to within 1% of the last scaling with a plan (uniform draws
/// rarely come near it). None if `x0` itself has no plan.
pub fn boundary_start<T: Real>(
    tables: &PlantTable<T>,
    topology: usize,
    x0: &[DVector<f64>],
) -> Option<(Vec<DVector<f64>>, StartPlan)> {
    let feasible = |lambda: f64| {
        let x: Vec<DVector<f64>> = x0.iter().map(|v| v * lambda).collect();
        dswmpc_host::startup::plan(tables, topology, &x, tables.dwell_time)
            .ok()
            .map(|p| (x, p))
    };
    let mut best = feasible(1.0)?;
    let (mut lo, mut hi) = (1.0f64, 2.0f64);
    while let Some(found) = feasible(hi) {
        best = found;
        lo = hi;
        hi *= 2.0;
        if hi > 64.0 {
            break;
        }
    }
    while hi - lo > 0.01 * lo {
        let mid = 0.5 * (lo + hi);
        match feasible(mid) {
            Some(found) => {
                best = found;
                lo = mid;
            }
            None => hi = mid,
        }
    }
    Some(best)
}

fn campaign<'t, T: Real + Sync>(
    spec: &Spec,
    tables: &'t PlantTable<'t, T>,
    o: &McOptions,
) -> Result<Vec<Outcome>, AppError> {
    let next = AtomicUsize::new(0);
    let bar = o.progress.then(|| {
        let b = indicatif::ProgressBar::new(o.runs as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{msg} [{bar:40}] {pos}/{len} runs, {eta} left",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b.set_message(format!("montecarlo {}", spec.name));
        b
    });
    let threads = o.threads.max(1);
    let results: Vec<Result<Vec<(usize, Outcome)>, AppError>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(|| {
                    let plant = Plant::new(spec);
                    let mut mine = Vec::new();
                    loop {
                        let r = next.fetch_add(1, Ordering::Relaxed);
                        if r >= o.runs {
                            break;
                        }
                        mine.push((r, one_run(spec, tables, &plant, o, r)?));
                        if let Some(b) = &bar {
                            b.inc(1);
                        }
                    }
                    Ok(mine)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(AppError::design("a Monte Carlo worker panicked")))
            })
            .collect()
    });
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let mut all = Vec::with_capacity(o.runs);
    for r in results {
        all.extend(r?);
    }
    all.sort_by_key(|(r, _)| *r);
    Ok(all.into_iter().map(|(_, o)| o).collect())
}

/// Run the campaign; the report (also written to DIR/montecarlo.json and the
/// failing runs to DIR/failures/ with --out).
pub fn montecarlo_command(o: &McOptions) -> Result<McReport, AppError> {
    if let Some(out) = &o.out {
        crate::output::check_output_dir(out)?;
    }
    if o.runs == 0 || o.steps == 0 {
        return Err(AppError::input("--runs and --steps must be at least 1"));
    }
    if o.max_iterations == Some(0) {
        return Err(AppError::input("--max-iterations must be at least 1"));
    }
    let spec =
        dswmpc_codegen::spec::read_spec(&o.spec).map_err(|e| AppError::input(e.to_string()))?;
    let data = crate::app::design(&spec, o.progress)?.lowered.plant;
    let t0 = Instant::now();
    let arena = bumpalo::Bump::new();
    let (outcomes, bound) = if o.f64 {
        let t = data.tables_in::<f64>(&arena);
        (campaign(&spec, t, o)?, iteration_bound(t))
    } else {
        let t = data.tables_in::<f32>(&arena);
        (campaign(&spec, t, o)?, iteration_bound(t))
    };
    let draws: usize = outcomes.iter().map(|x| x.draws).sum();
    let report = McReport {
        spec: spec.name.clone(),
        seed: o.seed,
        runs: o.runs,
        steps_per_run: o.steps,
        subsystem_steps: o.runs * o.steps * spec.subsystems.len(),
        switches: outcomes.iter().map(|x| x.switches).sum(),
        x0_draws: draws,
        acceptance: o.runs as f64 / draws.max(1) as f64,
        violations: outcomes.iter().map(|x| x.violations).sum(),
        infeasible: outcomes.iter().map(|x| x.infeasible).sum(),
        fallbacks: outcomes.iter().map(|x| x.fallbacks).sum(),
        replans: outcomes.iter().map(|x| x.replans).sum(),
        alarms: outcomes.iter().map(|x| x.alarms).sum(),
        converged: outcomes.iter().filter(|x| x.final_norm < CONVERGED).count(),
        max_final_norm: outcomes.iter().map(|x| x.final_norm).fold(0.0, f64::max),
        max_iterations: outcomes.iter().map(|x| x.max_iterations).max().unwrap_or(0),
        iteration_bound: bound,
        cap: o.max_iterations.unwrap_or(bound),
        cap_hits: outcomes.iter().map(|x| x.cap_hits).sum(),
        sse: outcomes.iter().map(|x| x.sse).sum(),
        stability: outcomes.iter().map(|x| &x.stability).collect(),
        seconds: t0.elapsed().as_secs_f64(),
        failures: outcomes.into_iter().filter_map(|x| x.failure).collect(),
    };
    if let Some(out) = &o.out {
        crate::output::write_campaign(&report, out)?;
    }
    Ok(report)
}

impl crate::output::ReplayCases for McReport {
    const FILE: &'static str = "montecarlo.json";
    fn cases(&self) -> Vec<(String, &str, &str)> {
        self.failures
            .iter()
            .map(|f| {
                (
                    format!("failures/run-{}", f.run),
                    f.x0_csv.as_str(),
                    f.switching_csv.as_str(),
                )
            })
            .collect()
    }
}
