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
    /// An upper bound on the maximum, certified by the dual bound (computed
    /// in f64, not in interval arithmetic), and the final vertex.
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

/// Row indices: 0..2p are the box's (2k: th_k <= hi_k, 2k + 1: -th_k <=
/// -lo_k), 2p + j is G's row j. A basis is p row indices; since the
/// partition only appends rows to a region, a basis of a region is a basis
/// of its subregions too (the warm start).
pub type Basis = Vec<usize>;

impl Polytope<'_> {
    fn p(&self) -> usize {
        self.g.ncols()
    }
    /// All rows, the box's included.
    fn rows(&self) -> usize {
        2 * self.p() + self.g.nrows()
    }
    fn coef(&self, j: usize, c: usize) -> f64 {
        let p = self.p();
        if j >= 2 * p {
            self.g[(j - 2 * p, c)]
        } else if j / 2 != c {
            0.0
        } else if j.is_multiple_of(2) {
            1.0
        } else {
            -1.0
        }
    }
    fn rhs(&self, j: usize) -> f64 {
        let p = self.p();
        if j >= 2 * p {
            self.h[j - 2 * p]
        } else if j.is_multiple_of(2) {
            self.hi[j / 2]
        } else {
            -self.lo[j / 2]
        }
    }
    /// G_j x (the box's rows without a product).
    fn dot(&self, j: usize, x: &[f64]) -> f64 {
        let p = self.p();
        if j >= 2 * p {
            self.g
                .row(j - 2 * p)
                .iter()
                .zip(x)
                .map(|(a, b)| a * b)
                .sum()
        } else if j.is_multiple_of(2) {
            x[j / 2]
        } else {
            -x[j / 2]
        }
    }
    /// max over the box of w'th.
    fn box_max(&self, w: &[f64]) -> f64 {
        (0..self.p())
            .map(|c| (w[c] * self.hi[c]).max(w[c] * self.lo[c]))
            .sum()
    }

    /// maximize c'th over the polytope (see [`Answer`]), from `start` (a
    /// basis of this polytope or of one it was cut from) or from the box's
    /// corner; also the final basis, to start the next LP from.
    pub fn maximize(&self, c: &[f64], start: Option<&[usize]>) -> (Answer, Option<Basis>) {
        let mut s = match start.and_then(|b| Simplex::warm(self, b)) {
            Some(mut s) => {
                // first a point: the dual simplex for the objective the basis
                // is optimal for (the sum of its rows), then the primal
                // simplex for c from that vertex
                let aux = s.row_sum(self);
                match s.dual(self, &aux) {
                    Step::Done => {}
                    Step::Empty(row, alpha) => {
                        return (s.certify_empty(self, row, &alpha), Some(s.basis))
                    }
                    Step::Stuck => return (Answer::Unknown, None),
                }
                if s.primal(self, c).is_none() {
                    return (Answer::Unknown, None);
                }
                s
            }
            None => {
                let mut s = Simplex::corner(self, c);
                match s.dual(self, c) {
                    Step::Done => {}
                    Step::Empty(row, alpha) => {
                        return (s.certify_empty(self, row, &alpha), Some(s.basis))
                    }
                    Step::Stuck => return (Answer::Unknown, None),
                }
                s
            }
        };
        let answer = s.certify_max(self, c);
        (answer, Some(std::mem::take(&mut s.basis)))
    }

    /// A point of the polytope or a certificate that there is none, from
    /// `start` as in [`Polytope::maximize`] (`probe`: the objective of a
    /// cold start).
    pub fn feasible(&self, probe: &[f64], start: Option<&[usize]>) -> (Answer, Option<Basis>) {
        match start.and_then(|b| Simplex::warm(self, b)) {
            Some(mut s) => {
                let aux = s.row_sum(self);
                match s.dual(self, &aux) {
                    Step::Done => {
                        let a = s.certify_max(self, &aux);
                        (a, Some(s.basis))
                    }
                    Step::Empty(row, alpha) => {
                        let a = s.certify_empty(self, row, &alpha);
                        (a, Some(s.basis))
                    }
                    Step::Stuck => (Answer::Unknown, None),
                }
            }
            None => self.maximize(probe, None),
        }
    }
}

/// How a run of pivots ended.
enum Step {
    Done,
    /// The row no basis change can satisfy, and its alpha (Farkas).
    Empty(usize, Vec<f64>),
    Stuck,
}

