//! QP benchmark: `cargo bench -p dswmpc-codegen --bench qp`.
//!
//! On the same instances of the kernel's QP (Eq. 35, drawn on the paper's three
//! examples as `tests/qp_parity.rs` draws them) it times
//! - the kernel's Goldfarb-Idnani solve alone, f64 and f32, on the exported dense
//!   rows (`DenseConstraints`) and on the rows generated from the set tables (the
//!   controller's `Constraints`), the generation of one pass over all rows, and the
//!   whole `Controller::step`;
//! - Clarabel (`DefaultSolver::new` and `solve`, default tolerances);
//! - OSQP 0.6 through the `osqp` crate 0.6 (`Problem::new` and `solve`,
//!   eps_abs = eps_rel = 1e-6, polishing on; osqp 1.x fetches QDLDL from the
//!   network at build time, 0.6 ships it);
//!
//! and writes every instance (H, f, A, b, the kernel's z, status, iterations and
//! `solve_ns`, the f64 dense solve time) to `target/qp-instances.jsonl` for
//! `scripts/bench_daqp.py`. Figures, not assertions.
//!
//! Each time is the mean of back-to-back repetitions of the same instance (warm
//! caches), after one untimed run; the statistics are over instances. Run
//! without `--bench` (as `cargo test --benches` does) it only does a short smoke
//! run and writes nothing. Environment: QP_BENCH_FEASIBLE (feasible instances
//! per example, default 1100), QP_BENCH_REPS (kernel repetitions, default 200),
//! QP_BENCH_REF_REPS (Clarabel and OSQP repetitions, default 30), QP_BENCH_OUT
//! (path of the JSON lines).

mod common {
    pub mod anchors;
    pub mod instances;
}

use common::anchors::{clarabel_time, osqp_time};
use common::instances::{generate, Example, Instance, C32, C64, NZ};
use dswmpc_codegen::qpdump::{dense, record};
use dswmpc_kernel::qp::{Constraints, DenseConstraints, QpResult, QpSolver, QpStatus};
use dswmpc_kernel::real::Real;
use serde_json::{json, Value};
use std::cell::Cell;
use std::hint::black_box;
use std::io::Write;
use std::time::Instant;

const EXAMPLES: [&str; 3] = ["example1.toml", "example2.toml", "example3.toml"];

struct Config {
    feasible_per_example: usize,
    reps: usize,
    ref_reps: usize,
    write: bool,
}

impl Config {
    fn from_env() -> Config {
        let env = |k: &str, d: usize| {
            std::env::var(k)
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(d)
        };
        if std::env::args().any(|a| a == "--bench") {
            Config {
                feasible_per_example: env("QP_BENCH_FEASIBLE", 1100),
                reps: env("QP_BENCH_REPS", 200).max(1),
                ref_reps: env("QP_BENCH_REF_REPS", 30).max(1),
                write: true,
            }
        } else {
            Config {
                feasible_per_example: 20,
                reps: 3,
                ref_reps: 2,
                write: false,
            }
        }
    }
}

/// Mean time in ns of one call of `f`, over `reps` calls after one untimed call.
fn time_ns(reps: usize, mut f: impl FnMut()) -> f64 {
    f();
    let t = Instant::now();
    for _ in 0..reps {
        f();
    }
    t.elapsed().as_nanos() as f64 / reps as f64
}

/// Counts the row reads of a solve.
struct Counting<'a, C> {
    inner: &'a C,
    reads: Cell<usize>,
}

impl<T: Real, C: Constraints<T, NZ>> Constraints<T, NZ> for Counting<'_, C> {
    fn count(&self) -> usize {
        self.inner.count()
    }
    fn row(&self, i: usize, row: &mut [T; NZ]) -> T {
        self.reads.set(self.reads.get() + 1);
        self.inner.row(i, row)
    }
}

fn max_dev(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max)
}

