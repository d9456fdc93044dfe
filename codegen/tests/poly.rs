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

// ---------------------------------------------------------------------------
// strategies
// ---------------------------------------------------------------------------

/// A random convex polygon as the H-form of the hull of 3..10 grid points in
/// [-5, 5]^2 (grid 1/8: the hull is computed exactly), with its true vertices
/// (counter-clockwise).
fn hull_polygon() -> impl Strategy<Value = (Polytope, Vec<Vec<f64>>)> {
    (
        prop::collection::vec((-40i32..=40, -40i32..=40), 3..10),
        prop::collection::vec(0.5f64..3.0, 1..5),
        prop::collection::vec(0.0f64..1.0, 1..12),
    )
        .prop_filter_map("degenerate hull", |(pts, factors, keys)| {
            let pts: Vec<Vec<f64>> = pts
                .iter()
                .map(|&(i, j)| vec![i as f64 / 8.0, j as f64 / 8.0])
                .collect();
            let hull = convex_hull(&pts);
            if hull.len() < 3 || signed_area(&hull) < 1.0 {
                return None;
            }
            Some((h_form_of_ccw(&hull, &factors, &keys), hull))
        })
}

/// A random polygon as 1..8 random half-planes {x : n'x <= h} with h > 0 around
/// the origin, bounded by the box [-4, 4]^2, then translated by c (often with
/// redundant rows).
fn halfplane_polygon() -> impl Strategy<Value = Polytope> {
    (
        prop::collection::vec((0.0..std::f64::consts::TAU, 0.3f64..3.0, 0.3f64..2.0), 1..8),
        prop::collection::vec(-2.0f64..2.0, 2),
    )
        .prop_map(|(planes, c)| {
            let mut p = Polytope::from_box(&[-4.0, -4.0], &[4.0, 4.0]);
            for (t, h, s) in planes {
                // row scaled by s: not normalized on purpose
                p = p.intersect(&half_space(&[s * t.cos(), s * t.sin()], s * h));
            }
            p.translate(&c)
        })
}

fn any_polygon() -> impl Strategy<Value = Polytope> {
    prop_oneof![hull_polygon().prop_map(|(p, _)| p), halfplane_polygon()]
}

/// A random 3-D polytope: a box [-b, b] (b_k in [0.5, 3]) cut by 0..5 random
/// half-spaces a'x <= h, h > 0, then translated.
fn poly3() -> impl Strategy<Value = Polytope> {
    (
        prop::collection::vec(0.5f64..3.0, 3),
        prop::collection::vec((prop::collection::vec(-1.0f64..1.0, 3), 0.3f64..2.0), 0..5),
        prop::collection::vec(-1.0f64..1.0, 3),
    )
        .prop_map(|(b, cuts, c)| {
            let lo: Vec<f64> = b.iter().map(|v| -v).collect();
            let mut p = Polytope::from_box(&lo, &b);
            for (a, h) in cuts {
                if norm(&a) > 0.2 {
                    p = p.intersect(&half_space(&a, h));
                }
            }
            p.translate(&c)
        })
}

fn dir2() -> impl Strategy<Value = Vec<f64>> {
    (0.0..std::f64::consts::TAU, 0.2f64..3.0).prop_map(|(t, r)| vec![r * t.cos(), r * t.sin()])
}

fn dir3() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(-2.0f64..2.0, 3).prop_filter("zero direction", |d| norm(d) > 0.2)
}

fn dirs2() -> impl Strategy<Value = Vec<Vec<f64>>> {
    prop::collection::vec(dir2(), 6)
}

fn dirs3() -> impl Strategy<Value = Vec<Vec<f64>>> {
    prop::collection::vec(dir3(), 6)
}

/// A random box lo <= hi in dimension n (widths in [0.1, 4]).
fn rand_box(n: usize) -> impl Strategy<Value = (Vec<f64>, Vec<f64>)> {
    prop::collection::vec((-3.0f64..3.0, 0.1f64..4.0), n).prop_map(|v| {
        (
            v.iter().map(|p| p.0).collect(),
            v.iter().map(|p| p.0 + p.1).collect(),
        )
    })
}

fn mat_strategy(r: usize, c: usize) -> impl Strategy<Value = DMatrix<f64>> {
    prop::collection::vec(-2.0f64..2.0, r * c).prop_map(move |v| mat(r, c, &v))
}

/// A random matrix of rank at most `rank`: A (r x rank) times B (rank x c).
fn low_rank(r: usize, c: usize, rank: usize) -> impl Strategy<Value = DMatrix<f64>> {
    (mat_strategy(r, rank), mat_strategy(rank, c)).prop_map(|(a, b)| a * b)
}

fn invertible(n: usize) -> impl Strategy<Value = DMatrix<f64>> {
    mat_strategy(n, n).prop_filter("near-singular", |m| m.determinant().abs() > 0.3)
}

// ---------------------------------------------------------------------------
// 1. closed-form boxes
// ---------------------------------------------------------------------------

#[test]
fn box_support_in_sign_directions() {
    let boxes: [(&[f64], &[f64]); 5] = [
        (&[-1.0], &[2.0]),
        (&[-1.0, -2.0], &[1.0, 2.0]),
        (&[0.5, -3.0], &[1.5, -1.0]),
        (&[-1.0, 0.0, 2.0], &[1.0, 3.0, 2.5]),
        (&[-1.0, -2.0, -3.0, -4.0], &[4.0, 3.0, 2.0, 1.0]),
    ];
    for (lo, hi) in boxes {
        let p = Polytope::from_box(lo, hi);
        assert_eq!(p.dim(), lo.len());
        assert_eq!(p.len(), 2 * lo.len());
        for d in sign_dirs(lo.len()) {
            let want = box_support(lo, hi, &d);
            assert_close(
                p.support(&d),
                want,
                &format!("box {lo:?}..{hi:?}, d = {d:?}"),
            );
            // the maximizer is the corner picked by the signs
            let x = p.support_point(&d).expect("optimal");
            for k in 0..d.len() {
                let corner = if d[k] > 0.0 { hi[k] } else { lo[k] };
                assert!((x[k] - corner).abs() < 1e-6, "corner {x:?} for d = {d:?}");
            }
        }
        // not a tautology: a wrong box gives a different answer
        let d = vec![1.0; lo.len()];
        let wrong: Vec<f64> = hi.iter().map(|v| v + 0.5).collect();
        assert!(!close(p.support(&d), box_support(lo, &wrong, &d), TOL));
    }
}

