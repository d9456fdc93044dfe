use clarabel::algebra::CscMatrix;
use clarabel::solver::*;
use dswmpc_kernel::qp::{DenseConstraints, QpSolver, QpStatus};
use nalgebra::DMatrix;

fn lcg(s: &mut u64) -> f64 {
    *s = s
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*s >> 11) as f64) / ((1u64 << 53) as f64) * 2.0 - 1.0
}

fn clarabel_qp(h: &DMatrix<f64>, f: &[f64], a: &DMatrix<f64>, b: &[f64]) -> Option<Vec<f64>> {
    let n = h.nrows();
    let hu = DMatrix::from_fn(n, n, |r, c| if r <= c { h[(r, c)] } else { 0.0 });
    let p = dswmpc_codegen::lp::csc(&hu);
    let am = dswmpc_codegen::lp::csc(a);
    let cones = vec![NonnegativeConeT(b.len())];
    let mut settings = dswmpc_codegen::lp::quiet_settings();
    settings.tol_gap_abs = 1e-10;
    settings.tol_gap_rel = 1e-10;
    settings.tol_feas = 1e-10;
    let mut s = DefaultSolver::new(&p, f, &am, b, &cones, settings).ok()?;
    s.solve();
    matches!(s.solution.status, SolverStatus::Solved).then(|| s.solution.x.clone())
}

#[test]
fn kernel_qp_matches_clarabel_on_random_instances() {
    let _ = CscMatrix::<f64>::zeros((1, 1));
    let mut seed = 7u64;
    let mut worst: f64 = 0.0;
    let mut infeasible_agree = 0;
    for inst in 0..500 {
        let n = 2 + inst % 6;
        let m = 3 + (inst * 7) % 40;
        let g = DMatrix::from_fn(n, n, |_, _| lcg(&mut seed));
        let h = &g * g.transpose() + DMatrix::identity(n, n) * 0.1;
        let f: Vec<f64> = (0..n).map(|_| 3.0 * lcg(&mut seed)).collect();
        let a = DMatrix::from_fn(m, n, |_, _| lcg(&mut seed));
        let shift = if inst % 10 == 9 { -2.0 } else { 0.2 };
        let b: Vec<f64> = (0..m).map(|_| lcg(&mut seed).abs() + shift).collect();
        let l = h.clone().cholesky().unwrap().l();
        let lrow: Vec<f64> = (0..n * n).map(|k| l[(k / n, k % n)]).collect();
        let arow: Vec<f64> = (0..m * n).map(|k| a[(k / n, k % n)]).collect();
        let mut solver = QpSolver::<f64, 8>::new(n, &lrow).unwrap();
        let mut fz = [0.0; 8];
        fz[..n].copy_from_slice(&f);
        let mut z = [0.0; 8];
        let res = solver.solve(
            &fz,
            &DenseConstraints {
                a: &arow,
                b: &b,
                n,
                norms: &[],
            },
            500,
            &mut z,
        );
        let reference = clarabel_qp(&h, &f, &a, &b);
        match (res.status, reference) {
            (QpStatus::Optimal, Some(x)) => {
                let err = x
                    .iter()
                    .zip(&z)
                    .map(|(p, q)| (p - q).abs())
                    .fold(0.0, f64::max);
                worst = worst.max(err);
                assert!(
                    err < 1e-6,
                    "instance {inst}: error {err}, kernel {:?} clarabel {:?}",
                    &z[..n],
                    x
                );
            }
            (QpStatus::Infeasible, None) => infeasible_agree += 1,
            (s, r) => panic!("instance {inst}: kernel {s:?}, clarabel {:?}", r.is_some()),
        }
    }
    println!("worst error {worst:.3e}, infeasible agreed {infeasible_agree}");
}
