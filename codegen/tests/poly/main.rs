//! Test suite of the polytope engine (`dswmpc_codegen::poly`).
//!
//! Three groups:
//! 1. closed-form boxes: every operation has an analytic answer on axis-aligned
//!    boxes (support, Minkowski sum, Pontryagin difference, intersection,
//!    Chebyshev ball, boundedness, containment margin);
//! 2. random polytopes (proptest, fixed seed): identities of support functions that
//!    cross-check the LP against vertex enumeration and against the operations
//!    (Minkowski, image, preimage, Fourier-Motzkin, redundancy removal, scale,
//!    translate);
//! 3. degenerate sets: segments and flat sets, the origin, zero rows, unbounded and
//!    empty sets.
//!
//! Random polygons come from two independent generators: the H-form of the convex
//! hull of random grid points (so the true vertices are known without the engine),
//! and random half-planes around the origin bounded by a box.

use dswmpc_codegen::poly::{fourier_motzkin, order_2d, vertices_of, Polytope};
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use proptest::test_runner::{Config as ProptestConfig, RngSeed};

mod boxes;
mod degenerate;
mod random;
mod strategies;

use strategies::*;

// ---------------------------------------------------------------------------
// helpers
// ---------------------------------------------------------------------------

/// Relative tolerance of the LP-based comparisons (Clarabel works to ~1e-8).
const TOL: f64 = 1e-6;

fn cfg(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        rng_seed: RngSeed::Fixed(0x00d5_a1c0_de00_5eed),
        failure_persistence: None,
        max_shrink_iters: 256,
        ..ProptestConfig::default()
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

fn close(got: f64, want: f64, tol: f64) -> bool {
    if got.is_infinite() || want.is_infinite() {
        return got == want;
    }
    (got - want).abs() <= tol * (1.0 + got.abs().max(want.abs()))
}

#[track_caller]
fn assert_close(got: f64, want: f64, what: &str) {
    assert!(
        close(got, want, TOL),
        "{what}: got {got}, want {want} (diff {})",
        got - want
    );
}

/// Analytic support of the box lo <= x <= hi: sum_k max(d_k lo_k, d_k hi_k).
fn box_support(lo: &[f64], hi: &[f64], d: &[f64]) -> f64 {
    (0..d.len()).map(|k| (d[k] * lo[k]).max(d[k] * hi[k])).sum()
}

/// Support from a vertex list: max_v d'v.
fn vsup(vs: &[Vec<f64>], d: &[f64]) -> f64 {
    vs.iter()
        .map(|v| dot(v, d))
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The 2^n directions with entries +-1.
fn sign_dirs(n: usize) -> Vec<Vec<f64>> {
    (0..1usize << n)
        .map(|mask| {
            (0..n)
                .map(|k| if mask >> k & 1 == 1 { 1.0 } else { -1.0 })
                .collect()
        })
        .collect()
}

/// Sign directions plus the unit axes: enough to pin down a box.
fn test_dirs(n: usize) -> Vec<Vec<f64>> {
    let mut out = sign_dirs(n);
    for k in 0..n {
        for s in [1.0, -1.0] {
            let mut e = vec![0.0; n];
            e[k] = s;
            out.push(e);
        }
    }
    out
}

/// Signed area of a closed polygon (shoelace; > 0 for counter-clockwise).
fn signed_area(v: &[Vec<f64>]) -> f64 {
    let n = v.len();
    (0..n)
        .map(|i| {
            let (a, b) = (&v[i], &v[(i + 1) % n]);
            a[0] * b[1] - a[1] * b[0]
        })
        .sum::<f64>()
        / 2.0
}

fn cross(o: &[f64], a: &[f64], b: &[f64]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Convex hull (Andrew's monotone chain), counter-clockwise, without collinear points.
fn convex_hull(pts: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut p: Vec<Vec<f64>> = pts.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let mut lower: Vec<Vec<f64>> = Vec::new();
    for q in &p {
        while lower.len() >= 2 && cross(&lower[lower.len() - 2], &lower[lower.len() - 1], q) <= 0.0
        {
            lower.pop();
        }
        lower.push(q.clone());
    }
    let mut upper: Vec<Vec<f64>> = Vec::new();
    for q in p.iter().rev() {
        while upper.len() >= 2 && cross(&upper[upper.len() - 2], &upper[upper.len() - 1], q) <= 0.0
        {
            upper.pop();
        }
        upper.push(q.clone());
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

/// H-form of a counter-clockwise convex polygon, each row multiplied by a positive
/// factor (so nothing may rely on normalized rows) and the rows put in the order of
/// `keys` (so nothing may rely on the rows coming in boundary order).
fn h_form_of_ccw(v: &[Vec<f64>], factors: &[f64], keys: &[f64]) -> Polytope {
    let n = v.len();
    let mut rows: Vec<(f64, [f64; 2], f64)> = (0..n)
        .map(|i| {
            let (a, b) = (&v[i], &v[(i + 1) % n]);
            let f = factors[i % factors.len()];
            let nrm = [f * (b[1] - a[1]), -f * (b[0] - a[0])];
            (
                keys[i % keys.len()] + i as f64 * 1e-3,
                nrm,
                nrm[0] * a[0] + nrm[1] * a[1],
            )
        })
        .collect();
    rows.sort_by(|x, y| x.0.total_cmp(&y.0));
    let hm = DMatrix::from_fn(n, 2, |r, c| rows[r].1[c]);
    let h = DVector::from_fn(n, |r, _| rows[r].2);
    Polytope::new(hm, h)
}

/// Each point of `a` is within `tol` of a point of `b`, and vice versa.
fn same_points(a: &[Vec<f64>], b: &[Vec<f64>], tol: f64) -> bool {
    let near = |p: &Vec<f64>, q: &Vec<f64>| p.iter().zip(q).all(|(x, y)| (x - y).abs() <= tol);
    a.len() == b.len()
        && a.iter().all(|p| b.iter().any(|q| near(p, q)))
        && b.iter().all(|q| a.iter().any(|p| near(p, q)))
}

fn mat(r: usize, c: usize, v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(r, c, v)
}

fn half_space(a: &[f64], b: f64) -> Polytope {
    Polytope::new(mat(1, a.len(), a), DVector::from_vec(vec![b]))
}

/// Supports of `p` and `q` agree in every direction of `dirs`.
#[track_caller]
fn assert_same_support(p: &Polytope, q: &Polytope, dirs: &[Vec<f64>], what: &str) {
    for d in dirs {
        assert_close(p.support(d), q.support(d), &format!("{what}, d = {d:?}"));
    }
}
