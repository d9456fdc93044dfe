//! Disturbance sets W_i^m (Eq. 31), tubes Z_i^m (RPI outer epsilon-approximation
//! of the minimal RPI set, Rakovic, Kerrigan, Kouramas, Mayne 2005) and the sets
//! derived from them: dE, dU (Eqs. 35d, 35e) and the tightened X^, U^ (Eqs. 33, 34).

use super::deviation::powers;
use super::gains::Gains;
use super::modes::LocalModes;
use super::{mt_a, Progress, Support, SET_MARGIN};
use crate::error::DesignError;
use crate::poly::{template_rpi, ImageSum, Polytope};
use crate::spec::{DesignParams, Spec};
use nalgebra::DMatrix;

/// How a tube Z was computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TubeForm {
    /// In the plane: the exact half-space form of the outer epsilon-approximation
    /// (1 - alpha)^-1 (W + F W + ... + F^(terms-1) W) of Rakovic et al. 2005.
    Exact { terms: usize, alpha: f64 },
    /// From dimension 3, or where the exact form has more than
    /// design.max_tube_rows rows: a template RPI set with rows D_0 F^k, k < blocks
    /// ([`crate::poly::template_rpi`]); `excess` is its largest relative excess
    /// over the minimal RPI set's support in the directions D_0, `capped` says
    /// the row cap (design.max_tube_rows) stopped it before rpi_epsilon.
    Template {
        blocks: usize,
        excess: f64,
        capped: bool,
    },
}

/// The sets of one (subsystem, cover set).
#[derive(Debug, Clone)]
pub struct Tube {
    pub cover: Vec<usize>,
    /// W by its support (Eq. 31): the exact set the tube is robust to.
    pub w_sum: ImageSum,
    /// W in half-space form: exact in the plane, else its outer approximation
    /// in the template directions (for reports; every check uses `w_sum`'s terms).
    pub w: Polytope,
    pub z: Polytope,
    pub form: TubeForm,
    pub de: Polytope,
    pub du: Polytope,
    pub xhat: Polytope,
    pub uhat: Polytope,
}

/// W = sum over j in cover of (A_ij E_j + B_ij E_j^u), by its support.
pub fn disturbance(
    spec: &Spec,
    i: usize,
    cover: &[usize],
    e: &[Polytope],
    eu: &[Polytope],
) -> ImageSum {
    let mut w = ImageSum::zero(spec.subsystems[i].nx());
    for &j in cover {
        if let Some(c) = spec.coupling(i, j) {
            w.add(&c.a, &e[j]);
            w.add(&c.b, &eu[j]);
        }
    }
    w
}

/// The directions D_0 whose supports of Z the design needs exactly: the
/// facets of X and E (X^ = X - Z, dE = E - Z), of K'U and K'Eu (U^, dU), and
/// the axes (so the template is bounded); unit rows, without repeats. Each
/// comes with its scale, the offset of the constraint it tightens in the
/// same units (E's, or Eu's through K, for a row of both; X's support for an
/// axis), by which the template's accuracy is measured.
pub fn tube_directions(
    x: &Polytope,
    e: &Polytope,
    u: &Polytope,
    eu: &Polytope,
    k: &DMatrix<f64>,
) -> (Vec<Vec<f64>>, Vec<f64>) {
    let n = x.dim();
    let mut out: Vec<Vec<f64>> = Vec::new();
    let mut scales: Vec<f64> = Vec::new();
    let mut push = |v: Vec<f64>, offset: f64| {
        let norm = v.iter().map(|a| a * a).sum::<f64>().sqrt();
        if norm < 1e-12 {
            return;
        }
        let v: Vec<f64> = v.iter().map(|a| a / norm).collect();
        let scale = (offset / norm).max(1e-12);
        match out
            .iter()
            .position(|o| o.iter().zip(&v).all(|(a, b)| (a - b).abs() < 1e-9))
        {
            Some(i) => scales[i] = scales[i].min(scale),
            None => {
                out.push(v);
                scales.push(scale);
            }
        }
    };
    let sx = super::Support::new(x);
    for kk in 0..n {
        for sign in [1.0, -1.0] {
            let mut v = vec![0.0; n];
            v[kk] = sign;
            let h = sx.eval(&v);
            push(v, h);
        }
    }
    for p in [x, e] {
        for r in 0..p.len() {
            push(p.row(r), p.h[r]);
        }
    }
    for p in [u, eu] {
        for r in 0..p.len() {
            push(mt_a(k, &p.row(r)), p.h[r]);
        }
    }
    (out, scales)
}

