//! The figures and checks of the stability argument (docs/notes.md,
//! "Stability: what is proved") that the inclusion checks do not cover:
//! the cost weights are positive definite (the convergence theorem's (A4)),
//! every collective terminal-law loop contracts in the common P-norm (the
//! convergence of the true state), and the factor by which a switch may
//! raise the summed cost (Lemma 2).
//!
//! The contraction follows from the Lyapunov check with Q + K'RK > 0
//! (F'PF <= P - Qbar < P); it is checked on its own as a second opinion and
//! because its figure, lambda_F, is what the convergence proof uses. It can
//! fail only together with one of those (the mutation test grows P_1).

use crate::design::gains::collective;
use crate::design::Design;
use crate::linalg::block_diag;
use nalgebra::DMatrix;

/// The stability figures of a design.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StabilityFigures {
    /// lambda_F = max over topologies of ||P^1/2 F^m P^-1/2||: |F^m x|_P <=
    /// lambda_F |x|_P in every topology (< 1 for convergence; NaN if P is
    /// not positive definite).
    pub contraction: f64,
    /// mu = max_i lambda_max(Q_i^-1/2 P_i Q_i^-1/2): a switch multiplies the
    /// summed cost by at most mu (Lemma 2; NaN if a Q_i is not positive
    /// definite).
    pub jump_factor: f64,
    /// Smallest eigenvalue of any Q_i and of any R_i.
    pub q_min: f64,
    pub r_min: f64,
}

/// lambda_max(L^-1 M L^-T) with S = L L' (Cholesky): the largest eigenvalue of
/// M relative to S; NaN if S is not positive definite.
pub(super) fn relative_max(m: &DMatrix<f64>, s: &DMatrix<f64>) -> f64 {
    let Some(ch) = s.clone().cholesky() else {
        return f64::NAN;
    };
    let l = ch.l();
    let Some(li) = l.clone().try_inverse() else {
        return f64::NAN;
    };
    let r = &li * m * li.transpose();
    ((&r + r.transpose()) * 0.5)
        .symmetric_eigen()
        .eigenvalues
        .max()
}

/// The largest of `v`, NaN if any is (f64::max would drop it).
fn worst(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(0.0, |m: f64, x| {
        if m.is_nan() || x.is_nan() {
            f64::NAN
        } else {
            m.max(x)
        }
    })
}

/// Smallest eigenvalue of the symmetric part of `m`.
pub(super) fn min_eig(m: &DMatrix<f64>) -> f64 {
    ((m + m.transpose()) * 0.5)
        .symmetric_eigen()
        .eigenvalues
        .min()
}

/// The figures of `d`.
pub fn figures(d: &Design) -> StabilityFigures {
    let spec = &d.spec;
    let k: Vec<DMatrix<f64>> = d.subsystems.iter().map(|s| s.k.clone()).collect();
    let kbig = block_diag(&k);
    let pbig = block_diag(&d.subsystems.iter().map(|s| s.p.clone()).collect::<Vec<_>>());
    let contraction = worst((0..spec.topologies.len()).map(|t| {
        let (a, b) = collective(spec, t);
        let f = &a + &b * &kbig;
        // ||P^1/2 F P^-1/2||^2 = lambda_max(F'PF relative to P)
        relative_max(&(f.transpose() * &pbig * &f), &pbig)
            .max(0.0)
            .sqrt()
    }));
    let jump_factor = worst(
        spec.subsystems
            .iter()
            .zip(&d.subsystems)
            .map(|(s, sd)| relative_max(&sd.p, &s.q)),
    );
    let q_min = spec
        .subsystems
        .iter()
        .map(|s| min_eig(&s.q))
        .fold(f64::INFINITY, f64::min);
    let r_min = spec
        .subsystems
        .iter()
        .map(|s| min_eig(&s.r))
        .fold(f64::INFINITY, f64::min);
    StabilityFigures {
        contraction,
        jump_factor,
        q_min,
        r_min,
    }
}
