//! The polytope engine: convex polytopes in half-space form {x : H x <= h}.
//!
//! One type, [`Polytope`], for every set of the design (X, U, E, W, Z, dE, X^,
//! Xf, T, ...). LPs go through [`crate::lp`]. Projection is Fourier-Motzkin with
//! LP redundancy removal ([`project`]); vertices are enumerated in low
//! dimension ([`vertices`]) for plots and for the independent checks of
//! [`crate::verify`]. What scales with the dimension: [`Support`] (supports of
//! a fixed set: boxes in closed form, vertices while few, LP), [`ImageSum`]
//! (Minkowski sums of linear images by their support, for W) and the template
//! sets of [`template`] (the tube Z and the capped Xf, with rows bounded and
//! invariance certified by fixed dual multipliers).

mod planar;
mod project;
mod sum;
mod support;
mod template;
mod vertices;

pub use project::fourier_motzkin;
pub use sum::ImageSum;
pub use support::Support;
pub use template::{template_invariant_inner, template_rpi, TemplateRpi};
pub use vertices::{hull_2d, hull_polytope_2d, order_2d, vertices_of};

use crate::lp::{maximize, LpStatus};
use nalgebra::{DMatrix, DVector};

/// Tolerance of the engine's comparisons (rows are normalized to unit norm).
pub const TOL: f64 = 1e-9;

#[derive(Debug, Clone, PartialEq)]
pub struct Polytope {
    /// H, one row per half-space.
    pub hm: DMatrix<f64>,
    /// h.
    pub h: DVector<f64>,
}

impl Polytope {
    pub fn new(hm: DMatrix<f64>, h: DVector<f64>) -> Self {
        assert_eq!(hm.nrows(), h.len(), "H and h must have as many rows");
        Polytope { hm, h }
    }

    /// The box lo <= x <= hi.
    pub fn from_box(lo: &[f64], hi: &[f64]) -> Self {
        let n = lo.len();
        let mut hm = DMatrix::zeros(2 * n, n);
        let mut h = DVector::zeros(2 * n);
        for k in 0..n {
            hm[(2 * k, k)] = 1.0;
            h[2 * k] = hi[k];
            hm[(2 * k + 1, k)] = -1.0;
            h[2 * k + 1] = -lo[k];
        }
        Polytope { hm, h }
    }

    /// The set {0} in dimension n.
    pub fn origin(n: usize) -> Self {
        Polytope::from_box(&vec![0.0; n], &vec![0.0; n])
    }

    pub fn dim(&self) -> usize {
        self.hm.ncols()
    }

    /// Number of half-spaces (facets once [`Polytope::minimal`] was applied).
    pub fn len(&self) -> usize {
        self.hm.nrows()
    }

    pub fn is_empty(&self) -> bool {
        match self.chebyshev() {
            // `None` also means "no rows" (R^n) or "unbounded radius" (a half-space, a
            // cone): neither is empty, so settle it with a plain feasibility LP (an LP
            // failure still counts as empty, as before).
            None => {
                let p = self.normalized();
                p.len() > 0 && !p.support(&vec![0.0; p.dim()]).is_finite()
            }
            Some((_, r)) => r < -TOL,
        }
    }

    pub fn row(&self, i: usize) -> Vec<f64> {
        self.hm.row(i).iter().copied().collect()
    }

    /// Rows scaled to unit norm; zero rows dropped (or the set made empty).
    pub fn normalized(&self) -> Polytope {
        let mut rows = Vec::new();
        let mut h = Vec::new();
        let n = self.dim();
        let mut empty = false;
        for i in 0..self.len() {
            let norm = self.hm.row(i).norm();
            if norm <= 1e-14 {
                if self.h[i] < -TOL {
                    empty = true;
                }
                continue;
            }
            rows.push(self.hm.row(i) / norm);
            h.push(self.h[i] / norm);
        }
        if empty {
            let mut hm = DMatrix::zeros(1, n);
            if n > 0 {
                hm[(0, 0)] = 1.0;
            }
            let mut p = Polytope::new(hm.clone(), DVector::from_vec(vec![-1.0]));
            p = p.intersect(&Polytope::new(-hm, DVector::from_vec(vec![-1.0])));
            return p;
        }
        if rows.is_empty() {
            return Polytope::new(DMatrix::zeros(0, n), DVector::zeros(0));
        }
        Polytope::new(DMatrix::from_rows(&rows), DVector::from_vec(h))
    }

