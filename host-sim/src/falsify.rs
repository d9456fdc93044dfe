//! `dswmpc-sim falsify`: an adversarial search for a switching signal that
//! breaks a guarantee, where `montecarlo` draws signals at random.
//!
//! Each start r takes a start topology (all of them in turn) and an initial
//! state on the boundary of the start set (a uniform draw in X with a start-up
//! plan, pushed out along its ray, [`crate::montecarlo::boundary_start`]). The
//! closed loop then runs as in `dswmpc-sim run` (kernel nodes on the
//! in-process bus), and at every admissible instant (the dwell time held) the
//! search tries each choice, staying or switching to each successor of the
//! mode graph, on a copy of the whole loop for `lookahead` ticks, and keeps
//! the choice whose QPs come nearest to infeasible. Three policies per start:
//! - `greedy`: the nearest-to-infeasible choice among staying and switching;
//! - `earliest`: always switch at the earliest admissible instant, to the
//!   nearest-to-infeasible successor;
//! - `costly`: always switch at the earliest admissible instant, to the
//!   successor whose summed plan cost is largest after the lookahead: an
//!   attack on the part of the stability argument that is not proved (that
//!   the switches do not keep the cost up, docs/notes.md), which the
//!   stability witness judges.
//!
//! Nearness to infeasibility is the depth of a QP's feasible set: the largest
//! r with A z + r |a_i| <= b for some z (the radius of the largest ball in the
//! feasible set, an LP by Clarabel; negative if the QP is infeasible), the
//! smallest over the nodes and the lookahead ticks. The report gives the
//! smallest depth met and counts every violation, infeasible QP, fallback and
//! alarm; a failing run is written out (with --out) as files that `dswmpc-sim
//! run --x0 --switching` replays.

use crate::app::{iteration_bound, AppError};
use crate::bus::InProcessBus;
use crate::montecarlo::boundary_start;
use crate::output::summarize;
use crate::plant::Plant;
use crate::signal::Signal;
use crate::sim::NodeLoop;
use crate::stability::Stability;
use dswmpc_codegen::spec::Spec;
use dswmpc_kernel::real::Real;
use dswmpc_kernel::tables::PlantTable;
use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use serde::Serialize;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Draws of a ray per start before giving up.
const MAX_DRAWS: usize = 100_000;

/// Options of `falsify`.
#[derive(Debug, Clone)]
pub struct FalsifyOptions {
    pub spec: PathBuf,
    /// Initial states tried (each with every policy).
    pub starts: usize,
    pub seed: u64,
    pub steps: usize,
    /// Ticks each choice is simulated ahead before it is judged.
    pub lookahead: usize,
    /// Successor topologies judged per admissible instant; where the mode
    /// graph offers more, a seeded random sample of this many (a beam).
    pub max_choices: usize,
    pub threads: usize,
    pub out: Option<PathBuf>,
    pub progress: bool,
    /// Fault injection: cap the nodes' QP iterations (default: the tables'
    /// bound). A cap below what the QPs need makes them fall back, and the
    /// falsifier must report it.
    pub max_iterations: Option<u16>,
}

/// The search policies (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Policy {
    Greedy = 0,
    Earliest = 1,
    Costly = 2,
}

impl Policy {
    /// Every policy, in the order of a start's runs.
    pub const ALL: [Policy; 3] = [Policy::Greedy, Policy::Earliest, Policy::Costly];
}

/// One run that broke a guarantee, with what replays it.
#[derive(Debug, Clone, Serialize)]
pub struct Counterexample {
    pub start: usize,
    pub policy: Policy,
    pub violations: usize,
    pub infeasible: usize,
    pub fallbacks: usize,
    pub alarms: usize,
    /// Checks of the stability witness that failed (decrease and jump).
    pub stability_failed: usize,
    /// `subsystem,x1..xn` rows (the --x0 file of `dswmpc-sim run`).
    pub x0_csv: String,
    /// `t,mode` rows (the --switching file).
    pub switching_csv: String,
}

