//! A robust positively invariant set of x+ = F x + w, w in W, in half-space
//! form with a bounded number of rows: a template polytope
//! P(c) = {x : D x <= c} whose rows are D_0 F^k (k < L) for the directions D_0
//! the design needs exactly (the facets of X, E and of K'U, K'Eu, and the
//! axes), with an invariance certificate.
//!
//! The certificate (fixed dual multipliers; Trodden 2016, "A one-step
//! approach to computing a polytopic robust positively invariant set", IEEE
//! TAC 61(12), uses the same duality): for every row d_k there are multipliers
//! lambda_k >= 0 with D' lambda_k = F' d_k, so that by weak LP duality
//! max {d_k' F x : D x <= c} <= lambda_k' c for every c. With the matrix
//! Lambda of the multipliers fixed, "P(c) is RPI" is implied by the linear
//! condition Lambda c + h_W(D) <= c, whose least solution is
//! c = (I - Lambda)^-1 h_W(D). A row of block k < L-1 maps onto the same row
//! of block k+1 exactly (one multiplier); the last block's multipliers come
//! from an LP. The set contains the minimal RPI set, so c >= its support; the
//! excess over it in the directions D_0 is the accuracy, and L grows until
//! the excess is below the target or the row cap is reached.
//!
//! [`crate::verify`] checks F P + W inside P by LPs on the emitted rows,
//! independently of this certificate.

use super::{ImageSum, Polytope};
use crate::lp::{maximize, LpStatus};
use nalgebra::{DMatrix, DVector, RowDVector};

/// The result of [`template_rpi`].
#[derive(Debug, Clone)]
pub struct TemplateRpi {
    /// The RPI set (redundant rows removed).
    pub set: Polytope,
    /// Blocks of the template (rows D_0 F^k, k < blocks).
    pub blocks: usize,
    /// Largest excess of the set's support over the minimal RPI set's in the
    /// directions D_0, as a share of each direction's scale (the offset of the
    /// constraint it tightens): max (c - h_mRPI) / scale.
    pub excess: f64,
    /// True if the row cap stopped the growth of the template before the
    /// excess reached the target.
    pub capped: bool,
}

/// Rows of the template and their norms before normalization.
struct Template {
    /// Unit rows, block by block; `base[r]` is the D_0 row a row came from
    /// and `block[r]` its k.
    rows: Vec<Vec<f64>>,
    norm: Vec<f64>,
    base: Vec<usize>,
    block: Vec<usize>,
}

fn template(f: &DMatrix<f64>, d0: &[Vec<f64>], blocks: usize) -> Template {
    let mut t = Template {
        rows: Vec::new(),
        norm: Vec::new(),
        base: Vec::new(),
        block: Vec::new(),
    };
    for (b, d) in d0.iter().enumerate() {
        let mut v = d.clone();
        for k in 0..blocks {
            let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if norm < 1e-12 {
                break;
            }
            t.rows.push(v.iter().map(|x| x / norm).collect());
            t.norm.push(norm);
            t.base.push(b);
            t.block.push(k);
            v = crate::design::mt_a(f, &v);
        }
    }
    t
}