/// The tube Z of x+ = F x + w, w in W: exact in the plane ([`rpi_outer`])
/// while that has at most design.max_tube_rows rows, else (and from
/// dimension 3) a template RPI set in the directions `dirs`. `w` comes
/// relaxed by [`SET_MARGIN`] ([`disturbance_polytope`]) and the template's
/// sum gets a box of that size: Z is RPI for a W larger by SET_MARGIN in
/// every direction, so "F Z + W inside Z" holds with that margin (and a
/// subsystem without couplings gets a tube of that size, not the origin,
/// whose check would have no margin at all).
pub fn tube_set(
    f: &DMatrix<f64>,
    w_sum: &ImageSum,
    w: &Polytope,
    (dirs, scales): (&[Vec<f64>], &[f64]),
    prm: &DesignParams,
) -> Result<(Polytope, TubeForm), String> {
    if f.nrows() <= 2 {
        // the exact form of a slow F has as many edges as the sum has terms
        // (a generated 2-state plant gave 184): above the cap, the template
        let terms = RpiTerms {
            epsilon: prm.rpi_epsilon,
            max_terms: prm.rpi_max_terms,
            max_rows: prm.max_tube_rows,
        };
        if let Some((z, terms, alpha)) = rpi_outer(f, w, &terms)? {
            if z.len() <= prm.max_tube_rows {
                return Ok((z, TubeForm::Exact { terms, alpha }));
            }
        }
    }
    let n = f.nrows();
    let mut w_plus = w_sum.clone();
    w_plus.add(
        &DMatrix::identity(n, n),
        &Polytope::from_box(&vec![-SET_MARGIN; n], &vec![SET_MARGIN; n]),
    );
    let t = template_rpi(f, &w_plus, dirs, scales, prm.rpi_epsilon, prm.max_tube_rows)?;
    Ok((
        t.set,
        TubeForm::Template {
            blocks: t.blocks,
            excess: t.excess,
            capped: t.capped,
        },
    ))
}

/// W's half-space form: exact in the plane ([`disturbance_set`]), else the
/// outer approximation of `w_sum` in the directions `dirs`; either relaxed
/// by [`SET_MARGIN`] (so "W covers the coupling" has that margin).
pub fn disturbance_polytope(
    spec: &Spec,
    i: usize,
    cover: &[usize],
    e: &[Polytope],
    eu: &[Polytope],
    w_sum: &ImageSum,
    dirs: &[Vec<f64>],
) -> Polytope {
    let w = if spec.subsystems[i].nx() <= 2 {
        disturbance_set(spec, i, cover, e, eu)
    } else if w_sum.is_zero() {
        Polytope::origin(spec.subsystems[i].nx())
    } else {
        w_sum.outer(dirs).minimal()
    };
    w.relaxed(SET_MARGIN)
}

/// W = sum over j in cover of (A_ij E_j + B_ij E_j^u), in half-space form by
/// exact Minkowski sums (the plane; exponential in the dimension).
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

/// The limits of [`rpi_outer`].
#[derive(Debug, Clone, Copy)]
pub struct RpiTerms {
    /// The approximation's epsilon (design.rpi_epsilon).
    pub epsilon: f64,
    /// At most this many terms F^k W (design.rpi_max_terms).
    pub max_terms: usize,
    /// In the plane, give up (Ok(None)) when the sum has more facets than
    /// this (design.max_tube_rows): the caller takes the template instead.
    pub max_rows: usize,
}

