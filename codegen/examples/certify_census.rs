//! A census of the kernel's active-set sequences over a mode's parameter set
//! Theta (`lower::certify::mpqp_of`): how many distinct sequences (paths) a
//! number of uniform samples follows, how many were seen once and twice, and
//! Chao1's estimate of how many there are at least, D + f1^2 / (2 f2). Every
//! path is at least one leaf of the exact partition (`certify::tree`), so the
//! estimate says how large that partition is, which is why the tables' cap
//! stays sampled (codegen/src/lower/certify/mod.rs). The column `act.sets`
//! counts the distinct active sets the draws reach after a full step: each
//! is at least one region of the partition too.
//!
//! With `--exact REGIONS` it also computes the exact certificate of each
//! (subsystem, mode, delta) within REGIONS regions (`certify::tree`, as the
//! design does on plants small enough) and prints it beside the largest
//! counts the draws and the local search found, and the controller's own
//! count at the worst region's witness.
//!
//! `cargo run --release -p dswmpc-codegen --example certify_census -- SPEC [SUBSYSTEM MODE DELTA SAMPLES] [--exact REGIONS] [--estimate PROBES]`
//! (1-based subsystem, 0 for every one; 0-based mode and remaining dwell delta).
//!
//! With `--estimate PROBES` it estimates the size of the partition without
//! making it (`certify::estimate`, Knuth's estimator from PROBES random
//! root-to-leaf probes) and the time the exhaustive search would take at
//! its rate on the first 20,000 regions.

use std::collections::{HashMap, HashSet};

use dswmpc_codegen::design::NoProgress;
use dswmpc_codegen::lower::certify::{
    certify, estimate, kernel_at, mpqp_of, CertifySettings, DenseKernel, MpQp, ThetaSampler,
};
use dswmpc_kernel::qp::{QpEvent, QpStatus};
use dswmpc_kernel::tables::PlantTable;

/// One (subsystem, mode, delta) to take the census of, and how.
struct Job<'a> {
    plant: &'a PlantTable<'a, f64>,
    plant32: &'a PlantTable<'a, f32>,
    i: usize,
    mode: usize,
    delta: usize,
    samples: usize,
    verbose: bool,
    /// `--exact REGIONS`.
    exact: Option<usize>,
    /// `--estimate PROBES`.
    probes: Option<usize>,
}

impl Job<'_> {
    /// A seed of this (subsystem, mode, delta).
    fn seed(&self) -> u64 {
        (self.i * 1000 + self.mode * 10 + self.delta) as u64
    }
}

/// What the uniform draws over Theta found.
struct Draws {
    /// How often each active-set sequence (path) was followed.
    seen: HashMap<Vec<QpEvent>, u32>,
    /// The distinct active sets reached.
    sets: HashSet<Vec<usize>>,
    /// The 16 longest paths' lengths and parameters, longest first.
    top: Vec<(usize, Vec<f64>)>,
    /// The longest path on a draw solved to optimality.
    optimal_seen: u16,
}

impl Draws {
    /// Paths seen once and twice, and Chao1's estimate D + f1^2 / (2 f2).
    fn chao1(&self) -> (usize, usize, f64) {
        let f1 = self.seen.values().filter(|&&c| c == 1).count();
        let f2 = self.seen.values().filter(|&&c| c == 2).count();
        (
            f1,
            f2,
            self.seen.len() as f64 + (f1 * f1) as f64 / (2.0 * f2.max(1) as f64),
        )
    }
}