/// The state: a basis and the inverse of its rows (column k of binv is the
/// direction that moves off basis row k alone).
struct Simplex {
    basis: Basis,
    binv: DMatrix<f64>,
    in_basis: Vec<bool>,
    since_refactor: usize,
    /// Inverse row norms of G's rows (box rows: 1).
    inv_norm: Vec<f64>,
}

impl Simplex {
    fn new(poly: &Polytope<'_>, basis: Basis, binv: DMatrix<f64>) -> Simplex {
        let mut in_basis = vec![false; poly.rows()];
        for &b in &basis {
            in_basis[b] = true;
        }
        let p = poly.p();
        let inv_norm = (0..poly.rows())
            .map(|j| {
                if j < 2 * p {
                    1.0
                } else {
                    let n = poly.g.row(j - 2 * p).norm();
                    if n > 0.0 {
                        1.0 / n
                    } else {
                        0.0
                    }
                }
            })
            .collect();
        Simplex {
            basis,
            binv,
            in_basis,
            since_refactor: 0,
            inv_norm,
        }
    }

    /// The box's corner that maximizes c: dual feasible, y = |c|.
    fn corner(poly: &Polytope<'_>, c: &[f64]) -> Simplex {
        let p = poly.p();
        let basis = (0..p)
            .map(|k| if c[k] >= 0.0 { 2 * k } else { 2 * k + 1 })
            .collect();
        let mut binv = DMatrix::<f64>::zeros(p, p);
        for k in 0..p {
            binv[(k, k)] = if c[k] >= 0.0 { 1.0 } else { -1.0 };
        }
        Simplex::new(poly, basis, binv)
    }

    /// A given basis, if its rows exist and are independent.
    fn warm(poly: &Polytope<'_>, basis: &[usize]) -> Option<Simplex> {
        let p = poly.p();
        if basis.len() != p || basis.iter().any(|&b| b >= poly.rows()) {
            return None;
        }
        let binv = Simplex::invert(poly, basis)?;
        Some(Simplex::new(poly, basis.to_vec(), binv))
    }

    fn invert(poly: &Polytope<'_>, basis: &[usize]) -> Option<DMatrix<f64>> {
        let p = poly.p();
        let mut gb = DMatrix::<f64>::zeros(p, p);
        for (k, &b) in basis.iter().enumerate() {
            for col in 0..p {
                gb[(k, col)] = poly.coef(b, col);
            }
        }
        let inv = gb.try_inverse()?;
        inv.iter().all(|v| v.is_finite()).then_some(inv)
    }

    /// The sum of the basis rows: an objective the basis is optimal for
    /// (y = 1).
    fn row_sum(&self, poly: &Polytope<'_>) -> Vec<f64> {
        let p = poly.p();
        (0..p)
            .map(|col| self.basis.iter().map(|&b| poly.coef(b, col)).sum())
            .collect()
    }

    fn y(&self, c: &[f64]) -> Vec<f64> {
        let p = c.len();
        (0..p)
            .map(|k| (0..p).map(|i| c[i] * self.binv[(i, k)]).sum())
            .collect()
    }

    fn x(&self, poly: &Polytope<'_>) -> Vec<f64> {
        let p = poly.p();
        (0..p)
            .map(|i| {
                (0..p)
                    .map(|k| self.binv[(i, k)] * poly.rhs(self.basis[k]))
                    .sum()
            })
            .collect()
    }

    /// alpha_k = G_row binv[:, k]: G_row = sum_k alpha_k G_{B_k}.
    fn alpha(&self, poly: &Polytope<'_>, row: usize) -> Vec<f64> {
        let p = poly.p();
        (0..p)
            .map(|k| (0..p).map(|i| poly.coef(row, i) * self.binv[(i, k)]).sum())
            .collect()
    }

    /// Row `row` replaces basis position k (pivot alpha[k] != 0).
    fn pivot(&mut self, poly: &Polytope<'_>, k: usize, row: usize, alpha: &[f64]) -> bool {
        let p = alpha.len();
        let piv = alpha[k];
        let col: Vec<f64> = (0..p).map(|i| self.binv[(i, k)] / piv).collect();
        for j in 0..p {
            if j != k {
                for i in 0..p {
                    self.binv[(i, j)] -= alpha[j] * col[i];
                }
            }
        }
        for i in 0..p {
            self.binv[(i, k)] = col[i];
        }
        self.in_basis[self.basis[k]] = false;
        self.in_basis[row] = true;
        self.basis[k] = row;
        self.since_refactor += 1;
        if self.since_refactor >= REFACTOR {
            match Simplex::invert(poly, &self.basis) {
                Some(inv) => self.binv = inv,
                None => return false,
            }
            self.since_refactor = 0;
        }
        true
    }

