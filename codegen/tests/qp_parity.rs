//! QP parity: the kernel's QPs of Eq. 35, built by the controller from random
//! states and references on the paper's three examples (every mode and every
//! remaining dwell time; drawn by `lower::sample::Sampler`, the distribution
//! the iteration bound was sampled from, with other seeds), re-solved by Clarabel. f64 must match to
//! 1e-6 and agree on infeasibility; the f32 answer, judged on the f64 QP, to a
//! relative cost gap of 1e-4 and a row violation of 1e-4 in units of the
//! row's |a|_1 + |b| (ten times the kernel's tolerance; and within 2e-2 of
//! Clarabel's z: where the optimum is ill-conditioned the rounding of the
//! tables moves z more than the cost).

use dswmpc_codegen::design::NoProgress;
use dswmpc_codegen::lower::sample::Sampler;
use dswmpc_codegen::qp::reference_qp;
use dswmpc_codegen::qpdump::dense;
use dswmpc_codegen::Verified;
use dswmpc_kernel::controller::Controller;
use dswmpc_kernel::qp::{Constraints, QpSolver, QpStatus, RowMetric, Scan};
use dswmpc_kernel::tables::PlantTable;

type C64<'t> = Controller<'t, f64, 2, 1, 3, 7, 8>;

/// The controller's rows with the trait's default scan (every row read in full),
/// to check the controller's fast scan of predicted states against.
struct FullScan<'a, C>(&'a C);

impl<C: Constraints<f64, 7>> Constraints<f64, 7> for FullScan<'_, C> {
    fn count(&self) -> usize {
        self.0.count()
    }
    fn row(&self, i: usize, row: &mut [f64; 7]) -> f64 {
        self.0.row(i, row)
    }
}

/// The fast scan and the full scan give the same verdict at the kernel's
/// solution, at the origin and at perturbed points.
fn check_scans<C: Constraints<f64, 7>>(
    qp: &C,
    z: &[f64; 7],
    metric: &RowMetric<'_, f64, 7>,
    sampler: &mut Sampler,
    what: &str,
) {
    let mut row = [0.0; 7];
    let mut points = vec![*z, [0.0; 7]];
    for scale in [1e-3, 0.1, 1.0] {
        let mut p = *z;
        for v in p.iter_mut() {
            *v += scale * (sampler.uniform() - 0.5);
        }
        points.push(p);
    }
    // the violation (a'z - b) / |a| of row i at p, from the full row, |a| in
    // the solver's metric
    let viol = |i: usize, p: &[f64; 7], row: &mut [f64; 7]| {
        let b = qp.row(i, row);
        let az: f64 = row.iter().zip(p).map(|(a, x)| a * x).sum();
        let norm = metric.norm(row);
        ((az - b) / norm, (az.abs() + b.abs()) / norm)
    };
    for p in &points {
        let fast = qp.most_violated(p, 7, &mut row, metric);
        let full = FullScan(qp).most_violated(p, 7, &mut row, metric);
        if fast == full {
            continue;
        }
        // the fast scan takes each row's excess from the predicted state
        // (H_r x^(k) - h_r), the full scan from the built row (a'z - b): equal
        // but for rounding, so a different row may win a near tie; it must be
        // as violated as the full scan's choice, to rounding of the products
        match (fast, full) {
            (Scan::Violated(i), Scan::Violated(j)) => {
                let (vi, si) = viol(i, p, &mut row);
                let (vj, sj) = viol(j, p, &mut row);
                let eps = 1e-12 * (si + sj + 1.0);
                assert!(
                    vi >= vj - eps,
                    "{what}: the fast scan took row {i} ({vi}), the full scan row {j} ({vj}) at {p:?}"
                );
            }
            _ => panic!("{what}: scans differ at {p:?}: {fast:?} against {full:?}"),
        }
    }
}
type C32<'t> = Controller<'t, f32, 2, 1, 3, 7, 8>;

/// Largest absolute difference of two vectors.
fn deviation(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max)
}