/// What was measured on one feasible instance (times in ns per solve).
#[derive(Default, Clone)]
struct Row {
    example: usize,
    dense64: f64,
    dense32: Option<f64>,
    rows64: f64,
    rows32: Option<f64>,
    step64: f64,
    step32: Option<f64>,
    /// One pass over all m generated rows (f64).
    pass64: f64,
    m: usize,
    row_reads: usize,
    iterations: u16,
    iterations32: u16,
    clarabel_setup: f64,
    clarabel_solve: f64,
    clarabel_dev: Option<f64>,
    osqp_setup: f64,
    osqp_solve: f64,
    osqp_dev: Option<f64>,
    osqp_polished: bool,
    dev32: Option<f64>,
}

/// The kernel's answer to a QP with the dense data, timed.
fn kernel_dense<T: Real>(
    cap: u16,
    chol: &[T],
    n: usize,
    f: &[T; NZ],
    a: &[T],
    b: &[T],
    reps: usize,
) -> (f64, QpResult, [T; NZ]) {
    let mut solver = QpSolver::<T, NZ>::new(n, chol).expect("QP setup");
    let cons = DenseConstraints {
        a,
        b,
        n,
        norms: &[],
    };
    let mut z = [T::ZERO; NZ];
    let mut res = solver.solve(f, &cons, cap, &mut z);
    let ns = time_ns(reps, || {
        res = solver.solve(black_box(f), black_box(&cons), cap, &mut z);
        black_box(&z);
    });
    (ns, res, z)
}

/// The kernel's solve reading the rows generated from the tables, timed.
fn kernel_rows<T: Real, C: Constraints<T, NZ>>(
    cap: u16,
    chol: &[T],
    n: usize,
    f: &[T; NZ],
    cons: &C,
    reps: usize,
) -> f64 {
    let mut solver = QpSolver::<T, NZ>::new(n, chol).expect("QP setup");
    let mut z = [T::ZERO; NZ];
    time_ns(reps, || {
        black_box(solver.solve(black_box(f), black_box(cons), cap, &mut z));
        black_box(&z);
    })
}

/// `Controller::step` replayed on `reps` fresh copies of the controller.
fn time_steps<C: Clone>(before: &C, reps: usize, step: impl Fn(&mut C)) -> f64 {
    let mut warm = before.clone();
    step(&mut warm);
    let mut copies: Vec<C> = (0..reps).map(|_| before.clone()).collect();
    let t = Instant::now();
    for c in copies.iter_mut() {
        step(c);
    }
    t.elapsed().as_nanos() as f64 / reps as f64
}

/// (mean, median, p99) of a sample.
fn stats(v: &[f64]) -> (f64, f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    let q = |p: f64| {
        let k = ((s.len() - 1) as f64 * p).round() as usize;
        s[k.min(s.len() - 1)]
    };
    (s.iter().sum::<f64>() / s.len() as f64, q(0.5), q(0.99))
}

/// Kernel QP status of an f32 solve on its own data, if optimal.
fn f32_optimal(inst: &Instance) -> bool {
    inst.after32
        .last_qp()
        .is_some_and(|q| q.result.status == QpStatus::Optimal)
}

