//! DAQP and the kernel's QP solver on the host, on the same QPs, in one run.
//!
//! The QPs are the ones the simulator's nodes solved (`dswmpc-sim run SPEC
//! --dump-qp FILE.jsonl`): minimize 0.5 z'Hz + f'z subject to A z <= b, with
//! the kernel's z, status and iterations. H depends on the subsystem and A on
//! (subsystem, mode, delta).
//!
//! - DAQP (its C, built by build.rs, f64 and f32): one workspace per distinct
//!   (subsystem, mode, delta), set up once (the setup is timed on its own and
//!   not counted in a solve); per QP only f and b are updated
//!   (`daqp_update_ldp` with v and d) and solved. "warm": before each timed
//!   solve the workspace is put in the state the sequence of the dump leaves it
//!   in (emptied, then the previous QP of the same key solved, untimed), so it
//!   starts from that QP's working set; the first QP of a key starts from the
//!   empty set. "cold": the working set emptied before each solve.
//! - The kernel (`dswmpc_kernel::qp::QpSolver` over `DenseConstraints`, f64 and
//!   f32, NZ = 7 as on the target): "cold" is `solve` (from the unconstrained
//!   minimum); "hint" is `solve_warm` with the final active set of its own cold
//!   solve of the same QP as the hint: the best a warm start can do. The
//!   controller's own hint (the previous step's active set, shifted by one
//!   step) needs the rows' keys, which a dense dump does not have; its cost
//!   lies between the two.
//!
//! Each variant is timed `--reps` times per QP (the repetitions interleaved
//! across the variants), the QP's time is the median; the tables give the
//! median and the worst over the QPs. Hot: the data stay in cache.
//!
//! Usage: dswmpc-bench-daqp [--reps N] EXAMPLE=DUMP.jsonl...
//! Exits 1 if a status or a solution disagrees.

use std::collections::HashMap;
use std::hint::black_box;
use std::os::raw::c_int;
use std::process::ExitCode;
use std::time::Instant;

use dswmpc_kernel::qp::{DenseConstraints, QpSolver, QpStatus};
use dswmpc_kernel::real::Real;
use serde_json::Value;

/// Decision variables of the paper examples' QPs (the firmware's Node<.., 7, ..>).
const NZ: usize = 7;
/// Iteration cap of the kernel's solves (the dumped QPs need at most a dozen).
const MAX_ITER: u16 = 1000;
/// DAQP's primal tolerance in f64, as the kernel's f64 tolerance (1e-10; DAQP's
/// default 1e-6 moves z by up to ~3e-5 on these QPs, see scripts/bench_daqp.py).
/// In f32 DAQP keeps its default, as on the target.
const DAQP_PRIMAL_TOL_F64: f64 = 1e-10;
/// Timed setups per DAQP workspace (the median is reported).
const SETUP_REPS: usize = 21;

mod daqp;
mod dump;

use daqp::*;
use dump::*;

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let k = v.len();
    if k == 0 {
        f64::NAN
    } else if k % 2 == 1 {
        v[k / 2]
    } else {
        0.5 * (v[k / 2 - 1] + v[k / 2])
    }
}

fn worst(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::NAN, f64::max)
}

fn cast<T: Real>(v: &[f64]) -> Vec<T> {
    v.iter().map(|&x| T::from_f64(x)).collect()
}

fn max_diff<T: Real>(x: &[T], z: &[f64]) -> f64 {
    x.iter()
        .zip(z)
        .map(|(a, b)| (a.to_f64() - b).abs())
        .fold(0.0, f64::max)
}

/// Per QP: the median times (ns) of the variants, iterations, the solutions.
#[derive(Default)]
struct Timed {
    cold_ns: Vec<f64>,
    warm_ns: Vec<f64>,
    cold_iter: Vec<u64>,
    warm_iter: Vec<u64>,
    z: Vec<Vec<f64>>,
    ok: Vec<bool>,
    setup_ns: Vec<f64>,
}