    /// Support function h_P(a) = max a'x over P; +inf if unbounded, -inf if empty,
    /// NaN if the LP failed.
    pub fn support(&self, a: &[f64]) -> f64 {
        maximize(a, &self.hm, self.h.as_slice(), None).value
    }

    /// Maximizer of a'x over P, if the LP has one.
    pub fn support_point(&self, a: &[f64]) -> Option<Vec<f64>> {
        let r = maximize(a, &self.hm, self.h.as_slice(), None);
        (r.status == LpStatus::Optimal).then_some(r.x)
    }

    pub fn contains_point(&self, x: &[f64], tol: f64) -> bool {
        (0..self.len()).all(|i| {
            let v: f64 = self.hm.row(i).iter().zip(x).map(|(a, b)| a * b).sum();
            v <= self.h[i] + tol * (1.0 + self.h[i].abs())
        })
    }

    /// Smallest slack min_i (h_i - h_other(H_i)) over normalized rows: >= 0 iff
    /// other is inside self (up to the LP tolerance).
    pub fn containment_margin(&self, other: &Polytope) -> f64 {
        let me = self.normalized();
        (0..me.len())
            .map(|i| me.h[i] - other.support(&me.row(i)))
            .fold(f64::INFINITY, f64::min)
    }

    /// other inside self.
    pub fn contains(&self, other: &Polytope) -> bool {
        self.containment_margin(other) >= -1e-7
    }

    pub fn intersect(&self, other: &Polytope) -> Polytope {
        let n = self.dim();
        let mut hm = DMatrix::zeros(self.len() + other.len(), n);
        hm.view_mut((0, 0), (self.len(), n)).copy_from(&self.hm);
        hm.view_mut((self.len(), 0), (other.len(), n))
            .copy_from(&other.hm);
        let h = DVector::from_iterator(
            self.len() + other.len(),
            self.h.iter().chain(other.h.iter()).copied(),
        );
        Polytope::new(hm, h)
    }

    /// {x : H x <= h - s(H_i)} for a support function s: the Pontryagin difference
    /// self (-) S when s = h_S.
    pub fn tighten(&self, s: impl Fn(&[f64]) -> f64) -> Polytope {
        let h = DVector::from_iterator(
            self.len(),
            (0..self.len()).map(|i| self.h[i] - s(&self.row(i))),
        );
        Polytope::new(self.hm.clone(), h)
    }

    /// Every facet moved in by `m` (rows normalized first): the points at
    /// distance at least m inside each facet, P (-) m B for the unit ball B.
    pub fn shrunk(&self, m: f64) -> Polytope {
        self.normalized().tighten(|_| m)
    }

    /// Every facet moved out by `m` (rows normalized first): a superset of
    /// P (+) m B, with the same facet normals.
    pub fn relaxed(&self, m: f64) -> Polytope {
        self.normalized().tighten(|_| -m)
    }

    /// Pontryagin difference self (-) other = {x : x + other inside self}.
    pub fn pontryagin(&self, other: &Polytope) -> Polytope {
        self.tighten(|a| other.support(a))
    }

    /// theta * P.
    pub fn scale(&self, theta: f64) -> Polytope {
        if theta < 0.0 {
            // theta P = {x : H x / theta <= h} = {x : -H x <= |theta| h}: the rows flip
            return Polytope::new(-&self.hm, &self.h * -theta);
        }
        Polytope::new(self.hm.clone(), &self.h * theta)
    }

    /// Translate by c: P + c.
    pub fn translate(&self, c: &[f64]) -> Polytope {
        let cv = DVector::from_column_slice(c);
        Polytope::new(self.hm.clone(), &self.h + &self.hm * cv)
    }

    /// Preimage {x : M x in P}.
    pub fn preimage(&self, m: &DMatrix<f64>) -> Polytope {
        Polytope::new(&self.hm * m, self.h.clone())
    }