/// The figures of a search (falsify.json).
#[derive(Debug, Clone, Serialize)]
pub struct FalsifyReport {
    pub spec: String,
    pub seed: u64,
    pub starts: usize,
    pub runs: usize,
    pub steps_per_run: usize,
    pub lookahead: usize,
    pub max_choices: usize,
    pub switches: usize,
    /// Choices simulated ahead, and the QPs whose depth was computed.
    pub branches: usize,
    pub qps_judged: usize,
    /// The smallest depth of any QP met on the chosen paths after t = 0 (and
    /// where); t = 0 is on the start set's boundary, depth about 0.
    pub min_depth: f64,
    pub min_depth_at: Option<DepthAt>,
    pub violations: usize,
    pub infeasible: usize,
    pub fallbacks: usize,
    pub alarms: usize,
    pub max_iterations: u16,
    pub iteration_bound: u16,
    /// The stability witness over the chosen paths (`crate::stability`).
    pub stability: Stability,
    pub seconds: f64,
    pub counterexamples: Vec<Counterexample>,
}

/// Where the smallest depth was met.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct DepthAt {
    pub start: usize,
    pub policy: Policy,
    pub t: usize,
    /// 1-based.
    pub subsystem: usize,
}

impl FalsifyReport {
    /// True if no run broke a guarantee.
    pub fn guarantees_hold(&self) -> bool {
        self.violations + self.infeasible + self.fallbacks + self.alarms == 0
            && self.stability.holds()
    }

    /// The report as lines to print.
    pub fn lines(&self) -> String {
        let at = self.min_depth_at.map_or(String::new(), |a| {
            format!(
                " (start {}, {:?}, t {}, S{})",
                a.start, a.policy, a.t, a.subsystem
            )
        });
        format!(
            "falsify {}: {} starts on the start set's boundary x 3 policies x {} steps (seed {}, lookahead {}, at most {} successors judged per instant)\n\
             {} topology switches chosen; {} branches simulated, {} QPs judged\n\
             smallest QP depth on the chosen paths after t = 0 {:.3e}{at}\n\
             constraint violations {}  infeasible QPs {}  fallbacks {}  alarms {}\n\
             {}\n\
             max QP iterations {} (bound {}), {:.1} s",
            self.spec,
            self.starts,
            self.steps_per_run,
            self.seed,
            self.lookahead,
            self.max_choices,
            self.switches,
            self.branches,
            self.qps_judged,
            self.min_depth,
            self.violations,
            self.infeasible,
            self.fallbacks,
            self.alarms,
            self.stability.line(),
            self.max_iterations,
            self.iteration_bound,
            self.seconds
        )
    }
}

/// The depth of the feasible set {z : A z <= b} of a dumped QP (the radius of
/// the largest ball inside it, capped at 1; -inf if the LP finds it empty).
fn depth(qp: &serde_json::Value) -> f64 {
    let (Some(a), Some(b)) = (qp["A"].as_array(), qp["b"].as_array()) else {
        return f64::NEG_INFINITY;
    };
    let rows: Vec<Vec<f64>> = a
        .iter()
        .map(|r| {
            r.as_array()
                .map(|r| r.iter().filter_map(|v| v.as_f64()).collect())
                .unwrap_or_default()
        })
        .collect();
    let n = rows.first().map_or(0, |r| r.len());
    let m = rows.len();
    // rows: a_i z + |a_i| r <= b_i, and r <= 1
    let mut am = DMatrix::zeros(m + 1, n + 1);
    let mut bv = Vec::with_capacity(m + 1);
    for (i, (row, bi)) in rows.iter().zip(b).enumerate() {
        let norm = row.iter().map(|v| v * v).sum::<f64>().sqrt();
        for (j, v) in row.iter().enumerate() {
            am[(i, j)] = *v;
        }
        am[(i, n)] = norm;
        bv.push(bi.as_f64().unwrap_or(f64::NEG_INFINITY));
    }
    am[(m, n)] = 1.0;
    bv.push(1.0);
    let mut c = vec![0.0; n + 1];
    c[n] = 1.0;
    let r = dswmpc_host::lp::maximize(&c, &am, &bv, None);
    match r.status {
        dswmpc_host::lp::LpStatus::Optimal => r.value,
        _ => f64::NEG_INFINITY,
    }
}

