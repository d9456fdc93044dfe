use super::*;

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
