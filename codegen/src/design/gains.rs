//! Gains K_i (local LQR), Assumption 1 (every F_ii and every collective F^m
//! Schur) and the block-diagonal terminal weights P = diag(P_i) with one Lyapunov
//! inequality F'PF - P <= -(Q + K'RK) for all topologies at once (an SDP).

use super::{Progress, SET_MARGIN};
use crate::error::DesignError;
use crate::linalg::{block_diag, dlqr, spectral_radius};
use crate::lp::{csc, quiet_settings};
use crate::spec::Spec;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSolver, IPSolver, PSDTriangleConeT, SolverStatus, SupportedConeT};
use nalgebra::DMatrix;

pub struct Gains {
    pub k: Vec<DMatrix<f64>>,
    pub p: Vec<DMatrix<f64>>,
    /// Offsets of each subsystem's states and inputs in the collective vectors.
    pub x_off: Vec<usize>,
    pub u_off: Vec<usize>,
    pub collective_radius: Vec<f64>,
    pub lyapunov_margin: f64,
}

/// Collective A^m, B^m of a topology (Eq. 9): local blocks plus the couplings in force.
pub fn collective(spec: &Spec, topology: usize) -> (DMatrix<f64>, DMatrix<f64>) {
    let (xo, uo) = offsets(spec);
    let nx: usize = spec.subsystems.iter().map(|s| s.nx()).sum();
    let nu: usize = spec.subsystems.iter().map(|s| s.nu()).sum();
    let mut a = DMatrix::zeros(nx, nx);
    let mut b = DMatrix::zeros(nx, nu);
    for (i, s) in spec.subsystems.iter().enumerate() {
        a.view_mut((xo[i], xo[i]), (s.nx(), s.nx())).copy_from(&s.a);
        b.view_mut((xo[i], uo[i]), (s.nx(), s.nu())).copy_from(&s.b);
        for &j in &spec.topologies[topology].neighbors[i] {
            if let Some(c) = spec.coupling(i, j) {
                a.view_mut((xo[i], xo[j]), (c.a.nrows(), c.a.ncols()))
                    .copy_from(&c.a);
                b.view_mut((xo[i], uo[j]), (c.b.nrows(), c.b.ncols()))
                    .copy_from(&c.b);
            }
        }
    }
    (a, b)
}

pub fn offsets(spec: &Spec) -> (Vec<usize>, Vec<usize>) {
    let mut xo = Vec::new();
    let mut uo = Vec::new();
    let (mut x, mut u) = (0, 0);
    for s in &spec.subsystems {
        xo.push(x);
        uo.push(u);
        x += s.nx();
        u += s.nu();
    }
    (xo, uo)
}

/// Q + K'RK of the whole plant (block-diagonal over the subsystems, Q_i +
/// K_i' R_i K_i each): the stage cost under the terminal law u = K x, the
/// right-hand side of the Lyapunov inequality F'PF - P <= -(Q + K'RK) that
/// the terminal weights P satisfy in every topology (Assumption 1).
pub fn closed_loop_weight(spec: &Spec, k: &[DMatrix<f64>]) -> DMatrix<f64> {
    block_diag(
        &spec
            .subsystems
            .iter()
            .zip(k)
            .map(|(s, ki)| &s.q + ki.transpose() * &s.r * ki)
            .collect::<Vec<_>>(),
    )
}