/// The census of one (subsystem, mode, delta): samples, then a local search
/// from the longest paths found (steps of shrinking length inside Theta, kept
/// when the path is at least as long).
fn census(job: &Job) -> Result<Census, String> {
    let (qp, layout) = mpqp_of(job.plant, job.i, job.mode, job.delta)?;
    // the exact certificate first (its figures are printed with the census')
    let cert = job.exact.map(|regions| {
        let t0 = std::time::Instant::now();
        let settings = CertifySettings {
            max_nodes: regions,
            report_every: if job.verbose { 100_000 } else { 0 },
            ..CertifySettings::default()
        };
        (certify(&qp, settings), t0.elapsed().as_secs_f64())
    });
    let mut dense = DenseKernel::new(&qp)?;
    let mut rng = ThetaSampler::new(&qp, 0x9e37_79b9_7f4a_7c15 ^ job.seed())?;
    let mut draws = draw_paths(job, &qp, &mut dense, &mut rng);
    let sampled = draws.top.first().map_or(0, |t| t.0);
    let (searched, worst_th) = local_search(&qp, &mut dense, &mut rng, &mut draws.top, sampled);
    let (_, _, chao1) = draws.chao1();
    let cap = job.plant.subsystems[job.i].max_iterations;
    // the longest path, solved again by the controller's own rows and scan
    let (i, mode, delta) = (job.i, job.mode, job.delta);
    let (s64, k64) = kernel_at(job.plant, i, mode, delta, &layout, &worst_th, 1000)?;
    let (s32, k32) = kernel_at(job.plant32, i, mode, delta, &layout, &worst_th, 1000)?;
    let exceeds = k64.max(k32) > cap;
    // a QP that is not solved to optimality ends in the controller's fallback
    // whether it reaches the cap or not: only an optimal one that needs more
    // than the cap is cut short
    let cut_short = (optimal(s64) && k64 > cap) || (optimal(s32) && k32 > cap);
    println!(
        "subsystem {} mode {mode} delta {delta}: rows {}, samples {}, paths {}, chao1 {chao1:.0}, longest sampled {sampled} (on QPs solved to optimality {}), after local search {searched} (controller f64 {k64} {s64:?}, f32 {k32} {s32:?}), tables' cap {cap}{}",
        i + 1,
        qp.m(),
        job.samples,
        draws.seen.len(),
        draws.optimal_seen,
        match (exceeds, cut_short) {
            (_, true) => "  EXCEEDS THE CAP on a QP solved to optimality",
            (true, false) => "  exceeds the cap on a QP not solved to optimality (a fallback either way)",
            _ => "",
        }
    );
    let estimated = match job.probes {
        Some(probes) => Some(estimate_partition(job, &qp, probes)?),
        None => None,
    };
    let mut certified = None;
    if let Some((c, secs)) = cert {
        match c {
            Ok(c) => {
                let (_, w64) = kernel_at(job.plant, i, mode, delta, &layout, &c.witness, 1000)?;
                let (_, w32) = kernel_at(job.plant32, i, mode, delta, &layout, &c.witness, 1000)?;
                println!(
                    "  certified {} ({} regions, {} sequences, {} LPs of which {} by Clarabel, {secs:.1} s); the controller at the worst region's center (radius {:.1e}): f64 {w64}, f32 {w32}; largest drawn {sampled} (on QPs solved to optimality {}), after the local search {searched}",
                    c.worst, c.nodes, c.leaves, c.lps, c.fallbacks, c.witness_radius, draws.optimal_seen
                );
                certified = Some((c.worst, w64 == c.worst));
            }
            Err(e) => println!("  not certified: {e} ({secs:.1} s)"),
        }
    }
    Ok(Census {
        estimated,
        certified,
        paths: draws.seen.len(),
        chao1,
        sampled,
        k64,
        k32,
        cap,
        exceeds,
    })
}

fn optimal(s: QpStatus) -> bool {
    s == QpStatus::Optimal
}

/// `job.samples` uniform draws over Theta, each solved by the dense kernel:
/// the paths they follow, the active sets they reach, the longest; with
/// `verbose`, a table at every doubling of the draws.
fn draw_paths(job: &Job, qp: &MpQp, dense: &mut DenseKernel, rng: &mut ThetaSampler) -> Draws {
    let mut d = Draws {
        seen: HashMap::new(),
        sets: HashSet::new(),
        top: Vec::new(),
        optimal_seen: 0,
    };
    let mut next_report = 1000;
    if job.verbose {
        println!(
            "subsystem {} mode {} delta {}: nz {}, {} rows, Theta of {} parameters and {} half-spaces",
            job.i + 1,
            job.mode,
            job.delta,
            qp.n(),
            qp.m(),
            qp.p(),
            qp.g.nrows()
        );
        println!(
            "{:>8} {:>8} {:>8} {:>8} {:>10} {:>6} {:>8}",
            "samples", "paths", "once", "twice", "chao1", "worst", "act.sets"
        );
    }
    for s in 1..=job.samples {
        let th = rng.draw().to_vec();
        let (status, _, path) = dense.solve(qp, &th, 1000);
        let len = path.len();
        if optimal(status) {
            d.optimal_seen = d.optimal_seen.max(len as u16);
        }
        if d.top.len() < 16 || len > d.top[d.top.len() - 1].0 {
            d.top.push((len, th));
            d.top.sort_by_key(|t| std::cmp::Reverse(t.0));
            d.top.truncate(16);
        }
        let mut act: Vec<usize> = Vec::new();
        for e in &path {
            match *e {
                QpEvent::Add(r) => {
                    act.push(r);
                    let mut k = act.clone();
                    k.sort_unstable();
                    d.sets.insert(k);
                }
                QpEvent::Drop(r) => act.retain(|&x| x != r),
            }
        }
        *d.seen.entry(path).or_insert(0) += 1;
        if job.verbose && (s == next_report || s == job.samples) {
            let (f1, f2, chao1) = d.chao1();
            println!(
                "{s:>8} {:>8} {f1:>8} {f2:>8} {chao1:>10.0} {:>6} {:>8}",
                d.seen.len(),
                d.top[0].0,
                d.sets.len()
            );
            next_report *= 2;
        }
    }
    d
}

