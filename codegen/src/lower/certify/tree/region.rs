//! What the LPs say about the current region (Theta cut by the decisions
//! on the path): its bounding box, whether it is empty, its Chebyshev
//! center, the largest value of an affine function over it.

use super::*;
use crate::lp::{maximize, LpResult, LpStatus};

impl Search<'_> {
    pub(super) fn p(&self) -> usize {
        self.qp.p()
    }

    /// Theta's bounding box by Clarabel, widened by 1% of its width (plus
    /// 1e-6) so that it holds Theta relaxed by the tolerances too; None if
    /// Theta is unbounded or an LP fails.
    pub(super) fn theta_box(&mut self) -> Option<(Vec<f64>, Vec<f64>)> {
        let p = self.p();
        let (mut lo, mut hi) = (vec![0.0; p], vec![0.0; p]);
        for j in 0..p {
            let mut e = Affine::zeros(p + 1);
            e[j] = 1.0;
            hi[j] = self.max_over_clarabel(&e);
            lo[j] = -self.max_over_clarabel(&-e);
            if !(hi[j].is_finite() && lo[j].is_finite()) {
                return None;
            }
            let pad = 0.01 * (hi[j] - lo[j]) + 1e-6;
            lo[j] -= pad;
            hi[j] += pad;
        }
        Some((lo, hi))
    }

    /// Rows i > j with the same normalized row and right-hand side as row j:
    /// equal violation for every z and th.
    pub(super) fn mark_duplicates(&mut self) {
        let m = self.qp.m();
        for i in 0..m {
            for j in 0..i {
                if self.shadowed[j] || self.norms[i] == 0.0 || self.norms[j] == 0.0 {
                    continue;
                }
                let same_a = (0..self.qp.n()).all(|c| {
                    (self.qp.a[(i, c)] / self.norms[i] - self.qp.a[(j, c)] / self.norms[j]).abs()
                        <= 1e-12
                });
                let same_b = (0..self.p() + 1).all(|c| {
                    (self.qp.b[(i, c)] / self.norms[i] - self.qp.b[(j, c)] / self.norms[j]).abs()
                        <= 1e-12
                });
                if same_a && same_b {
                    self.shadowed[i] = true;
                    break;
                }
            }
        }
    }

    /// The LP over (th, s) on Theta cut by `self.cuts` plus `extra`:
    /// maximize s <= 1, where s is the margin of the rows that `margined`
    /// picks (c'th + |c| s <= -c0: a ball of radius s inside them); the
    /// other rows are relaxed by `lp_tol` (Theta's by lp_tol, a cut's by its
    /// norm times lp_tol). `margined(None)` decides for Theta's rows,
    /// `margined(Some(cut))` for a cut.
    pub(super) fn margin_lp(
        &mut self,
        extra: &[Cut],
        margined: &dyn Fn(Option<&Cut>) -> bool,
    ) -> LpResult {
        let p = self.p();
        let tol = self.settings.lp_tol;
        let theta = &self.qp.g;
        let rows = theta.nrows() + self.cuts.len() + extra.len() + 1;
        let mut a = DMatrix::zeros(rows, p + 1);
        let mut b = vec![0.0; rows];
        let theta_margin = margined(None);
        for i in 0..theta.nrows() {
            for c in 0..p {
                a[(i, c)] = theta[(i, c)];
            }
            if theta_margin {
                a[(i, p)] = theta.row(i).norm();
                b[i] = self.qp.g0[i];
            } else {
                b[i] = self.qp.g0[i] + tol;
            }
        }
        for (k, cut) in self.cuts.iter().chain(extra).enumerate() {
            let (r, f) = (theta.nrows() + k, &cut.f);
            let norm = f.rows(0, p).norm();
            for c in 0..p {
                a[(r, c)] = f[c];
            }
            if margined(Some(cut)) {
                a[(r, p)] = norm;
                b[r] = -f[p];
            } else {
                b[r] = -f[p] + tol * norm;
            }
        }
        // s is capped (an unbounded parameter set still has a center)
        a[(rows - 1, p)] = 1.0;
        b[rows - 1] = 1.0;
        let mut c = vec![0.0; p + 1];
        c[p] = 1.0;
        self.lps += 1;
        maximize(&c, &a, &b, None)
    }

    /// True if Theta cut by `self.cuts` plus `extra` has a point: one within
    /// `lp_tol` of the closed half-spaces and at least `lp_tol` inside the
    /// strict ones (s is the margin of the strict rows).
    pub(super) fn nonempty(&mut self, extra: &[Cut]) -> bool {
        self.found = None;
        let Some(bbox) = self.bbox.clone() else {
            return self.nonempty_clarabel(extra);
        };
        let (g, h) = self.rows(extra, Rows::Margined);
        let poly = Polytope {
            g: &g,
            h: &h,
            lo: &bbox.0,
            hi: &bbox.1,
        };
        self.lps += 1;
        let (answer, basis) = poly.feasible(
            &self.feasibility_objective,
            self.bases.last().map(|b| &b[..]),
        );
        self.found = basis;
        match answer {
            Answer::Max { .. } => true,
            Answer::Empty => false,
            Answer::Unknown => {
                self.fallbacks += 1;
                self.nonempty_clarabel(extra)
            }
        }
    }

    /// The region's rows plus `extra`, as [`Rows`] says.
    pub(super) fn rows(&self, extra: &[Cut], kind: Rows) -> (DMatrix<f64>, Vec<f64>) {
        let p = self.p();
        let tol = match kind {
            Rows::Exact => 0.0,
            Rows::Relaxed | Rows::Margined => self.settings.lp_tol,
        };
        let theta = &self.qp.g;
        let rows = theta.nrows() + self.cuts.len() + extra.len();
        let mut a = DMatrix::zeros(rows, p);
        let mut b = vec![0.0; rows];
        a.rows_mut(0, theta.nrows()).copy_from(theta);
        for i in 0..theta.nrows() {
            b[i] = self.qp.g0[i] + tol;
        }
        for (k, cut) in self.cuts.iter().chain(extra).enumerate() {
            let (r, f) = (theta.nrows() + k, &cut.f);
            let norm = f.rows(0, p).norm();
            for c in 0..p {
                a[(r, c)] = f[c];
            }
            b[r] = -f[p]
                + if cut.strict && kind == Rows::Margined {
                    -tol * norm
                } else {
                    tol * norm
                };
        }
        (a, b)
    }

    pub(super) fn nonempty_clarabel(&mut self, extra: &[Cut]) -> bool {
        let any_strict = self.cuts.iter().chain(extra).any(|c| c.strict);
        let res = self.margin_lp(extra, &|cut| cut.is_some_and(|c| c.strict));
        match res.status {
            LpStatus::Optimal => !any_strict || res.value > self.settings.lp_tol,
            LpStatus::Infeasible => false,
            // no answer: kept (conservative: a region too many can only
            // raise the bound)
            _ => {
                self.lp_failures += 1;
                true
            }
        }
    }

    /// The Chebyshev center and radius of the current region (its cuts
    /// strict or not; None: empty within the tolerance): the witness of a leaf.
    pub(super) fn center(&mut self) -> Option<(Vec<f64>, f64)> {
        let p = self.p();
        let res = self.margin_lp(&[], &|_| true);
        match res.status {
            LpStatus::Optimal if res.value >= -self.settings.lp_tol => {
                Some((res.x[..p].to_vec(), res.value.max(0.0)))
            }
            _ => None,
        }
    }

    /// An upper bound on the max of `fun` over the current region, tight up
    /// to rounding: the simplex's certified dual bound over the exact region,
    /// else over the relaxed one (where the exact one is empty by rounding),
    /// else Clarabel's ([`Search::max_over_clarabel`]: +inf without an
    /// answer).
    pub(super) fn max_over(&mut self, fun: &Affine) -> f64 {
        let Some(bbox) = self.bbox.clone() else {
            return self.max_over_clarabel(fun);
        };
        let p = self.p();
        let c: Vec<f64> = (0..p).map(|i| fun[i]).collect();
        for kind in [Rows::Exact, Rows::Relaxed] {
            let (a, b) = self.rows(&[], kind);
            let poly = Polytope {
                g: &a,
                h: &b,
                lo: &bbox.0,
                hi: &bbox.1,
            };
            self.lps += 1;
            let (answer, basis) = poly.maximize(&c, self.bases.last().map(|b| &b[..]));
            if let Answer::Max { bound, .. } = answer {
                if let (Some(basis), Some(top)) = (basis, self.bases.last_mut()) {
                    // the same region: the next LP starts from this basis
                    *top = basis;
                }
                return bound + fun[p];
            }
        }
        // no certified answer: Clarabel decides
        self.fallbacks += 1;
        self.max_over_clarabel(fun)
    }

    /// Clarabel's maximum over the relaxed region; +inf where it has none
    /// (the row stays a candidate: conservative).
    pub(super) fn max_over_clarabel(&mut self, fun: &Affine) -> f64 {
        let p = self.p();
        let (a, b) = self.rows(&[], Rows::Relaxed);
        let c: Vec<f64> = (0..p).map(|i| fun[i]).collect();
        self.lps += 1;
        let res = maximize(&c, &a, &b, None);
        match res.status {
            LpStatus::Optimal => res.value + fun[p],
            _ => {
                self.lp_failures += 1;
                f64::INFINITY
            }
        }
    }
}