    /// The dual simplex for c (the basis must be dual feasible for it):
    /// pivots until no row is violated.
    fn dual(&mut self, poly: &Polytope<'_>, c: &[f64]) -> Step {
        let p = poly.p();
        for _ in 0..PIVOTS_PER_VAR * p {
            let y: Vec<f64> = self.y(c).into_iter().map(|v| v.max(0.0)).collect();
            let x = self.x(poly);
            let mut worst = (usize::MAX, -FEAS_TOL);
            for j in 0..poly.rows() {
                if self.in_basis[j] || self.inv_norm[j] == 0.0 {
                    continue;
                }
                let s = (poly.rhs(j) - poly.dot(j, &x)) * self.inv_norm[j];
                if s < worst.1 {
                    worst = (j, s);
                }
            }
            if worst.0 == usize::MAX {
                return Step::Done;
            }
            let row = worst.0;
            let alpha = self.alpha(poly, row);
            let scale = alpha.iter().fold(1.0f64, |m, a| m.max(a.abs()));
            let mut leave: Option<usize> = None;
            let mut best = f64::INFINITY;
            for k in 0..p {
                if alpha[k] > PIV_TOL * scale {
                    let t = y[k] / alpha[k];
                    let tie = leave.is_some_and(|l| t == best && self.basis[k] < self.basis[l]);
                    if t < best || tie {
                        best = t;
                        leave = Some(k);
                    }
                }
            }
            let Some(k) = leave else {
                return Step::Empty(row, alpha);
            };
            if !self.pivot(poly, k, row, &alpha) {
                return Step::Stuck;
            }
        }
        Step::Stuck
    }

    /// The primal simplex for c from the current vertex (feasible within
    /// the tolerance): pivots until every multiplier is >= 0. None: stuck.
    fn primal(&mut self, poly: &Polytope<'_>, c: &[f64]) -> Option<()> {
        let p = poly.p();
        let mut degenerate = 0usize;
        for _ in 0..PIVOTS_PER_VAR * p {
            let y = self.y(c);
            let ymax = y.iter().fold(1e-300f64, |m, v| m.max(v.abs()));
            // the most negative multiplier; Bland's rule (the lowest row)
            // after a run of degenerate pivots
            let mut enter_k: Option<usize> = None;
            for k in 0..p {
                if y[k] < -1e-12 * ymax {
                    let better = match enter_k {
                        None => true,
                        Some(l) if degenerate > 2 * p => self.basis[k] < self.basis[l],
                        Some(l) => y[k] < y[l],
                    };
                    if better {
                        enter_k = Some(k);
                    }
                }
            }
            let Some(k) = enter_k else {
                return Some(());
            };
            // d = -binv[:, k]: off row k, along the others
            let d: Vec<f64> = (0..p).map(|i| -self.binv[(i, k)]).collect();
            let x = self.x(poly);
            let dn = d.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let mut block: Option<(usize, f64)> = None;
            for j in 0..poly.rows() {
                if self.in_basis[j] || self.inv_norm[j] == 0.0 {
                    continue;
                }
                let gd = poly.dot(j, &d);
                if gd * self.inv_norm[j] <= PIV_TOL * dn {
                    continue;
                }
                let t = (poly.rhs(j) - poly.dot(j, &x)).max(0.0) / gd;
                let better = match block {
                    None => true,
                    Some((l, tb)) => t < tb || (t == tb && j < l),
                };
                if better {
                    block = Some((j, t));
                }
            }
            let (row, t) = block?;
            degenerate = if t == 0.0 { degenerate + 1 } else { 0 };
            let alpha = self.alpha(poly, row);
            if alpha[k].abs() <= PIV_TOL {
                return None;
            }
            if !self.pivot(poly, k, row, &alpha) {
                return None;
            }
        }
        None
    }