/// Outer epsilon-approximation of the minimal RPI set of x+ = F x + w, w in W:
/// the smallest s with F^s W inside alpha W, alpha <= eps / (1 + eps), and
/// Z = (1 - alpha)^-1 (W + F W + ... + F^(s-1) W), for a W with the origin
/// in its interior. Returns (Z, s, alpha), or None in the plane when Z would
/// have more than `lim.max_rows` facets.
pub fn rpi_outer(
    f: &DMatrix<f64>,
    w: &Polytope,
    lim: &RpiTerms,
) -> Result<Option<(Polytope, usize, f64)>, String> {
    let (eps, max_terms) = (lim.epsilon, lim.max_terms);
    let n = f.nrows();
    let wn = w.normalized();
    // F^s W inside alpha W needs 0 in the interior of W: the callers' W is
    // relaxed by SET_MARGIN (disturbance_polytope), so every offset is at
    // least that; a W without room around the origin is a caller's error
    if let Some(r) = (0..wn.len()).find(|&r| wn.h[r] <= 1e-9) {
        return Err(format!(
            "W does not hold the origin in its interior (row {} has offset {:.3e}); the tube needs W relaxed first",
            r + 1,
            wn.h[r]
        ));
    }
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
        // In the plane the facet normals of a Minkowski sum are those of its
        // summands, each a facet of the sum: their number, once parallel ones
        // are merged, is the sum's facet count, known before any support.
        let mut normals: Vec<Vec<f64>> = Vec::new();
        for p in &pw[..s] {
            let img = wn.image(p).normalized();
            for r in 0..img.len() {
                let a = img.row(r);
                if !normals
                    .iter()
                    .any(|b| (a[0] - b[0]).abs() < 1e-10 && (a[1] - b[1]).abs() < 1e-10)
                {
                    normals.push(a);
                }
            }
            if normals.len() > lim.max_rows {
                return Ok(None);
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
    Ok(Some((sum.scale(1.0 / (1.0 - alpha)), s, alpha)))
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

/// `set` (-) S for the support function `support` of S, less [`QP_BACKOFF`]
/// and [`SET_MARGIN`]: a set the QP enforces (Eqs. 33, 34, 35d, 35e), whose
/// check "set + S inside the constraint, with the back-off" has SET_MARGIN.
pub fn tightened(set: &Polytope, support: impl Fn(&[f64]) -> f64) -> Polytope {
    set.normalized()
        .tighten(|a| support(a) + QP_BACKOFF + SET_MARGIN)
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
            progress.budget()?;
            let t0 = std::time::Instant::now();
            let k = &g.k[i];
            let (dirs, scales) = tube_directions(&s.x, &e[i], &s.u, &eu[i], k);
            let w_sum = disturbance(spec, i, cover, e, eu);
            let w = disturbance_polytope(spec, i, cover, e, eu, &w_sum, &dirs);
            let (z, form) = tube_set(&f, &w_sum, &w, (&dirs, &scales), &spec.design)
                .map_err(|m| DesignError::at(Some(i), Some(&label), "Z", m))?;
            let sz = Support::new(&z);
            let hz = |a: &[f64]| sz.eval(a);
            let hkz = |c: &[f64]| sz.eval(&mt_a(k, c));
            let de = tightened(&e[i], hz);
            let du = tightened(&eu[i], hkz);
            let xhat = tightened(&s.x, hz);
            let uhat = tightened(&s.u, hkz);
            for (set, name) in [(&de, "dE"), (&du, "dU"), (&xhat, "Xhat"), (&uhat, "Uhat")] {
                check_interior(set, i, &label, name)?;
            }
            progress.note(&format!(
                "subsystem {} {label}: Z {} rows ({form:?}), {:.2} s",
                i + 1,
                z.len(),
                t0.elapsed().as_secs_f64()
            ));
            tubes.push(Tube {
                cover: cover.clone(),
                w_sum,
                w,
                z,
                form,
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
