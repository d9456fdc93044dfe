//! Where a re-plan starts when the node has no plan of the tick before (it
//! restarted and rejoined just before a switch): the re-plan lemma needs only
//! two things of y(0) = p (docs/notes.md, "The re-plan lemma"): p in T_i of
//! the mode before the switch, and x_i(tau) - p in Z_i. The lost plan's
//! x^(1|tau-1) is one such point (at an admissible switch), so the set is not
//! empty; its point nearest to the measured state is the solution of
//!
//!   min 0.5 |p|^2 - x'p  subject to  H_T p <= h_T,  -H_Z p <= h_Z - H_Z x,
//!
//! which the kernel's QP solves with H = I.

use super::Controller;
use crate::qp::{Constraints, QpSolver, QpStatus};
use crate::real::Real;
use crate::tables::SetTable;

/// The rows of the nearest-point problem: T's, then Z's about x.
struct StartRows<'a, 't, T, const NX: usize> {
    t: &'a SetTable<'t, T>,
    z: &'a SetTable<'t, T>,
    x: &'a [T; NX],
}

impl<T: Real, const NX: usize, const NZ: usize> Constraints<T, NZ> for StartRows<'_, '_, T, NX> {
    fn count(&self) -> usize {
        self.t.rows + self.z.rows
    }

    fn row(&self, i: usize, row: &mut [T; NZ]) -> T {
        *row = [T::ZERO; NZ];
        let (set, r, sign) = if i < self.t.rows {
            (self.t, i, T::ONE)
        } else {
            (self.z, i - self.t.rows, -T::ONE)
        };
        let cols = set.cols.min(NX).min(NZ);
        for (c, d) in row.iter_mut().enumerate().take(cols) {
            *d = sign * set.h_mat.get(r * set.cols + c).copied().unwrap_or(T::ZERO);
        }
        let h = set.h.get(r).copied().unwrap_or(T::ZERO);
        if i < self.t.rows {
            h
        } else {
            h - set.row_dot(r, self.x)
        }
    }
}

impl<
        't,
        T: Real,
        const NX: usize,
        const NU: usize,
        const NB: usize,
        const NZ: usize,
        const NK: usize,
    > Controller<'t, T, NX, NU, NB, NZ, NK>
{
    /// The point p of T (of the local mode of the last step) with x - p in
    /// the tube Z nearest to the measured state x; None if the QP finds no
    /// such point within its cap (four changes per row; the set is empty
    /// only if the lemma's premise failed).
    #[inline(never)]
    pub(super) fn lemma_start(&self, x: &[T; NX]) -> Option<[T; NX]> {
        let sub = self.sub;
        let mode = sub.modes.get(self.mode)?;
        let nx = sub.nx.min(NX).min(NZ);
        let rows = StartRows {
            t: &mode.t,
            z: &mode.z,
            x,
        };
        let mut qp = QpSolver::<T, NZ>::identity(nx).ok()?;
        let mut f = [T::ZERO; NZ];
        for (d, v) in f.iter_mut().zip(x.iter()).take(nx) {
            *d = -*v;
        }
        let count = Constraints::<T, NZ>::count(&rows);
        let cap = u16::try_from(4 * count + 8).unwrap_or(u16::MAX);
        let mut z = [T::ZERO; NZ];
        if qp.solve(&f, &rows, cap, &mut z).status != QpStatus::Optimal {
            return None;
        }
        let mut p = [T::ZERO; NX];
        for (d, v) in p.iter_mut().zip(z.iter()).take(nx) {
            *d = *v;
        }
        Some(p)
    }
}