    /// The dual bound of the multipliers on the basis rows (module doc).
    fn certify_max(&self, poly: &Polytope<'_>, c: &[f64]) -> Answer {
        let p = poly.p();
        let y = self.y(c);
        let mut resid = c.to_vec();
        let mut bound = 0.0;
        for (k, &b) in self.basis.iter().enumerate() {
            if y[k] <= 0.0 {
                continue;
            }
            bound += y[k] * poly.rhs(b);
            for col in 0..p {
                resid[col] -= y[k] * poly.coef(b, col);
            }
        }
        let bound = bound + poly.box_max(&resid);
        if bound.is_finite() {
            Answer::Max {
                bound,
                x: self.x(poly),
            }
        } else {
            Answer::Unknown
        }
    }

    /// The Farkas combination of the violated row and the basis rows with
    /// alpha_k <= 0 (module doc), checked.
    fn certify_empty(&self, poly: &Polytope<'_>, row: usize, alpha: &[f64]) -> Answer {
        let p = poly.p();
        let mut w: Vec<f64> = (0..p).map(|col| poly.coef(row, col)).collect();
        let mut lh = poly.rhs(row);
        for (k, &b) in self.basis.iter().enumerate() {
            let lam = (-alpha[k]).max(0.0);
            if lam == 0.0 {
                continue;
            }
            lh += lam * poly.rhs(b);
            for col in 0..p {
                w[col] += lam * poly.coef(b, col);
            }
        }
        // a point => min over the box of w'th <= lambda'h
        let neg: Vec<f64> = w.iter().map(|v| -v).collect();
        let min_w = -poly.box_max(&neg);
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

    /// Random polytopes, some empty: the simplex's certified answers, cold and
    /// warm-started from a parent polytope's basis, agree with Clarabel's.
    #[test]
    fn agrees_with_clarabel() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let mut next = move || -> f64 { rng.random_range(-1.0..1.0) };
        let (mut maxes, mut empties) = (0, 0);
        for trial in 0..400 {
            let p = 2 + trial % 9;
            let rows = p + 3 + trial % 40;
            let mut g = DMatrix::zeros(rows, p);
            let mut h = vec![0.0; rows];
            // a shifted ball-ish polytope; some trials get a cut that empties it
            for j in 0..rows {
                for c in 0..p {
                    g[(j, c)] = next();
                }
                h[j] = 0.2 + next().abs();
            }
            if trial % 3 == 0 {
                // a row against the first: a'th <= -h0 - 0.1 with a = -g0
                for c in 0..p {
                    g[(rows - 1, c)] = -g[(0, c)];
                }
                h[rows - 1] = -h[0] - 0.1 * (1.0 + next().abs());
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
            let c: Vec<f64> = (0..p).map(|_| next()).collect();
            let poly = Polytope {
                g: &g,
                h: &h,
                lo: &lo,
                hi: &hi,
            };
            // a parent: the first half of the rows, solved for another
            // objective; its basis starts the child's LPs
            let half = rows / 2;
            let gp = g.rows(0, half).into_owned();
            let parent = Polytope {
                g: &gp,
                h: &h[..half],
                lo: &lo,
                hi: &hi,
            };
            let c0: Vec<f64> = (0..p).map(|_| next()).collect();
            let (_, start) = parent.maximize(&c0, None);
            let start = start.expect("the parent has an answer");
            let reference = maximize(&c, &gb, &hb, None);
            let cold = poly.maximize(&c, None).0;
            let warm = poly.maximize(&c, Some(&start)).0;
            let found = poly.feasible(&c0, Some(&start)).0;
            for answer in [cold, warm] {
                match answer {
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
            match found {
                Answer::Max { x, .. } => {
                    assert_eq!(reference.status, LpStatus::Optimal, "trial {trial}");
                    // the point is in the polytope
                    for j in 0..rows {
                        let gx: f64 = (0..p).map(|c| g[(j, c)] * x[c]).sum();
                        assert!(gx <= h[j] + 1e-8, "trial {trial}: row {j}");
                    }
                }
                Answer::Empty => assert_eq!(reference.status, LpStatus::Infeasible),
                Answer::Unknown => panic!("trial {trial}: no answer"),
            }
        }
        eprintln!("{maxes} maxima, {empties} empty");
        assert!(
            maxes > 100 && empties > 50,
            "{maxes} maxima, {empties} empty"
        );
    }
}
