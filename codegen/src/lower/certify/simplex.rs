//! A small dense dual simplex for the partition's LPs ([`super::tree`]):
//! maximize c'th, or find a point, over {G th <= h} inside a known bounding
//! box, with th free. The partition solves tens of LPs per region, each with
//! about 20 variables and a few hundred rows; an interior-point solve
//! (Clarabel, `crate::lp`) costs about a millisecond there, a simplex from
//! the box's corner a few dozen pivots of O(rows x p).
//!
//! Nothing here is trusted: every answer the partition acts on carries a
//! certificate checked afterwards in plain arithmetic, independently of the
//! pivoting that found it:
//! - a maximum is reported as the dual bound y'h + max over the box of
//!   (c - G'y)'th for the final multipliers y >= 0, an upper bound on c'th
//!   over the polytope for any y >= 0 (weak duality; the box term covers
//!   the rounding in c = G'y);
//! - emptiness is reported only with a Farkas combination lambda >= 0 such
//!   that min over the box of (lambda'G)'th > lambda'h.
//!
//! A point is reported as found, not proved (a wrong "non-empty" only adds
//! regions, which can only raise the bound). When the pivoting stalls or a
//! certificate fails, the caller falls back to Clarabel.

// Index loops mirror the matrices' rows and columns.
#![allow(clippy::needless_range_loop)]

use nalgebra::DMatrix;

/// The LP: rows G th <= h (G row-major, rows x p) and the box lo <= th <= hi
/// that contains the polytope (the box's rows are the simplex's start).
pub struct Polytope<'a> {
    pub g: &'a DMatrix<f64>,
    pub h: &'a [f64],
    pub lo: &'a [f64],
    pub hi: &'a [f64],
}

/// What the simplex found.
#[derive(Debug, Clone, PartialEq)]
pub enum Answer {
    /// A certified upper bound on the maximum (within rounding of the
    /// certificate's own arithmetic, which is conservative) and the vertex.
    Max { bound: f64, x: Vec<f64> },
    /// No point: a Farkas combination was found and checked.
    Empty,
    /// No answer (pivot limit, tiny pivot, a certificate that did not check).
    Unknown,
}

/// Pivots before giving up, per variable.
const PIVOTS_PER_VAR: usize = 40;
/// A row counts as violated above this normalized distance.
const FEAS_TOL: f64 = 1e-10;
/// Pivot elements below this (relative) are not used.
const PIV_TOL: f64 = 1e-11;
/// Pivots between refactorizations of the basis inverse.
const REFACTOR: usize = 25;