#[test]
fn box_bounding_box_and_vertices() {
    let (lo, hi) = ([-1.0, 0.5, -2.0], [3.0, 1.5, -1.0]);
    let p = Polytope::from_box(&lo, &hi);
    let (blo, bhi) = p.bounding_box();
    for k in 0..3 {
        assert_close(blo[k], lo[k], "bounding box lo");
        assert_close(bhi[k], hi[k], "bounding box hi");
    }
    let corners: Vec<Vec<f64>> = sign_dirs(3)
        .iter()
        .map(|s| {
            (0..3)
                .map(|k| if s[k] > 0.0 { hi[k] } else { lo[k] })
                .collect()
        })
        .collect();
    assert!(
        same_points(&p.vertices(), &corners, 1e-9),
        "{:?}",
        p.vertices()
    );
    assert!(same_points(&vertices_of(&p), &corners, 1e-9));
}

#[test]
fn box_minkowski_2d_fast_path() {
    let (la, ha) = ([-1.0, -2.0], [1.0, 2.0]);
    let (lb, hb) = ([0.25, -0.5], [2.0, 0.5]);
    let s = Polytope::from_box(&la, &ha).minkowski(&Polytope::from_box(&lb, &hb));
    let lo = [-0.75, -2.5];
    let hi = [3.0, 2.5];
    assert_eq!(s.len(), 4, "a box sum has 4 facets: {s:?}");
    for d in test_dirs(2) {
        assert_close(
            s.support(&d),
            box_support(&lo, &hi, &d),
            &format!("d = {d:?}"),
        );
    }
    let corners = vec![
        vec![-0.75, -2.5],
        vec![3.0, -2.5],
        vec![3.0, 2.5],
        vec![-0.75, 2.5],
    ];
    assert!(
        same_points(&s.vertices(), &corners, 1e-7),
        "{:?}",
        s.vertices()
    );
}

/// (lo_a, hi_a, lo_b, hi_b).
type BoxPair<'a> = (&'a [f64], &'a [f64], &'a [f64], &'a [f64]);

#[test]
fn box_minkowski_lift_path() {
    // 1-D, 3-D and 4-D go through the lift + Fourier-Motzkin
    let cases: [BoxPair; 3] = [
        (&[-1.0], &[2.0], &[0.5], &[0.75]),
        (
            &[-1.0, -1.0, -1.0],
            &[1.0, 1.0, 1.0],
            &[0.0, -0.5, 1.0],
            &[1.0, 2.0, 3.0],
        ),
        (
            &[-1.0, 0.0, -2.0, 1.0],
            &[0.0, 1.0, 2.0, 1.5],
            &[0.0, 0.0, -1.0, -1.0],
            &[0.5, 1.0, 1.0, 0.0],
        ),
    ];
    for (la, ha, lb, hb) in cases {
        let n = la.len();
        let s = Polytope::from_box(la, ha).minkowski(&Polytope::from_box(lb, hb));
        assert_eq!(s.dim(), n);
        assert_eq!(s.len(), 2 * n, "a box sum has 2n facets: {s:?}");
        let lo: Vec<f64> = (0..n).map(|k| la[k] + lb[k]).collect();
        let hi: Vec<f64> = (0..n).map(|k| ha[k] + hb[k]).collect();
        for d in test_dirs(n) {
            assert_close(
                s.support(&d),
                box_support(&lo, &hi, &d),
                &format!("n = {n}, d = {d:?}"),
            );
        }
    }
}

#[test]
fn box_pontryagin_and_empty_difference() {
    let a = Polytope::from_box(&[-2.0, -1.0, 0.0], &[2.0, 3.0, 1.0]);
    let b = Polytope::from_box(&[-0.5, 0.0, -0.25], &[1.0, 0.5, 0.25]);
    let d = a.pontryagin(&b);
    let (lo, hi) = ([-1.5, -1.0, 0.25], [1.0, 2.5, 0.75]);
    for dir in test_dirs(3) {
        assert_close(
            d.support(&dir),
            box_support(&lo, &hi, &dir),
            &format!("d = {dir:?}"),
        );
    }
    // (A - B) + B = A for boxes
    let back = d.minkowski(&b);
    assert!(a.contains(&back) && back.contains(&a));
    // B wider than A in x: the difference is empty, Chebyshev radius is -(excess)/2
    let wide = Polytope::from_box(&[-3.0, 0.0, 0.0], &[2.0, 0.5, 0.5]);
    let e = a.pontryagin(&wide);
    assert!(e.is_empty());
    let (_, r) = e.chebyshev().expect("chebyshev of an empty box difference");
    assert_close(r, -0.5, "radius of the empty difference");
    assert_eq!(e.support(&[1.0, 0.0, 0.0]), f64::NEG_INFINITY);
    assert!(e.vertices().is_empty());
}

#[test]
fn box_intersection() {
    let a = Polytope::from_box(&[-1.0, -1.0], &[2.0, 1.0]);
    let b = Polytope::from_box(&[0.0, -3.0], &[4.0, 0.5]);
    let i = a.intersect(&b);
    assert_eq!(i.len(), 8);
    let (lo, hi) = ([0.0, -1.0], [2.0, 0.5]);
    for d in test_dirs(2) {
        assert_close(
            i.support(&d),
            box_support(&lo, &hi, &d),
            &format!("d = {d:?}"),
        );
    }
    assert_eq!(i.minimal().len(), 4);
    // disjoint boxes
    let c = Polytope::from_box(&[3.0, -1.0], &[4.0, 1.0]);
    let e = a.intersect(&c);
    assert!(e.is_empty());
    assert_eq!(e.support(&[1.0, 1.0]), f64::NEG_INFINITY);
    let (_, r) = e.chebyshev().unwrap();
    assert_close(r, -0.5, "radius of a gap of 1");
    // touching boxes: a segment, not empty
    let t = Polytope::from_box(&[2.0, -5.0], &[3.0, 5.0]);
    let seg = a.intersect(&t);
    assert!(!seg.is_empty());
    assert_close(seg.support(&[1.0, 0.0]), 2.0, "touching x max");
    assert_close(seg.support(&[-1.0, 0.0]), -2.0, "touching x min");
    assert_close(seg.support(&[0.0, 1.0]), 1.0, "touching y max");
}

