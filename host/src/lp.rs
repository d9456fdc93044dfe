//! Linear programs through Clarabel: the one place the polytope engine and the
//! design call an LP solver (the QPs Clarabel solves are in [`crate::qp`]).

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