/// The RPI template set of x+ = F x + w, w in `w`, over the directions `d0`
/// (unit rows that positively span the space, e.g. including the axes), each
/// with a positive scale (the offset of the constraint its support tightens).
/// Grows the template until the excess over the minimal RPI set is at most
/// `eps` of every scale or the template would exceed `max_rows` rows (one
/// block, D_0 itself, is always tried, even if it alone is larger). Err if
/// no template within the cap gives a certificate (F not contractive enough
/// on it).
pub fn template_rpi(
    f: &DMatrix<f64>,
    w: &ImageSum,
    d0: &[Vec<f64>],
    scales: &[f64],
    eps: f64,
    max_rows: usize,
) -> Result<TemplateRpi, String> {
    // the minimal RPI set's support sum_k h_W(F^k' d), until the terms vanish
    let h_mrpi = |d: &[f64]| -> f64 {
        let mut v = d.to_vec();
        let mut sum = 0.0;
        for _ in 0..10_000 {
            let term = w.support(&v);
            sum += term;
            v = crate::design::mt_a(f, &v);
            if v.iter().map(|x| x.abs()).fold(0.0, f64::max) < 1e-13
                || term.abs() < 1e-15 * sum.abs()
            {
                break;
            }
        }
        sum
    };
    let reference: Vec<f64> = d0.iter().map(|d| h_mrpi(d)).collect();
    let mut best: Option<TemplateRpi> = None;
    let mut last_err = String::from("no template was tried");
    for blocks in 1.. {
        let t = template(f, d0, blocks);
        if t.rows.len() > max_rows && blocks > 1 {
            break;
        }
        match certify(f, w, &t, &h_mrpi) {
            Ok(c) => {
                let excess = (0..t.rows.len())
                    .filter(|&r| t.block[r] == 0)
                    .map(|r| {
                        let b = t.base[r];
                        (c[r] - reference[b]) / scales.get(b).copied().unwrap_or(1.0).max(1e-12)
                    })
                    .fold(0.0, f64::max);
                let better = best.as_ref().is_none_or(|b| excess < b.excess);
                if better {
                    let rows: Vec<RowDVector<f64>> = t
                        .rows
                        .iter()
                        .map(|r| RowDVector::from_row_slice(r))
                        .collect();
                    // a relative margin: Lambda c' + h_W = c' - delta h_W for c' = (1 + delta) c
                    let h =
                        DVector::from_iterator(c.len(), c.iter().map(|v| v * (1.0 + 1e-9) + 1e-12));
                    best = Some(TemplateRpi {
                        set: Polytope::new(DMatrix::from_rows(&rows), h),
                        blocks,
                        excess,
                        capped: false,
                    });
                }
                if excess <= eps {
                    break;
                }
            }
            Err(e) => last_err = e,
        }
        if blocks >= 200 || t.rows.len() >= max_rows {
            break;
        }
    }
    match best {
        Some(mut b) => {
            b.capped = b.excess > eps;
            b.set = b.set.minimal();
            Ok(b)
        }
        None => Err(format!(
            "no template RPI set within {max_rows} rows: {last_err} (raise design.max_tube_rows)"
        )),
    }
}

/// The least offsets c with Lambda c + h_W(D) = c, or why there are none.
fn certify(
    f: &DMatrix<f64>,
    w: &ImageSum,
    t: &Template,
    h_mrpi: &dyn Fn(&[f64]) -> f64,
) -> Result<Vec<f64>, String> {
    let m = t.rows.len();
    let lambda = multipliers(f, t, h_mrpi)?;
    let hw = DVector::from_iterator(m, t.rows.iter().map(|d| w.support(d)));
    let c = (DMatrix::<f64>::identity(m, m) - &lambda)
        .lu()
        .solve(&hw)
        .ok_or_else(|| "I - Lambda is singular".to_string())?;
    // c = Lambda c + h_W with Lambda >= 0, h_W >= 0: a true least solution is >= h_W
    if c.iter()
        .zip(hw.iter())
        .any(|(ci, wi)| !ci.is_finite() || *ci < wi - 1e-9 * (1.0 + wi.abs()))
    {
        return Err("F is not contractive on this template (I - Lambda is not an M-matrix)".into());
    }
    Ok(c.iter().copied().collect())
}

/// The multipliers Lambda >= 0 with Lambda D = D F: a row of block k maps
/// onto the same row of block k+1; a last row d by the LP
/// min weights' lambda s.t. D' lambda = F' d, lambda >= 0.
fn multipliers(
    f: &DMatrix<f64>,
    t: &Template,
    weight: &dyn Fn(&[f64]) -> f64,
) -> Result<DMatrix<f64>, String> {
    let m = t.rows.len();
    let n = f.nrows();
    let mut lambda = DMatrix::<f64>::zeros(m, m);
    // the rows as the columns of D'
    let dt = DMatrix::from_fn(n, m, |c, r| t.rows[r][c]);
    let weights: Vec<f64> = t.rows.iter().map(|d| weight(d).max(1e-9)).collect();
    for r in 0..m {
        let next = (r + 1 < m && t.base[r + 1] == t.base[r] && t.block[r + 1] == t.block[r] + 1)
            .then_some(r + 1);
        let g = crate::design::mt_a(f, &t.rows[r]);
        if let Some(s) = next {
            // d F^k F = |d F^(k+1)| / |d F^k| times the next unit row
            lambda[(r, s)] = t.norm[s] / t.norm[r];
            continue;
        }
        if g.iter().map(|x| x.abs()).fold(0.0, f64::max) < 1e-13 {
            continue; // d F = 0: no multiplier needed
        }
        let neg_eye = -DMatrix::<f64>::identity(m, m);
        let cost: Vec<f64> = weights.iter().map(|v| -v).collect();
        let res = maximize(&cost, &neg_eye, &vec![0.0; m], Some((&dt, &g)));
        if res.status != LpStatus::Optimal {
            return Err(format!(
                "the template does not positively span F' d ({:?})",
                res.status
            ));
        }
        for s in 0..m {
            lambda[(r, s)] = res.x[s].max(0.0);
        }
        // the equality to the LP's accuracy; the verification checks the set itself
        let resid =
            (&dt * DVector::from_column_slice(&res.x) - DVector::from_column_slice(&g)).amax();
        if resid > 1e-7 {
            return Err(format!("multiplier residual {resid:.2e}"));
        }
    }
    Ok(lambda)
}