#[test]
fn box_chebyshev() {
    let cases: [(&[f64], &[f64]); 3] = [
        (&[-1.0, -2.0], &[1.0, 2.0]),
        (&[0.0, 5.0, -1.0], &[10.0, 5.5, 3.0]),
        (&[-3.0], &[-2.0]),
    ];
    for (lo, hi) in cases {
        let p = Polytope::from_box(lo, hi);
        let (c, r) = p.chebyshev().expect("bounded box");
        let want = (0..lo.len())
            .map(|k| (hi[k] - lo[k]) / 2.0)
            .fold(f64::INFINITY, f64::min);
        assert_close(r, want, &format!("radius of {lo:?}..{hi:?}"));
        for k in 0..lo.len() {
            assert!(
                c[k] >= lo[k] + r - 1e-6 && c[k] <= hi[k] - r + 1e-6,
                "center {c:?}"
            );
        }
        assert!(!p.is_empty());
        // row scaling must not change the ball (rows are normalized inside)
        let s = Polytope::new(&p.hm * 7.0, &p.h * 7.0);
        assert_close(s.chebyshev().unwrap().1, want, "scaled rows");
    }
    // a contradictory pair x <= -1, x >= 1: radius -1, empty
    let p = Polytope::new(mat(2, 1, &[1.0, -1.0]), DVector::from_vec(vec![-1.0, -1.0]));
    let (_, r) = p.chebyshev().expect("the ball LP is feasible");
    assert_close(r, -1.0, "contradictory pair");
    assert!(p.is_empty());
    assert_eq!(p.support(&[1.0]), f64::NEG_INFINITY);
    // the same in 2-D with a free second coordinate
    let q = Polytope::new(
        mat(2, 2, &[1.0, 0.0, -1.0, 0.0]),
        DVector::from_vec(vec![-1.0, -1.0]),
    );
    assert!(q.is_empty());
}

#[test]
fn boundedness() {
    let half = half_space(&[1.0, 0.0], 1.0);
    assert!(!half.is_bounded());
    assert_close(half.support(&[1.0, 0.0]), 1.0, "half-plane in its normal");
    assert_eq!(half.support(&[-1.0, 0.0]), f64::INFINITY);
    assert_eq!(half.support(&[0.0, 1.0]), f64::INFINITY);
    assert!(!half.is_empty(), "a half-plane is not empty");
    // a quadrant (has a vertex but is unbounded) and a strip
    let quad = Polytope::new(
        mat(2, 2, &[1.0, 0.0, 0.0, 1.0]),
        DVector::from_vec(vec![0.0, 0.0]),
    );
    assert!(!quad.is_bounded());
    assert!(!quad.is_empty(), "a quadrant is not empty");
    let strip = Polytope::new(
        mat(2, 2, &[1.0, 1.0, -1.0, -1.0]),
        DVector::from_vec(vec![1.0, 1.0]),
    );
    assert!(!strip.is_bounded());
    let (_, r) = strip.chebyshev().expect("a strip has a finite inradius");
    assert_close(r, 1.0 / 2f64.sqrt(), "strip inradius");
    // a diagonal strip closed by one more row is still unbounded
    let wedge = strip.intersect(&half_space(&[1.0, 0.0], 3.0));
    assert!(!wedge.is_bounded());
    let closed = wedge.intersect(&half_space(&[-1.0, 0.0], 3.0));
    assert!(closed.is_bounded());
    assert!(Polytope::from_box(&[-1.0; 3], &[1.0; 3]).is_bounded());
}

#[test]
fn containment_margins() {
    let a = Polytope::from_box(&[-2.0, -1.0], &[2.0, 1.0]);
    let b = Polytope::from_box(&[-0.5, -0.5], &[1.0, 0.25]);
    // margins of a's facets: x: 2-1, 2-0.5; y: 1-0.25, 1-0.5
    assert_close(a.containment_margin(&b), 0.5, "a around b");
    assert!(a.contains(&b));
    // the other way round: b's facets minus a's support: 1-2, 0.5-2, 0.25-1, 0.5-1
    assert_close(b.containment_margin(&a), -1.5, "b around a");
    assert!(!b.contains(&a));
    // the margin is measured in normalized rows: scaling a's rows changes nothing
    let a3 = Polytope::new(&a.hm * 3.0, &a.h * 3.0);
    assert_close(a3.containment_margin(&b), 0.5, "scaled rows");
    // a diamond |x| + |y| <= 1 and a square touching it: margin 0, contained
    let diamond = Polytope::new(
        mat(4, 2, &[1.0, 1.0, 1.0, -1.0, -1.0, 1.0, -1.0, -1.0]),
        DVector::from_vec(vec![1.0; 4]),
    );
    let sq = Polytope::from_box(&[-0.5, -0.5], &[0.5, 0.5]);
    assert!(diamond.containment_margin(&sq).abs() < 1e-7);
    assert!(diamond.contains(&sq));
    let small = Polytope::from_box(&[-0.4, -0.4], &[0.4, 0.4]);
    assert_close(
        diamond.containment_margin(&small),
        0.2 / 2f64.sqrt(),
        "diamond around small square",
    );
    let big = Polytope::from_box(&[-0.6, -0.6], &[0.6, 0.6]);
    assert_close(
        diamond.containment_margin(&big),
        -0.2 / 2f64.sqrt(),
        "diamond around big square",
    );
    assert!(!diamond.contains(&big));
    // partial overlap
    let shifted = sq.translate(&[1.8, 0.0]);
    assert!(!a.contains(&shifted));
    assert_close(a.containment_margin(&shifted), -0.3, "shifted square");
    // an unbounded set is in no box; an empty set is in every box
    assert!(!a.contains(&half_space(&[1.0, 0.0], 0.0)));
    let empty = Polytope::from_box(&[1.0, 1.0], &[0.0, 0.0]);
    assert!(a.contains(&empty));
    // points
    assert!(a.contains_point(&[2.0, 1.0], 1e-12));
    assert!(a.contains_point(&[-1.0, 0.5], 0.0));
    assert!(!a.contains_point(&[2.01, 0.0], 1e-9));
    assert!(!a.contains_point(&[0.0, -1.1], 1e-9));
}

// ---------------------------------------------------------------------------
// 2. random polytopes
// ---------------------------------------------------------------------------

