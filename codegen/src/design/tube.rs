//! Disturbance sets W_i^m (Eq. 31), tubes Z_i^m (RPI outer epsilon-approximation
//! of the minimal RPI set, Rakovic, Kerrigan, Kouramas, Mayne 2005) and the sets
//! derived from them: dE, dU (Eqs. 35d, 35e) and the tightened X^, U^ (Eqs. 33, 34).

use super::deviation::powers;
use super::gains::Gains;
use super::modes::LocalModes;
use super::{mt_a, Progress, Support};
use crate::error::DesignError;
use crate::poly::Polytope;
use crate::spec::Spec;
use nalgebra::DMatrix;

/// The sets of one (subsystem, cover set).
#[derive(Debug, Clone)]
pub struct Tube {
    pub cover: Vec<usize>,
    pub w: Polytope,
    pub z: Polytope,
    pub terms: usize,
    pub alpha: f64,
    pub de: Polytope,
    pub du: Polytope,
    pub xhat: Polytope,
    pub uhat: Polytope,
}

/// W = sum over j in cover of (A_ij E_j + B_ij E_j^u).
pub fn disturbance_set(
    spec: &Spec,
    i: usize,
    cover: &[usize],
    e: &[Polytope],
    eu: &[Polytope],
) -> Polytope {
    let n = spec.subsystems[i].nx();
    let mut w: Option<Polytope> = None;
    for &j in cover {
        let Some(c) = spec.coupling(i, j) else {
            continue;
        };
        for (mat, set) in [(&c.a, &e[j]), (&c.b, &eu[j])] {
            if mat.iter().all(|v| *v == 0.0) {
                continue;
            }
            let img = set.image(mat);
            w = Some(match w {
                None => img,
                Some(acc) => acc.minkowski(&img),
            });
        }
    }
    w.map(|p| p.minimal())
        .unwrap_or_else(|| Polytope::origin(n))
}

/// Outer epsilon-approximation of the minimal RPI set of x+ = F x + w, w in W:
/// the smallest s with F^s W inside alpha W, alpha <= eps / (1 + eps), and
/// Z = (1 - alpha)^-1 (W + F W + ... + F^(s-1) W). Returns (Z, s, alpha).
pub fn rpi_outer(
    f: &DMatrix<f64>,
    w: &Polytope,
    eps: f64,
    max_terms: usize,
) -> Result<(Polytope, usize, f64), String> {
    let n = f.nrows();
    let wn = w.normalized();
    if wn.h.iter().all(|v| v.abs() < 1e-14)
        || w.bounding_box()
            .1
            .iter()
            .zip(w.bounding_box().0.iter())
            .all(|(h, l)| (h - l).abs() < 1e-14)
    {
        return Ok((Polytope::origin(n), 0, 0.0));
    }
    // F^s W inside alpha W needs 0 in the interior of W; pad a flat W slightly
    // (a larger W gives a larger, still valid, RPI set).
    let wn = if wn.h.iter().any(|&v| v <= 1e-9) {
        let (lo, hi) = wn.bounding_box();
        let size = hi.iter().zip(&lo).map(|(h, l)| h - l).fold(0.0, f64::max);
        let pad = 1e-6 * size.max(1e-9);
        wn.minkowski(&Polytope::from_box(&vec![-pad; n], &vec![pad; n]))
            .normalized()
    } else {
        wn
    };
    let sw = Support::new(&wn);
    let pw = powers(f, max_terms);
    let target = eps / (1.0 + eps);
    let mut s = 0;
    let mut alpha = f64::INFINITY;
    for (k, p) in pw.iter().enumerate().skip(1) {
        let a = (0..wn.len())
            .map(|r| sw.eval(&mt_a(p, &wn.row(r))) / wn.h[r])
            .fold(f64::NEG_INFINITY, f64::max);
        if a <= target {
            s = k;
            alpha = a.max(0.0);
            break;
        }
        if k >= max_terms {
            break;
        }
    }
    if s == 0 {
        return Err(format!(
            "the RPI approximation needs more than {max_terms} terms (design.rpi_max_terms)"
        ));
    }
    let sum = if n == 2 {
        // In the plane the facet normals of a Minkowski sum are those of its summands.
        let mut normals: Vec<Vec<f64>> = Vec::new();
        for p in &pw[..s] {
            let img = wn.image(p).normalized();
            for r in 0..img.len() {
                normals.push(img.row(r));
            }
        }
        let h: Vec<f64> = normals
            .iter()
            .map(|a| pw[..s].iter().map(|p| sw.eval(&mt_a(p, a))).sum())
            .collect();
        let rows: Vec<nalgebra::RowDVector<f64>> = normals
            .iter()
            .map(|a| nalgebra::RowDVector::from_row_slice(a))
            .collect();
        Polytope::new(DMatrix::from_rows(&rows), nalgebra::DVector::from_vec(h)).minimal()
    } else {
        let mut acc = wn.clone();
        for p in &pw[1..s] {
            acc = acc.minkowski(&wn.image(p));
        }
        acc.minimal()
    };
    Ok((sum.scale(1.0 / (1.0 - alpha)), s, alpha))
}