/// A robust positively invariant set of x+ = F x + d, d in D (support `hd`),
/// inside `shape` (an iterate of the invariant-set recursion that still fits
/// the row cap, so inside R) and with its rows: {x : H x <= c} with the
/// largest offsets c <= h, relative to h, that the fixed-multiplier
/// certificate of [`template_rpi`] proves invariant: (Lambda - I) c <=
/// -h_D(H), with each row's multipliers from the LP dual of
/// max {h_i' F x : x in shape}. One LP for c. A sound inner approximation of
/// the maximal RPI set where the exact one needs more rows; None if the LP
/// finds no set with the origin inside.
pub fn template_invariant_inner(
    f: &DMatrix<f64>,
    hd: &dyn Fn(&[f64]) -> f64,
    shape: &Polytope,
) -> Option<Polytope> {
    let sn = shape.normalized();
    let m = sn.len();
    let n = f.nrows();
    if m == 0 || sn.h.iter().any(|v| !v.is_finite() || *v <= 0.0) {
        return None;
    }
    let t = Template {
        rows: (0..m).map(|i| sn.row(i)).collect(),
        norm: vec![1.0; m],
        base: (0..m).collect(),
        block: vec![0; m],
    };
    // every row is a "last" row: its multipliers from the LP, weighted by
    // the shape's offsets (the dual of the support of F' h_i over the shape)
    let offset = |d: &[f64]| {
        (0..m)
            .find(|&i| t.rows[i].iter().zip(d).all(|(a, b)| a == b))
            .map_or(1.0, |i| sn.h[i])
    };
    let lambda = multipliers(f, &t, &offset).ok()?;
    // variables (c, s): maximize s subject to the invariance, s h <= c <= h, s <= 1
    let nv = m + 1;
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut rhs: Vec<f64> = Vec::new();
    for i in 0..m {
        let mut row = vec![0.0; nv];
        for j in 0..m {
            row[j] = lambda[(i, j)];
        }
        row[i] -= 1.0;
        rows.push(row);
        // a small slack, so LP round-off cannot break the invariance
        rhs.push(-hd(&t.rows[i]) - 1e-9 * (1.0 + sn.h[i]));
        let mut low = vec![0.0; nv];
        low[m] = sn.h[i];
        low[i] = -1.0;
        rows.push(low);
        rhs.push(0.0);
        let mut up = vec![0.0; nv];
        up[i] = 1.0;
        rows.push(up);
        rhs.push(sn.h[i]);
    }
    let mut top = vec![0.0; nv];
    top[m] = 1.0;
    rows.push(top);
    rhs.push(1.0);
    let a = DMatrix::from_fn(rows.len(), nv, |i, j| rows[i][j]);
    let mut cost = vec![0.0; nv];
    cost[m] = 1.0;
    let res = maximize(&cost, &a, &rhs, None);
    if res.status != LpStatus::Optimal || res.x[m] <= 1e-6 {
        return None;
    }
    let hm = DMatrix::from_fn(m, n, |i, j| t.rows[i][j]);
    let h = DVector::from_iterator(m, res.x[..m].iter().copied());
    Some(Polytope::new(hm, h).minimal())
}
