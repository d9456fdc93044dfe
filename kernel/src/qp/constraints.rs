//! The seam between the solver and its rows: [`Constraints`] (how the rows
//! are read), [`Judge`] (the one rule by which a row counts as violated) and a
//! dense implementation for tests and tools.

use crate::real::Real;

/// Read access to the rows of A z <= b.
pub trait Constraints<T: Real, const NZ: usize> {
    /// Number of rows m.
    fn count(&self) -> usize;
    /// Write row i of A into `row` (first n entries) and return b_i. Rows out of
    /// range must return a trivially satisfied row (zero row, b = 0).
    fn row(&self, i: usize, row: &mut [T; NZ]) -> T;

    /// Row i's norm in the solver's metric if it is known beforehand (as a
    /// controller's tables hold them); `None`: the scan computes it through
    /// the metric for a row in excess.
    fn norm(&self, _i: usize) -> Option<T> {
        None
    }

    /// The most violated row at `z` (the first n entries), judged by
    /// [`Judge`], its violation measured in `metric` (the solver's). The
    /// default reads every row; an implementation that can tell cheaply which
    /// rows hold (the MPC evaluates whole predicted states at once) may
    /// override it, passing only the rows that may be violated to `Judge`
    /// (with their norms in `metric`, precomputed or not).
    fn most_violated(
        &self,
        z: &[T; NZ],
        n: usize,
        row: &mut [T; NZ],
        metric: &RowMetric<'_, T, NZ>,
    ) -> Scan {
        let mut judge = Judge::new();
        for i in 0..self.count() {
            let b = self.row(i, row);
            let offer = Offer {
                i,
                a: row,
                b,
                norm: self.norm(i),
            };
            if let Some(scan) = judge.offer(offer, z, n, metric) {
                return scan;
            }
        }
        judge.verdict()
    }
}

/// The norm in which a row's violation is measured: |a|_M = |L^-1 a| =
/// sqrt(a' H^-1 a) for H = L L', so that (a'z - b) / |a|_M is the distance
/// from z to the half-space a'v <= b in the norm |v|_H = sqrt(v' H v).
/// Row norms precomputed offline (the tables' `row_norms`) are in this
/// metric too.
#[derive(Debug, Clone, Copy)]
pub struct RowMetric<'a, T, const NZ: usize> {
    /// The rows of L^-1 (the first n entries of the first n rows).
    linv: &'a [[T; NZ]; NZ],
    n: usize,
}

impl<'a, T: Real, const NZ: usize> RowMetric<'a, T, NZ> {
    /// The metric of the factor whose inverse has the rows `linv` (n x n).
    pub fn new(linv: &'a [[T; NZ]; NZ], n: usize) -> Self {
        RowMetric { linv, n: n.min(NZ) }
    }

    /// |L^-1 a| over the first n entries of a.
    pub fn norm(&self, a: &[T; NZ]) -> T {
        let mut s = T::ZERO;
        for r in self.linv.iter().take(self.n) {
            let mut y = T::ZERO;
            for (l, x) in r.iter().zip(a).take(self.n) {
                y += *l * *x;
            }
            s += y * y;
        }
        s.sqrt()
    }
}

/// Result of a scan of the constraints at a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scan {
    /// Every row holds to the tolerance.
    Satisfied,
    /// Row i is the most violated (by the slack scaled by the row's norm in
    /// the solver's [`RowMetric`]).
    Violated(usize),
    /// A zero row with a negative right-hand side.
    Infeasible,
    /// A non-finite right-hand side or product.
    BadInput,
}

/// A row offered to [`Judge::offer`]: its index in the QP, a and b of
/// a'z <= b, and |a| in the solver's metric if known (precomputed).
#[derive(Debug, Clone, Copy)]
pub struct Offer<'r, T, const NZ: usize> {
    pub i: usize,
    pub a: &'r [T; NZ],
    pub b: T,
    pub norm: Option<T>,
}

/// The one rule by which a row counts as violated: (a'z - b) / |a| above
/// TOL (1 + |b| / |a|), |a| the row's norm in the solver's [`RowMetric`].
/// The norm is only computed for rows with a'z > b, so a scan costs one dot
/// product per row.
#[derive(Debug, Clone, Copy)]
pub struct Judge<T: Real> {
    worst: T,
    index: usize,
}