proptest! {
    #![proptest_config(cfg(48))]

    #[test]
    fn random_box_support((lo, hi) in rand_box(3), dirs in dirs3()) {
        let p = Polytope::from_box(&lo, &hi);
        for d in &dirs {
            assert_close(p.support(d), box_support(&lo, &hi, d), &format!("d = {d:?}"));
        }
    }

    #[test]
    fn random_box_algebra(n in 2usize..4, seed in prop::collection::vec((-3.0f64..3.0, 0.0f64..3.0, -1.0f64..1.0, 0.0f64..2.0), 3)) {
        // B (widths may be 0: flat), D, A = D + B: check A + B, A - B = D, A cap B
        let lb: Vec<f64> = seed[..n].iter().map(|s| s.2).collect();
        let hb: Vec<f64> = seed[..n].iter().map(|s| s.2 + s.3).collect();
        let ld: Vec<f64> = seed[..n].iter().map(|s| s.0).collect();
        let hd: Vec<f64> = seed[..n].iter().map(|s| s.0 + s.1 + 0.1).collect();
        let la: Vec<f64> = (0..n).map(|k| ld[k] + lb[k]).collect();
        let ha: Vec<f64> = (0..n).map(|k| hd[k] + hb[k]).collect();
        let (a, b) = (Polytope::from_box(&la, &ha), Polytope::from_box(&lb, &hb));
        let diff = a.pontryagin(&b);
        let sum = a.minkowski(&b);
        let cap = a.intersect(&b);
        let ls: Vec<f64> = (0..n).map(|k| la[k] + lb[k]).collect();
        let hs: Vec<f64> = (0..n).map(|k| ha[k] + hb[k]).collect();
        let li: Vec<f64> = (0..n).map(|k| la[k].max(lb[k])).collect();
        let hi: Vec<f64> = (0..n).map(|k| ha[k].min(hb[k])).collect();
        for d in test_dirs(n) {
            assert_close(diff.support(&d), box_support(&ld, &hd, &d), &format!("A - B, d = {d:?}"));
            assert_close(sum.support(&d), box_support(&ls, &hs, &d), &format!("A + B, d = {d:?}"));
            if (0..n).all(|k| li[k] <= hi[k] - 1e-6) {
                assert_close(cap.support(&d), box_support(&li, &hi, &d), &format!("A cap B, d = {d:?}"));
            }
        }
        let (_, r) = diff.chebyshev().unwrap();
        let want = (0..n).map(|k| (hd[k] - ld[k]) / 2.0).fold(f64::INFINITY, f64::min);
        assert_close(r, want, "chebyshev radius of A - B");
        let gap = (0..n).map(|k| (hi[k] - li[k]) / 2.0).fold(f64::INFINITY, f64::min);
        if gap < -1e-6 {
            prop_assert!(cap.is_empty());
            assert_close(cap.chebyshev().unwrap().1, gap, "radius of a disjoint pair");
        } else if gap > 1e-6 {
            prop_assert!(!cap.is_empty());
        }
    }

    #[test]
    fn hull_polygon_vertices_and_support((p, hull) in hull_polygon(), dirs in dirs2()) {
        let v = p.vertices();
        prop_assert!(same_points(&v, &hull, 1e-9), "vertices {:?} != hull {:?}", v, hull);
        for d in &dirs {
            let s = p.support(d);
            assert_close(s, vsup(&hull, d), &format!("LP vs hull, d = {d:?}"));
            let x = p.support_point(d).expect("optimal");
            prop_assert!(p.contains_point(&x, 1e-6), "support point {:?} outside", x);
            assert_close(dot(&x, d), s, "value at the support point");
        }
    }

    #[test]
    fn polygon_support_matches_vertices(p in any_polygon(), dirs in dirs2()) {
        let v = p.vertices();
        prop_assert!(v.len() >= 3, "a full-dimensional polygon has >= 3 vertices: {:?}", v);
        for d in &dirs {
            assert_close(p.support(d), vsup(&v, d), &format!("LP vs vertices, d = {d:?}"));
        }
    }

    #[test]
    fn polygon_vertices_counter_clockwise(p in any_polygon()) {
        let v = p.vertices();
        prop_assert!(signed_area(&v) > 0.0, "clockwise: {:?}", v);
        // strictly convex position, every turn to the left
        let n = v.len();
        for i in 0..n {
            let c = cross(&v[i], &v[(i + 1) % n], &v[(i + 2) % n]);
            prop_assert!(c > 0.0, "turn {} not left ({}): {:?}", i, c, v);
        }
        // order_2d of a reversed copy gives the same cyclic order
        let mut rev = v.clone();
        rev.reverse();
        let again = order_2d(rev);
        prop_assert!(signed_area(&again) > 0.0);
        assert_close(signed_area(&again), signed_area(&v), "area after re-ordering");
    }

    #[test]
    fn hull_polygon_area((p, hull) in hull_polygon()) {
        assert_close(signed_area(&p.vertices()), signed_area(&hull), "area");
    }

    #[test]
    fn poly3_support_matches_vertices(p in poly3(), dirs in dirs3()) {
        let v = p.vertices();
        prop_assert!(v.len() >= 4, "a full-dimensional 3-D polytope has >= 4 vertices");
        for d in &dirs {
            assert_close(p.support(d), vsup(&v, d), &format!("LP vs vertices, d = {d:?}"));
        }
        // the bounding box agrees with the vertices
        let (lo, hi) = p.bounding_box();
        for k in 0..3 {
            let mut e = vec![0.0; 3];
            e[k] = 1.0;
            assert_close(hi[k], vsup(&v, &e), "bounding box hi");
            e[k] = -1.0;
            assert_close(-lo[k], vsup(&v, &e), "bounding box lo");
        }
    }
}

