//! Dense strictly convex QP by the dual active-set method of Goldfarb and Idnani
//! (1983): minimize 0.5 z'Hz + f'z subject to a_i'z <= b_i, i < m.
//!
//! H enters only through its Cholesky factor L (H = L L'), computed offline and
//! stored in the tables; online the solver starts from the unconstrained minimum
//! and adds the most violated constraint, dropping active ones whose multiplier
//! would turn negative. "Most violated" is measured in the metric of H
//! ([`RowMetric`]: the slack over |L^-1 a|, the distance to the half-space in
//! the norm |v|_H), which a change of variables z = T w leaves alone, and
//! which takes fewer active-set changes than the slack over the Euclidean |a|
//! (docs/notes.md, "Kernel speed"). Every iterate is dual feasible; the
//! iteration count is capped, so a solve always ends. The constraint rows are read through
//! [`Constraints`], so the MPC can generate them from the set tables on the fly
//! instead of storing the whole constraint matrix.
//!
//! Sizes are const generic: `NZ` is the largest number of decision variables;
//! the actual `n <= NZ` is set at construction. Nothing allocates; no index can
//! leave its array (every loop bound is clamped to `NZ`).

// Index loops mirror the linear algebra of the method; bounds are clamped to NZ.
#![allow(clippy::needless_range_loop)]

use crate::real::Real;

mod change;
mod constraints;
pub mod wcet;

use change::{Change, Toward};

pub use constraints::{Constraints, DenseConstraints, Judge, Offer, RowMetric, Scan};

/// Outcome of a solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum QpStatus {
    /// Every constraint holds to the tolerance; z is the minimizer.
    Optimal = 0,
    /// The iteration cap was hit; z is the last (dual feasible) iterate.
    IterationCap = 1,
    /// No z satisfies the constraints (or they are numerically inconsistent).
    Infeasible = 2,
    /// Non-finite data (NaN or infinity in f or a row).
    BadInput = 3,
}

/// One active-set change of a solve, as [`QpSolver::solve_traced`] reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum QpEvent {
    /// Row i joined the active set (a full step).
    Add(usize),
    /// Row i left the active set (a partial step).
    Drop(usize),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QpResult {
    pub status: QpStatus,
    /// Active-set changes made (additions plus deletions).
    pub iterations: u16,
    /// Number of active constraints at the end.
    pub active: u8,
}

/// Errors of the setup (never of a solve).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QpSetupError {
    /// n is zero or larger than NZ.
    Dimension,
    /// The factor has the wrong length.
    FactorLength,
    /// The factor has a zero, negative or non-finite diagonal entry.
    NotPositiveDefinite,
}

impl core::fmt::Display for QpSetupError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            QpSetupError::Dimension => "QP dimension zero or above the capacity NZ",
            QpSetupError::FactorLength => "Hessian factor of the wrong length",
            QpSetupError::NotPositiveDefinite => {
                "Hessian factor with a zero, negative or non-finite diagonal entry"
            }
        })
    }
}

impl core::error::Error for QpSetupError {}

/// Workspace of the solver for one Hessian.
#[derive(Debug, Clone)]
pub struct QpSolver<T: Real, const NZ: usize> {
    n: usize,
    /// L^-1 = (L^-T)', the initial J' (J J' = H^-1).
    jinv: [[T; NZ]; NZ],
    /// J' where J = L^-T Q, updated by Givens rotations. Stored transposed:
    /// every product with J or J' and every rotation of two columns of J
    /// then runs along contiguous rows.
    j: [[T; NZ]; NZ],
    /// R, upper triangular, q x q: J' N = [R; 0] for the active normals N.
    r: [[T; NZ]; NZ],
    act: [usize; NZ],
    u: [T; NZ],
    q: usize,
}

/// `v[c] = v[c + 1]` for `c` in `from..to`, in that order (indices past the end
/// are skipped, so nothing can panic).
#[inline]
fn shift_left<U: Copy>(v: &mut [U], from: usize, to: usize) {
    for c in from..to {
        if let Some(next) = v.get(c + 1).copied() {
            if let Some(slot) = v.get_mut(c) {
                *slot = next;
            }
        }
    }
}

