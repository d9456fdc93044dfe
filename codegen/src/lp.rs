//! Linear programs through Clarabel: the one place the polytope engine and the
//! design call an LP solver.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};
use nalgebra::DMatrix;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LpStatus {
    Optimal,
    Infeasible,
    Unbounded,
    /// The solver stopped without an answer (numerical trouble, iteration cap).
    Failed,
}

#[derive(Debug, Clone)]
pub struct LpResult {
    pub status: LpStatus,
    /// The maximizer (empty unless optimal).
    pub x: Vec<f64>,
    /// The maximum of c'x (+inf when unbounded, -inf when infeasible, NaN on failure).
    pub value: f64,
}

/// Dense matrix to Clarabel's compressed-column form (zeros dropped).
pub fn csc(m: &DMatrix<f64>) -> CscMatrix<f64> {
    let (r, c) = m.shape();
    let mut colptr = Vec::with_capacity(c + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    for j in 0..c {
        for i in 0..r {
            let v = m[(i, j)];
            if v != 0.0 {
                rowval.push(i);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(r, c, colptr, rowval, nzval)
}

pub fn quiet_settings() -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        max_iter: 400,
        ..DefaultSettings::default()
    }
}

/// maximize c'x subject to a x <= b and aeq x = beq (x free).
pub fn maximize(
    c: &[f64],
    a: &DMatrix<f64>,
    b: &[f64],
    eq: Option<(&DMatrix<f64>, &[f64])>,
) -> LpResult {
    let n = c.len();
    let meq = eq.map_or(0, |(e, _)| e.nrows());
    let m = a.nrows();
    let mut stacked = DMatrix::zeros(meq + m, n);
    let mut rhs = Vec::with_capacity(meq + m);
    if let Some((e, be)) = eq {
        stacked.view_mut((0, 0), (meq, n)).copy_from(e);
        rhs.extend_from_slice(be);
    }
    stacked.view_mut((meq, 0), (m, n)).copy_from(a);
    rhs.extend_from_slice(b);
    let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
    if meq > 0 {
        cones.push(ZeroConeT(meq));
    }
    if m > 0 {
        cones.push(NonnegativeConeT(m));
    }
    let p = CscMatrix::zeros((n, n));
    let q: Vec<f64> = c.iter().map(|v| -v).collect();
    let amat = csc(&stacked);
    let failed = LpResult {
        status: LpStatus::Failed,
        x: Vec::new(),
        value: f64::NAN,
    };
    let Ok(mut solver) = DefaultSolver::new(&p, &q, &amat, &rhs, &cones, quiet_settings()) else {
        return failed;
    };
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            let x = solver.solution.x.clone();
            let value = c.iter().zip(&x).map(|(a, b)| a * b).sum();
            LpResult {
                status: LpStatus::Optimal,
                x,
                value,
            }
        }
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => LpResult {
            status: LpStatus::Infeasible,
            x: Vec::new(),
            value: f64::NEG_INFINITY,
        },
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => LpResult {
            status: LpStatus::Unbounded,
            x: Vec::new(),
            value: f64::INFINITY,
        },
        _ => failed,
    }
}

/// The reference solution of a dense QP, minimize 0.5 z'Hz + f'z subject to
/// A z <= b (H n x n and A m x n row-major), by Clarabel with tight
/// tolerances (1e-11): what the tests compare the kernel's QP solver with.
/// None when Clarabel finds no solution (infeasible or failed).
pub fn reference_qp(h: &[f64], f: &[f64], a: &[f64], b: &[f64], n: usize) -> Option<Vec<f64>> {
    use clarabel::solver::{DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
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
