//! The solver's inner step (Goldfarb and Idnani's step 2) and what it
//! carries from one call to the next.

use super::{dot_all, zero, QpSolver};
use crate::real::Real;

impl<T: Real, const NZ: usize> QpSolver<T, NZ> {
    /// One active-set change toward the violated row `toward` (Goldfarb and
    /// Idnani's step 2): the primal and dual directions, the step lengths,
    /// then the row added (a full step) or an active row dropped (a partial
    /// one). Out of line and independent of the [`Constraints`](super::Constraints): one copy
    /// serves every solve, so the worst-case analysis of the step
    /// (docs/wcet.md) times it on its own. Its loops run over n, q and k <
    /// q, at most NZ each.
    #[inline(never)]
    pub(super) fn change(&mut self, toward: &mut Toward<T, NZ>, z: &mut [T; NZ]) -> Change {
        let n = self.n.min(NZ);
        let q = self.q.min(n);
        let np = &toward.np;
        // d = J' np (J' and np zero from n on: full-length products); for
        // a row with one nonzero entry k (an input's bound) the one product
        // J'_ck np_k, from zero: the same sum, as every other product is a
        // zero (J is finite) and adding zeros to zero leaves +0
        let mut d: [T; NZ] = zero();
        match toward.single {
            Some(k) if k < NZ => {
                for (dc, jc) in d.iter_mut().zip(&self.j).take(n) {
                    *dc = T::ZERO + jc[k] * np[k];
                }
            }
            _ => {
                for (dc, jc) in d.iter_mut().zip(&self.j).take(n) {
                    *dc = dot_all(jc, np);
                }
            }
        }
        // primal direction zd = J2 d2, dual direction rr = R^-1 d1
        // (the columns q..n as slices: an iterator's skip and take
        // cost more per column on the target than its 7 products)
        let mut zd: [T; NZ] = zero();
        let mut d2 = T::ZERO; // |d2|^2
        if let (Some(js), Some(ds)) = (self.j.get(q..n), d.get(q..n)) {
            for (jc, dc) in js.iter().zip(ds) {
                d2 += *dc * *dc;
                for (out, jcr) in zd.iter_mut().zip(jc) {
                    *out += *jcr * *dc;
                }
            }
        }
        let mut rr: [T; NZ] = zero();
        for i in (0..q).rev() {
            let mut s = d[i];
            for k in i + 1..q {
                s -= self.r[i][k] * rr[k];
            }
            rr[i] = s / self.r[i][i];
        }
        // step lengths: dual (partial) t1, primal (full) t2
        let mut t1 = T::INFINITY;
        let mut kdrop = usize::MAX;
        for i in 0..q {
            if rr[i] > T::TOL * T::TOL {
                let t = self.u[i] / rr[i];
                if t < t1 {
                    t1 = t;
                    kdrop = i;
                }
            }
        }
        // z, zd and np are zero from n on: full-length sums
        let zn = dot_all(&zd, np);
        let slack = crate::linalg::dot_from(-toward.beta, np, z);
        // a primal step only if np is not in the span of the active
        // normals: |d2| > TOL |d|, relative (zd = J2 d2 has |d2| as
        // its length in the metric of H), so that a dependent row's
        // rounding noise is not taken for a direction; compared
        // squared (a square root costs a call on a target without
        // one in hardware)
        // |d|^2 = n'H^-1 n is the same at every inner step (J J' =
        // H^-1): computed at the first
        if toward.row_dd == T::ZERO {
            toward.row_dd = dot_all(&d, &d);
        }
        let dd = toward.row_dd;
        let t2 = if d2 > T::TOL * T::TOL * dd && zn > T::ZERO {
            -slack / zn
        } else {
            T::INFINITY
        };
        let t = t1.min(t2);
        if !t.is_finite() {
            return Change::Stuck;
        }
        if !t2.is_finite() {
            // dual step only: drop a constraint and retry
            for i in 0..q {
                self.u[i] -= t * rr[i];
            }
            toward.u_plus += t;
            let dropped = self.act.get(kdrop).copied().unwrap_or(usize::MAX);
            self.drop(kdrop);
            return Change::Dropped(dropped);
        }
        for (zk, dk) in z.iter_mut().zip(&zd) {
            *zk += t * *dk;
        }
        for i in 0..q {
            self.u[i] -= t * rr[i];
        }
        toward.u_plus += t;
        if t2 <= t1 {
            return if self.add(&mut d, dd, toward.row, toward.u_plus) {
                Change::Added
            } else {
                Change::Dependent
            };
        }
        let dropped = self.act.get(kdrop).copied().unwrap_or(usize::MAX);
        self.drop(kdrop);
        Change::Dropped(dropped)
    }
}

/// The violated row a solve is moving toward, in >= form (np'z >= beta with
/// np = -a_p, beta = -b_p), and what its inner steps carry from one to the
/// next: the multiplier it has gained and its squared norm in the metric of H.
#[derive(Debug, Clone, Copy)]
pub(super) struct Toward<T, const NZ: usize> {
    pub(super) np: [T; NZ],
    pub(super) beta: T,
    /// Its index in the QP.
    pub(super) row: usize,
    pub(super) u_plus: T,
    /// |J' np|^2, computed at the first inner step (0 before).
    pub(super) row_dd: T,
    /// The index of np's one nonzero entry, if it has exactly one.
    pub(super) single: Option<usize>,
}

impl<T: Real, const NZ: usize> Toward<T, NZ> {
    /// Row `p` of the QP, a'z <= b, in >= form: np'z >= beta with np = -a,
    /// beta = -b, over the first `n` columns.
    #[inline(always)]
    pub(super) fn new(a: &[T; NZ], b: T, p: usize, n: usize) -> Self {
        let mut np: [T; NZ] = zero();
        let mut nonzero = 0;
        let mut single = 0;
        for k in 0..n {
            np[k] = -a[k];
            if a[k] != T::ZERO {
                nonzero += 1;
                single = k;
            }
        }
        Toward {
            np,
            beta: -b,
            row: p,
            u_plus: T::ZERO,
            row_dd: T::ZERO,
            single: (nonzero == 1).then_some(single),
        }
    }
}

/// What one inner step did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Change {
    /// The row joined the active set (a full step).
    Added,
    /// The active row with this index left it (a partial step).
    Dropped(usize),
    /// No step is finite: the constraints are inconsistent (counted as no
    /// iteration, as before the split).
    Stuck,
    /// The full step was taken but the row depends on the active set.
    Dependent,
}
