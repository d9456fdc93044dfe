use super::*;

// ---------------------------------------------------------------------------
// strategies
// ---------------------------------------------------------------------------

/// A random convex polygon as the H-form of the hull of 3..10 grid points in
/// [-5, 5]^2 (grid 1/8: the hull is computed exactly), with its true vertices
/// (counter-clockwise).
pub(crate) fn hull_polygon() -> impl Strategy<Value = (Polytope, Vec<Vec<f64>>)> {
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
pub(crate) fn halfplane_polygon() -> impl Strategy<Value = Polytope> {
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

pub(crate) fn any_polygon() -> impl Strategy<Value = Polytope> {
    prop_oneof![hull_polygon().prop_map(|(p, _)| p), halfplane_polygon()]
}

/// A random 3-D polytope: a box [-b, b] (b_k in [0.5, 3]) cut by 0..5 random
/// half-spaces a'x <= h, h > 0, then translated.
pub(crate) fn poly3() -> impl Strategy<Value = Polytope> {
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

pub(crate) fn dir2() -> impl Strategy<Value = Vec<f64>> {
    (0.0..std::f64::consts::TAU, 0.2f64..3.0).prop_map(|(t, r)| vec![r * t.cos(), r * t.sin()])
}

pub(crate) fn dir3() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(-2.0f64..2.0, 3).prop_filter("zero direction", |d| norm(d) > 0.2)
}

pub(crate) fn dirs2() -> impl Strategy<Value = Vec<Vec<f64>>> {
    prop::collection::vec(dir2(), 6)
}

pub(crate) fn dirs3() -> impl Strategy<Value = Vec<Vec<f64>>> {
    prop::collection::vec(dir3(), 6)
}

/// A random box lo <= hi in dimension n (widths in [0.1, 4]).
pub(crate) fn rand_box(n: usize) -> impl Strategy<Value = (Vec<f64>, Vec<f64>)> {
    prop::collection::vec((-3.0f64..3.0, 0.1f64..4.0), n).prop_map(|v| {
        (
            v.iter().map(|p| p.0).collect(),
            v.iter().map(|p| p.0 + p.1).collect(),
        )
    })
}

pub(crate) fn mat_strategy(r: usize, c: usize) -> impl Strategy<Value = DMatrix<f64>> {
    prop::collection::vec(-2.0f64..2.0, r * c).prop_map(move |v| mat(r, c, &v))
}

/// A random matrix of rank at most `rank`: A (r x rank) times B (rank x c).
pub(crate) fn low_rank(r: usize, c: usize, rank: usize) -> impl Strategy<Value = DMatrix<f64>> {
    (mat_strategy(r, rank), mat_strategy(rank, c)).prop_map(|(a, b)| a * b)
}

pub(crate) fn invertible(n: usize) -> impl Strategy<Value = DMatrix<f64>> {
    mat_strategy(n, n).prop_filter("near-singular", |m| m.determinant().abs() > 0.3)
}