/// The kernel in precision T: "cold" (solve) and "warm" (solve_warm with the
/// ideal hint) per QP.
fn kernel<T: Real>(qps: &[Qp], reps: usize) -> Result<Timed, String> {
    let mut out = Timed::default();
    for qp in qps {
        let n = qp.f.len();
        let l = cholesky(&qp.h, n).ok_or(format!(
            "t={} node={}: H not positive definite",
            qp.t, qp.node
        ))?;
        let mut solver = QpSolver::<T, NZ>::new(n, &cast::<T>(&l))
            .map_err(|e| format!("t={} node={}: {e}", qp.t, qp.node))?;
        let mut f = [T::ZERO; NZ];
        for (d, s) in f.iter_mut().zip(&qp.f) {
            *d = T::from_f64(*s);
        }
        let (a, b) = (cast::<T>(&qp.a), cast::<T>(&qp.b));
        // each row's norm in the solver's metric, once per QP (as the
        // tables hold them for the controller; DAQP's setup is not timed
        // either)
        let metric = solver.metric();
        let norms: Vec<T> = a
            .chunks_exact(n.max(1))
            .map(|r| {
                let mut row = [T::ZERO; NZ];
                for (d, s) in row.iter_mut().zip(r) {
                    *d = *s;
                }
                metric.norm(&row)
            })
            .collect();
        let cons = DenseConstraints {
            a: &a,
            b: &b,
            n,
            norms: &norms,
        };
        let mut z = [T::ZERO; NZ];
        let res = solver.solve(&f, &cons, MAX_ITER, &mut z);
        let hint: Vec<usize> = solver.active_set().to_vec();
        let mut zw = [T::ZERO; NZ];
        let resw = solver.solve_warm(&f, &cons, MAX_ITER, &mut zw, &hint);
        let (mut tc, mut tw) = (Vec::with_capacity(reps), Vec::with_capacity(reps));
        for _ in 0..reps {
            let t0 = Instant::now();
            black_box(solver.solve(black_box(&f), &cons, MAX_ITER, &mut z));
            tc.push(t0.elapsed().as_nanos() as f64);
            let t0 = Instant::now();
            black_box(solver.solve_warm(black_box(&f), &cons, MAX_ITER, &mut zw, &hint));
            tw.push(t0.elapsed().as_nanos() as f64);
        }
        out.cold_ns.push(median(&mut tc));
        out.warm_ns.push(median(&mut tw));
        out.cold_iter.push(res.iterations as u64);
        out.warm_iter.push(resw.iterations as u64);
        let status_ok = match qp.status.as_str() {
            "Optimal" => res.status == QpStatus::Optimal && resw.status == QpStatus::Optimal,
            "Infeasible" => {
                res.status == QpStatus::Infeasible && resw.status == QpStatus::Infeasible
            }
            _ => true,
        };
        out.ok.push(
            status_ok
                && max_diff(
                    &z[..n],
                    &zw[..n].iter().map(|v| v.to_f64()).collect::<Vec<_>>(),
                ) <= 1e-4,
        );
        out.z.push(z[..n].iter().map(|v| v.to_f64()).collect());
    }
    Ok(out)
}

struct Row {
    label: String,
    ns: Vec<f64>,
    iters: Vec<u64>,
}

fn us(v: f64) -> String {
    format!("{:.3}", v / 1000.0)
}

/// One example's QPs and every solver's figures on them.
struct Results {
    qps: Vec<Qp>,
    k64: Timed,
    k32: Timed,
    d64: Timed,
    /// DAQP in f32, where build.rs could make it.
    d32: Option<Timed>,
}

fn run_example(ex: &str, path: &str, reps: usize) -> Result<bool, String> {
    let (qps, nkeys) = load(path)?;
    if qps.is_empty() {
        return Err(format!("{path}: no QP"));
    }
    let k64 = kernel::<f64>(&qps, reps)?;
    let k32 = kernel::<f32>(&qps, reps)?;
    let d64 = daqp::<D64>(&qps, nkeys, reps)?;
    #[cfg(daqp_f32)]
    let d32 = Some(daqp::<D32>(&qps, nkeys, reps)?);
    #[cfg(not(daqp_f32))]
    let d32: Option<Timed> = None;
    println!(
        "\nExample {ex}: {} QPs from {path}, {nkeys} distinct (subsystem, mode, delta) = DAQP workspaces; \
         per QP the median of {reps} timed solves",
        qps.len()
    );
    let r = Results {
        qps,
        k64,
        k32,
        d64,
        d32,
    };
    print_times(&r);
    print_ratios(&r);
    Ok(check_agreement(&r))
}