proptest! {
    #![proptest_config(cfg(24))]

    #[test]
    fn minkowski_2d_support_is_additive(p in any_polygon(), q in any_polygon(), dirs in dirs2()) {
        let s = p.minkowski(&q);
        for d in &dirs {
            assert_close(s.support(d), p.support(d) + q.support(d), &format!("d = {d:?}"));
        }
        // also along every normal of the result
        for i in 0..s.len() {
            let a = s.row(i);
            assert_close(s.support(&a), p.support(&a) + q.support(&a), "along a facet normal");
        }
        // at most as many facets as the two summands together
        prop_assert!(s.len() <= p.minimal().len() + q.minimal().len());
    }

    #[test]
    fn minkowski_2d_vertices_are_hull_of_sums((p, vp) in hull_polygon(), (q, vq) in hull_polygon()) {
        let sums: Vec<Vec<f64>> = vp.iter().flat_map(|a| vq.iter().map(move |b| vec![a[0] + b[0], a[1] + b[1]])).collect();
        let hull = convex_hull(&sums);
        let v = p.minkowski(&q).vertices();
        prop_assert!(same_points(&v, &hull, 1e-7), "{:?} != {:?}", v, hull);
    }

    #[test]
    fn pontryagin_then_minkowski(p in any_polygon(), (lo, hi) in rand_box(2)) {
        // (P - B) + B is inside P; P - B is the largest set with that property along
        // P's rows: support of (P - B) + B in each facet normal equals P's
        let b = Polytope::from_box(&lo, &hi).translate(&[-(lo[0] + hi[0]) / 2.0, -(lo[1] + hi[1]) / 2.0]).scale(0.2);
        let d = p.pontryagin(&b);
        prop_assume!(!d.is_empty());
        let back = d.minkowski(&b);
        prop_assert!(p.contains(&back), "margin {}", p.containment_margin(&back));
        for x in d.vertices() {
            for y in b.vertices() {
                prop_assert!(p.contains_point(&[x[0] + y[0], x[1] + y[1]], 1e-7));
            }
        }
    }

    #[test]
    fn scale_and_translate(p in any_polygon(), theta in 0.1f64..3.0, c in prop::collection::vec(-3.0f64..3.0, 2), dirs in dirs2()) {
        let s = p.scale(theta);
        let t = p.translate(&c);
        let n = p.scale(-theta);
        for d in &dirs {
            let h = p.support(d);
            assert_close(s.support(d), theta * h, &format!("scale, d = {d:?}"));
            assert_close(t.support(d), h + dot(d, &c), &format!("translate, d = {d:?}"));
            let minus: Vec<f64> = d.iter().map(|v| -v).collect();
            assert_close(n.support(d), theta * p.support(&minus), &format!("negative scale, d = {d:?}"));
        }
        let v = p.vertices();
        let vt: Vec<Vec<f64>> = v.iter().map(|x| vec![x[0] + c[0], x[1] + c[1]]).collect();
        prop_assert!(same_points(&t.vertices(), &vt, 1e-7));
        let vs: Vec<Vec<f64>> = v.iter().map(|x| vec![theta * x[0], theta * x[1]]).collect();
        prop_assert!(same_points(&s.vertices(), &vs, 1e-7));
    }

    #[test]
    fn scaled_copy_containment_margin((p, hull) in hull_polygon(), theta in 0.1f64..0.9) {
        // centre the polygon on its vertex mean so that it contains the origin
        let m = [
            hull.iter().map(|v| v[0]).sum::<f64>() / hull.len() as f64,
            hull.iter().map(|v| v[1]).sum::<f64>() / hull.len() as f64,
        ];
        let p = p.translate(&[-m[0], -m[1]]);
        let hull: Vec<Vec<f64>> = hull.iter().map(|v| vec![v[0] - m[0], v[1] - m[1]]).collect();
        let q = p.scale(theta);
        // expected margin from the true vertices: min over normalized rows of
        // h_i - theta * max_v a_i'v
        let pn = p.normalized();
        let want = (0..pn.len())
            .map(|i| pn.h[i] - theta * vsup(&hull, &pn.row(i)))
            .fold(f64::INFINITY, f64::min);
        prop_assert!(want > 0.0);
        assert_close(p.containment_margin(&q), want, "margin of theta P in P");
        prop_assert!(p.contains(&q));
        prop_assert!(!q.contains(&p));
    }

    #[test]
    fn image_2x2(p in any_polygon(), m in invertible(2), u in dir2(), w in dir2(), dirs in dirs2()) {
        let im = p.image(&m);
        for d in &dirs {
            let mtd: Vec<f64> = (m.transpose() * DVector::from_column_slice(d)).iter().copied().collect();
            assert_close(im.support(d), p.support(&mtd), &format!("invertible image, d = {d:?}"));
        }
        // rank one: M = u w'; the image is the segment {t u}
        let s = mat(2, 1, &u) * mat(1, 2, &w);
        let seg = p.image(&s);
        let mut all = dirs.clone();
        all.push(vec![-u[1], u[0]]);
        all.push(vec![u[1], -u[0]]);
        for d in &all {
            let mtd: Vec<f64> = (s.transpose() * DVector::from_column_slice(d)).iter().copied().collect();
            assert_close(seg.support(d), p.support(&mtd), &format!("rank-1 image, d = {d:?}"));
        }
        // the zero map: the origin
        let z = p.image(&DMatrix::zeros(2, 2));
        for d in &dirs {
            prop_assert!(z.support(d).abs() < 1e-7);
        }
    }

    #[test]
    fn image_3x2_and_2x3(p in any_polygon(), p3 in poly3(), m32 in mat_strategy(3, 2), u in dir3(), w in dir2(), m23 in mat_strategy(2, 3), dirs2 in dirs2(), dirs3 in dirs3()) {
        // 2-D polygon into 3-D: a flat polygon (rank 2) or a segment (rank 1)
        let r1 = mat(3, 1, &u) * mat(1, 2, &w);
        for m in [&m32, &r1] {
            let im = p.image(m);
            prop_assert_eq!(im.dim(), 3);
            let mut all = dirs3.clone();
            // the normal of the plane spanned by the columns (if any)
            let nrm = m.column(0).cross(&m.column(1));
            if nrm.norm() > 1e-3 {
                all.push(nrm.iter().copied().collect());
                all.push(nrm.iter().map(|v| -v).collect());
            }
            for d in &all {
                let mtd: Vec<f64> = (m.transpose() * DVector::from_column_slice(d)).iter().copied().collect();
                assert_close(im.support(d), p.support(&mtd), &format!("3x2 image, d = {d:?}"));
            }
        }
        // 3-D polytope onto the plane
        let im = p3.image(&m23);
        prop_assert_eq!(im.dim(), 2);
        for d in &dirs2 {
            let mtd: Vec<f64> = (m23.transpose() * DVector::from_column_slice(d)).iter().copied().collect();
            assert_close(im.support(d), p3.support(&mtd), &format!("2x3 image, d = {d:?}"));
        }
    }
}

