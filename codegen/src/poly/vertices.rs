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

/// Counter-clockwise order of 2-D points around their mean.
pub fn order_2d(mut v: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
    if v.is_empty() {
        return v;
    }
    let cx = v.iter().map(|p| p[0]).sum::<f64>() / v.len() as f64;
    let cy = v.iter().map(|p| p[1]).sum::<f64>() / v.len() as f64;
    v.sort_by(|a, b| {
        let ta = (a[1] - cy).atan2(a[0] - cx);
        let tb = (b[1] - cy).atan2(b[0] - cx);
        ta.total_cmp(&tb)
    });
    v
}