/// The table of times per QP (median, worst, iterations) of every variant,
/// and DAQP's setup per workspace.
fn print_times(r: &Results) {
    let mut rows = vec![
        Row {
            label: "DAQP f64, warm (update f, b + solve)".into(),
            ns: r.d64.warm_ns.clone(),
            iters: r.d64.warm_iter.clone(),
        },
        Row {
            label: "DAQP f64, cold".into(),
            ns: r.d64.cold_ns.clone(),
            iters: r.d64.cold_iter.clone(),
        },
    ];
    if let Some(d) = &r.d32 {
        rows.push(Row {
            label: "DAQP f32, warm (update f, b + solve)".into(),
            ns: d.warm_ns.clone(),
            iters: d.warm_iter.clone(),
        });
        rows.push(Row {
            label: "DAQP f32, cold".into(),
            ns: d.cold_ns.clone(),
            iters: d.cold_iter.clone(),
        });
    }
    rows.push(Row {
        label: "kernel f64, cold (solve)".into(),
        ns: r.k64.cold_ns.clone(),
        iters: r.k64.cold_iter.clone(),
    });
    rows.push(Row {
        label: "kernel f64, ideal hint (solve_warm)".into(),
        ns: r.k64.warm_ns.clone(),
        iters: r.k64.warm_iter.clone(),
    });
    rows.push(Row {
        label: "kernel f32, cold (solve)".into(),
        ns: r.k32.cold_ns.clone(),
        iters: r.k32.cold_iter.clone(),
    });
    rows.push(Row {
        label: "kernel f32, ideal hint (solve_warm)".into(),
        ns: r.k32.warm_ns.clone(),
        iters: r.k32.warm_iter.clone(),
    });
    println!(
        "  {:40} {:>10} {:>10} {:>14}",
        "time per QP (us)", "median", "worst", "iterations max"
    );
    for r in &mut rows {
        let w = worst(&r.ns);
        let m = median(&mut r.ns.clone());
        println!(
            "  {:40} {:>10} {:>10} {:>14}",
            r.label,
            us(m),
            us(w),
            r.iters.iter().max().unwrap_or(&0)
        );
    }
    let as_used = r.qps.iter().map(|q| q.iterations).max().unwrap_or(0);
    println!("  (the kernel as the controller used it, from the dump: iterations max {as_used})");
    let mut setup = r.d64.setup_ns.clone();
    let sw = worst(&setup);
    print!("  DAQP setup per workspace (median of {SETUP_REPS}; not in the solves): f64 median {} worst {} us", us(median(&mut setup)), us(sw));
    if let Some(d) = &r.d32 {
        let mut s = d.setup_ns.clone();
        let w = worst(&s);
        print!("; f32 median {} worst {} us", us(median(&mut s)), us(w));
    }
    println!();
}

/// The kernel's times over DAQP's (warm): of the medians, of the worsts, and
/// the median of the per-QP ratios.
fn print_ratios(r: &Results) {
    let ratio = |label: &str, k: &[f64], d: &[f64]| {
        let per: Vec<f64> = k.iter().zip(d).map(|(a, b)| a / b).collect();
        println!(
            "  {:40} {:>9.2}x {:>9.2}x {:>13.2}x",
            label,
            median(&mut k.to_vec()) / median(&mut d.to_vec()),
            worst(k) / worst(d),
            median(&mut per.clone())
        );
    };
    println!(
        "  {:40} {:>10} {:>10} {:>14}",
        "kernel / DAQP warm", "medians", "worsts", "median per QP"
    );
    ratio(
        "f64: kernel cold / DAQP warm",
        &r.k64.cold_ns,
        &r.d64.warm_ns,
    );
    ratio(
        "f64: kernel ideal hint / DAQP warm",
        &r.k64.warm_ns,
        &r.d64.warm_ns,
    );
    if let Some(d) = &r.d32 {
        ratio("f32: kernel cold / DAQP warm", &r.k32.cold_ns, &d.warm_ns);
        ratio(
            "f32: kernel ideal hint / DAQP warm",
            &r.k32.warm_ns,
            &d.warm_ns,
        );
    }
}