/// Step `lp` in `topology` on a fresh bus; the smallest depth of the QPs the
/// nodes solved (subsystem 0-based) and how many there were.
fn judged_step<T: Real>(
    lp: &mut NodeLoop<'_, T>,
    topology: usize,
) -> Result<(f64, usize, usize), AppError> {
    let mut qps = Vec::new();
    let mut sink = |v: serde_json::Value| qps.push(v);
    let mut dump: crate::sim::QpSink<'_> = Some(&mut sink);
    lp.step(topology, &mut InProcessBus::new(), &mut dump)
        .map_err(AppError::design)?;
    let mut worst = (f64::INFINITY, 0usize);
    for q in &qps {
        let d = depth(q);
        if d < worst.0 {
            let s = q["extra"]["subsystem"].as_u64().unwrap_or(1) as usize;
            worst = (d, s.saturating_sub(1));
        }
    }
    Ok((worst.0, worst.1, qps.len()))
}

struct Outcome {
    switches: usize,
    branches: usize,
    qps: usize,
    min_depth: (f64, usize, usize),
    violations: usize,
    infeasible: usize,
    fallbacks: usize,
    alarms: usize,
    max_iterations: u16,
    stability: Stability,
    counterexample: Option<Counterexample>,
}

/// What every search of a campaign shares: the spec, its tables, the
/// plant and the options.
#[derive(Clone, Copy)]
struct Campaign<'a, 't, T> {
    spec: &'a Spec,
    tables: &'t PlantTable<'t, T>,
    plant: &'a Plant,
    o: &'a FalsifyOptions,
}

/// One start of a campaign: its index, the initial states and start-up plan
/// drawn for it, and the topology it starts in.
struct Start<'a> {
    index: usize,
    x0: &'a [DVector<f64>],
    plan: &'a dswmpc_host::startup::StartPlan,
    first: usize,
}

/// One start with one policy.
fn search<T: Real>(
    campaign: &Campaign<'_, '_, T>,
    at: &Start<'_>,
    policy: Policy,
) -> Result<Outcome, AppError> {
    let Campaign {
        spec,
        tables,
        plant,
        o,
    } = *campaign;
    let Start {
        index: start,
        x0,
        plan,
        first,
    } = *at;
    let settings = dswmpc_kernel::controller::Settings {
        max_iterations: o.max_iterations,
        ..Default::default()
    };
    let mut lp = NodeLoop::new("dswmpc", tables, plant, x0, Some(plan), settings)
        .map_err(AppError::design)?;
    let mut chosen = Vec::with_capacity(o.steps);
    let (mut current, mut held) = (first, 0usize);
    let (mut branches, mut qps) = (0, 0);
    let mut min_depth = (f64::INFINITY, 0, 0);
    let mut rng = Pcg64::seed_from_u64(
        o.seed ^ (start as u64).wrapping_mul(0xA24B_AED4_963E_E407) ^ policy as u64,
    );
    for t in 0..o.steps {
        let mut choices: Vec<usize> = Vec::new();
        if t > 0 && held >= spec.dwell_time {
            choices.extend(
                (0..spec.topologies.len())
                    .filter(|&j| j != current && spec.transitions.allows(current, j)),
            );
            // a seeded sample where the mode graph offers more than the beam
            while choices.len() > o.max_choices.max(1) {
                let k = rng.random_range(0..choices.len());
                choices.swap_remove(k);
            }
        }
        if policy == Policy::Greedy || choices.is_empty() {
            choices.push(current);
        }
        // judge every choice on a copy of the loop, `lookahead` ticks on
        let mut best: Option<(f64, usize)> = None;
        if choices.len() > 1 {
            for &c in &choices {
                let mut copy = lp.clone();
                let mut d = f64::INFINITY;
                for _ in 0..o.lookahead.max(1).min(o.steps - t) {
                    if policy == Policy::Costly {
                        copy.step(c, &mut InProcessBus::new(), &mut None)
                            .map_err(AppError::design)?;
                        continue;
                    }
                    let (dd, _, n) = judged_step(&mut copy, c)?;
                    d = d.min(dd);
                    qps += n;
                }
                if policy == Policy::Costly {
                    // the largest cost is the "nearest" choice
                    d = -copy.summed_cost();
                }
                branches += 1;
                if best.is_none_or(|(b, _)| d < b) {
                    best = Some((d, c));
                }
            }
        }
        let next = best.map_or(choices[0], |(_, c)| c);
        if next != current {
            held = 0;
            current = next;
        }
        held += 1;
        chosen.push(current);
        let (d, s, n) = judged_step(&mut lp, current)?;
        qps += n;
        // t = 0 starts on the start set's boundary, so its depth is about 0
        // by construction: the figure is over the ticks after it
        if t > 0 && d < min_depth.0 {
            min_depth = (d, t, s);
        }
    }
    let signal = Signal::from_indices(chosen);
    let run = lp.finish();
    let sum = summarize(&run, plant, iteration_bound(tables));
    let stability = run.stability.clone().unwrap_or_default();
    let stability_failed = stability.decrease_failed + stability.jumps_failed;
    let broken =
        sum.violations + sum.infeasible + sum.fallbacks + sum.alarms + stability_failed > 0;
    Ok(Outcome {
        switches: signal.switches().len().saturating_sub(1),
        branches,
        qps,
        min_depth,
        violations: sum.violations,
        infeasible: sum.infeasible,
        fallbacks: sum.fallbacks,
        alarms: sum.alarms,
        max_iterations: sum.max_iterations,
        stability,
        counterexample: broken.then(|| Counterexample {
            start,
            policy,
            violations: sum.violations,
            infeasible: sum.infeasible,
            fallbacks: sum.fallbacks,
            alarms: sum.alarms,
            stability_failed,
            x0_csv: crate::inputs::x0_csv(x0),
            switching_csv: signal.to_csv(spec),
        }),
    })
}

