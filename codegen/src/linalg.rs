//! Small dense linear algebra the design needs beyond nalgebra: spectral radius,
//! the discrete LQR gain, and stabilizability.

use nalgebra::DMatrix;

/// Largest modulus of the eigenvalues.
pub fn spectral_radius(m: &DMatrix<f64>) -> f64 {
    if m.nrows() == 0 {
        return 0.0;
    }
    m.complex_eigenvalues()
        .iter()
        // libm's hypot, not Complex::norm's (glibc's): the same on every CPU
        .map(|c| libm::hypot(c.re, c.im))
        .fold(0.0, f64::max)
}

pub fn is_schur(m: &DMatrix<f64>) -> bool {
    spectral_radius(m) < 1.0 - 1e-9
}

/// Infinite-horizon discrete LQR: returns (K, P) with u = K x (note the sign:
/// A + B K is the closed loop) and P the solution of the Riccati equation.
/// `None` if the Riccati iteration does not converge (pair not stabilizable).
pub fn dlqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
    let mut p = q.clone();
    for _ in 0..100_000 {
        let btp = b.transpose() * &p;
        let s = r + &btp * b;
        let gain = s.clone().lu().solve(&(&btp * a))?;
        let next = q + a.transpose() * &p * a - a.transpose() * &p * b * &gain;
        let next = (&next + next.transpose()) * 0.5;
        let diff = (&next - &p).abs().max();
        let scale = 1.0 + next.abs().max();
        p = next;
        if !p.iter().all(|v| v.is_finite()) || scale > 1e12 {
            return None;
        }
        if diff <= 1e-13 * scale {
            let btp = b.transpose() * &p;
            let s = r + &btp * b;
            let k = -s.lu().solve(&(&btp * a))?;
            if !is_schur(&(a + b * &k)) {
                return None;
            }
            return Some((k, p));
        }
    }
    None
}

/// PBH test: every eigenvalue with modulus >= 1 is controllable.
pub fn is_stabilizable(a: &DMatrix<f64>, b: &DMatrix<f64>) -> bool {
    let n = a.nrows();
    let q = DMatrix::identity(n, n);
    let r = DMatrix::identity(b.ncols(), b.ncols());
    dlqr(a, b, &q, &r).is_some()
}

/// Block-diagonal matrix of the given blocks.
pub fn block_diag(blocks: &[DMatrix<f64>]) -> DMatrix<f64> {
    let r: usize = blocks.iter().map(|b| b.nrows()).sum();
    let c: usize = blocks.iter().map(|b| b.ncols()).sum();
    let mut out = DMatrix::zeros(r, c);
    let (mut i, mut j) = (0, 0);
    for b in blocks {
        out.view_mut((i, j), (b.nrows(), b.ncols())).copy_from(b);
        i += b.nrows();
        j += b.ncols();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lqr_double_integrator() {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 0.0, 1.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.5, 1.0]);
        let (k, p) = dlqr(&a, &b, &DMatrix::identity(2, 2), &DMatrix::identity(1, 1)).unwrap();
        let f = &a + &b * &k;
        assert!(spectral_radius(&f) < 1.0);
        // Riccati residual
        let res =
            DMatrix::<f64>::identity(2, 2) + k.transpose() * &k + f.transpose() * &p * &f - &p;
        assert!(res.abs().max() < 1e-9, "{res}");
    }

    #[test]
    fn unstabilizable_detected() {
        let a = DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 0.5]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        assert!(!is_stabilizable(&a, &b));
        let b2 = DMatrix::from_row_slice(2, 1, &[1.0, 0.0]);
        assert!(is_stabilizable(&a, &b2));
    }
}
