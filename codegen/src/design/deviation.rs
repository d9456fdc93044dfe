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

/// Where each scaling sits among the LP's variables: alpha_i (auto E), then
/// beta_i (auto Eu), then t, the smallest scaling.
struct Layout {
    alpha: Vec<Option<usize>>,
    beta: Vec<Option<usize>>,
    /// t's index, the number of automatic scalings.
    t: usize,
}

impl Layout {
    fn new(spec: &Spec) -> Self {
        let m = spec.subsystems.len();
        let mut alpha = vec![None; m];
        let mut beta = vec![None; m];
        let mut nv = 0;
        for (i, s) in spec.subsystems.iter().enumerate() {
            if matches!(s.e, DeviationChoice::Auto) {
                alpha[i] = Some(nv);
                nv += 1;
            }
        }
        for (i, s) in spec.subsystems.iter().enumerate() {
            if matches!(s.eu, DeviationChoice::Auto) {
                beta[i] = Some(nv);
                nv += 1;
            }
        }
        Layout { alpha, beta, t: nv }
    }

    /// The number of variables.
    fn len(&self) -> usize {
        self.t + 1
    }
}

/// The deviation sets the spec fixes: E_i, E_i^u, None where they are automatic.
struct Fixed {
    e: Vec<Option<Polytope>>,
    eu: Vec<Option<Polytope>>,
}

impl Fixed {
    fn new(spec: &Spec) -> Self {
        let fixed = |c: &DeviationChoice, shape: &Polytope| match c {
            DeviationChoice::Set(p) => Some(p.clone()),
            DeviationChoice::Scale(s) => Some(shape.scale(*s)),
            DeviationChoice::Auto => None,
        };
        Fixed {
            e: spec.subsystems.iter().map(|s| fixed(&s.e, &s.x)).collect(),
            eu: spec.subsystems.iter().map(|s| fixed(&s.eu, &s.u)).collect(),
        }
    }
}

/// An affine function of the LP's variables: (coefficients, constant).
type Affine = (Vec<f64>, f64);

/// The LP's rows a'x <= b, in the variables of [`Layout`].
#[derive(Default)]
struct Rows {
    a: Vec<Vec<f64>>,
    b: Vec<f64>,
}

impl Rows {
    fn push(&mut self, coef: Vec<f64>, b: f64) {
        self.a.push(coef);
        self.b.push(b);
    }
}

/// The rows of "the support of the tube term in each facet direction a of
/// `shape` is at most `factor` h_a", times the scaling variable `scale` when
/// the set is scaled (else its fixed size): `support(a)` is the term's affine
/// support in the LP's variables.
fn inside_rows(
    shape: &Polytope,
    factor: f64,
    scale: Option<usize>,
    support: &dyn Fn(&[f64]) -> Affine,
    rows: &mut Rows,
) {
    for r in 0..shape.len() {
        let (mut coef, cst) = support(&shape.row(r));
        let b = match scale {
            Some(v) => {
                coef[v] -= factor * shape.h[r];
                -cst
            }
            None => factor * shape.h[r] - cst,
        };
        rows.push(coef, b);
    }
}

/// What the tube rows of the LP read: the supports of X_j, U_j and of the
/// fixed E_j, E_j^u.
struct TubeTerms<'a> {
    spec: &'a Spec,
    g: &'a Gains,
    vars: &'a Layout,
    fixed: &'a Fixed,
    sx: Vec<Support>,
    su: Vec<Support>,
    sfe: Vec<Option<Support>>,
    sfu: Vec<Option<Support>>,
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
    let vars = Layout::new(spec);
    let fixed = Fixed::new(spec);
    if vars.t == 0 {
        return Ok((
            fixed.e.into_iter().flatten().collect(),
            fixed.eu.into_iter().flatten().collect(),
        ));
    }
    let terms = TubeTerms::new(spec, g, &vars, &fixed);
    let mut rows = Rows::default();
    for i in 0..spec.subsystems.len() {
        terms.tube_rows(local, i, &mut rows);
    }
    scaling_bounds(&vars, &mut rows);
    let x = solve_scalings(&vars, &rows)?;
    Ok(scaled_sets(spec, &vars, &fixed, &x, scale))
}

impl<'a> TubeTerms<'a> {
    fn new(spec: &'a Spec, g: &'a Gains, vars: &'a Layout, fixed: &'a Fixed) -> Self {
        let sx: Vec<Support> = spec.subsystems.iter().map(|s| Support::new(&s.x)).collect();
        let su: Vec<Support> = spec.subsystems.iter().map(|s| Support::new(&s.u)).collect();
        let sfe: Vec<Option<Support>> = fixed
            .e
            .iter()
            .map(|p| p.as_ref().map(Support::new))
            .collect();
        let sfu: Vec<Option<Support>> = fixed
            .eu
            .iter()
            .map(|p| p.as_ref().map(Support::new))
            .collect();
        TubeTerms {
            spec,
            g,
            vars,
            fixed,
            sx,
            su,
            sfe,
            sfu,
        }
    }

    /// The rows of subsystem i's tubes, one per cover set.
    fn tube_rows(&self, local: &LocalModes, i: usize, rows: &mut Rows) {
        let s = &self.spec.subsystems[i];
        let f = &s.a + &s.b * &self.g.k[i];
        let pw = powers(&f, self.spec.design.rpi_max_terms);
        for cover in cover_sets(self.spec, local, i) {
            let hz = |a: &[f64]| self.tube_support(i, &cover, &pw, a);
            self.state_rows(i, &hz, rows);
            self.input_rows(i, &hz, rows);
        }
    }