/// The local gains K_i (discrete LQR of each subsystem), the terminal weights
/// P_i (one block-diagonal P for every topology) and the collective spectral radii.
pub fn design_gains(spec: &Spec, progress: &dyn Progress) -> Result<Gains, DesignError> {
    let mut k = Vec::new();
    for (i, s) in spec.subsystems.iter().enumerate() {
        let Some((ki, _)) = dlqr(&s.a, &s.b, &s.q, &s.r) else {
            return Err(DesignError::at(Some(i), None, "K", "the LQR Riccati iteration does not converge: (A, B) not stabilizable with these Q, R"));
        };
        let rho = spectral_radius(&(&s.a + &s.b * &ki));
        if rho >= 1.0 - 1e-9 {
            return Err(DesignError::at(Some(i), None, "K", format!("F_ii = A_ii + B_ii K_i is not Schur (spectral radius {rho:.6}); Assumption 1 (i) fails")));
        }
        k.push(ki);
    }
    let kbig = block_diag(&k);
    let mut fs = Vec::new();
    let mut radius = Vec::new();
    progress.step(
        "Assumption 1: collective closed loops",
        spec.topologies.len() as u64,
    );
    for (t, top) in spec.topologies.iter().enumerate() {
        let (a, b) = collective(spec, t);
        let f = &a + &b * &kbig;
        let rho = spectral_radius(&f);
        if rho >= 1.0 - 1e-9 {
            return Err(DesignError::at(None, Some(&top.name), "F", format!("the collective closed loop A + B K is not Schur (spectral radius {rho:.6}); Assumption 1 (ii) fails")));
        }
        radius.push(rho);
        fs.push(f);
        progress.tick();
    }
    progress.done();
    let qbar = closed_loop_weight(spec, &k);
    progress.step("terminal weights P (SDP)", 1);
    // the SDP aims at (1 + zeta) Qbar + delta I: its P meets F'PF - P <= -Qbar
    // with about delta to spare (the check's margin), not at the solver's
    // accuracy, and with zeta Qbar more where the spec asks for a slack that
    // the dwell-time certificate can use (design.lyapunov_slack)
    let delta = SET_MARGIN * (1.0 + qbar.abs().max());
    let qaim = &qbar * (1.0 + spec.design.lyapunov_slack)
        + DMatrix::identity(qbar.nrows(), qbar.ncols()) * delta;
    let p = lyapunov_cutting_planes(spec, &fs, &qaim)?;
    progress.tick();
    progress.done();
    let pbig = block_diag(&p);
    let margin = fs
        .iter()
        .map(|f| lyapunov_residual(f, &pbig, &qbar))
        .fold(f64::NEG_INFINITY, f64::max);
    let (x_off, u_off) = offsets(spec);
    Ok(Gains {
        k,
        p,
        x_off,
        u_off,
        collective_radius: radius,
        lyapunov_margin: margin,
    })
}

/// Largest eigenvalue of F'PF - P + Qbar (<= 0 when the inequality holds).
fn lyapunov_residual(f: &DMatrix<f64>, p: &DMatrix<f64>, qbar: &DMatrix<f64>) -> f64 {
    let m = f.transpose() * p * f - p + qbar;
    ((&m + m.transpose()) * 0.5)
        .symmetric_eigen()
        .eigenvalues
        .max()
}

/// The SDP with one LMI per topology grows with the topology count (2401 for
/// Example 3). Most LMIs are inactive at the optimum, so solve it on a working
/// set, add the topologies whose inequality the solution violates, and repeat:
/// the result satisfies every LMI (checked by eigenvalues) and is the optimum of
/// the full problem, since the full problem's optimum is feasible for each
/// relaxation and the last relaxation's optimum is feasible for the full one.
fn lyapunov_cutting_planes(
    spec: &Spec,
    fs: &[DMatrix<f64>],
    qbar: &DMatrix<f64>,
) -> Result<Vec<DMatrix<f64>>, DesignError> {
    // start from the most and the least coupled topologies
    let coupling_count: Vec<usize> = spec
        .topologies
        .iter()
        .map(|t| t.neighbors.iter().map(|n| n.len()).sum())
        .collect();
    let mut work: Vec<usize> = Vec::new();
    if let Some(t) = (0..fs.len()).max_by_key(|&t| (coupling_count[t], usize::MAX - t)) {
        work.push(t);
    }
    if let Some(t) = (0..fs.len()).min_by_key(|&t| (coupling_count[t], t)) {
        if !work.contains(&t) {
            work.push(t);
        }
    }
    let tol = 1e-9 * (1.0 + qbar.abs().max());
    for _round in 0..200 {
        let sub: Vec<DMatrix<f64>> = work.iter().map(|&t| fs[t].clone()).collect();
        let p = common_block_lyapunov(spec, &sub, qbar)?;
        let pbig = block_diag(&p);
        let mut violated: Vec<(f64, usize)> = (0..fs.len())
            .filter(|t| !work.contains(t))
            .map(|t| (lyapunov_residual(&fs[t], &pbig, qbar), t))
            .filter(|(r, _)| *r > tol)
            .collect();
        if violated.is_empty() {
            return Ok(p);
        }
        violated.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        work.extend(violated.iter().take(8).map(|(_, t)| *t));
    }
    Err(DesignError::at(
        None,
        None,
        "P",
        "the cutting-plane SDP for P did not settle in 200 rounds",
    ))
}

/// Index of (r, c), r <= c, in Clarabel's packed upper triangle (column-wise).
fn svec_index(r: usize, c: usize) -> usize {
    c * (c + 1) / 2 + r
}