fn measure(inst: &Instance, ex: &Example, cfg: &Config, out: &mut Vec<Value>) -> Option<Row> {
    let qp = inst.after64.last_qp()?;
    let n = qp.nz;
    let (h, f, a, b) = dense(&qp);
    // the controller's cap (its settings leave it to the tables)
    let cap = ex.p64.subsystems[inst.subsystem].max_iterations;
    let chol64 = ex.p64.subsystems[inst.subsystem].hessian_chol;
    let (dense64, res64, z64) = kernel_dense(cap, chol64, n, qp.f, &a, &b, cfg.reps);
    let zstep: Vec<f64> = qp.z[..n].to_vec();
    assert_eq!(res64.status, qp.result.status, "re-solve differs");
    assert!(
        res64.status != QpStatus::Optimal || max_dev(&z64[..n], &zstep) == 0.0,
        "dense re-solve differs from the step's solution"
    );
    let mut rec = record(
        &qp,
        json!({ "example": ex.name, "subsystem": inst.subsystem, "topology": inst.topology }),
    );
    // the kernel's production path: rows generated from the set tables
    let rows64 = kernel_rows(cap, chol64, n, qp.f, &qp, cfg.reps);
    if let Value::Object(o) = &mut rec {
        o.insert("solve_ns".into(), json!(dense64));
        o.insert("rows_ns".into(), json!(rows64));
        o.insert("m".into(), json!(b.len()));
    }
    out.push(rec);
    if res64.status != QpStatus::Optimal {
        return None;
    }
    let mut row = Row {
        example: inst.example,
        dense64,
        m: b.len(),
        iterations: res64.iterations,
        ..Row::default()
    };
    row.rows64 = rows64;
    // rows built in full by the trait's default scan (the controller's own scan
    // builds only the rows that may be violated)
    let counting = Counting {
        inner: &qp,
        reads: Cell::new(0),
    };
    let mut solver = QpSolver::<f64, NZ>::new(n, chol64).expect("QP setup");
    let mut z = [0.0; NZ];
    solver.solve(qp.f, &counting, cap, &mut z);
    row.row_reads = counting.reads.get();
    let mut buf = [0.0; NZ];
    let m = Constraints::<f64, NZ>::count(&qp);
    row.pass64 = time_ns(cfg.reps, || {
        for i in 0..m {
            black_box(qp.row(black_box(i), &mut buf));
        }
    });
    row.step64 = time_steps(&inst.before64, cfg.reps, |c: &mut C64| inst.step64(c));

    if f32_optimal(inst) {
        let q32 = inst.after32.last_qp()?;
        let (_, _, a32, b32) = dense(&q32);
        let a32: Vec<f32> = a32.iter().map(|v| *v as f32).collect();
        let b32: Vec<f32> = b32.iter().map(|v| *v as f32).collect();
        let cap32 = ex.p32.subsystems[inst.subsystem].max_iterations;
        let chol32 = ex.p32.subsystems[inst.subsystem].hessian_chol;
        let (t, r32, z32) = kernel_dense(cap32, chol32, n, q32.f, &a32, &b32, cfg.reps);
        row.dense32 = Some(t);
        row.iterations32 = r32.iterations;
        let z32: Vec<f64> = z32[..n].iter().map(|v| *v as f64).collect();
        row.dev32 = Some(max_dev(&z32, &zstep));
        row.rows32 = Some(kernel_rows(cap32, chol32, n, q32.f, &q32, cfg.reps));
        row.step32 = Some(time_steps(&inst.before32, cfg.reps, |c: &mut C32| {
            inst.step32(c)
        }));
    }

    let (cs, cv, cx) = clarabel_time(&h, &f, &a, &b, n, cfg.ref_reps);
    row.clarabel_setup = cs;
    row.clarabel_solve = cv;
    row.clarabel_dev = cx.map(|x| max_dev(&x, &zstep));
    let (os, ov, ox, polished) = osqp_time(&h, &f, &a, &b, n, cfg.ref_reps);
    row.osqp_polished = polished;
    row.osqp_setup = os;
    row.osqp_solve = ov;
    row.osqp_dev = ox.map(|x| max_dev(&x, &zstep));
    Some(row)
}

fn us(v: f64) -> String {
    if v.is_nan() {
        "-".into()
    } else {
        format!("{:.3}", v / 1000.0)
    }
}

type Pick = fn(&Row) -> Option<f64>;

fn series() -> Vec<(&'static str, Pick)> {
    vec![
        ("kernel f64 QP solve (dense rows)", |r| Some(r.dense64)),
        ("kernel f32 QP solve (dense rows)", |r| r.dense32),
        ("kernel f64 QP solve (generated rows)", |r| Some(r.rows64)),
        ("kernel f32 QP solve (generated rows)", |r| r.rows32),
        ("kernel f64 Controller::step", |r| Some(r.step64)),
        ("kernel f32 Controller::step", |r| r.step32),
        ("  f64: one pass over all m rows", |r| Some(r.pass64)),
        ("Clarabel setup + solve", |r| {
            Some(r.clarabel_setup + r.clarabel_solve)
        }),
        ("  Clarabel setup (DefaultSolver::new)", |r| {
            Some(r.clarabel_setup)
        }),
        ("  Clarabel solve", |r| Some(r.clarabel_solve)),
        ("OSQP setup + solve", |r| Some(r.osqp_setup + r.osqp_solve)),
        ("  OSQP setup (Problem::new)", |r| Some(r.osqp_setup)),
        ("  OSQP solve", |r| Some(r.osqp_solve)),
    ]
}

