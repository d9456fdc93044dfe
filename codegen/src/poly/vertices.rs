//! Vertex enumeration in low dimension: every choice of `dim` rows whose
//! intersection point is feasible. Independent of the LP solver, so the checks of
//! [`crate::verify`] can use it as a second opinion.

use super::Polytope;
use nalgebra::{DMatrix, DVector};

/// All vertices of a bounded polytope (deduplicated; any order). Exponential in
/// the dimension: meant for dimension <= 4 and a few dozen rows.
pub fn vertices_of(p: &Polytope) -> Vec<Vec<f64>> {
    let n = p.dim();
    let m = p.len();
    let mut out: Vec<Vec<f64>> = Vec::new();
    if n == 0 || m < n {
        return out;
    }
    let scale = 1.0 + p.h.amax();
    let mut idx: Vec<usize> = (0..n).collect();
    loop {
        let a = DMatrix::from_fn(n, n, |r, c| p.hm[(idx[r], c)]);
        let b = DVector::from_fn(n, |r, _| p.h[idx[r]]);
        if let Some(x) = a.clone().lu().solve(&b) {
            // reject near-singular picks: the residual must be tiny
            let ok = (&a * &x - &b).amax() < 1e-9 * scale && x.iter().all(|v| v.is_finite());
            if ok && p.contains_point(x.as_slice(), 1e-9) {
                let v: Vec<f64> = x.iter().copied().collect();
                if !out
                    .iter()
                    .any(|w| w.iter().zip(&v).all(|(a, b)| (a - b).abs() < 1e-9 * scale))
                {
                    out.push(v);
                }
            }
        }
        // next combination
        let mut k = n;
        loop {
            if k == 0 {
                return out;
            }
            k -= 1;
            if idx[k] < m - n + k {
                idx[k] += 1;
                for t in k + 1..n {
                    idx[t] = idx[t - 1] + 1;
                }
                break;
            }
        }
    }
}

/// Counter-clockwise order of 2-D points around their mean (by the libm
/// crate's atan2, the same on every CPU, as glibc's need not be).
pub fn order_2d(mut v: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
    if v.is_empty() {
        return v;
    }
    let cx = v.iter().map(|p| p[0]).sum::<f64>() / v.len() as f64;
    let cy = v.iter().map(|p| p[1]).sum::<f64>() / v.len() as f64;
    v.sort_by(|a, b| {
        let ta = libm::atan2(a[1] - cy, a[0] - cx);
        let tb = libm::atan2(b[1] - cy, b[0] - cx);
        ta.total_cmp(&tb)
    });
    v
}

/// The convex hull of points in the plane, counter-clockwise, without
/// collinear points (Andrew's monotone chain): exact up to the relative
/// tolerance that decides a turn.
pub fn hull_2d(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p: Vec<[f64; 2]> = points.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let scale = p
        .iter()
        .flat_map(|q| q.iter())
        .fold(0.0f64, |m, v| m.max(v.abs()))
        .max(1e-300);
    let turn = |o: &[f64; 2], a: &[f64; 2], b: &[f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    // a turn smaller than this is taken as straight: no sliver edges
    let eps = 1e-12 * scale * scale;
    let mut lower: Vec<[f64; 2]> = Vec::new();
    for q in &p {
        while lower.len() >= 2 && turn(&lower[lower.len() - 2], &lower[lower.len() - 1], q) <= eps {
            lower.pop();
        }
        lower.push(*q);
    }
    let mut upper: Vec<[f64; 2]> = Vec::new();
    for q in p.iter().rev() {
        while upper.len() >= 2 && turn(&upper[upper.len() - 2], &upper[upper.len() - 1], q) <= eps {
            upper.pop();
        }
        upper.push(*q);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

/// The half-space form of the convex hull of points in the plane: a row per
/// edge, its offset the largest value over the points (so the form contains
/// every point, whatever the rounding of the edge's normal). A segment or a
/// point gives a flat set: two opposite rows across it, two along it.
pub fn hull_polytope_2d(points: &[[f64; 2]]) -> Polytope {
    let hull = hull_2d(points);
    let sup = |a: [f64; 2]| {
        points
            .iter()
            .map(|q| a[0] * q[0] + a[1] * q[1])
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let mut normals: Vec<[f64; 2]> = Vec::new();
    match hull.len() {
        0 => {}
        1 => normals.extend([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]),
        2 => {
            let d = [hull[1][0] - hull[0][0], hull[1][1] - hull[0][1]];
            let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
            let (u, n) = ([d[0] / l, d[1] / l], [d[1] / l, -d[0] / l]);
            normals.extend([n, [-n[0], -n[1]], u, [-u[0], -u[1]]]);
        }
        k => {
            for i in 0..k {
                let (a, b) = (hull[i], hull[(i + 1) % k]);
                let d = [b[0] - a[0], b[1] - a[1]];
                let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
                // outward for a counter-clockwise hull
                normals.push([d[1] / l, -d[0] / l]);
            }
        }
    }
    let rows: Vec<f64> = normals.iter().flat_map(|n| n.iter().copied()).collect();
    let h: Vec<f64> = normals.iter().map(|&n| sup(n)).collect();
    Polytope::new(
        DMatrix::from_row_slice(normals.len(), 2, &rows),
        DVector::from_vec(h),
    )
}
