//! Automatic choice of the deviation sets E_i = alpha_i X_i and E_i^u = beta_i U_i.
//!
//! The tube Z_i is (up to the RPI approximation) sum_k F_ii^k W_i with
//! W_i = sum_j (A_ij E_j + B_ij E_j^u), so its support function is linear in the
//! scalings: h_Z(a) = sum_j alpha_j c^X_ij(a) + beta_j c^U_ij(a), with
//! c^X_ij(a) = sum_k h_X_j(A_ij' F^k' a). "Z inside (1 - margin) E" and
//! "K Z inside (1 - margin) E^u" (room for dE, dU), and the caps on how much of X
//! and U the tube may take, are then linear inequalities: one LP, maximizing the
//! smallest scaling. It is feasible when a small-gain condition holds.

use super::gains::Gains;
use super::modes::LocalModes;
use super::{mt_a, Support};
use crate::error::DesignError;
use crate::lp::{maximize, LpStatus};
use crate::poly::Polytope;
use crate::spec::{DeviationChoice, Spec};
use nalgebra::DMatrix;

/// Safety factor on the truncated tube sum, covering the RPI approximation.
const RPI_SLACK: f64 = 0.02;

/// The cover sets of subsystem i: the neighbour sets its disturbance sets must
/// cover, one per local mode (deduplicated; with [`super::modes::tube_cover`]
/// one per subsystem).
pub fn cover_sets(spec: &Spec, local: &LocalModes, i: usize) -> Vec<Vec<usize>> {
    let mut out: Vec<Vec<usize>> = Vec::new();
    for _ in &local.sets[i] {
        let c = super::modes::tube_cover(spec, i);
        if !out.contains(&c) {
            out.push(c);
        }
    }
    out
}

/// Powers F^0 .. F^(S-1) until they are negligible.
pub fn powers(f: &DMatrix<f64>, max_terms: usize) -> Vec<DMatrix<f64>> {
    let mut out = vec![DMatrix::identity(f.nrows(), f.ncols())];
    while out.len() < max_terms.max(1000) {
        let next = out.last().unwrap_or(f) * f;
        if next.abs().max() < 1e-12 {
            break;
        }
        out.push(next);
    }
    out
}

