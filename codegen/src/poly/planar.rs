//! The image of a bounded polytope of any dimension in the plane, from its
//! support function alone: the polygon's edges are found one LP each, by
//! refining the hull of the points found so far until every edge is a
//! supporting line (the "quickhull with an LP oracle" of the
//! computational-geometry texts). Exact when the refinement ends, an outer
//! approximation at any stage: the rows are supporting half-planes of the
//! image, never cut through it. Where the source has too many vertices to
//! enumerate (a 5-state deviation set), the lift and Fourier-Motzkin of
//! [`Polytope::image`] are exponential; this is linear in the polygon's edges.

use super::{hull_2d, Polytope};
use crate::lp::{maximize, LpStatus};
use nalgebra::{DMatrix, DVector};

/// At most this many LPs per image: a polygon of more edges (rounding can
/// split one edge into many) keeps the supporting half-planes found so far.
const MAX_LPS: usize = 512;

/// A point this far beyond an edge (relative) is a new vertex; nearer, the
/// edge is a supporting line (the LPs' accuracy is about 1e-8).
const EDGE_TOL: f64 = 1e-7;

/// M P for a bounded P and a 2-row M; None if an LP fails.
pub fn image_in_plane(p: &Polytope, m: &DMatrix<f64>) -> Option<Polytope> {
    // the support of M P in direction a is the support of P in M'a
    let support = |a: [f64; 2]| -> Option<(f64, [f64; 2])> {
        let c: Vec<f64> = (0..m.ncols())
            .map(|j| a[0] * m[(0, j)] + a[1] * m[(1, j)])
            .collect();
        let r = maximize(&c, &p.hm, p.h.as_slice(), None);
        if r.status != LpStatus::Optimal {
            return None;
        }
        let x = DVector::from_column_slice(&r.x);
        let y = m * x;
        Some((r.value, [y[0], y[1]]))
    };
    let mut rows: Vec<([f64; 2], f64)> = Vec::new();
    let mut points: Vec<[f64; 2]> = Vec::new();
    for a in [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]] {
        let (h, y) = support(a)?;
        rows.push((a, h));
        points.push(y);
    }
    let mut confirmed: Vec<[f64; 2]> = Vec::new();
    let mut lps = 4;
    'refine: loop {
        let hull = hull_2d(&points);
        if hull.len() == 2 {
            // a segment so far: its two normals, and a point off it refines
            let d = [hull[1][0] - hull[0][0], hull[1][1] - hull[0][1]];
            let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
            let n = [d[1] / l, -d[0] / l];
            let mut off = None;
            for n in [n, [-n[0], -n[1]]] {
                let (h, y) = support(n)?;
                let (on, at_y) = (
                    n[0] * hull[0][0] + n[1] * hull[0][1],
                    n[0] * y[0] + n[1] * y[1],
                );
                rows.push((n, h.max(at_y)));
                if at_y > on + EDGE_TOL * (1.0 + on.abs()) {
                    off = Some(y);
                }
            }
            lps += 2;
            match off {
                Some(y) if lps < MAX_LPS => {
                    points.push(y);
                    continue 'refine;
                }
                _ => break,
            }
        }
        if hull.len() < 3 {
            break; // a point: the four rows bound it
        }
        let k = hull.len();
        for i in 0..k {
            let (a, b) = (hull[i], hull[(i + 1) % k]);
            let d = [b[0] - a[0], b[1] - a[1]];
            let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
            if l == 0.0 {
                continue;
            }
            // outward for a counter-clockwise hull
            let n = [d[1] / l, -d[0] / l];
            if confirmed
                .iter()
                .any(|c| (c[0] - n[0]).abs() + (c[1] - n[1]).abs() < 1e-12)
            {
                continue;
            }
            if lps >= MAX_LPS {
                break 'refine;
            }
            lps += 1;
            let (h, y) = support(n)?;
            let (on_edge, at_y) = (n[0] * a[0] + n[1] * a[1], n[0] * y[0] + n[1] * y[1]);
            rows.push((n, h.max(at_y)));
            // judged by the point, not the LP's value: an interior-point LP
            // returns a point inside an optimal edge, and its value can
            // exceed the edge's by its tolerance without a new vertex
            if at_y <= on_edge + EDGE_TOL * (1.0 + on_edge.abs()) {
                confirmed.push(n);
            } else {
                points.push(y);
                continue 'refine;
            }
        }
        break;
    }
    let hm = DMatrix::from_fn(rows.len(), 2, |r, c| rows[r].0[c]);
    let h = DVector::from_iterator(rows.len(), rows.iter().map(|r| r.1));
    Some(Polytope::new(hm, h))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_image_of_a_cube_is_the_hull_of_its_vertex_images() {
        // a 5-cube into the plane: 32 vertex images
        let p = Polytope::from_box(&[-1.0; 5], &[1.0; 5]);
        let m =
            DMatrix::from_row_slice(2, 5, &[0.3, -0.2, 0.5, 0.1, 0.0, 0.1, 0.4, -0.3, 0.2, 0.6]);
        let img = image_in_plane(&p, &m).unwrap().minimal();
        // its support equals the largest vertex image in every direction
        for k in 0..32 {
            let th = k as f64 * std::f64::consts::PI / 16.0 + 0.1;
            let a = [th.cos(), th.sin()];
            let mut best = f64::NEG_INFINITY;
            for v in 0..32u32 {
                let x: Vec<f64> = (0..5)
                    .map(|j| if v >> j & 1 == 1 { 1.0 } else { -1.0 })
                    .collect();
                let y0: f64 = (0..5).map(|j| m[(0, j)] * x[j]).sum();
                let y1: f64 = (0..5).map(|j| m[(1, j)] * x[j]).sum();
                best = best.max(a[0] * y0 + a[1] * y1);
            }
            let s = img.support(&a);
            assert!((s - best).abs() < 1e-7, "direction {k}: {s} against {best}");
        }
    }

    #[test]
    fn a_flat_image_is_bounded_around_its_segment() {
        let p = Polytope::from_box(&[-1.0; 3], &[1.0; 3]);
        // rank one: the image is the segment [-3, 3] (1, 2)
        let m = DMatrix::from_row_slice(2, 3, &[1.0, 1.0, 1.0, 2.0, 2.0, 2.0]);
        let img = image_in_plane(&p, &m).unwrap();
        assert!((img.support(&[1.0, 0.0]) - 3.0).abs() < 1e-7);
        assert!((img.support(&[0.0, -1.0]) - 6.0).abs() < 1e-7);
        // and holds no point off the segment's direction by more than rounding
        let n = [2.0 / 5f64.sqrt(), -1.0 / 5f64.sqrt()];
        assert!(img.support(&n) < 1e-6, "{}", img.support(&n));
    }
}
