use super::*;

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
