//! Quadratic programs through Clarabel (the kernel's own QP solver is
//! `dswmpc_kernel::qp`): the dense reference QP the parity tests compare the
//! kernel with ([`reference_qp`]), and the sparse QP of the coordinated
//! start-up plan and the clairvoyant bound ([`SparseQp`]).

use crate::lp::{csc, quiet_settings, LpStatus};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT, ZeroConeT,
};
use nalgebra::DMatrix;

/// The reference solution of a dense QP, minimize 0.5 z'Hz + f'z subject to
/// A z <= b (H n x n and A m x n row-major), by Clarabel with tight
/// tolerances (1e-11): what the tests compare the kernel's QP solver with.
/// None when Clarabel finds no solution (infeasible or failed).
pub fn reference_qp(h: &[f64], f: &[f64], a: &[f64], b: &[f64], n: usize) -> Option<Vec<f64>> {
    let m = b.len();
    if h.len() != n * n || f.len() != n || a.len() != m * n {
        return None;
    }
    let hu = DMatrix::from_fn(n, n, |r, c| if r <= c { h[r * n + c] } else { 0.0 });
    let am = DMatrix::from_fn(m, n, |r, c| a[r * n + c]);
    let mut settings = quiet_settings();
    settings.tol_gap_abs = 1e-11;
    settings.tol_gap_rel = 1e-11;
    settings.tol_feas = 1e-11;
    let cones = vec![NonnegativeConeT(m)];
    let mut s = DefaultSolver::new(&csc(&hu), f, &csc(&am), b, &cones, settings).ok()?;
    s.solve();
    match s.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Some(s.solution.x.clone()),
        _ => None,
    }
}

/// A sparse convex QP: minimize 0.5 z'Pz + q'z subject to Aeq z = beq and
/// A z <= b. Matrices are (row, column, value) triplets; P only its upper
/// triangle (row <= column), repeated entries add up.
#[derive(Debug, Clone, Default)]
pub struct SparseQp {
    pub n: usize,
    pub p: Vec<(usize, usize, f64)>,
    pub q: Vec<f64>,
    pub eq: Vec<(usize, usize, f64)>,
    pub beq: Vec<f64>,
    pub ineq: Vec<(usize, usize, f64)>,
    pub b: Vec<f64>,
}

impl SparseQp {
    /// Solve by Clarabel (tolerances 1e-9): the minimizer, or the status
    /// (`Infeasible`, `Failed`) when there is none.
    pub fn solve(&self) -> Result<Vec<f64>, LpStatus> {
        let (n, meq, m) = (self.n, self.beq.len(), self.b.len());
        let triplets = |t: &[(usize, usize, f64)], rows: usize, shift: usize| {
            let (mut i, mut j, mut v) = (Vec::new(), Vec::new(), Vec::new());
            for &(r, c, x) in t {
                if r < rows && c < n && x != 0.0 {
                    i.push(r + shift);
                    j.push(c);
                    v.push(x);
                }
            }
            (i, j, v)
        };
        let (pi, pj, pv) = triplets(&self.p, n, 0);
        let pmat = CscMatrix::new_from_triplets(n, n, pi, pj, pv);
        let (mut ai, mut aj, mut av) = triplets(&self.eq, meq, 0);
        let (bi, bj, bv) = triplets(&self.ineq, m, meq);
        ai.extend(bi);
        aj.extend(bj);
        av.extend(bv);
        let amat = CscMatrix::new_from_triplets(meq + m, n, ai, aj, av);
        let rhs: Vec<f64> = self.beq.iter().chain(&self.b).copied().collect();
        let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
        if meq > 0 {
            cones.push(ZeroConeT(meq));
        }
        if m > 0 {
            cones.push(NonnegativeConeT(m));
        }
        let mut settings = quiet_settings();
        settings.tol_gap_abs = 1e-9;
        settings.tol_gap_rel = 1e-9;
        settings.tol_feas = 1e-9;
        let mut s = DefaultSolver::new(&pmat, &self.q, &amat, &rhs, &cones, settings)
            .map_err(|_| LpStatus::Failed)?;
        s.solve();
        match s.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(s.solution.x.clone()),
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                Err(LpStatus::Infeasible)
            }
            _ => Err(LpStatus::Failed),
        }
    }
}