impl<T: Real> Default for Judge<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real> Judge<T> {
    /// A judge with no row yet. Its bar starts at TOL, not at zero: a row
    /// counts only with (a'z - b) / |a| > TOL (1 + |b| / |a|) >= TOL, so a row
    /// no more violated than TOL can never count, and its b (products, in the
    /// MPC's rows) is not computed. The verdict is the same as from zero.
    pub fn new() -> Self {
        Judge {
            worst: T::TOL,
            index: usize::MAX,
        }
    }

    /// Judge `row` at the first n entries of z, its norm the row's own or
    /// else computed in `metric`; `Some` ends the scan early.
    pub fn offer<const NZ: usize>(
        &mut self,
        row: Offer<'_, T, NZ>,
        z: &[T; NZ],
        n: usize,
        metric: &RowMetric<'_, T, NZ>,
    ) -> Option<Scan> {
        let Offer {
            i,
            a: row,
            b,
            norm: known,
        } = row;
        let n = n.min(NZ);
        let mut az = T::ZERO;
        for k in 0..n {
            az += row[k] * z[k];
        }
        if !b.is_finite() || !az.is_finite() {
            return Some(Scan::BadInput);
        }
        if az <= b {
            return None;
        }
        let norm = known.unwrap_or_else(|| metric.norm(row));
        self.judge(i, az - b, b, norm)
    }

    /// Judge row `i` from its excess a'z - b (> 0), its right-hand side b and
    /// its norm |a| (for scans that have the norm precomputed and the excess
    /// from a shorter product); `Some` ends the scan early. The same rule as
    /// [`Judge::offer`].
    #[inline]
    pub fn judge(&mut self, i: usize, excess: T, b: T, norm: T) -> Option<Scan> {
        self.judge_with(i, excess, norm, || b)
    }

    /// [`Judge::judge`] with b computed only when it decides: for a row
    /// (with |a| > 0) no more violated than the worst so far, the
    /// verdict cannot change whatever b is, and b is not computed. A scan
    /// whose b costs products (the MPC's rows) saves them for most rows.
    #[inline]
    pub fn judge_with(
        &mut self,
        i: usize,
        excess: T,
        norm: T,
        b: impl FnOnce() -> T,
    ) -> Option<Scan> {
        if !excess.is_finite() {
            return Some(Scan::BadInput);
        }
        if norm == T::ZERO {
            let b = b();
            if !b.is_finite() {
                return Some(Scan::BadInput);
            }
            return (b < -T::TOL).then_some(Scan::Infeasible);
        }
        let viol = excess / norm;
        // the same test as `viol > tol && viol > worst`, the cheap half
        // first; of two rows as violated the lower index wins, so that the
        // verdict does not depend on the order the rows are offered in
        if viol < self.worst || (viol == self.worst && i >= self.index) {
            return None;
        }
        let b = b();
        if !b.is_finite() {
            return Some(Scan::BadInput);
        }
        if viol > T::TOL * (T::ONE + b.abs() / norm) {
            self.worst = viol;
            self.index = i;
        }
        None
    }

    /// The violation of the most violated row so far (TOL before any: the
    /// bar a row must beat).
    pub fn worst(&self) -> T {
        self.worst
    }

    pub fn verdict(&self) -> Scan {
        if self.index == usize::MAX {
            Scan::Satisfied
        } else {
            Scan::Violated(self.index)
        }
    }
}

/// Constraints held as a dense row-major matrix (for tests and tools).
pub struct DenseConstraints<'a, T> {
    pub a: &'a [T],
    pub b: &'a [T],
    pub n: usize,
    /// Each row's norm in the solver's metric, precomputed (as a controller's
    /// tables hold them); empty: computed by the scan for each row in excess.
    pub norms: &'a [T],
}

impl<T: Real, const NZ: usize> Constraints<T, NZ> for DenseConstraints<'_, T> {
    fn count(&self) -> usize {
        self.b.len()
    }

    fn norm(&self, i: usize) -> Option<T> {
        self.norms.get(i).copied()
    }
    fn row(&self, i: usize, row: &mut [T; NZ]) -> T {
        let n = self.n.min(NZ);
        match (self.a.get(i * self.n..i * self.n + n), self.b.get(i)) {
            (Some(r), Some(b)) => {
                for (dst, src) in row.iter_mut().zip(r) {
                    *dst = *src;
                }
                *b
            }
            _ => {
                *row = [T::ZERO; NZ];
                T::ZERO
            }
        }
    }
}