    /// Image M P = {M x : x in P}, for any M (rows = dimension of the result).
    pub fn image(&self, m: &DMatrix<f64>) -> Polytope {
        let (r, c) = m.shape();
        assert_eq!(c, self.dim(), "image: M has the wrong number of columns");
        if r == c {
            if let Some(inv) = m.clone().try_inverse() {
                // The residual alone does not catch a numerically singular M (a rank-1
                // 2x2 can invert to ~1e17 entries with M inv == I exactly), which would
                // give garbage rows H inv: also require a sane condition number.
                if (m * &inv - DMatrix::<f64>::identity(r, r)).abs().max() < 1e-9
                    && m.norm() * inv.norm() < 1e8
                {
                    return Polytope::new(&self.hm * inv, self.h.clone()).minimal();
                }
            }
        }
        // Into the plane from a small bounded set: the hull of the images of
        // its vertices. Exact, with no LP, for a singular or badly conditioned
        // M too (the lift below, on a polygon of many edges, is quadratic in
        // its rows with an LP per row: the powers F^k of a tube took minutes).
        if r == 2 && c <= 4 && self.is_bounded() {
            let v = vertices_of(self);
            if !v.is_empty() {
                let pts: Vec<[f64; 2]> = v
                    .iter()
                    .map(|x| {
                        let y = m * DVector::from_column_slice(x);
                        [y[0], y[1]]
                    })
                    .collect();
                return hull_polytope_2d(&pts);
            }
        }
        // Into the plane from a bounded set of more dimensions: its support
        // function, an LP per edge of the image (the lift below is
        // exponential in the eliminated dimensions: a 5-state deviation set
        // ran for minutes in W).
        if r == 2 && self.is_bounded() {
            if let Some(p) = planar::image_in_plane(self, m) {
                return p.minimal();
            }
        }
        // Lift: (y, x) with H x <= h and y = M x as two inequalities; eliminate x.
        let rows = self.len() + 2 * r;
        let mut hm = DMatrix::zeros(rows, r + c);
        let mut h = DVector::zeros(rows);
        hm.view_mut((0, r), (self.len(), c)).copy_from(&self.hm);
        h.rows_mut(0, self.len()).copy_from(&self.h);
        for k in 0..r {
            let i = self.len() + 2 * k;
            hm[(i, k)] = 1.0;
            hm[(i + 1, k)] = -1.0;
            for j in 0..c {
                hm[(i, r + j)] = -m[(k, j)];
                hm[(i + 1, r + j)] = m[(k, j)];
            }
        }
        fourier_motzkin(&Polytope::new(hm, h), r)
    }

    /// Minkowski sum self (+) other.
    pub fn minkowski(&self, other: &Polytope) -> Polytope {
        let n = self.dim();
        if n == 2 {
            return minkowski_2d(self, other);
        }
        // {x : exists y in other, x - y in self}: lift to (x, y), eliminate y.
        let (m1, m2) = (self.len(), other.len());
        let mut hm = DMatrix::zeros(m1 + m2, 2 * n);
        let mut h = DVector::zeros(m1 + m2);
        hm.view_mut((0, 0), (m1, n)).copy_from(&self.hm);
        hm.view_mut((0, n), (m1, n)).copy_from(&(-&self.hm));
        h.rows_mut(0, m1).copy_from(&self.h);
        hm.view_mut((m1, n), (m2, n)).copy_from(&other.hm);
        h.rows_mut(m1, m2).copy_from(&other.h);
        fourier_motzkin(&Polytope::new(hm, h), n)
    }

    /// Chebyshev ball: (center, radius) of the largest ball inside; `None` if the
    /// LP fails or the radius is unbounded. A negative radius means empty.
    pub fn chebyshev(&self) -> Option<(Vec<f64>, f64)> {
        let n = self.dim();
        let p = self.normalized();
        let m = p.len();
        if m == 0 {
            return None;
        }
        // variables (x, r); rows H_i x + r <= h_i, and r <= 1e6 to keep it bounded
        let mut a = DMatrix::zeros(m + 1, n + 1);
        let mut b = vec![0.0; m + 1];
        for i in 0..m {
            for j in 0..n {
                a[(i, j)] = p.hm[(i, j)];
            }
            a[(i, n)] = 1.0;
            b[i] = p.h[i];
        }
        a[(m, n)] = 1.0;
        b[m] = 1e6;
        let mut c = vec![0.0; n + 1];
        c[n] = 1.0;
        let r = maximize(&c, &a, &b, None);
        match r.status {
            LpStatus::Optimal if r.x[n] < 1e6 - 1.0 => Some((r.x[..n].to_vec(), r.x[n])),
            LpStatus::Infeasible => Some((vec![0.0; n], f64::NEG_INFINITY)),
            _ => None,
        }
    }