/// The dot product of the first n entries.
#[inline]
fn dot<T: Real, const NZ: usize>(a: &[T; NZ], b: &[T; NZ], n: usize) -> T {
    let n = n.min(NZ);
    crate::linalg::dot_from(T::ZERO, &a[..n], &b[..n])
}

/// The dot product over all NZ entries: for vectors whose entries from n on
/// are zero (the rows of J', the normals, z, the directions), the same sum
/// as [`dot`] up to the sign of a zero result, with a length known at compile
/// time (the loop unrolled, no bound to test).
#[inline]
fn dot_all<T: Real, const NZ: usize>(a: &[T; NZ], b: &[T; NZ]) -> T {
    crate::linalg::dot_from(T::ZERO, a, b)
}

/// Zero row for out-of-range reads.
#[inline]
fn zero<T: Real, const NZ: usize>() -> [T; NZ] {
    [T::ZERO; NZ]
}

impl<T: Real, const NZ: usize> QpSolver<T, NZ> {
    /// Set up from the lower Cholesky factor L of H (n x n, row-major).
    pub fn new(n: usize, chol: &[T]) -> Result<Self, QpSetupError> {
        if n == 0 || n > NZ {
            return Err(QpSetupError::Dimension);
        }
        if chol.len() != n * n {
            return Err(QpSetupError::FactorLength);
        }
        let l = |r: usize, c: usize| chol.get(r * n + c).copied().unwrap_or(T::ZERO);
        for k in 0..n {
            let d = l(k, k);
            if d <= T::ZERO || !d.is_finite() {
                return Err(QpSetupError::NotPositiveDefinite);
            }
        }
        // X = L^-T: solve L' X = I column by column (X upper triangular);
        // jinv = X' = L^-1 holds column c of X as its row c
        let mut jinv = [[T::ZERO; NZ]; NZ];
        for c in 0..n.min(NZ) {
            // column c of X: L' x = e_c, back substitution
            for r in (0..c + 1).rev() {
                let mut s = if r == c { T::ONE } else { T::ZERO };
                for k in r + 1..c + 1 {
                    s -= l(k, r) * jinv[c][k];
                }
                jinv[c][r] = s / l(r, r);
            }
        }
        Ok(Self::from_inverse_factor(n, jinv))
    }

    /// Set up for H = I (n x n): the solver of a nearest-point problem.
    pub fn identity(n: usize) -> Result<Self, QpSetupError> {
        if n == 0 || n > NZ {
            return Err(QpSetupError::Dimension);
        }
        let mut jinv = [[T::ZERO; NZ]; NZ];
        for (k, r) in jinv.iter_mut().enumerate().take(n) {
            if let Some(d) = r.get_mut(k) {
                *d = T::ONE;
            }
        }
        Ok(Self::from_inverse_factor(n, jinv))
    }

    fn from_inverse_factor(n: usize, jinv: [[T; NZ]; NZ]) -> Self {
        QpSolver {
            n,
            jinv,
            j: jinv,
            r: [[T::ZERO; NZ]; NZ],
            act: [0; NZ],
            u: [T::ZERO; NZ],
            q: 0,
        }
    }

    pub fn dim(&self) -> usize {
        self.n
    }