/// A tightened set must keep the origin in its interior.
pub fn check_interior(
    p: &Polytope,
    i: usize,
    mode: &str,
    set: &'static str,
) -> Result<(), DesignError> {
    let pn = p.normalized();
    if let Some(r) = (0..pn.len()).find(|&r| pn.h[r] <= 1e-9) {
        return Err(DesignError::at(
            Some(i),
            Some(mode),
            set,
            format!("the set does not keep the origin in its interior (row {} has offset {:.3e}); the tube is too large for the constraints", r + 1, pn.h[r]),
        ));
    }
    match p.chebyshev() {
        Some((_, r)) if r > 1e-9 => Ok(()),
        other => Err(DesignError::at(
            Some(i),
            Some(mode),
            set,
            format!(
                "the set is empty or flat (Chebyshev radius {:?})",
                other.map(|o| o.1)
            ),
        )),
    }
}

/// Back-off of every set the QP enforces on the nominal trajectory (dE, dU,
/// X^, U^), in the units of the sets' normalized rows. The kernel accepts a QP
/// row violated by up to TOL (|a| + |b|) (`qp::Judge`; TOL = 1e-5 in f32, and
/// |a| + |b| is a few units here), so the sets it enforces lie this much inside
/// the exact Pontryagin differences and its f32 solutions keep the true
/// constraints x in X, u in U and x - x~ in E. `verify` checks the margin.
pub const QP_BACKOFF: f64 = 1e-3;

/// `set` (-) S for the support function `support` of S, less [`QP_BACKOFF`]:
/// a set the QP enforces (Eqs. 33, 34, 35d, 35e).
pub fn tightened(set: &Polytope, support: impl Fn(&[f64]) -> f64) -> Polytope {
    set.normalized()
        .tighten(|a| support(a) + QP_BACKOFF)
        .minimal()
}
/// Tubes for every (subsystem, cover set), keyed by subsystem then cover.
pub fn design_tubes(
    spec: &Spec,
    g: &Gains,
    local: &LocalModes,
    e: &[Polytope],
    eu: &[Polytope],
    progress: &dyn Progress,
) -> Result<Vec<Vec<Tube>>, DesignError> {
    let covers: Vec<Vec<Vec<usize>>> = (0..spec.subsystems.len())
        .map(|i| super::deviation::cover_sets(spec, local, i))
        .collect();
    progress.step(
        "tubes Z and tightened sets",
        covers.iter().map(|c| c.len() as u64).sum(),
    );
    let mut out = Vec::new();
    for (i, s) in spec.subsystems.iter().enumerate() {
        let f = &s.a + &s.b * &g.k[i];
        let mut tubes = Vec::new();
        for cover in &covers[i] {
            let mode = super::modes::mode_name(cover);
            let label = format!("covering neighbours {mode}");
            let w = disturbance_set(spec, i, cover, e, eu);
            let (z, terms, alpha) =
                rpi_outer(&f, &w, spec.design.rpi_epsilon, spec.design.rpi_max_terms)
                    .map_err(|m| DesignError::at(Some(i), Some(&label), "Z", m))?;
            let sz = Support::new(&z);
            let k = &g.k[i];
            let hz = |a: &[f64]| sz.eval(a);
            let hkz = |c: &[f64]| sz.eval(&mt_a(k, c));
            let de = tightened(&e[i], hz);
            let du = tightened(&eu[i], hkz);
            let xhat = tightened(&s.x, hz);
            let uhat = tightened(&s.u, hkz);
            for (set, name) in [(&de, "dE"), (&du, "dU"), (&xhat, "Xhat"), (&uhat, "Uhat")] {
                check_interior(set, i, &label, name)?;
            }
            tubes.push(Tube {
                cover: cover.clone(),
                w,
                z,
                terms,
                alpha,
                de,
                du,
                xhat,
                uhat,
            });
            progress.tick();
        }
        out.push(tubes);
    }
    progress.done();
    Ok(out)
}