    pub fn is_bounded(&self) -> bool {
        let n = self.dim();
        (0..n).all(|k| {
            let mut e = vec![0.0; n];
            e[k] = 1.0;
            let up = self.support(&e);
            e[k] = -1.0;
            let down = self.support(&e);
            up.is_finite() && down.is_finite()
        })
    }

    /// Same set, with duplicate and redundant half-spaces removed (one LP per row).
    pub fn minimal(&self) -> Polytope {
        project::remove_redundant(&self.normalized())
    }

    /// Axis-aligned bounding box (lo, hi).
    pub fn bounding_box(&self) -> (Vec<f64>, Vec<f64>) {
        let n = self.dim();
        let mut lo = vec![0.0; n];
        let mut hi = vec![0.0; n];
        for k in 0..n {
            let mut e = vec![0.0; n];
            e[k] = 1.0;
            hi[k] = self.support(&e);
            e[k] = -1.0;
            lo[k] = -self.support(&e);
        }
        (lo, hi)
    }

    /// Points of P whose convex hull covers it well, for sampling: the
    /// vertices up to dimension 3, else the maximizers of the facet normals and
    /// of the axes (each a point of the boundary; one LP each, so the count
    /// grows with the rows, not exponentially in the dimension).
    pub fn extreme_points(&self) -> Vec<Vec<f64>> {
        let n = self.dim();
        if n <= 3 {
            return self.vertices();
        }
        let p = self.normalized();
        let mut dirs: Vec<Vec<f64>> = (0..p.len()).map(|r| p.row(r)).collect();
        for k in 0..n {
            for sign in [1.0, -1.0] {
                let mut e = vec![0.0; n];
                e[k] = sign;
                dirs.push(e);
            }
        }
        let scale = 1.0 + p.h.amax();
        let mut out: Vec<Vec<f64>> = Vec::new();
        for d in &dirs {
            if let Some(x) = p.support_point(d) {
                if !out
                    .iter()
                    .any(|w| w.iter().zip(&x).all(|(a, b)| (a - b).abs() < 1e-9 * scale))
                {
                    out.push(x);
                }
            }
        }
        out
    }

    /// Vertices (low dimension only; see [`vertices_of`]). In 2-D they come in
    /// counter-clockwise order.
    pub fn vertices(&self) -> Vec<Vec<f64>> {
        let v = vertices_of(self);
        if self.dim() == 2 {
            order_2d(v)
        } else {
            v
        }
    }
}

/// In the plane, every edge of P (+) Q is parallel to an edge of P or of Q, so the
/// sum is exactly {x : n'x <= h_P(n) + h_Q(n)} over the normals n of both.
fn minkowski_2d(p: &Polytope, q: &Polytope) -> Polytope {
    let (p, q) = (p.normalized(), q.normalized());
    let vp = vertices_of(&p);
    let vq = vertices_of(&q);
    // An unbounded summand may still have vertices (a cone, a quadrant): the vertex
    // supports below would then make the sum wrongly bounded, so it takes the lift too.
    if vp.is_empty() || vq.is_empty() || !p.is_bounded() || !q.is_bounded() {
        // empty or unbounded summand: fall back to the lift
        let mut hm = DMatrix::zeros(p.len() + q.len(), 4);
        let mut h = DVector::zeros(p.len() + q.len());
        hm.view_mut((0, 0), (p.len(), 2)).copy_from(&p.hm);
        hm.view_mut((0, 2), (p.len(), 2)).copy_from(&(-&p.hm));
        h.rows_mut(0, p.len()).copy_from(&p.h);
        hm.view_mut((p.len(), 2), (q.len(), 2)).copy_from(&q.hm);
        h.rows_mut(p.len(), q.len()).copy_from(&q.h);
        return fourier_motzkin(&Polytope::new(hm, h), 2);
    }
    let sup = |v: &Vec<Vec<f64>>, a: &[f64]| {
        v.iter()
            .map(|x| a[0] * x[0] + a[1] * x[1])
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let mut rows = Vec::new();
    let mut h = Vec::new();
    for src in [&p, &q] {
        for i in 0..src.len() {
            let a = src.row(i);
            rows.push(nalgebra::RowDVector::from_row_slice(&a));
            h.push(sup(&vp, &a) + sup(&vq, &a));
        }
    }
    Polytope::new(DMatrix::from_rows(&rows), DVector::from_vec(h)).minimal()
}