    /// The metric in which this solver measures a row's violation
    /// ([`RowMetric`]: the norm of L^-1 a, from the factor it was set up with).
    pub fn metric(&self) -> RowMetric<'_, T, NZ> {
        RowMetric::new(&self.jinv, self.n)
    }

    /// Indices of the active constraints after the last solve.
    pub fn active_set(&self) -> &[usize] {
        &self.act[..self.q.min(NZ)]
    }

    /// Multipliers of the active constraints after the last solve.
    pub fn multipliers(&self) -> &[T] {
        &self.u[..self.q.min(NZ)]
    }

    fn givens(a: T, b: T) -> (T, T, T) {
        let h = (a * a + b * b).sqrt();
        if h == T::ZERO {
            (T::ONE, T::ZERO, T::ZERO)
        } else {
            (a / h, b / h, h)
        }
    }

    /// Rotate columns k0, k1 of J (rows of the stored J') by (c, s).
    /// The rows are zero from n on (so they stay zero): the loop runs over
    /// all NZ entries, a length known at compile time.
    fn rotate_j(&mut self, k0: usize, k1: usize, c: T, s: T) {
        if k0 >= k1 {
            return;
        }
        let Some((head, tail)) = self.j.split_at_mut_checked(k1) else {
            return;
        };
        let (Some(r0), Some(r1)) = (head.get_mut(k0), tail.first_mut()) else {
            return;
        };
        for (a, b) in r0.iter_mut().zip(r1.iter_mut()) {
            let (x, y) = (*a, *b);
            *a = c * x + s * y;
            *b = c * y - s * x;
        }
    }

    /// Add the constraint with J'n = d (d overwritten) to the active set;
    /// false if it depends on the active set: its part d2 outside the
    /// active normals, |d2| = |d[q]| after the rotations, is within TOL of
    /// |d| (`dd` = |d|^2, the row's squared norm in the metric of H).
    fn add(&mut self, d: &mut [T; NZ], dd: T, index: usize, mult: T) -> bool {
        let n = self.n.min(NZ);
        let q = self.q;
        if q >= n {
            return false;
        }
        let mut k = n - 1;
        while k > q {
            let (c, s, h) = Self::givens(d[k - 1], d[k]);
            d[k - 1] = h;
            d[k] = T::ZERO;
            self.rotate_j(k - 1, k, c, s);
            k -= 1;
        }
        if d[q] * d[q] <= T::TOL * T::TOL * dd {
            return false; // linearly dependent on the active set
        }
        for (i, row) in self.r.iter_mut().enumerate().take(q + 1) {
            row[q] = d[i];
        }
        self.act[q] = index;
        self.u[q] = mult;
        self.q = q + 1;
        true
    }

    /// Drop active constraint number k (0-based in the active set).
    fn drop(&mut self, k: usize) {
        let q = self.q.min(NZ);
        if k >= q {
            return;
        }
        // shift columns of R, the indices and the multipliers left
        for row in self.r.iter_mut().take(q) {
            shift_left(row, k, q - 1);
        }
        shift_left(&mut self.act, k, q - 1);
        shift_left(&mut self.u, k, q - 1);
        for row in self.r.iter_mut().take(q) {
            row[q - 1] = T::ZERO;
        }
        // R is now upper Hessenberg in columns k..q-2: restore it with rotations
        for i in k..q - 1 {
            let (c, s, h) = Self::givens(self.r[i][i], self.r[i + 1][i]);
            self.r[i][i] = h;
            self.r[i + 1][i] = T::ZERO;
            for col in i + 1..q - 1 {
                let (a, b) = (self.r[i][col], self.r[i + 1][col]);
                self.r[i][col] = c * a + s * b;
                self.r[i + 1][col] = c * b - s * a;
            }
            self.rotate_j(i, i + 1, c, s);
        }
        self.q = q - 1;
    }

    /// Solve from the unconstrained minimum (a cold start); `z` receives the
    /// solution (or the last iterate). `max_iter` caps the active-set changes.
    /// Never panics, never loops unbounded.
    pub fn solve<C: Constraints<T, NZ>>(
        &mut self,
        f: &[T; NZ],
        cons: &C,
        max_iter: u16,
        z: &mut [T; NZ],
    ) -> QpResult {
        self.solve_warm(f, cons, max_iter, z, &[])
    }

    /// Solve with a warm start: the rows in `hint` (typically the active set of
    /// the previous, similar QP) are tried first, in order, and each that is
    /// violated at the current iterate is added before any scan of all rows.
    /// Goldfarb-Idnani may add any violated row (the dual objective still rises
    /// strictly), so the result is the cold start's; a good hint only saves the
    /// full scans and the add-then-drop detours. Hints out of range are skipped.
    /// Out of line: a step's time splits at the solve (docs/wcet.md).
    #[inline(never)]
    pub fn solve_warm<C: Constraints<T, NZ>>(
        &mut self,
        f: &[T; NZ],
        cons: &C,
        max_iter: u16,
        z: &mut [T; NZ],
        hint: &[usize],
    ) -> QpResult {
        self.solve_traced(f, cons, max_iter, z, hint, &mut |_| {})
    }

    /// [`Self::solve_warm`], reporting every active-set change to `event` in
    /// order (the path the iteration-count certificate follows; see
    /// `dswmpc_codegen::lower::certify`). The no-op closure of `solve_warm`
    /// compiles away.
    pub fn solve_traced<C: Constraints<T, NZ>, E: FnMut(QpEvent)>(
        &mut self,
        f: &[T; NZ],
        cons: &C,
        max_iter: u16,
        z: &mut [T; NZ],
        hint: &[usize],
        event: &mut E,
    ) -> QpResult {
        let n = self.n.min(NZ);
        self.j = self.jinv;
        self.q = 0;
        let mut iterations: u16 = 0;
        let done = |status, iterations, q: usize| QpResult {
            status,
            iterations,
            active: q.min(255) as u8,
        };
        if f.iter().take(n).any(|v| !v.is_finite()) {
            *z = zero();
            return done(QpStatus::BadInput, 0, 0);
        }
        self.unconstrained_minimum(f, z, n);
        let mut row: [T; NZ] = zero();
        let mut next_hint = 0;
        loop {
            // a hinted row that is violated, if any; else the most violated row,
            // with the slack b - a'z scaled by |a|
            let scan = match self.hinted_row(cons, hint, &mut next_hint, z, &mut row) {
                Ok(Some(i)) => Scan::Violated(i),
                Ok(None) => cons.most_violated(z, n, &mut row, &RowMetric::new(&self.jinv, n)),
                Err(status) => return done(status, iterations, self.q),
            };
            let p = match scan {
                Scan::Satisfied => return done(QpStatus::Optimal, iterations, self.q),
                Scan::Violated(p) => p,
                Scan::Infeasible => return done(QpStatus::Infeasible, iterations, self.q),
                Scan::BadInput => return done(QpStatus::BadInput, iterations, self.q),
            };
            let b = cons.row(p, &mut row);
            let mut toward = Toward::new(&row, b, p, n);
            loop {
                if iterations >= max_iter {
                    return done(QpStatus::IterationCap, iterations, self.q);
                }
                let change = self.change(&mut toward, z);
                if change != Change::Stuck {
                    iterations = iterations.saturating_add(1);
                }
                match change {
                    Change::Added => {
                        event(QpEvent::Add(p));
                        break;
                    }
                    Change::Dropped(i) => event(QpEvent::Drop(i)),
                    Change::Stuck | Change::Dependent => {
                        return done(QpStatus::Infeasible, iterations, self.q)
                    }
                }
            }
        }
    }
    /// Phase 1: the unconstrained minimum z = -J J' f.
    #[inline(always)]
    fn unconstrained_minimum(&self, f: &[T; NZ], z: &mut [T; NZ], n: usize) {
        *z = zero();
        if n == NZ {
            // the same products and sums at a length known at compile time
            for jc in self.j.iter() {
                let jtf = dot_all(jc, f);
                for (zr, jcr) in z.iter_mut().zip(jc) {
                    *zr -= *jcr * jtf;
                }
            }
        } else {
            for jc in self.j.iter().take(n) {
                let jtf = dot(jc, f, n);
                for (zr, jcr) in z.iter_mut().zip(jc).take(n) {
                    *zr -= *jcr * jtf;
                }
            }
        }
    }

    /// Phase 2 with hints: the next hinted row (from `hint[*next..]`) that
    /// is violated at z, if any; the QP's status if a hinted row says the
    /// QP is infeasible or its input bad.
    #[inline(always)]
    fn hinted_row<C: Constraints<T, NZ>>(
        &self,
        cons: &C,
        hint: &[usize],
        next: &mut usize,
        z: &[T; NZ],
        row: &mut [T; NZ],
    ) -> Result<Option<usize>, QpStatus> {
        let n = self.n.min(NZ);
        while let Some(&i) = hint.get(*next) {
            *next += 1;
            if i >= cons.count() || self.active_set().contains(&i) {
                continue;
            }
            let b = cons.row(i, row);
            let mut judge = Judge::new();
            let offer = Offer {
                i,
                a: row,
                b,
                norm: cons.norm(i),
            };
            if let Some(scan) = judge.offer(offer, z, n, &RowMetric::new(&self.jinv, n)) {
                return Err(match scan {
                    Scan::Infeasible => QpStatus::Infeasible,
                    _ => QpStatus::BadInput,
                });
            }
            if let Scan::Violated(i) = judge.verdict() {
                return Ok(Some(i));
            }
        }
        Ok(None)
    }
}

#[cfg(test)]
mod tests;