fn collect(rows: &[&Row], pick: Pick) -> Vec<f64> {
    rows.iter().filter_map(|r| pick(r)).collect()
}

fn report(label: &str, rows: &[&Row]) {
    println!("\n{label}: {} feasible instances", rows.len());
    println!(
        "  {:40} {:>10} {:>10} {:>10}",
        "time per solve (us)", "mean", "median", "p99"
    );
    for (name, pick) in series() {
        let v = collect(rows, pick);
        let (mean, med, p99) = stats(&v);
        let note = if v.len() < rows.len() {
            format!("  ({} instances: f32 optimal)", v.len())
        } else {
            String::new()
        };
        println!(
            "  {name:40} {:>10} {:>10} {:>10}{note}",
            us(mean),
            us(med),
            us(p99)
        );
    }
    let kernel = stats(&collect(rows, |r| Some(r.dense64)));
    let step = stats(&collect(rows, |r| Some(r.step64)));
    println!(
        "  {:40} {:>10} {:>10} {:>10}",
        "ratio (of mean / median / p99)", "mean", "median", "p99"
    );
    for (name, pick, base, bname) in [
        (
            "Clarabel (setup+solve)",
            (|r| Some(r.clarabel_setup + r.clarabel_solve)) as Pick,
            kernel,
            "kernel f64 solve",
        ),
        (
            "Clarabel (solve only)",
            |r| Some(r.clarabel_solve),
            kernel,
            "kernel f64 solve",
        ),
        (
            "OSQP (setup+solve)",
            |r| Some(r.osqp_setup + r.osqp_solve),
            kernel,
            "kernel f64 solve",
        ),
        (
            "OSQP (solve only)",
            |r| Some(r.osqp_solve),
            kernel,
            "kernel f64 solve",
        ),
        (
            "Clarabel (setup+solve)",
            |r| Some(r.clarabel_setup + r.clarabel_solve),
            step,
            "kernel f64 step",
        ),
        (
            "OSQP (setup+solve)",
            |r| Some(r.osqp_setup + r.osqp_solve),
            step,
            "kernel f64 step",
        ),
    ] {
        let s = stats(&collect(rows, pick));
        println!(
            "  {:40} {:>9.1}x {:>9.1}x {:>9.1}x",
            format!("{name} / {bname}"),
            s.0 / base.0,
            s.1 / base.1,
            s.2 / base.2
        );
    }
    let max_iter = rows.iter().map(|r| r.iterations).max().unwrap_or(0);
    let max_iter32 = rows.iter().map(|r| r.iterations32).max().unwrap_or(0);
    let mean_iter = rows.iter().map(|r| r.iterations as f64).sum::<f64>() / rows.len() as f64;
    let mean_m = rows.iter().map(|r| r.m as f64).sum::<f64>() / rows.len() as f64;
    let mean_reads = rows.iter().map(|r| r.row_reads as f64).sum::<f64>() / rows.len() as f64;
    let worst =
        |pick: fn(&Row) -> Option<f64>| rows.iter().filter_map(|r| pick(r)).fold(0.0, f64::max);
    let failed = |pick: fn(&Row) -> Option<f64>| rows.iter().filter(|r| pick(r).is_none()).count();
    println!(
        "  kernel iterations (f64): max {max_iter}, mean {mean_iter:.2}; f32 max {max_iter32}; \
         m = {mean_m:.1} rows on average, {mean_reads:.1} row reads per solve ({:.2} passes)",
        mean_reads / mean_m
    );
    println!(
        "  max deviation from the kernel's f64 z: Clarabel {:.2e} ({} not solved), \
         OSQP {:.2e} ({} not solved, {} not polished), kernel f32 {:.2e}",
        worst(|r| r.clarabel_dev),
        failed(|r| r.clarabel_dev),
        worst(|r| r.osqp_dev),
        failed(|r| r.osqp_dev),
        rows.iter().filter(|r| !r.osqp_polished).count(),
        worst(|r| r.dev32)
    );
}