    /// h_Z(a) of subsystem i's tube over `cover`, the sum truncated at the
    /// powers `pw` of F_ii, as (coefficients on the variables, constant).
    fn tube_support(&self, i: usize, cover: &[usize], pw: &[DMatrix<f64>], a: &[f64]) -> Affine {
        let vars = self.vars;
        let mut coef = vec![0.0; vars.len()];
        let mut cst = 0.0;
        for p in pw {
            let fa = mt_a(p, a);
            for &j in cover {
                let Some(c) = self.spec.coupling(i, j) else {
                    continue;
                };
                let ax = mt_a(&c.a, &fa);
                let bx = mt_a(&c.b, &fa);
                if c.a.iter().any(|v| *v != 0.0) {
                    match (&self.sfe[j], vars.alpha[j]) {
                        (Some(se), _) => cst += se.eval(&ax),
                        (None, Some(v)) => coef[v] += self.sx[j].eval(&ax),
                        (None, None) => {}
                    }
                }
                if c.b.iter().any(|v| *v != 0.0) {
                    match (&self.sfu[j], vars.beta[j]) {
                        (Some(se), _) => cst += se.eval(&bx),
                        (None, Some(v)) => coef[v] += self.su[j].eval(&bx),
                        (None, None) => {}
                    }
                }
            }
        }
        let k = 1.0 + RPI_SLACK;
        (coef.iter().map(|c| c * k).collect(), cst * k)
    }

    /// (a) Z inside (1 - margin) E_i, (c) Z takes at most a share of X_i.
    fn state_rows(&self, i: usize, hz: &dyn Fn(&[f64]) -> Affine, rows: &mut Rows) {
        let prm = &self.spec.design;
        let xs = self.spec.subsystems[i].x.normalized();
        let e_shape = self.fixed.e[i]
            .as_ref()
            .map(|p| p.normalized())
            .unwrap_or_else(|| xs.clone());
        let margin = 1.0 - prm.deviation_margin;
        inside_rows(&e_shape, margin, self.vars.alpha[i], &|a| hz(a), rows);
        inside_rows(&xs, prm.max_state_tightening, None, &|a| hz(a), rows);
    }

    /// (b) K Z inside (1 - margin) E^u_i, (d) K Z takes at most a share of U_i.
    fn input_rows(&self, i: usize, hz: &dyn Fn(&[f64]) -> Affine, rows: &mut Rows) {
        let prm = &self.spec.design;
        let k = &self.g.k[i];
        let us = self.spec.subsystems[i].u.normalized();
        let eu_shape = self.fixed.eu[i]
            .as_ref()
            .map(|p| p.normalized())
            .unwrap_or_else(|| us.clone());
        let margin = 1.0 - prm.deviation_margin;
        let hkz = |a: &[f64]| hz(&mt_a(k, a));
        inside_rows(&eu_shape, margin, self.vars.beta[i], &hkz, rows);
        inside_rows(&us, prm.max_input_tightening, None, &hkz, rows);
    }
}

/// t <= scaling <= 1 for every automatic scaling.
fn scaling_bounds(vars: &Layout, rows: &mut Rows) {
    let t_var = vars.t;
    for v in 0..t_var {
        let mut r = vec![0.0; vars.len()];
        r[v] = 1.0;
        rows.push(r.clone(), 1.0);
        r[v] = -1.0;
        r[t_var] = 1.0;
        rows.push(r, 0.0);
    }
}

/// The LP's maximizer: the largest smallest scaling t (with a small reward
/// on every scaling), an error unless t is positive.
fn solve_scalings(vars: &Layout, rows: &Rows) -> Result<Vec<f64>, DesignError> {
    let (nv, t_var) = (vars.len(), vars.t);
    let a = DMatrix::from_fn(rows.a.len(), nv, |r, c| rows.a[r][c]);
    let mut c = vec![1e-3; nv];
    c[t_var] = 1.0;
    let res = maximize(&c, &a, &rows.b, None);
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
    Ok(res.x)
}

/// E_i and E_i^u: the fixed sets, and X_i, U_i scaled by the LP's scalings
/// (at most 1) times `scale`.
fn scaled_sets(
    spec: &Spec,
    vars: &Layout,
    fixed: &Fixed,
    x: &[f64],
    scale: f64,
) -> (Vec<Polytope>, Vec<Polytope>) {
    let mut e = Vec::new();
    let mut eu = Vec::new();
    for (i, s) in spec.subsystems.iter().enumerate() {
        e.push(match (&fixed.e[i], vars.alpha[i]) {
            (Some(p), _) => p.clone(),
            (None, Some(v)) => s.x.scale(x[v].min(1.0) * scale),
            (None, None) => unreachable_set(&s.x),
        });
        eu.push(match (&fixed.eu[i], vars.beta[i]) {
            (Some(p), _) => p.clone(),
            (None, Some(v)) => s.u.scale(x[v].min(1.0) * scale),
            (None, None) => unreachable_set(&s.u),
        });
    }
    (e, eu)
}

/// Every subsystem has either a fixed or an automatic set; this is never reached,
/// but returns the constraint set itself rather than panicking.
fn unreachable_set(p: &Polytope) -> Polytope {
    p.clone()
}