/// The deviation sets: the user's where the spec gives them, else the LP's
/// largest common scaling times `scale` (in (0, 1]: the LP's conditions are
/// homogeneous in the scalings, so a smaller factor keeps them, with a smaller
/// tube and a larger X^, U^, and less room dE, dU for the QP).
pub fn choose_deviation_sets(
    spec: &Spec,
    g: &Gains,
    local: &LocalModes,
    scale: f64,
) -> Result<(Vec<Polytope>, Vec<Polytope>), DesignError> {
    let m = spec.subsystems.len();
    let prm = &spec.design;
    // variable layout: alpha_i (auto E), beta_i (auto Eu), t
    let mut alpha_var = vec![None; m];
    let mut beta_var = vec![None; m];
    let mut nv = 0;
    for (i, s) in spec.subsystems.iter().enumerate() {
        if matches!(s.e, DeviationChoice::Auto) {
            alpha_var[i] = Some(nv);
            nv += 1;
        }
    }
    for (i, s) in spec.subsystems.iter().enumerate() {
        if matches!(s.eu, DeviationChoice::Auto) {
            beta_var[i] = Some(nv);
            nv += 1;
        }
    }
    let fixed = |c: &DeviationChoice, shape: &Polytope| match c {
        DeviationChoice::Set(p) => Some(p.clone()),
        DeviationChoice::Scale(s) => Some(shape.scale(*s)),
        DeviationChoice::Auto => None,
    };
    let fixed_e: Vec<Option<Polytope>> =
        spec.subsystems.iter().map(|s| fixed(&s.e, &s.x)).collect();
    let fixed_eu: Vec<Option<Polytope>> =
        spec.subsystems.iter().map(|s| fixed(&s.eu, &s.u)).collect();
    if nv == 0 {
        return Ok((
            fixed_e.into_iter().flatten().collect(),
            fixed_eu.into_iter().flatten().collect(),
        ));
    }
    let t_var = nv;
    nv += 1;
    let sx: Vec<Support> = spec.subsystems.iter().map(|s| Support::new(&s.x)).collect();
    let su: Vec<Support> = spec.subsystems.iter().map(|s| Support::new(&s.u)).collect();
    let sfe: Vec<Option<Support>> = fixed_e
        .iter()
        .map(|p| p.as_ref().map(Support::new))
        .collect();
    let sfu: Vec<Option<Support>> = fixed_eu
        .iter()
        .map(|p| p.as_ref().map(Support::new))
        .collect();

    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut rhs: Vec<f64> = Vec::new();
    for i in 0..m {
        let s = &spec.subsystems[i];
        let f = &s.a + &s.b * &g.k[i];
        let pw = powers(&f, prm.rpi_max_terms);
        for cover in cover_sets(spec, local, i) {
            // h_Z(a) as (coefficients on the variables, constant)
            let hz = |a: &[f64]| -> (Vec<f64>, f64) {
                let mut coef = vec![0.0; nv];
                let mut cst = 0.0;
                for p in &pw {
                    let fa = mt_a(p, a);
                    for &j in &cover {
                        let Some(c) = spec.coupling(i, j) else {
                            continue;
                        };
                        let ax = mt_a(&c.a, &fa);
                        let bx = mt_a(&c.b, &fa);
                        if c.a.iter().any(|v| *v != 0.0) {
                            match (&sfe[j], alpha_var[j]) {
                                (Some(se), _) => cst += se.eval(&ax),
                                (None, Some(v)) => coef[v] += sx[j].eval(&ax),
                                (None, None) => {}
                            }
                        }
                        if c.b.iter().any(|v| *v != 0.0) {
                            match (&sfu[j], beta_var[j]) {
                                (Some(se), _) => cst += se.eval(&bx),
                                (None, Some(v)) => coef[v] += su[j].eval(&bx),
                                (None, None) => {}
                            }
                        }
                    }
                }
                let k = 1.0 + RPI_SLACK;
                (coef.iter().map(|c| c * k).collect(), cst * k)
            };
            // (a) Z inside (1 - margin) E_i, (c) Z takes at most a share of X_i
            let xs = s.x.normalized();
            let e_shape = fixed_e[i]
                .as_ref()
                .map(|p| p.normalized())
                .unwrap_or_else(|| xs.clone());
            for r in 0..e_shape.len() {
                let a = e_shape.row(r);
                let (mut coef, cst) = hz(&a);
                if let Some(v) = alpha_var[i] {
                    coef[v] -= (1.0 - prm.deviation_margin) * e_shape.h[r];
                }
                let b = if alpha_var[i].is_some() {
                    -cst
                } else {
                    (1.0 - prm.deviation_margin) * e_shape.h[r] - cst
                };
                rows.push(coef);
                rhs.push(b);
            }
            for r in 0..xs.len() {
                let (coef, cst) = hz(&xs.row(r));
                rows.push(coef);
                rhs.push(prm.max_state_tightening * xs.h[r] - cst);
            }
            // (b) K Z inside (1 - margin) E^u_i, (d) K Z takes at most a share of U_i
            let us = s.u.normalized();
            let eu_shape = fixed_eu[i]
                .as_ref()
                .map(|p| p.normalized())
                .unwrap_or_else(|| us.clone());
            for r in 0..eu_shape.len() {
                let (mut coef, cst) = hz(&mt_a(&g.k[i], &eu_shape.row(r)));
                if let Some(v) = beta_var[i] {
                    coef[v] -= (1.0 - prm.deviation_margin) * eu_shape.h[r];
                }
                let b = if beta_var[i].is_some() {
                    -cst
                } else {
                    (1.0 - prm.deviation_margin) * eu_shape.h[r] - cst
                };
                rows.push(coef);
                rhs.push(b);
            }
            for r in 0..us.len() {
                let (coef, cst) = hz(&mt_a(&g.k[i], &us.row(r)));
                rows.push(coef);
                rhs.push(prm.max_input_tightening * us.h[r] - cst);
            }
        }
    }
    // t <= scaling <= 1
    for v in 0..t_var {
        let mut r = vec![0.0; nv];
        r[v] = 1.0;
        rows.push(r.clone());
        rhs.push(1.0);
        r[v] = -1.0;
        r[t_var] = 1.0;
        rows.push(r);
        rhs.push(0.0);
    }
    let a = DMatrix::from_fn(rows.len(), nv, |r, c| rows[r][c]);
    let mut c = vec![1e-3; nv];
    c[t_var] = 1.0;
    let res = maximize(&c, &a, &rhs, None);
    let t = if res.status == LpStatus::Optimal {
        res.x[t_var]
    } else {
        f64::NEG_INFINITY
    };
    if t <= 1e-6 {
        return Err(DesignError::at(
            None,
            None,
            "E",
            format!(
                "no scaling of X_i, U_i gives deviation sets with Z + dE inside E and K Z + dU inside Eu within the tightening caps (LP {:?}, smallest scaling {t:.3e}): the small-gain condition fails; give E, Eu in the spec, or raise design.max_state_tightening / max_input_tightening",
                res.status
            ),
        ));
    }
    let mut e = Vec::new();
    let mut eu = Vec::new();
    for (i, s) in spec.subsystems.iter().enumerate() {
        e.push(match (&fixed_e[i], alpha_var[i]) {
            (Some(p), _) => p.clone(),
            (None, Some(v)) => s.x.scale(res.x[v].min(1.0) * scale),
            (None, None) => unreachable_set(&s.x),
        });
        eu.push(match (&fixed_eu[i], beta_var[i]) {
            (Some(p), _) => p.clone(),
            (None, Some(v)) => s.u.scale(res.x[v].min(1.0) * scale),
            (None, None) => unreachable_set(&s.u),
        });
    }
    Ok((e, eu))
}

/// Every subsystem has either a fixed or an automatic set; this is never reached,
/// but returns the constraint set itself rather than panicking.
fn unreachable_set(p: &Polytope) -> Polytope {
    p.clone()
}