fn main() {
    let cfg = Config::from_env();
    let t0 = Instant::now();
    let mut rows = Vec::new();
    let mut records = Vec::new();
    let mut infeasible = Vec::new();
    let mut other = 0usize;
    let mut examples = Vec::new();
    // one arena for every example's tables, alive to the end of the run
    let arena = bumpalo::Bump::new();
    for (k, name) in EXAMPLES.iter().enumerate() {
        let ex = Example::load(name, &arena);
        // draw as many as needed for the target number of feasible instances
        let mut count = cfg.feasible_per_example * 6 / 5 + 10;
        let instances = loop {
            let v = generate(&ex, k, count, 11 + k as u64);
            let feasible = v
                .iter()
                .filter(|i| {
                    i.after64
                        .last_qp()
                        .is_some_and(|q| q.result.status == QpStatus::Optimal)
                })
                .count();
            if feasible >= cfg.feasible_per_example || count > 20 * cfg.feasible_per_example {
                break v;
            }
            count = count * 3 / 2;
        };
        let mut kept = 0;
        for inst in &instances {
            if kept >= cfg.feasible_per_example {
                break;
            }
            let before = records.len();
            match measure(inst, &ex, &cfg, &mut records) {
                Some(r) => {
                    kept += 1;
                    rows.push(r);
                }
                None => {
                    if let Some(rec) = records.get(before) {
                        if rec["status"] == "Infeasible" {
                            infeasible.push(rec["solve_ns"].as_f64().unwrap_or(f64::NAN));
                        } else {
                            other += 1;
                        }
                    }
                }
            }
        }
        examples.push(ex);
    }
    let elapsed = t0.elapsed().as_secs_f64();
    println!(
        "QP benchmark on the paper's examples: {} feasible instances, {} infeasible, {other} other \
         (iteration cap or bad input); {:.0} s",
        rows.len(),
        infeasible.len(),
        elapsed
    );
    println!(
        "Each time: mean of {} back-to-back solves of the instance ({} for Clarabel and OSQP, fresh \
         setup each time) after one untimed run, warm caches; statistics over instances. \
         Clarabel: default tolerances; OSQP: eps_abs = eps_rel = 1e-6, polishing on.",
        cfg.reps, cfg.ref_reps
    );
    for (k, ex) in examples.iter().enumerate() {
        let r: Vec<&Row> = rows.iter().filter(|r| r.example == k).collect();
        report(ex.name, &r);
    }
    let all: Vec<&Row> = rows.iter().collect();
    report("overall", &all);
    // most QPs have a feasible unconstrained minimum: the others, on their own
    let active: Vec<&Row> = rows.iter().filter(|r| r.iterations > 0).collect();
    report("overall, QPs with >= 1 active-set change", &active);
    let (mi, me, p9) = stats(&infeasible);
    println!(
        "\ninfeasible instances ({}): kernel f64 detection time mean {} us, median {} us, p99 {} us",
        infeasible.len(),
        us(mi),
        us(me),
        us(p9)
    );
    if cfg.write {
        let path = std::env::var("QP_BENCH_OUT").unwrap_or_else(|_| {
            format!(
                "{}/../target/qp-instances.jsonl",
                env!("CARGO_MANIFEST_DIR")
            )
        });
        let file = std::fs::File::create(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
        let mut w = std::io::BufWriter::new(file);
        for r in &records {
            writeln!(w, "{r}").expect("write");
        }
        w.flush().expect("write");
        println!("wrote {} QPs to {path}", records.len());
    }
}