/// The kernel's answer against Clarabel's: the deviation when both solved the
/// QP, None when both found it infeasible; any disagreement fails the test.
fn compare(what: &str, status: QpStatus, z: &[f64], reference: &Option<Vec<f64>>) -> Option<f64> {
    match (status, reference) {
        (QpStatus::Optimal, Some(r)) => Some(deviation(r, z)),
        (QpStatus::Infeasible, None) => None,
        (s, r) => panic!(
            "{what}: kernel {s:?} but Clarabel {}",
            if r.is_some() {
                "solved"
            } else {
                "found no solution"
            }
        ),
    }
}

fn design(name: &str) -> Verified {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../examples/paper")
        .join(name);
    let spec = dswmpc_codegen::spec::read_spec(&path).unwrap();
    dswmpc_codegen::design_and_verify(&spec, &NoProgress).unwrap()
}

#[derive(Default, Debug)]
struct Tally {
    optimal: usize,
    infeasible: usize,
    worst64: f64,
    worst32: f64,
    /// Relative cost gap and largest row violation (per |a|_1 + |b| of the
    /// row, the kernel's tolerance scale) of the f32 answers on the f64 QP.
    worst32_gap: f64,
    worst32_viol: f64,
    status32_differs: usize,
    max_iter: u16,
    /// Warm-started second steps checked.
    warm: usize,
}

impl Tally {
    /// The f32 answer `z32` of an instance whose f64 QP (h, f, a, b) Clarabel
    /// solved to `r`. Where the optimum is ill-conditioned (nearly parallel
    /// active rows, a flat cost direction) the f32 rounding of the tables
    /// moves z more than the cost: the f32 answer is judged on the f64 QP by
    /// its cost gap and its violation.
    fn judge_f32(&mut self, what: &str, (h, f, a, b): DenseQp, r: &[f64], z32: &[f64]) {
        let err32 = deviation(r, z32);
        self.worst32 = self.worst32.max(err32);
        let n = f.len();
        let cost = |z: &[f64]| -> f64 {
            let mut c = 0.0;
            for r in 0..n {
                c += f[r] * z[r];
                for k in 0..n {
                    c += 0.5 * z[r] * h[r * n + k] * z[k];
                }
            }
            c
        };
        let gap = cost(&z32[..n]) - cost(&r[..n]);
        let viol = b
            .iter()
            .enumerate()
            .map(|(row, bi)| {
                // in the kernel's own scale of a row, |a|_1 + |b|
                let scale = (0..n).map(|k| a[row * n + k].abs()).sum::<f64>() + bi.abs();
                ((0..n).map(|k| a[row * n + k] * z32[k]).sum::<f64>() - bi) / scale.max(1e-12)
            })
            .fold(0.0, f64::max);
        self.worst32_gap = self
            .worst32_gap
            .max(gap.abs() / (1.0 + cost(&r[..n]).abs()));
        self.worst32_viol = self.worst32_viol.max(viol);
        assert!(
            gap.abs() <= 1e-4 * (1.0 + cost(&r[..n]).abs()) && viol <= 1e-4 && err32 < 2e-2,
            "{what}: f32 kernel: distance {err32:.3e}, cost gap {gap:.3e}, violation {viol:.3e}"
        );
    }

    /// The next step's warm-started QP (f64) from `x1` in topology `top`:
    /// within the tables' bound `cap` and Clarabel's answer.
    fn warm_step(&mut self, what: &str, c64: &mut C64, (top, x1): (usize, &[f64]), cap: u16) {
        let o1 = c64.step(1, top, x1);
        let Some(qp) = c64.last_qp() else {
            return;
        };
        self.warm += 1;
        self.max_iter = self.max_iter.max(o1.qp.iterations);
        assert!(
            o1.qp.iterations <= cap,
            "{what}: warm start took {} iterations, over the bound {cap}",
            o1.qp.iterations,
        );
        let (h, f, a, b) = dense(&qp);
        let reference = reference_qp(&h, &f, &a, &b, qp.nz);
        if let Some(err) = compare(what, o1.qp.status, &qp.z[..qp.nz], &reference) {
            self.worst64 = self.worst64.max(err);
            assert!(
                err < 1e-6,
                "{what}: kernel differs from Clarabel by {err:.3e}"
            );
        }
    }
}

/// A dense QP: the Hessian, the linear term, the rows and their bounds.
type DenseQp<'a> = (&'a [f64], &'a [f64], &'a [f64], &'a [f64]);