/// From each of the longest draws: random directions, steps shrinking,
/// staying in Theta, kept when the path is at least as long. The longest
/// path found and its parameter.
fn local_search(
    qp: &MpQp,
    dense: &mut DenseKernel,
    rng: &mut ThetaSampler,
    top: &mut [(usize, Vec<f64>)],
    sampled: usize,
) -> (usize, Vec<f64>) {
    let mut searched = sampled;
    let mut worst_th = top.first().map(|t| t.1.clone()).unwrap_or_default();
    for (len0, th0) in top.iter_mut() {
        let mut len = *len0;
        let mut step = 0.05;
        for _ in 0..400 {
            let cand: Vec<f64> = th0.iter().map(|v| v + step * rng.normal()).collect();
            if !rng.contains(&cand) {
                step *= 0.97;
                continue;
            }
            let l = dense.solve(qp, &cand, 1000).2.len();
            if l >= len {
                len = l;
                *th0 = cand;
            } else {
                step *= 0.99;
            }
        }
        if len > searched {
            searched = len;
            worst_th = th0.clone();
        }
    }
    (searched, worst_th)
}

/// The partition's size by Knuth's estimator from `probes` probes, and the
/// exhaustive search's rate on its first 20,000 regions: (regions, seconds
/// the exhaustive search would take).
fn estimate_partition(job: &Job, qp: &MpQp, probes: usize) -> Result<(f64, f64), String> {
    let t0 = std::time::Instant::now();
    let e = estimate(qp, CertifySettings::default(), probes, 0x5eed ^ job.seed())
        .map_err(|e| e.to_string())?;
    let probe_secs = t0.elapsed().as_secs_f64();
    let budget = 20_000;
    let t1 = std::time::Instant::now();
    let full = certify(
        qp,
        CertifySettings {
            max_nodes: budget,
            ..CertifySettings::default()
        },
    );
    let secs = t1.elapsed().as_secs_f64();
    let per_region = match &full {
        Ok(c) => secs / c.nodes.max(1) as f64,
        Err(_) => secs / budget as f64,
    };
    println!(
        "  estimated partition: {:.3e} regions (standard error {:.1e}), {:.3e} sequences ({:.1e}), from {} probes ({probe_secs:.1} s; longest sequence a probe followed {}); the exhaustive search at {:.0} regions/s would take {:.1e} s{}",
        e.regions, e.regions_stderr, e.leaves, e.leaves_stderr, e.probes, e.longest,
        1.0 / per_region, e.regions * per_region,
        match &full { Ok(c) => format!(" (it finished: {} regions)", c.nodes), Err(_) => String::new() }
    );
    Ok((e.regions, e.regions * per_region))
}

/// One (subsystem, mode, delta)'s figures.
struct Census {
    /// With `--estimate`: the estimated regions and seconds of the partition.
    estimated: Option<(f64, f64)>,
    /// The certified worst case and whether the controller attains it at the
    /// witness (with `--exact`).
    certified: Option<(u16, bool)>,
    paths: usize,
    chao1: f64,
    sampled: usize,
    k64: u16,
    k32: u16,
    cap: u16,
    exceeds: bool,
}

/// `flag N` taken out of `args`, if there.
fn take_flag(args: &mut Vec<String>, flag: &str, what: &str) -> Result<Option<usize>, String> {
    let Some(k) = args.iter().position(|a| a == flag) else {
        return Ok(None);
    };
    let v = args
        .get(k + 1)
        .ok_or(format!("{flag} needs {what}"))?
        .parse::<usize>()
        .map_err(|e| format!("{flag}: {e}"))?;
    args.drain(k..k + 2);
    Ok(Some(v))
}