proptest! {
    #![proptest_config(cfg(12))]

    #[test]
    fn image_3x3(p in poly3(), m in invertible(3), s in low_rank(3, 3, 2), r in low_rank(3, 3, 1), dirs in dirs3()) {
        for (what, m) in [("invertible", &m), ("rank 2", &s), ("rank 1", &r)] {
            let im = p.image(m);
            prop_assert_eq!(im.dim(), 3);
            for d in &dirs {
                let mtd: Vec<f64> = (m.transpose() * DVector::from_column_slice(d)).iter().copied().collect();
                assert_close(im.support(d), p.support(&mtd), &format!("{what} image, d = {d:?}"));
            }
        }
    }

    #[test]
    fn minkowski_3d_support_is_additive(p in poly3(), q in poly3(), dirs in dirs3()) {
        let s = p.minkowski(&q);
        prop_assert_eq!(s.dim(), 3);
        for d in &dirs {
            assert_close(s.support(d), p.support(d) + q.support(d), &format!("d = {d:?}"));
        }
        // cross-check against the vertices: the vertices of the sum are sums of vertices
        let sums: Vec<Vec<f64>> = p.vertices().iter().flat_map(|a| {
            q.vertices().into_iter().map(move |b| vec![a[0] + b[0], a[1] + b[1], a[2] + b[2]])
        }).collect();
        for d in &dirs {
            assert_close(s.support(d), vsup(&sums, d), &format!("vs vertex sums, d = {d:?}"));
        }
    }

    #[test]
    fn fourier_motzkin_projects(p in poly3(), dirs in dirs2()) {
        let proj = fourier_motzkin(&p, 2);
        prop_assert_eq!(proj.dim(), 2);
        for d in &dirs {
            assert_close(proj.support(d), p.support(&[d[0], d[1], 0.0]), &format!("d = {d:?}"));
        }
        // the projected vertices are projections of the 3-D vertices
        let v3: Vec<Vec<f64>> = p.vertices().iter().map(|v| vec![v[0], v[1]]).collect();
        for v in proj.vertices() {
            prop_assert!(v3.iter().any(|w| (w[0] - v[0]).abs() < 1e-6 && (w[1] - v[1]).abs() < 1e-6), "{:?} is no projected vertex", v);
        }
        // onto one coordinate: an interval
        let line = fourier_motzkin(&p, 1);
        assert_close(line.support(&[1.0]), p.support(&[1.0, 0.0, 0.0]), "1-D max");
        assert_close(line.support(&[-1.0]), p.support(&[-1.0, 0.0, 0.0]), "1-D min");
        prop_assert!(line.len() <= 2);
    }

    #[test]
    fn fourier_motzkin_4d(lift in prop::collection::vec(-1.0f64..1.0, 4), p in poly3(), dirs in dirs2()) {
        // a 4-D polytope: P x [-1, 1] sheared by x4 = l'x + t; projecting on the first
        // two coordinates gives the projection of P
        let mut hm = DMatrix::zeros(p.len() + 2, 4);
        hm.view_mut((0, 0), (p.len(), 3)).copy_from(&p.hm);
        let mut h = DVector::zeros(p.len() + 2);
        h.rows_mut(0, p.len()).copy_from(&p.h);
        for (k, s) in [1.0, -1.0].into_iter().enumerate() {
            for j in 0..3 {
                hm[(p.len() + k, j)] = -s * lift[j];
            }
            hm[(p.len() + k, 3)] = s;
            h[p.len() + k] = 1.0 + lift[3].abs();
        }
        let p4 = Polytope::new(hm, h);
        let proj = fourier_motzkin(&p4, 2);
        for d in &dirs {
            assert_close(proj.support(d), p.support(&[d[0], d[1], 0.0]), &format!("d = {d:?}"));
        }
    }

    #[test]
    fn minimal_3d(p in poly3(), extra in prop::collection::vec((dir3(), 0.05f64..2.0), 1..4), dirs in dirs3()) {
        // add strictly redundant rows (offset above the support) and a duplicate
        let mut q = p.clone();
        for (a, slack) in &extra {
            q = q.intersect(&half_space(a, p.support(a) + slack));
        }
        let r0 = p.row(0);
        q = q.intersect(&half_space(&r0.iter().map(|v| 2.5 * v).collect::<Vec<_>>(), 2.5 * p.h[0]));
        let m = q.minimal();
        prop_assert!(m.len() <= p.len(), "{} rows kept of {}", m.len(), q.len());
        assert_same_support(&m, &p, &dirs, "minimal keeps the set");
        // each kept row is a facet: tight, and dropping it enlarges the set
        for i in 0..m.len() {
            let a = m.row(i);
            assert_close(m.support(&a), m.h[i], "kept row is tight");
            let keep: Vec<usize> = (0..m.len()).filter(|&j| j != i).collect();
            let without = Polytope::new(m.hm.select_rows(&keep), m.h.select_rows(&keep));
            prop_assert!(without.support(&a) > m.h[i] + 1e-6, "row {} is redundant", i);
        }
        prop_assert_eq!(m.minimal().len(), m.len());
    }
}