/// The initial state of start r: a seeded uniform draw in X with a start-up
/// plan in `first`, pushed to the start set's boundary along its ray.
fn start_state<'t, T: Real>(
    spec: &Spec,
    tables: &'t PlantTable<'t, T>,
    seed: u64,
    first: usize,
) -> Result<(Vec<DVector<f64>>, dswmpc_host::startup::StartPlan), AppError> {
    let mut rng = Pcg64::seed_from_u64(seed);
    let boxes = dswmpc_codegen::startup::StateBoxes::of(spec);
    for _ in 0..MAX_DRAWS {
        let x0 = boxes.point(|| rng.random::<f64>());
        if let Some(found) = boundary_start(tables, first, &x0) {
            return Ok(found);
        }
    }
    Err(AppError::design(format!(
        "{}: topology {}: no initial state in {MAX_DRAWS} draws from which DSwMPC can start",
        spec.file, spec.topologies[first].name
    )))
}

/// Run the search; the report (also written to DIR/falsify.json, and the
/// counterexamples to DIR/counterexamples/, with --out).
pub fn falsify_command(o: &FalsifyOptions) -> Result<FalsifyReport, AppError> {
    if let Some(out) = &o.out {
        crate::output::check_output_dir(out)?;
    }
    if o.starts == 0 || o.steps == 0 {
        return Err(AppError::input("--starts and --steps must be at least 1"));
    }
    let spec =
        dswmpc_codegen::spec::read_spec(&o.spec).map_err(|e| AppError::input(e.to_string()))?;
    let data = crate::app::design(&spec, false)?.lowered.plant;
    let arena = bumpalo::Bump::new();
    let tables = data.tables_in::<f32>(&arena);
    let t0 = Instant::now();
    let all = search_starts(&spec, tables, o, t0)?;
    let (min_depth, min_depth_at) = deepest(&all);
    let mut counterexamples: Vec<Counterexample> = all
        .iter()
        .filter_map(|x| x.counterexample.clone())
        .collect();
    counterexamples.sort_by_key(|c| (c.start, c.policy as u8));
    let report = FalsifyReport {
        spec: spec.name.clone(),
        seed: o.seed,
        starts: o.starts,
        runs: all.len(),
        steps_per_run: o.steps,
        lookahead: o.lookahead,
        max_choices: o.max_choices,
        switches: all.iter().map(|x| x.switches).sum(),
        branches: all.iter().map(|x| x.branches).sum(),
        qps_judged: all.iter().map(|x| x.qps).sum(),
        min_depth,
        min_depth_at,
        violations: all.iter().map(|x| x.violations).sum(),
        infeasible: all.iter().map(|x| x.infeasible).sum(),
        fallbacks: all.iter().map(|x| x.fallbacks).sum(),
        alarms: all.iter().map(|x| x.alarms).sum(),
        max_iterations: all.iter().map(|x| x.max_iterations).max().unwrap_or(0),
        iteration_bound: iteration_bound(tables),
        stability: all.iter().map(|x| &x.stability).collect(),
        seconds: t0.elapsed().as_secs_f64(),
        counterexamples,
    };
    if let Some(out) = &o.out {
        crate::output::write_campaign(&report, out)?;
    }
    Ok(report)
}