/// The solutions' largest differences, then every status and solution
/// checked: true if all agree.
fn check_agreement(r: &Results) -> bool {
    // agreement
    let diff = |a: &Timed, b: &[Vec<f64>]| -> f64 {
        r.qps
            .iter()
            .zip(a.z.iter().zip(b))
            .filter(|(q, _)| q.status == "Optimal")
            .map(|(_, (x, y))| max_diff(x, y))
            .fold(0.0, f64::max)
    };
    let dump: Vec<Vec<f64>> = r.qps.iter().map(|q| q.z.clone()).collect();
    print!(
        "  max |z difference| over the optimal QPs: DAQP f64 - kernel f64 {:.2e}; kernel f64 - dump (f32 nodes) {:.2e}; \
         kernel f32 - dump {:.2e}",
        diff(&r.d64, &r.k64.z),
        diff(&r.k64, &dump),
        diff(&r.k32, &dump)
    );
    if let Some(d) = &r.d32 {
        print!("; DAQP f32 - dump {:.2e}", diff(d, &dump));
    }
    println!();
    let tol64 = 1e-6;
    let tol32 = 1e-3;
    let mut bad = Vec::new();
    for (j, q) in r.qps.iter().enumerate() {
        let scale = 1.0 + q.z.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut check = |what: &str, ok: bool| {
            if !ok {
                bad.push(format!("t={} node={}: {what}", q.t, q.node));
            }
        };
        check("kernel f64 status", r.k64.ok[j]);
        check("kernel f32 status", r.k32.ok[j]);
        check("DAQP f64 status", r.d64.ok[j]);
        if q.status == "Optimal" {
            check(
                "DAQP f64 z vs kernel f64",
                max_diff(&r.d64.z[j], &r.k64.z[j]) <= tol64 * scale,
            );
            check(
                "kernel f32 z vs dump",
                max_diff(&r.k32.z[j], &q.z) <= tol32 * scale,
            );
        }
        if let Some(d) = &r.d32 {
            check("DAQP f32 status", d.ok[j]);
            if q.status == "Optimal" {
                check(
                    "DAQP f32 z vs dump",
                    max_diff(&d.z[j], &q.z) <= tol32 * scale,
                );
            }
        }
    }
    if bad.is_empty() {
        println!("  statuses agree; solutions agree (f64 to {tol64:e}, f32 to {tol32:e}, times 1 + max |z|)");
    } else {
        println!("  DISAGREEMENTS ({}):", bad.len());
        for b in bad.iter().take(20) {
            println!("    {b}");
        }
    }
    bad.is_empty()
}

fn main() -> ExitCode {
    let mut reps = 301;
    let mut inputs = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--reps" {
            match args.next().and_then(|v| v.parse().ok()) {
                Some(r) if r > 0 => reps = r,
                _ => {
                    eprintln!("dswmpc-bench-daqp: --reps needs a positive integer");
                    return ExitCode::from(2);
                }
            }
        } else if let Some((ex, path)) = a.split_once('=') {
            inputs.push((ex.to_string(), path.to_string()));
        } else {
            eprintln!("usage: dswmpc-bench-daqp [--reps N] EXAMPLE=DUMP.jsonl...");
            return ExitCode::from(2);
        }
    }
    if inputs.is_empty() {
        eprintln!("usage: dswmpc-bench-daqp [--reps N] EXAMPLE=DUMP.jsonl...");
        return ExitCode::from(2);
    }
    // the timer's own cost, in every figure below
    let mut empty: Vec<f64> = (0..1001)
        .map(|_| {
            let t0 = Instant::now();
            black_box(());
            t0.elapsed().as_nanos() as f64
        })
        .collect();
    println!(
        "DAQP 0.11.0 (C, cc crate{}) and the kernel's QP on the host, hot; Instant's own cost: {:.0} ns per reading pair",
        if cfg!(daqp_f32) { ", f64 and f32" } else { ", f64 only (no nm for the f32 build)" },
        median(&mut empty)
    );
    let mut ok = true;
    for (ex, path) in &inputs {
        match run_example(ex, path, reps) {
            Ok(good) => ok &= good,
            Err(e) => {
                eprintln!("dswmpc-bench-daqp: {e}");
                return ExitCode::FAILURE;
            }
        }
    }
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
