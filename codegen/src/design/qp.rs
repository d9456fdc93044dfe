//! The condensed QP of Eq. 35 for one subsystem: decision z = (x^(0), u^(0..N-1)),
//! predictions x^(k) = Phi_k z + (reference terms), and the Hessian of
//! sum_{k<N} (|x^(k)|_Q^2 + |u^(k)|_R^2) + |x^(N)|_P^2 written as 0.5 z' H z + f' z.
//! H depends on the tables only, so it and its Cholesky factor are computed here.

use crate::error::DesignError;
use nalgebra::DMatrix;

/// The condensed QP of one subsystem (the tables' `prediction`, `hessian`,
/// `hessian_chol`).
pub struct CondensedQp {
    /// Decision variables nx + N nu.
    pub nz: usize,
    /// Phi_0 .. Phi_N (each nx x nz).
    pub prediction: Vec<DMatrix<f64>>,
    /// H, with 0.5 z' H z the cost.
    pub hessian: DMatrix<f64>,
    /// Lower factor L, H = L L'.
    pub chol: DMatrix<f64>,
    /// The linear term as a map of the couplings ([`linear_map`]).
    pub f_map: DMatrix<f64>,
}

/// The condensed prediction of x(k+1) = A x(k) + B u(k) over the horizon N:
/// Phi_0 .. Phi_N (each n x (n + N m)) with x(k) = Phi_k z for
/// z = (x(0), u(0), ..., u(N-1)). The one condenser of the code: the nodes'
/// QP (Eq. 35, the neighbours' reference terms added by the kernel) and the
/// CSwMPC baseline (Eq. 27 on the collective model, x(0) measured) both use it.
pub fn predictions(a: &DMatrix<f64>, b: &DMatrix<f64>, horizon: usize) -> Vec<DMatrix<f64>> {
    let (n, m) = (a.nrows(), b.ncols());
    let nz = n + horizon * m;
    let mut phi = Vec::with_capacity(horizon + 1);
    let mut cur = DMatrix::zeros(n, nz);
    cur.view_mut((0, 0), (n, n))
        .copy_from(&DMatrix::identity(n, n));
    phi.push(cur.clone());
    for k in 0..horizon {
        let mut next = a * &cur;
        let mut blk = next.view_mut((0, n + k * m), (n, m));
        blk += b;
        cur = next;
        phi.push(cur.clone());
    }
    phi
}

/// S with z' S z = sum_{k<N} (|x(k)|_Q^2 + |u(k)|_R^2) + |x(N)|_P^2 on the
/// [`predictions`] `phi` (z = (x(0), u(0..N-1)), R of size m): not
/// symmetrized, so that each caller forms its Hessian S + S' (and the CSwMPC
/// its linear term 2 S_ux) from the same sums.
pub fn cost_matrix(
    phi: &[DMatrix<f64>],
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> DMatrix<f64> {
    let horizon = phi.len().saturating_sub(1);
    let m = r.nrows();
    let (n, nz) = phi.first().map_or((0, 0), |f| (f.nrows(), f.ncols()));
    let mut h = DMatrix::zeros(nz, nz);
    for (k, ph) in phi.iter().enumerate() {
        let w = if k < horizon { q } else { p };
        h += ph.transpose() * w * ph;
    }
    for k in 0..horizon {
        let mut blk = h.view_mut((n + k * m, n + k * m), (m, m));
        blk += r;
    }
    h
}

/// The condensed QP of one subsystem with horizon `horizon` (Eq. 35's cost).
pub fn condensed(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
    horizon: usize,
    subsystem: usize,
) -> Result<CondensedQp, DesignError> {
    let nz = a.nrows() + horizon * b.ncols();
    let phi = predictions(a, b, horizon);
    let h = cost_matrix(&phi, q, r, p);
    let h = (&h + h.transpose()) * 1.0; // 2 x (symmetrized half-sum): 0.5 z'Hz = cost
    let Some(ch) = h.clone().cholesky() else {
        return Err(DesignError::at(
            Some(subsystem),
            None,
            "QP",
            "the condensed Hessian is not positive definite (check Q, R)",
        ));
    };
    let f_map = linear_map(&phi, a, q, p);
    Ok(CondensedQp {
        nz,
        prediction: phi,
        hessian: h,
        chol: ch.l(),
        f_map,
    })
}

/// The linear term f = 2 sum_{k=1..N} Phi_k' W_k psi_k of the cost (W_k = Q,
/// P at k = N) as a map of the couplings c_0..c_{N-1} of Eq. 32 (psi_0 = 0,
/// psi_{k+1} = A psi_k + c_k): f = G (c_0; ...; c_{N-1}), G nz x N n with
/// block G_j = 2 sum_{k>j} Phi_k' W_k A^(k-1-j), by G_{N-1} = 2 Phi_N' P and
/// G_j = 2 Phi_{j+1}' Q + G_{j+1} A. Constant per subsystem: the node's step
/// takes f as one product with it instead of the sum over the horizon.
pub fn linear_map(
    phi: &[DMatrix<f64>],
    a: &DMatrix<f64>,
    q: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> DMatrix<f64> {
    let horizon = phi.len().saturating_sub(1);
    let (n, nz) = phi.first().map_or((0, 0), |f| (f.nrows(), f.ncols()));
    let mut g = DMatrix::zeros(nz, horizon * n);
    let mut next: Option<DMatrix<f64>> = None;
    for j in (0..horizon).rev() {
        let w = if j + 1 < horizon { q } else { p };
        let mut gj = phi[j + 1].transpose() * w * 2.0;
        if let Some(prev) = &next {
            gj += prev * a;
        }
        g.view_mut((0, j * n), (nz, n)).copy_from(&gj);
        next = Some(gj);
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hessian_matches_cost() {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 0.0, 1.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.5, 1.0]);
        let q = DMatrix::identity(2, 2);
        let r = DMatrix::identity(1, 1) * 0.5;
        let p = DMatrix::identity(2, 2) * 3.0;
        let qp = condensed(&a, &b, &q, &r, &p, 3, 0).unwrap();
        let z = nalgebra::DVector::from_vec(vec![0.3, -0.2, 0.1, -0.4, 0.25]);
        // simulate the cost directly
        let mut x = z.rows(0, 2).into_owned();
        let mut cost = 0.0;
        for k in 0..3 {
            let u = z.rows(2 + k, 1).into_owned();
            cost += (x.transpose() * &q * &x)[(0, 0)] + (u.transpose() * &r * &u)[(0, 0)];
            x = &a * &x + &b * &u;
        }
        cost += (x.transpose() * &p * &x)[(0, 0)];
        let quad = 0.5 * (z.transpose() * &qp.hessian * &z)[(0, 0)];
        assert!((cost - quad).abs() < 1e-12, "{cost} {quad}");
        let l = &qp.chol;
        assert!((l * l.transpose() - &qp.hessian).abs().max() < 1e-12);
    }
}
