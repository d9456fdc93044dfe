//! The anchors of the QP benchmark: Clarabel and OSQP on the same dense
//! QPs as the kernel, timed.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use nalgebra::DMatrix;
use std::hint::black_box;
use std::time::Instant;

/// Clarabel on the dense QP (h, f, a, b) of n variables: mean setup and
/// solve times (ns) over `reps` runs after an untimed one, and its answer.
pub fn clarabel_time(
    h: &[f64],
    f: &[f64],
    a: &[f64],
    b: &[f64],
    n: usize,
    reps: usize,
) -> (f64, f64, Option<Vec<f64>>) {
    let m = b.len();
    let hu = DMatrix::from_fn(n, n, |r, c| if r <= c { h[r * n + c] } else { 0.0 });
    let am = DMatrix::from_fn(m, n, |r, c| a[r * n + c]);
    let p: CscMatrix<f64> = dswmpc_codegen::lp::csc(&hu);
    let am = dswmpc_codegen::lp::csc(&am);
    let cones = [NonnegativeConeT(m)];
    let settings = dswmpc_codegen::lp::quiet_settings();
    let mut x = None;
    let (mut setup, mut solve) = (0u128, 0u128);
    for rep in 0..=reps {
        let t0 = Instant::now();
        let mut s = DefaultSolver::new(&p, f, &am, b, &cones, settings.clone()).expect("Clarabel");
        let t1 = Instant::now();
        s.solve();
        let t2 = Instant::now();
        if rep == 0 {
            // untimed first run; its answer is the one checked
            x = matches!(
                s.solution.status,
                SolverStatus::Solved | SolverStatus::AlmostSolved
            )
            .then(|| s.solution.x.clone());
        } else {
            setup += (t1 - t0).as_nanos();
            solve += (t2 - t1).as_nanos();
        }
        black_box(&s.solution.x);
    }
    (setup as f64 / reps as f64, solve as f64 / reps as f64, x)
}

/// OSQP 0.6 on the dense QP (h, f, a, b) of n variables (eps 1e-6,
/// polished): mean setup and solve times (ns) over `reps` runs after an
/// untimed one, its answer, and whether the polish succeeded.
pub fn osqp_time(
    h: &[f64],
    f: &[f64],
    a: &[f64],
    b: &[f64],
    n: usize,
    reps: usize,
) -> (f64, f64, Option<Vec<f64>>, bool) {
    let m = b.len();
    let p = osqp::CscMatrix::from_row_iter(n, n, h.iter().copied()).into_upper_tri();
    let am = osqp::CscMatrix::from_row_iter(m, n, a.iter().copied());
    // OSQP_INFTY = 1e30 stands for "no lower bound"
    let l = vec![-1e30; m];
    let settings = osqp::Settings::default()
        .verbose(false)
        .eps_abs(1e-6)
        .eps_rel(1e-6)
        .polish(true);
    let mut x = None;
    let mut polished = false;
    let (mut setup, mut solve) = (0u128, 0u128);
    for rep in 0..=reps {
        let t0 = Instant::now();
        let mut prob = osqp::Problem::new(&p, f, &am, &l, b, &settings).expect("OSQP setup");
        let t1 = Instant::now();
        let status = prob.solve();
        let t2 = Instant::now();
        if rep == 0 {
            x = match status {
                osqp::Status::Solved(s) => {
                    polished = s.polish_status() == osqp::PolishStatus::Successful;
                    Some(s.x().to_vec())
                }
                _ => None,
            };
        } else {
            setup += (t1 - t0).as_nanos();
            solve += (t2 - t1).as_nanos();
            black_box(status.x());
        }
    }
    (
        setup as f64 / reps as f64,
        solve as f64 / reps as f64,
        x,
        polished,
    )
}