fn main() -> Result<(), String> {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let exact = take_flag(&mut args, "--exact", "a number of regions")?;
    let probes = take_flag(&mut args, "--estimate", "a number of probes")?;
    let spec_path = args.first().ok_or(
        "usage: certify_census SPEC [SUBSYSTEM MODE DELTA SAMPLES] (SUBSYSTEM 0: every one)",
    )?;
    let num = |k: usize, d: usize| {
        args.get(k)
            .map_or(Ok(d), |s| s.parse::<usize>().map_err(|e| e.to_string()))
    };
    let (sub, mode, delta, samples) = (num(1, 0)?, num(2, 0)?, num(3, 0)?, num(4, 20_000)?);
    let spec = dswmpc_codegen::spec::read_spec(std::path::Path::new(spec_path))
        .map_err(|e| e.to_string())?;
    let v = dswmpc_codegen::design_and_verify(&spec, &NoProgress).map_err(|e| e.to_string())?;
    let arena = bumpalo::Bump::new();
    let plant = v.lowered.plant.tables_in::<f64>(&arena);
    let plant32 = v.lowered.plant.tables_in::<f32>(&arena);
    if sub > 0 {
        let job = Job {
            plant,
            plant32,
            i: sub - 1,
            mode,
            delta,
            samples,
            verbose: true,
            exact,
            probes,
        };
        return census(&job).map(|_| ());
    }
    let mut all = Vec::new();
    for (i, s) in plant.subsystems.iter().enumerate() {
        for mode in 0..s.modes.len() {
            for delta in 0..=plant.dwell_time {
                all.push(census(&Job {
                    plant,
                    plant32,
                    i,
                    mode,
                    delta,
                    samples,
                    verbose: false,
                    exact,
                    probes,
                })?);
            }
        }
    }
    let max = |f: &dyn Fn(&Census) -> f64| all.iter().map(f).fold(f64::NAN, f64::max);
    let min = |f: &dyn Fn(&Census) -> f64| all.iter().map(f).fold(f64::NAN, f64::min);
    println!(
        "summary {}: {} (subsystem, mode, delta); {samples} samples each: distinct paths {:.0}..{:.0}, chao1 {:.0}..{:.0}; longest sampled {:.0}; after local search, by the controller: f64 {:.0}, f32 {:.0}; tables' caps {:.0}..{:.0}; exceeded on {}",
        spec.name,
        all.len(),
        min(&|c| c.paths as f64),
        max(&|c| c.paths as f64),
        min(&|c| c.chao1),
        max(&|c| c.chao1),
        max(&|c| c.sampled as f64),
        max(&|c| f64::from(c.k64)),
        max(&|c| f64::from(c.k32)),
        min(&|c| f64::from(c.cap)),
        max(&|c| f64::from(c.cap)),
        all.iter().filter(|c| c.exceeds).count()
    );
    if probes.is_some() {
        let est: Vec<(f64, f64)> = all.iter().filter_map(|c| c.estimated).collect();
        let regions: f64 = est.iter().map(|e| e.0).sum();
        let secs: f64 = est.iter().map(|e| e.1).sum();
        println!(
            "estimated {}: the partitions of all {} (subsystem, mode, delta) have {regions:.2e} regions; the exhaustive search would take {secs:.2e} s ({:.1} days on one core)",
            spec.name,
            est.len(),
            secs / 86_400.0
        );
    }
    if exact.is_some() {
        let certified: Vec<(u16, bool)> = all.iter().filter_map(|c| c.certified).collect();
        if certified.len() == all.len() {
            let worst = certified.iter().map(|c| c.0).max().unwrap_or(0);
            println!(
                "certified {}: every (subsystem, mode, delta) partitioned; worst case {worst} active-set changes (attained by the controller at a witness on {} of {}), against {:.0} the largest drawn and {:.0} after the local search",
                spec.name,
                certified.iter().filter(|c| c.1).count(),
                certified.len(),
                max(&|c| c.sampled as f64),
                max(&|c| f64::from(c.k64.max(c.k32))),
            );
        } else {
            println!(
                "certified {}: {} of {} (subsystem, mode, delta) partitioned within the budget",
                spec.name,
                certified.len(),
                all.len()
            );
        }
    }
    Ok(())
}
