use super::*;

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
pub(crate) type BoxPair<'a> = (&'a [f64], &'a [f64], &'a [f64], &'a [f64]);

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