proptest! {
    #![proptest_config(cfg(32))]

    #[test]
    fn minimal_2d(p in any_polygon(), extra in prop::collection::vec((dir2(), 0.05f64..2.0), 0..4), dirs in dirs2()) {
        let mut q = p.clone();
        for (a, slack) in &extra {
            q = q.intersect(&half_space(a, p.support(a) + slack));
        }
        // a duplicate of row 0 written with another scale
        let r0 = p.row(0);
        q = q.intersect(&half_space(&[0.3 * r0[0], 0.3 * r0[1]], 0.3 * p.h[0]));
        let m = q.minimal();
        prop_assert!(m.len() <= q.len());
        prop_assert!(m.len() <= p.len());
        assert_same_support(&m, &q, &dirs, "minimal keeps the set");
        // a polygon has as many facets as vertices
        prop_assert_eq!(m.len(), p.vertices().len());
        // rows come out normalized
        for i in 0..m.len() {
            prop_assert!((norm(&m.row(i)) - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn preimage_invertible(p in any_polygon(), m in invertible(2), dirs in dirs2()) {
        // M^-1 P: support h(d) = h_P(M^-T d), and the same set as image(M^-1)
        let pre = p.preimage(&m);
        let inv = m.clone().try_inverse().unwrap();
        for d in &dirs {
            let mitd: Vec<f64> = (inv.transpose() * DVector::from_column_slice(d)).iter().copied().collect();
            assert_close(pre.support(d), p.support(&mitd), &format!("d = {d:?}"));
        }
        let im = p.image(&inv);
        prop_assert!(pre.containment_margin(&im) > -1e-6 && im.containment_margin(&pre) > -1e-6);
        // M (M^-1 P) = P
        let back = pre.image(&m);
        assert_same_support(&back, &p, &dirs, "image of the preimage");
    }

    #[test]
    fn preimage_singular(p in any_polygon(), u in dir2(), w in dir2(), m23 in mat_strategy(2, 3), dirs in dirs2()) {
        // M = u w': {x : (w'x) u in P} = {x : w'x in [smin, smax]} with s u in P
        let (mut smin, mut smax) = (f64::NEG_INFINITY, f64::INFINITY);
        for i in 0..p.len() {
            let au = dot(&p.row(i), &u);
            if au > 1e-12 {
                smax = smax.min(p.h[i] / au);
            } else if au < -1e-12 {
                smin = smin.max(p.h[i] / au);
            } else {
                prop_assume!(p.h[i] >= 0.0);
            }
        }
        prop_assume!(smin < smax - 1e-3);
        let pre = p.preimage(&(mat(2, 1, &u) * mat(1, 2, &w)));
        assert_close(pre.support(&w), smax, "along w");
        assert_close(pre.support(&[-w[0], -w[1]]), -smin, "against w");
        prop_assert_eq!(pre.support(&[-w[1], w[0]]), f64::INFINITY);
        prop_assert!(!pre.is_bounded());
        // onto map R^3 -> R^2: a prism; support in M'a is h_P(a), unbounded along the kernel
        prop_assume!((&m23 * m23.transpose()).determinant().abs() > 0.1);
        let pre3 = p.preimage(&m23);
        prop_assert_eq!(pre3.dim(), 3);
        for a in &dirs {
            let mta: Vec<f64> = (m23.transpose() * DVector::from_column_slice(a)).iter().copied().collect();
            assert_close(pre3.support(&mta), p.support(a), &format!("a = {a:?}"));
        }
        let k = m23.row(0).transpose().cross(&m23.row(1).transpose());
        prop_assert_eq!(pre3.support(k.as_slice()), f64::INFINITY);
        prop_assert!(!pre3.is_bounded());
    }
}

// ---------------------------------------------------------------------------
// explicit redundancy and degenerate cases
// ---------------------------------------------------------------------------

#[test]
fn minimal_removes_redundant_and_duplicate_rows() {
    let b = Polytope::from_box(&[-1.0, -1.0], &[1.0, 1.0]);
    // strictly redundant, weakly redundant (touches a corner), duplicate (scaled),
    // and a looser parallel copy
    let extra = Polytope::new(
        mat(4, 2, &[1.0, 1.0, 1.0, 1.0, 2.0, 0.0, 0.0, -1.0]),
        DVector::from_vec(vec![10.0, 2.0, 2.0, 1.5]),
    );
    let q = b.intersect(&extra);
    assert_eq!(q.len(), 8);
    let m = q.minimal();
    assert_eq!(m.len(), 4, "{m:?}");
    assert_same_support(&m, &b, &test_dirs(2), "minimal");
    // a duplicate tighter than the original wins
    let t = b.intersect(&half_space(&[3.0, 0.0], 1.5));
    let mt = t.minimal();
    assert_eq!(mt.len(), 4);
    assert_close(mt.support(&[1.0, 0.0]), 0.5, "tighter duplicate");
    // a row that cuts is kept
    let cut = b.intersect(&half_space(&[1.0, 1.0], 1.0));
    assert_eq!(cut.minimal().len(), 5);
    // an empty set comes back unchanged (and still empty)
    let e = b.intersect(&half_space(&[1.0, 0.0], -2.0));
    assert!(e.minimal().is_empty());
}

#[test]
fn segment_as_minkowski_summand() {
    let p = Polytope::from_box(&[-1.0, -1.0], &[1.0, 1.0]).intersect(&half_space(&[1.0, 1.0], 1.5));
    // an axis-aligned segment and a diagonal one (the image of a box by a rank-1 map)
    let sx = Polytope::from_box(&[-0.5, 0.0], &[0.5, 0.0]);
    let sd =
        Polytope::from_box(&[-1.0, -1.0], &[1.0, 1.0]).image(&mat(2, 2, &[0.5, 0.0, 0.5, 0.0]));
    assert_close(sd.support(&[1.0, 1.0]), 1.0, "diagonal segment end");
    assert_close(sd.support(&[1.0, -1.0]), 0.0, "diagonal segment is flat");
    let dirs: Vec<Vec<f64>> = (0..16)
        .map(|k| {
            let t = k as f64 * std::f64::consts::TAU / 16.0 + 0.1;
            vec![t.cos(), t.sin()]
        })
        .chain(test_dirs(2))
        .collect();
    for s in [&sx, &sd] {
        let sum = p.minkowski(s);
        let rev = s.minkowski(&p);
        for d in &dirs {
            assert_close(
                sum.support(d),
                p.support(d) + s.support(d),
                &format!("P + seg, d = {d:?}"),
            );
            assert_close(
                rev.support(d),
                p.support(d) + s.support(d),
                &format!("seg + P, d = {d:?}"),
            );
        }
    }
    // segment + segment: a parallelogram with corners +-(0.5, 0) +-(0.5, 0.5)
    let para = sx.minkowski(&sd);
    let want = vec![
        vec![-1.0, -0.5],
        vec![0.0, -0.5],
        vec![1.0, 0.5],
        vec![0.0, 0.5],
    ];
    assert!(
        same_points(&para.vertices(), &want, 1e-6),
        "{:?}",
        para.vertices()
    );
    assert!(signed_area(&para.vertices()) > 0.0);
    assert_close(signed_area(&para.vertices()), 1.0, "parallelogram area");
    // 3-D (lift path): cube + segment along (1, 1, 1)
    let cube = Polytope::from_box(&[-1.0; 3], &[1.0; 3]);
    let s3 = Polytope::from_box(&[0.0; 3], &[1.0; 3]).image(&mat(
        3,
        3,
        &[1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0],
    ));
    let sum3 = cube.minkowski(&s3);
    for d in sign_dirs(3)
        .iter()
        .chain(&[vec![1.0, -2.0, 0.5], vec![0.3, 0.3, -1.0]])
    {
        assert_close(
            sum3.support(d),
            cube.support(d) + s3.support(d),
            &format!("cube + seg, d = {d:?}"),
        );
    }
    // a flat square + a perpendicular segment: a box
    let sq = Polytope::from_box(&[-1.0, -1.0, 0.0], &[1.0, 1.0, 0.0]);
    let up = Polytope::from_box(&[0.0, 0.0, -0.5], &[0.0, 0.0, 2.0]);
    let bx = sq.minkowski(&up);
    for d in test_dirs(3) {
        assert_close(
            bx.support(&d),
            box_support(&[-1.0, -1.0, -0.5], &[1.0, 1.0, 2.0], &d),
            &format!("d = {d:?}"),
        );
    }
}

#[test]
fn origin_set() {
    for n in 1..4 {
        let o = Polytope::origin(n);
        assert_eq!(o.dim(), n);
        for d in test_dirs(n) {
            assert!(o.support(&d).abs() < 1e-7);
        }
        assert!(!o.is_empty());
        assert!(o.is_bounded());
        let (c, r) = o.chebyshev().unwrap();
        assert!(r.abs() < 1e-7 && norm(&c) < 1e-6, "{c:?} {r}");
        let b = Polytope::from_box(&vec![-1.0; n], &vec![2.0; n]);
        assert!(b.contains(&o));
        assert!(!o.contains(&b));
        // P + {0} = P and P - {0} = P
        let s = b.minkowski(&o);
        let d = b.pontryagin(&o);
        assert_same_support(&s, &b, &test_dirs(n), "P + 0");
        assert_same_support(&d, &b, &test_dirs(n), "P - 0");
        // {0} + P = P
        assert_same_support(&o.minkowski(&b), &b, &test_dirs(n), "0 + P");
    }
    let o = Polytope::origin(2);
    let v = o.vertices();
    assert_eq!(v.len(), 1);
    assert!(norm(&v[0]) < 1e-12);
    // the origin is the image of anything by the zero map, and its image is itself
    let z = Polytope::from_box(&[-1.0, -1.0], &[1.0, 1.0]).image(&DMatrix::zeros(2, 2));
    assert!(z.contains(&o) && o.contains(&z));
    let m = mat(2, 2, &[2.0, 1.0, -1.0, 3.0]);
    assert!(o.image(&m).support(&[1.0, 1.0]).abs() < 1e-7);
}

#[test]
fn zero_rows() {
    let b = Polytope::from_box(&[-1.0, -2.0], &[1.0, 2.0]);
    // 0'x <= 1: always true
    let z = b.intersect(&Polytope::new(
        DMatrix::zeros(1, 2),
        DVector::from_vec(vec![1.0]),
    ));
    assert_eq!(z.len(), 5);
    assert_same_support(&z, &b, &test_dirs(2), "harmless zero row");
    assert_eq!(z.normalized().len(), 4);
    assert_eq!(z.minimal().len(), 4);
    assert!(same_points(&z.vertices(), &b.vertices(), 1e-12));
    assert_close(z.chebyshev().unwrap().1, 1.0, "radius with a zero row");
    assert!(!z.is_empty());
    assert!(b.contains(&z) && z.contains(&b));
    assert_same_support(
        &z.minkowski(&b),
        &b.scale(2.0),
        &test_dirs(2),
        "zero row in the 2-D sum",
    );
    let z3 = Polytope::from_box(&[-1.0; 3], &[1.0; 3]).intersect(&Polytope::new(
        DMatrix::zeros(1, 3),
        DVector::from_vec(vec![0.0]),
    ));
    assert_same_support(
        &z3.minkowski(&z3),
        &Polytope::from_box(&[-2.0; 3], &[2.0; 3]),
        &test_dirs(3),
        "zero row in the lift",
    );
    let proj = fourier_motzkin(&z3, 2);
    assert_same_support(
        &proj,
        &Polytope::from_box(&[-1.0; 2], &[1.0; 2]),
        &test_dirs(2),
        "zero row in FM",
    );
    // 0'x <= -1: never true
    let e = b.intersect(&Polytope::new(
        DMatrix::zeros(1, 2),
        DVector::from_vec(vec![-1.0]),
    ));
    assert!(e.is_empty());
    assert!(e.normalized().is_empty());
    assert!(e.minimal().is_empty());
    assert_eq!(e.support(&[1.0, 0.0]), f64::NEG_INFINITY);
    assert!(e.vertices().is_empty());
    assert!(b.contains(&e));
    assert!(!e.contains(&b));
    // only a zero row: the whole plane
    let all = Polytope::new(DMatrix::zeros(1, 2), DVector::from_vec(vec![1.0]));
    assert!(!all.is_empty(), "the whole plane is not empty");
    assert!(!all.is_bounded());
    assert_eq!(all.support(&[1.0, 0.0]), f64::INFINITY);
    assert!(all.contains(&b));
}

#[test]
fn minkowski_with_unbounded_summand() {
    // a box plus a quadrant {x <= 0, y <= 0}: {x <= 1, y <= 1}, unbounded below
    let b = Polytope::from_box(&[-1.0, -1.0], &[1.0, 1.0]);
    let quad = Polytope::new(
        mat(2, 2, &[1.0, 0.0, 0.0, 1.0]),
        DVector::from_vec(vec![0.0, 0.0]),
    );
    let s = b.minkowski(&quad);
    assert_close(s.support(&[1.0, 0.0]), 1.0, "x max");
    assert_close(s.support(&[0.0, 1.0]), 1.0, "y max");
    assert_close(s.support(&[1.0, 1.0]), 2.0, "diagonal");
    assert_eq!(
        s.support(&[-1.0, 0.0]),
        f64::INFINITY,
        "unbounded to the left: {s:?}"
    );
    assert!(!s.is_bounded());
    // and with a half-plane
    let h = b.minkowski(&half_space(&[0.0, 1.0], 0.0));
    assert_close(h.support(&[0.0, 1.0]), 1.0, "half-plane sum");
    assert_eq!(h.support(&[1.0, 0.0]), f64::INFINITY);
    // an empty summand gives an empty sum
    let e = Polytope::from_box(&[1.0, 1.0], &[0.0, 0.0]);
    assert!(b.minkowski(&e).is_empty());
    assert!(e.minkowski(&b).is_empty());
}

#[test]
fn no_rows_is_the_whole_space() {
    let all = Polytope::new(DMatrix::zeros(0, 2), DVector::zeros(0));
    assert_eq!(all.support(&[1.0, 0.0]), f64::INFINITY);
    assert_close(all.support(&[0.0, 0.0]), 0.0, "zero direction");
    assert!(!all.is_empty());
    assert!(!all.is_bounded());
    assert!(all.contains(&Polytope::from_box(&[-1.0, -1.0], &[1.0, 1.0])));
    // a projection that loses every row: a strip in x2 projected onto x1
    let strip = Polytope::from_box(&[0.0], &[1.0]);
    let strip = Polytope::new(strip.hm.clone().insert_column(0, 0.0), strip.h.clone());
    let line = fourier_motzkin(&strip, 1);
    assert_eq!(line.len(), 0);
    assert_eq!(line.support(&[-1.0]), f64::INFINITY);
}

#[test]
fn tighten_by_a_ball() {
    // eroding a box by a ball of radius 0.25 moves each facet in by 0.25
    let b = Polytope::from_box(&[-1.0, -2.0], &[1.0, 2.0]);
    let t = b.tighten(|a| 0.25 * norm(a));
    assert_close(t.chebyshev().unwrap().1, 0.75, "eroded radius");
    for d in test_dirs(2) {
        assert_close(
            t.support(&d),
            box_support(&[-0.75, -1.75], &[0.75, 1.75], &d),
            &format!("d = {d:?}"),
        );
    }
}

#[test]
fn image_near_singular_regression() {
    // a rank-1 matrix whose floating-point inverse "exists" with M inv == I exactly:
    // the image must still be the segment, not a line
    let p = Polytope::new(
        mat(3, 2, &[0.0, -0.9375, 0.75, 0.9375, -0.75, 0.0]),
        DVector::from_vec(vec![0.0, 1.40625, 0.0]),
    );
    let u = [0.1997914751515162, 0.009130523357457652];
    let w = [-2.051102899859627, 1.7718270804338576];
    let m = mat(2, 1, &u) * mat(1, 2, &w);
    let im = p.image(&m);
    assert!(im.is_bounded(), "{im:?}");
    for d in test_dirs(2) {
        let mtd: Vec<f64> = (m.transpose() * DVector::from_column_slice(&d))
            .iter()
            .copied()
            .collect();
        assert_close(im.support(&d), p.support(&mtd), &format!("d = {d:?}"));
    }
    // badly conditioned but regular: the squashed box keeps its tiny height
    let b = Polytope::from_box(&[-1.0, -1.0], &[1.0, 1.0]);
    let sq = b.image(&mat(2, 2, &[1.0, 0.0, 0.0, 1e-10]));
    assert_close(sq.support(&[1.0, 0.0]), 1.0, "squashed width");
    assert!((sq.support(&[0.0, 1.0]) - 1e-10).abs() < 1e-9);
    assert!((sq.support(&[0.0, -1.0]) - 1e-10).abs() < 1e-9);
}

#[test]
#[should_panic(expected = "as many rows")]
fn new_checks_the_shapes() {
    let _ = Polytope::new(DMatrix::zeros(2, 2), DVector::zeros(3));
}

#[test]
#[should_panic(expected = "wrong number of columns")]
fn image_checks_the_shapes() {
    let _ = Polytope::from_box(&[0.0; 2], &[1.0; 2]).image(&DMatrix::identity(3, 3));
}