/// svec of a symmetric matrix: upper triangle column by column, off-diagonal
/// entries times sqrt(2) (Clarabel's PSDTriangleCone convention).
fn svec(m: &DMatrix<f64>) -> Vec<f64> {
    let n = m.nrows();
    let mut v = vec![0.0; n * (n + 1) / 2];
    for c in 0..n {
        for r in 0..=c {
            let s = if r == c {
                1.0
            } else {
                std::f64::consts::SQRT_2
            };
            v[svec_index(r, c)] = s * 0.5 * (m[(r, c)] + m[(c, r)]);
        }
    }
    v
}

/// Smallest-trace block-diagonal P >= eps I with P - F'PF - Qbar >= 0 for every F.
fn common_block_lyapunov(
    spec: &Spec,
    fs: &[DMatrix<f64>],
    qbar: &DMatrix<f64>,
) -> Result<Vec<DMatrix<f64>>, DesignError> {
    let (xo, _) = offsets(spec);
    let n = qbar.nrows();
    // decision variables: the upper triangle of each block P_i
    let mut basis: Vec<DMatrix<f64>> = Vec::new();
    let mut block_of = Vec::new();
    for (i, s) in spec.subsystems.iter().enumerate() {
        for c in 0..s.nx() {
            for r in 0..=c {
                let mut e = DMatrix::zeros(n, n);
                e[(xo[i] + r, xo[i] + c)] = 1.0;
                e[(xo[i] + c, xo[i] + r)] = 1.0;
                basis.push(e);
                block_of.push((i, r, c));
            }
        }
    }
    let nv = basis.len();
    let sn = n * (n + 1) / 2;
    let mut rows: Vec<Vec<f64>> = Vec::new(); // each row: coefficients of the nv variables
    let mut rhs = Vec::new();
    let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
    // s = b - A x = svec(M(x)) with M(x) = sum_k x_k M_k - C  =>  A = -svec(M_k), b = -svec(C)
    for f in fs {
        let cols: Vec<Vec<f64>> = basis
            .iter()
            .map(|e| svec(&(e - f.transpose() * e * f)))
            .collect();
        let b = svec(qbar);
        for r in 0..sn {
            rows.push(cols.iter().map(|c| -c[r]).collect());
            rhs.push(-b[r]);
        }
        cones.push(PSDTriangleConeT(n));
    }
    // P_i - eps I >= 0
    let eps = 1e-6;
    for (i, s) in spec.subsystems.iter().enumerate() {
        let ni = s.nx();
        let si = ni * (ni + 1) / 2;
        let start = rows.len();
        for _ in 0..si {
            rows.push(vec![0.0; nv]);
            rhs.push(0.0);
        }
        for (k, &(bi, r, c)) in block_of.iter().enumerate() {
            if bi == i {
                let sc = if r == c {
                    1.0
                } else {
                    std::f64::consts::SQRT_2
                };
                rows[start + svec_index(r, c)][k] = -sc;
            }
        }
        for d in 0..ni {
            rhs[start + svec_index(d, d)] = -eps;
        }
        cones.push(PSDTriangleConeT(ni));
    }
    // minimize trace(P)
    let q: Vec<f64> = block_of
        .iter()
        .map(|&(_, r, c)| if r == c { 1.0 } else { 0.0 })
        .collect();
    let a = DMatrix::from_fn(rows.len(), nv, |r, c| rows[r][c]);
    let p = CscMatrix::zeros((nv, nv));
    let fail = |m: String| DesignError::at(None, None, "P", m);
    let mut solver = DefaultSolver::new(&p, &q, &csc(&a), &rhs, &cones, quiet_settings())
        .map_err(|e| fail(format!("cannot set up the LMI: {e:?}")))?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        s => {
            return Err(fail(format!(
                "no block-diagonal P satisfies F'PF - P <= -(Q + K'RK) even for {} of the topologies (SDP status {s:?}): no common Lyapunov function of this structure",
                fs.len()
            )))
        }
    }
    let x = &solver.solution.x;
    let mut out: Vec<DMatrix<f64>> = spec
        .subsystems
        .iter()
        .map(|s| DMatrix::zeros(s.nx(), s.nx()))
        .collect();
    for (k, &(i, r, c)) in block_of.iter().enumerate() {
        out[i][(r, c)] = x[k];
        out[i][(c, r)] = x[k];
    }
    Ok(out)
}