fn run(name: &str, instances: usize, seed: u64) -> Tally {
    let v = design(name);
    let (d, data) = (&v.design, &v.lowered.plant);
    let arena = bumpalo::Bump::new();
    let p64: &PlantTable<f64> = data.tables_in(&arena);
    let p32: &PlantTable<f32> = data.tables_in(&arena);
    let mut sampler = Sampler::new(d, seed);
    let mut tally = Tally::default();
    for inst in 0..instances {
        let i = sampler.below(p64.subsystems.len());
        let draw = sampler.draw(p64, i, inst);
        let sub = &p64.subsystems[i];
        let top = draw.topology;
        let mut c64: C64 = draw.controller(p64, None).expect("f64 controller");
        let mut c32: C32 = draw.controller(p32, None).expect("f32 controller");
        let x = draw.state::<f64>();
        let o64 = c64.step(0, top, &x);
        let o32 = c32.step(0, top, &draw.state::<f32>());
        let Some(qp) = c64.last_qp() else {
            panic!(
                "{name} instance {inst}: no QP: {:?} sub {i} top {top}",
                o64.status
            )
        };
        let solver = QpSolver::<f64, 7>::new(sub.nz, sub.hessian_chol).unwrap();
        let metric = solver.metric();
        check_scans(
            &qp,
            qp.z,
            &metric,
            &mut sampler,
            &format!("{name} instance {inst}"),
        );
        let (h, f, a, b) = dense(&qp);
        let reference = reference_qp(&h, &f, &a, &b, qp.nz);
        tally.max_iter = tally.max_iter.max(o64.qp.iterations);
        // no solve may exceed the bound stored in the tables (lower::bound)
        assert!(
            o64.qp.iterations <= sub.max_iterations && o32.qp.iterations <= sub.max_iterations,
            "{name} instance {inst}: {} / {} iterations exceed the table bound {}",
            o64.qp.iterations,
            o32.qp.iterations,
            sub.max_iterations
        );
        let what = format!("{name} instance {inst}");
        match compare(&what, o64.qp.status, &qp.z[..qp.nz], &reference) {
            Some(err) => {
                tally.optimal += 1;
                tally.worst64 = tally.worst64.max(err);
                assert!(
                    err < 1e-6,
                    "{what}: f64 kernel differs from Clarabel by {err:.3e}"
                );
                let q32 = c32.last_qp().expect("f32 QP");
                if o32.qp.status == QpStatus::Optimal {
                    let r = reference.as_deref().unwrap_or_default();
                    let z32: Vec<f64> = q32.z.iter().map(|v| *v as f64).collect();
                    tally.judge_f32(&what, (&h, &f, &a, &b), r, &z32);
                } else {
                    tally.status32_differs += 1;
                }
            }
            None => {
                tally.infeasible += 1;
                if o32.qp.status != QpStatus::Infeasible {
                    tally.status32_differs += 1;
                }
            }
        }
        // the warm-started QP of the next step (f64): same answer as Clarabel's
        if o64.qp.status == QpStatus::Optimal {
            let x1 = draw.advance(&mut sampler, p64, &mut c64, &o64.u);
            let what = format!("{name} instance {inst}, warm step");
            tally.warm_step(&what, &mut c64, (top, &x1), sub.max_iterations);
        }
    }
    println!("{name}: {tally:?}");
    tally
}

#[test]
fn kernel_qp_matches_clarabel_on_the_paper_examples() {
    let mut total = 0;
    for (k, name) in ["example1.toml", "example2.toml", "example3.toml"]
        .iter()
        .enumerate()
    {
        let t = run(name, 3400, 11 + k as u64);
        total += t.optimal + t.infeasible;
        assert!(
            t.optimal > 1000,
            "{name}: too few feasible instances ({})",
            t.optimal
        );
        assert!(
            t.infeasible > 50,
            "{name}: too few infeasible instances ({})",
            t.infeasible
        );
        // f32 may disagree with f64 only on instances at the edge of feasibility
        assert!(
            t.status32_differs * 100 <= t.optimal + t.infeasible,
            "{name}: f32 status differs too often: {}",
            t.status32_differs
        );
    }
    assert!(total >= 10_000);
}