/// Every start searched under every policy, on `o.threads` threads; the
/// outcomes in the order of (start, policy), whatever the thread count.
fn search_starts(
    spec: &Spec,
    tables: &PlantTable<'_, f32>,
    o: &FalsifyOptions,
    t0: Instant,
) -> Result<Vec<Outcome>, AppError> {
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let every = (o.starts / 10).max(1);
    let results: Vec<Result<Vec<(usize, Outcome)>, AppError>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..o.threads.max(1))
            .map(|_| {
                scope.spawn(|| {
                    let plant = Plant::new(spec);
                    let mut mine = Vec::new();
                    loop {
                        let r = next.fetch_add(1, Ordering::Relaxed);
                        if r >= o.starts {
                            break;
                        }
                        let first = r % spec.topologies.len();
                        let seed = o.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ r as u64;
                        let (x0, plan) = start_state(spec, tables, seed, first)?;
                        for (k, policy) in Policy::ALL.into_iter().enumerate() {
                            let campaign = Campaign {
                                spec,
                                tables,
                                plant: &plant,
                                o,
                            };
                            let at = Start {
                                index: r,
                                x0: &x0,
                                plan: &plan,
                                first,
                            };
                            let out = search(&campaign, &at, policy)?;
                            mine.push((Policy::ALL.len() * r + k, out));
                        }
                        let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                        if o.progress && (k.is_multiple_of(every) || k == o.starts) {
                            // plain lines: they show in a pipe and in CI logs too
                            eprintln!(
                                "falsify {}: {k}/{} starts searched, {:.0} s",
                                spec.name,
                                o.starts,
                                t0.elapsed().as_secs_f64()
                            );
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
                    .unwrap_or_else(|_| Err(AppError::design("a falsifier worker panicked")))
            })
            .collect()
    });
    // in the order of (start, policy), whatever the thread count
    let mut all = Vec::new();
    for r in results {
        all.extend(r?);
    }
    all.sort_by_key(|(k, _)| *k);
    Ok(all.into_iter().map(|(_, o)| o).collect())
}

/// The smallest depth any run reached, and where.
fn deepest(all: &[Outcome]) -> (f64, Option<DepthAt>) {
    let mut min_depth = f64::INFINITY;
    let mut min_depth_at = None;
    for (k, x) in all.iter().enumerate() {
        if x.min_depth.0 < min_depth {
            min_depth = x.min_depth.0;
            min_depth_at = Some(DepthAt {
                start: k / Policy::ALL.len(),
                policy: Policy::ALL[k % Policy::ALL.len()],
                t: x.min_depth.1,
                subsystem: x.min_depth.2 + 1,
            });
        }
    }
    (min_depth, min_depth_at)
}

impl crate::output::ReplayCases for FalsifyReport {
    const FILE: &'static str = "falsify.json";
    fn cases(&self) -> Vec<(String, &str, &str)> {
        self.counterexamples
            .iter()
            .map(|c| {
                (
                    format!("counterexamples/start-{}-{:?}", c.start, c.policy).to_lowercase(),
                    c.x0_csv.as_str(),
                    c.switching_csv.as_str(),
                )
            })
            .collect()
    }
}
