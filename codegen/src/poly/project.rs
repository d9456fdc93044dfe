//! Exact projection (Fourier-Motzkin elimination) and LP redundancy removal.

use super::{Polytope, TOL};
use crate::lp::{maximize, LpStatus};
use nalgebra::{DMatrix, DVector, RowDVector};

/// Projection of `p` onto its first `keep` coordinates: eliminate the others one by
/// one, removing redundant rows after each step so the row count stays small.
pub fn fourier_motzkin(p: &Polytope, keep: usize) -> Polytope {
    let mut cur = remove_redundant(&p.normalized());
    while cur.dim() > keep {
        cur = remove_redundant(&eliminate_last(&cur).normalized());
    }
    cur
}

/// One Fourier-Motzkin step: eliminate the last coordinate.
fn eliminate_last(p: &Polytope) -> Polytope {
    let n = p.dim();
    let k = n - 1;
    let (mut pos, mut neg, mut zero) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..p.len() {
        let c = p.hm[(i, k)];
        if c > 1e-12 {
            pos.push(i);
        } else if c < -1e-12 {
            neg.push(i);
        } else {
            zero.push(i);
        }
    }
    let mut rows: Vec<RowDVector<f64>> = Vec::new();
    let mut h = Vec::new();
    for &i in &zero {
        rows.push(p.hm.row(i).columns(0, k).into_owned());
        h.push(p.h[i]);
    }
    for &i in &pos {
        for &j in &neg {
            let ci = p.hm[(i, k)];
            let cj = -p.hm[(j, k)];
            let r = p.hm.row(i).columns(0, k) / ci + p.hm.row(j).columns(0, k) / cj;
            rows.push(r);
            h.push(p.h[i] / ci + p.h[j] / cj);
        }
    }
    if rows.is_empty() {
        return Polytope::new(DMatrix::zeros(0, k), DVector::zeros(0));
    }
    Polytope::new(DMatrix::from_rows(&rows), DVector::from_vec(h))
}

/// Drop duplicate rows (keeping the tightest) and rows implied by the others.
/// Expects normalized rows. An empty set is returned unchanged.
pub fn remove_redundant(p: &Polytope) -> Polytope {
    let n = p.dim();
    // 1. duplicates: same normal, keep the smallest offset
    let mut keep: Vec<usize> = Vec::new();
    'rows: for i in 0..p.len() {
        for slot in keep.iter_mut() {
            let j = *slot;
            if (p.hm.row(i) - p.hm.row(j)).amax() < 1e-10 {
                if p.h[i] < p.h[j] {
                    *slot = i;
                }
                continue 'rows;
            }
        }
        keep.push(i);
    }
    // 2. LP test per row against the rows still kept
    let mut active = vec![true; keep.len()];
    for t in 0..keep.len() {
        let i = keep[t];
        let others: Vec<usize> = (0..keep.len())
            .filter(|&s| s != t && active[s])
            .map(|s| keep[s])
            .collect();
        let m = others.len() + 1;
        let mut a = DMatrix::zeros(m, n);
        let mut b = vec![0.0; m];
        for (r, &j) in others.iter().enumerate() {
            a.row_mut(r).copy_from(&p.hm.row(j));
            b[r] = p.h[j];
        }
        a.row_mut(m - 1).copy_from(&p.hm.row(i));
        b[m - 1] = p.h[i] + 1.0;
        let c: Vec<f64> = p.hm.row(i).iter().copied().collect();
        let r = maximize(&c, &a, &b, None);
        match r.status {
            LpStatus::Optimal if r.value <= p.h[i] + TOL * (1.0 + p.h[i].abs()) => {
                active[t] = false;
            }
            LpStatus::Infeasible => return p.clone(),
            _ => {}
        }
    }
    let rows: Vec<RowDVector<f64>> = (0..keep.len())
        .filter(|&t| active[t])
        .map(|t| p.hm.row(keep[t]).into_owned())
        .collect();
    let h: Vec<f64> = (0..keep.len())
        .filter(|&t| active[t])
        .map(|t| p.h[keep[t]])
        .collect();
    if rows.is_empty() {
        return Polytope::new(DMatrix::zeros(0, n), DVector::zeros(0));
    }
    Polytope::new(DMatrix::from_rows(&rows), DVector::from_vec(h))
}