impl Polytope<'_> {
    fn p(&self) -> usize {
        self.g.ncols()
    }
    fn rows(&self) -> usize {
        self.g.nrows()
    }
    /// Row j's coefficients at column c; rows past G are the box's:
    /// rows + 2k is th_k <= hi_k, rows + 2k + 1 is -th_k <= -lo_k.
    fn coef(&self, j: usize, c: usize) -> f64 {
        let r = self.rows();
        if j < r {
            self.g[(j, c)]
        } else {
            let k = (j - r) / 2;
            match (k == c, (j - r) % 2 == 0) {
                (false, _) => 0.0,
                (true, true) => 1.0,
                (true, false) => -1.0,
            }
        }
    }
    fn rhs(&self, j: usize) -> f64 {
        let r = self.rows();
        if j < r {
            self.h[j]
        } else {
            let k = (j - r) / 2;
            if (j - r) % 2 == 0 {
                self.hi[k]
            } else {
                -self.lo[k]
            }
        }
    }
    /// max over the box of w'th.
    fn box_max(&self, w: &[f64]) -> f64 {
        (0..self.p())
            .map(|c| (w[c] * self.hi[c]).max(w[c] * self.lo[c]))
            .sum()
    }

    /// maximize c'th over the polytope (see [`Answer`]).
    pub fn maximize(&self, c: &[f64]) -> Answer {
        let p = self.p();
        let r = self.rows();
        // the box's corner that maximizes c: dual feasible, y = |c|
        let mut basis: Vec<usize> = (0..p)
            .map(|k| if c[k] >= 0.0 { r + 2 * k } else { r + 2 * k + 1 })
            .collect();
        let mut binv = DMatrix::<f64>::zeros(p, p);
        for k in 0..p {
            binv[(k, k)] = if c[k] >= 0.0 { 1.0 } else { -1.0 };
        }
        let norms: Vec<f64> = (0..r).map(|j| self.g.row(j).norm()).collect();
        let mut in_basis = vec![false; r + 2 * p];
        for &b in &basis {
            in_basis[b] = true;
        }
        let mut y = vec![0.0; p];
        let mut x = vec![0.0; p];
        let mut since_refactor = 0;
        for _ in 0..PIVOTS_PER_VAR * p {
            if since_refactor >= REFACTOR {
                let mut gb = DMatrix::<f64>::zeros(p, p);
                for (k, &b) in basis.iter().enumerate() {
                    for col in 0..p {
                        gb[(k, col)] = self.coef(b, col);
                    }
                }
                match gb.try_inverse() {
                    Some(inv) => binv = inv,
                    None => return Answer::Unknown,
                }
                since_refactor = 0;
            }
            // y_k = c' binv[:, k], x = sum_k binv[:, k] h_{B_k}
            for k in 0..p {
                y[k] = (0..p).map(|i| c[i] * binv[(i, k)]).sum::<f64>().max(0.0);
            }
            for i in 0..p {
                x[i] = (0..p).map(|k| binv[(i, k)] * self.rhs(basis[k])).sum();
            }
            // the most violated row (normalized), the box's rows too
            let mut worst = (usize::MAX, -FEAS_TOL);
            for j in 0..r + 2 * p {
                if in_basis[j] {
                    continue;
                }
                let s = if j < r {
                    if norms[j] == 0.0 {
                        continue;
                    }
                    (self.h[j] - self.g.row(j).iter().zip(&x).map(|(a, b)| a * b).sum::<f64>())
                        / norms[j]
                } else {
                    let k = (j - r) / 2;
                    if (j - r) % 2 == 0 {
                        self.hi[k] - x[k]
                    } else {
                        x[k] - self.lo[k]
                    }
                };
                if s < worst.1 {
                    worst = (j, s);
                }
            }
            if worst.0 == usize::MAX {
                return self.certify_max(c, &basis, &y, x.clone());
            }
            let row = worst.0;
            // alpha_k = G_row binv[:, k]: G_row = sum_k alpha_k G_{B_k}
            let alpha: Vec<f64> = (0..p)
                .map(|k| (0..p).map(|i| self.coef(row, i) * binv[(i, k)]).sum())
                .collect();
            let scale = alpha.iter().fold(0.0f64, |m, a| m.max(a.abs())).max(1.0);
            let mut leave = None;
            let mut best = f64::INFINITY;
            for k in 0..p {
                if alpha[k] > PIV_TOL * scale {
                    let t = y[k] / alpha[k];
                    if t < best || (t == best && leave.is_some_and(|l: usize| basis[k] < basis[l])) {
                        best = t;
                        leave = Some(k);
                    }
                }
            }
            let Some(k) = leave else {
                return self.certify_empty(row, &basis, &alpha);
            };
            // binv: column k / alpha_k, the others minus alpha_j / alpha_k of it
            let piv = alpha[k];
            let col: Vec<f64> = (0..p).map(|i| binv[(i, k)] / piv).collect();
            for j in 0..p {
                if j == k {
                    continue;
                }
                for i in 0..p {
                    binv[(i, j)] -= alpha[j] * col[i];
                }
            }
            for i in 0..p {
                binv[(i, k)] = col[i];
            }
            in_basis[basis[k]] = false;
            in_basis[row] = true;
            basis[k] = row;
            since_refactor += 1;
        }
        Answer::Unknown
    }

    /// The dual bound of multipliers y >= 0 on the basis rows (module doc).
    fn certify_max(&self, c: &[f64], basis: &[usize], y: &[f64], x: Vec<f64>) -> Answer {
        let p = self.p();
        let mut resid = c.to_vec();
        let mut bound = 0.0;
        for (k, &b) in basis.iter().enumerate() {
            if y[k] <= 0.0 {
                continue;
            }
            bound += y[k] * self.rhs(b);
            for col in 0..p {
                resid[col] -= y[k] * self.coef(b, col);
            }
        }
        let bound = bound + self.box_max(&resid);
        if bound.is_finite() {
            Answer::Max { bound, x }
        } else {
            Answer::Unknown
        }
    }

    /// The Farkas combination of the violated row and the basis rows with
    /// alpha_k <= 0 (module doc), checked.
    fn certify_empty(&self, row: usize, basis: &[usize], alpha: &[f64]) -> Answer {
        let p = self.p();
        let mut w: Vec<f64> = (0..p).map(|col| self.coef(row, col)).collect();
        let mut lh = self.rhs(row);
        for (k, &b) in basis.iter().enumerate() {
            let lam = (-alpha[k]).max(0.0);
            if lam == 0.0 {
                continue;
            }
            lh += lam * self.rhs(b);
            for col in 0..p {
                w[col] += lam * self.coef(b, col);
            }
        }
        // feasible => min over the box of w'th <= lambda'h
        let neg: Vec<f64> = w.iter().map(|v| -v).collect();
        let min_w = -self.box_max(&neg);
        let scale = 1.0 + lh.abs() + min_w.abs();
        if min_w > lh + 1e-12 * scale {
            Answer::Empty
        } else {
            Answer::Unknown
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lp::{maximize, LpStatus};

    /// A deterministic generator (splitmix64).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }
    }

    /// Random polytopes, some empty: the simplex's certified answers agree
    /// with Clarabel's.
    #[test]
    fn agrees_with_clarabel() {
        let mut rng = Rng(7);
        let (mut maxes, mut empties) = (0, 0);
        for trial in 0..400 {
            let p = 2 + trial % 9;
            let rows = p + 3 + trial % 40;
            let mut g = DMatrix::zeros(rows, p);
            let mut h = vec![0.0; rows];
            // a shifted ball-ish polytope; some trials get a cut that empties it
            for j in 0..rows {
                for c in 0..p {
                    g[(j, c)] = rng.next();
                }
                h[j] = 0.2 + rng.next().abs();
            }
            if trial % 3 == 0 {
                // a row against the first: a'th <= -h0 - 0.1 with a = -g0
                for c in 0..p {
                    g[(rows - 1, c)] = -g[(0, c)];
                }
                h[rows - 1] = -h[0] - 0.1 * (1.0 + rng.next().abs());
            }
            let lo = vec![-50.0; p];
            let hi = vec![50.0; p];
            // the box as rows too, for Clarabel
            let mut gb = DMatrix::zeros(rows + 2 * p, p);
            let mut hb = h.clone();
            gb.rows_mut(0, rows).copy_from(&g);
            for c in 0..p {
                gb[(rows + 2 * c, c)] = 1.0;
                gb[(rows + 2 * c + 1, c)] = -1.0;
                hb.push(hi[c]);
                hb.push(-lo[c]);
            }
            let c: Vec<f64> = (0..p).map(|_| rng.next()).collect();
            let poly = Polytope {
                g: &g,
                h: &h,
                lo: &lo,
                hi: &hi,
            };
            let reference = maximize(&c, &gb, &hb, None);
            match poly.maximize(&c) {
                Answer::Max { bound, x } => {
                    assert_eq!(reference.status, LpStatus::Optimal, "trial {trial}");
                    assert!(
                        (bound - reference.value).abs() <= 1e-6 * (1.0 + reference.value.abs()),
                        "trial {trial}: {bound} against {}",
                        reference.value
                    );
                    // the bound is at least the value at the vertex
                    let at_x: f64 = c.iter().zip(&x).map(|(a, b)| a * b).sum();
                    assert!(bound >= at_x - 1e-9 * (1.0 + at_x.abs()));
                    maxes += 1;
                }
                Answer::Empty => {
                    assert_eq!(reference.status, LpStatus::Infeasible, "trial {trial}");
                    empties += 1;
                }
                Answer::Unknown => panic!("trial {trial}: no answer"),
            }
        }
        eprintln!("{maxes} maxima, {empties} empty");
        assert!(maxes > 100 && empties > 50, "{maxes} maxima, {empties} empty");
    }
}
