//! Terminal sets Xf_i^m and the switch-robust terminal sets T_i^m of Eq. 35g,
//! per subsystem and local mode, by the paper's Fig. 1 started from
//! Omega^0 = Xf^m (Section 5).
//!
//! Everything here runs the *terminal law* u = K_i x of the nominal subsystem
//! (Eq. 32) with the neighbours' reference terms as a bounded input:
//!
//! - R_i = X^_i intersected with {x : K_i x in U^_i}: where the terminal law keeps
//!   the tightened constraints (35f).
//! - D_i^m = sum_{j in N_i^m} (A_ij + B_ij K_j) R_j: the reference terms of mode m
//!   when every neighbour's reference lies in its R_j. A reference entry is
//!   either the terminal state of an earlier plan (inside T_j, inside R_j) or,
//!   right after a topology switch, a state of the re-planned coupled
//!   terminal-law trajectory, which stays in R_j by the induction of
//!   docs/notes.md ("Recursive feasibility"; that note also says which part of
//!   the re-plan the kernel runs today).
//! - Pre_m(S) = {x in R_i : F_ii x + D_i^m inside S}, F_ii = A_ii + B_ii K_i: a
//!   preimage under F_ii of S tightened by the support of D (no projection).
//! - Xf_i^m: the maximal robust positively invariant set of mode m inside R_i
//!   (Omega <- Omega intersected with Pre_m(Omega) until it stops changing). It
//!   is mode m's own terminal region and need not be invariant in other modes.
//! - T_i^m by Fig. 1: Omega_m <- Omega_m intersected with Pre_m(Omega_m) and with
//!   Pre_{m'}^d(Omega_{m'}) for every local transition (m, m'). Pre^d keeps every
//!   intermediate state in R_i, so from T_i^m the terminal law of the new mode
//!   reaches T_i^{m'} within the dwell time d while keeping X^ and U^.
//!
//! Why the terminal law and not "some u": the shifted candidate's last input is
//! u~(t+N) + (something in dU) with u~(t+N) = K x^(N|t) (the reference
//! convention), and the re-plan at a switch that these sets certify is the
//! coupled terminal-law trajectory; both run u = K x. `verify` checks exactly
//! these conditions by LPs on the emitted sets.

use super::gains::Gains;
use super::modes::LocalModes;
use super::terminal_sets::{terminal_with, TerminalInputs};
use super::tube::Tube;
use super::{mt_a, Progress, SubsystemDesign, Support, SET_MARGIN};
use crate::error::DesignError;
use crate::lp::{maximize, LpStatus};
use crate::poly::{fourier_motzkin, Polytope};
use crate::spec::Spec;
use nalgebra::{DMatrix, DVector};

/// (A_ij + B_ij K_j): how neighbour j's nominal state enters i under the terminal law.
pub fn coupled_gain(spec: &Spec, g: &Gains, i: usize, j: usize) -> DMatrix<f64> {
    match spec.coupling(i, j) {
        Some(c) => &c.a + &c.b * &g.k[j],
        None => DMatrix::zeros(spec.subsystems[i].nx(), spec.subsystems[j].nx()),
    }
}

/// Pre_m(S) = {x in X^ : exists u in U^, A x + B u + D inside S} (D by its support).
pub fn pre(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    s: &Polytope,
    hd: &dyn Fn(&[f64]) -> f64,
    xhat: &Polytope,
    uhat: &Polytope,
) -> Polytope {
    let (n, m) = (a.nrows(), b.ncols());
    let s = s.normalized();
    let rows = s.len() + xhat.len() + uhat.len();
    let mut hm = DMatrix::zeros(rows, n + m);
    let mut h = DVector::zeros(rows);
    hm.view_mut((0, 0), (s.len(), n)).copy_from(&(&s.hm * a));
    hm.view_mut((0, n), (s.len(), m)).copy_from(&(&s.hm * b));
    for r in 0..s.len() {
        h[r] = s.h[r] - hd(&s.row(r));
    }
    hm.view_mut((s.len(), 0), (xhat.len(), n))
        .copy_from(&xhat.hm);
    h.rows_mut(s.len(), xhat.len()).copy_from(&xhat.h);
    hm.view_mut((s.len() + xhat.len(), n), (uhat.len(), m))
        .copy_from(&uhat.hm);
    h.rows_mut(s.len() + xhat.len(), uhat.len())
        .copy_from(&uhat.h);
    fourier_motzkin(&Polytope::new(hm, h), n)
}

/// R_i = X^_i intersected with {x : K_i x in U^_i}, both shrunk by
/// [`SET_MARGIN`] (so "R inside X^" and "K R inside U^" have that margin).
pub fn law_set(t: &Tube, k: &DMatrix<f64>) -> Polytope {
    t.xhat
        .shrunk(SET_MARGIN)
        .intersect(&t.uhat.shrunk(SET_MARGIN).preimage(k))
        .minimal()
}

/// Pre(S) = {x in R : F x + D inside S}, D given by its support `hd`.
pub fn law_pre(
    f: &DMatrix<f64>,
    s: &Polytope,
    hd: &dyn Fn(&[f64]) -> f64,
    r: &Polytope,
) -> Polytope {
    s.normalized()
        .tighten(hd)
        .preimage(f)
        .intersect(r)
        .minimal()
}

/// Margins of the small-gain LP of [`reference_scalings`] that the design tries.
const SMALL_GAIN_MARGINS: [f64; 4] = [0.15, 0.35, 0.55, 0.75];

/// Per-subsystem scalings rho_i of the reference bound R_i = rho_i R_i^1
/// (R_i^1 = X^_i intersected with {x : K_i x in U^_i}) such that the minimal
/// robust invariant set of F_ii under the reference terms of every possible
/// neighbour, sum_k F_ii^k sum_j (A_ij + B_ij K_j) R_j, lies in (1 - margin) R_i.
/// Supports scale linearly, so this is an LP in rho (maximize sum rho, rho <= 1);
/// it is only a heuristic for where Xf can exist: the invariant-set recursion
/// decides, and `verify` checks the result.
fn reference_scalings(spec: &Spec, g: &Gains, full: &[Polytope], margin: f64) -> Option<Vec<f64>> {
    let m = spec.subsystems.len();
    let sup: Vec<Support> = full.iter().map(Support::new).collect();
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for i in 0..m {
        let s = &spec.subsystems[i];
        let f = &s.a + &s.b * &g.k[i];
        let r = full[i].normalized();
        let gains: Vec<(usize, DMatrix<f64>)> = spec.possible_neighbors[i]
            .iter()
            .map(|&j| (j, coupled_gain(spec, g, i, j)))
            .collect();
        for row in 0..r.len() {
            let mut a = r.row(row);
            let mut coef = vec![0.0; m];
            // sum_k h_D((F^k)' a) until the terms vanish (F_ii is Schur)
            for _ in 0..200 {
                let mut term = 0.0;
                for (j, c) in &gains {
                    let v = sup[*j].eval(&mt_a(c, &a));
                    coef[*j] += v;
                    term += v.abs();
                }
                a = mt_a(&f, &a);
                if term < 1e-12 {
                    break;
                }
            }
            coef[i] -= (1.0 - margin) * r.h[row];
            rows.push(coef);
        }
    }
    for i in 0..m {
        let mut up = vec![0.0; m];
        up[i] = 1.0;
        rows.push(up.clone());
        let mut low = vec![0.0; m];
        low[i] = -1.0;
        rows.push(low);
    }
    let nrows = rows.len();
    let mut rhs = vec![0.0; nrows - 2 * m];
    for _ in 0..m {
        rhs.push(1.0);
        rhs.push(-1e-3);
    }
    let a = DMatrix::from_fn(nrows, m, |r, c| rows[r][c]);
    let res = maximize(&vec![1.0; m], &a, &rhs, None);
    (res.status == LpStatus::Optimal).then(|| res.x.iter().map(|v| v.clamp(1e-3, 1.0)).collect())
}

/// Design Xf and T for each candidate reference bound (R_i^1 itself, and the
/// small-gain scalings for a few margins) and keep the one whose terminal sets
/// are largest: the sum over subsystems and modes of the Chebyshev radius of T
/// relative to that of R_i^1.
pub fn design_terminal(
    spec: &Spec,
    g: &Gains,
    local: &LocalModes,
    e: &[Polytope],
    eu: &[Polytope],
    tubes: Vec<Vec<Tube>>,
    progress: &dyn Progress,
) -> Result<Vec<SubsystemDesign>, DesignError> {
    let m = spec.subsystems.len();
    let full: Vec<Vec<Polytope>> = (0..m)
        .map(|i| tubes[i].iter().map(|t| law_set(t, &g.k[i])).collect())
        .collect();
    let radius = |p: &Polytope| p.chebyshev().map_or(0.0, |(_, r)| r);
    let full_r: Vec<f64> = full.iter().map(|v| radius(&v[0]).max(1e-12)).collect();
    let firsts: Vec<Polytope> = full.iter().map(|v| v[0].clone()).collect();
    let mut candidates = vec![vec![1.0; m]];
    for margin in SMALL_GAIN_MARGINS {
        if let Some(rho) = reference_scalings(spec, g, &firsts, margin) {
            if !candidates
                .iter()
                .any(|c| c.iter().zip(&rho).all(|(a, b)| (a - b).abs() < 1e-6))
            {
                candidates.push(rho);
            }
        }
    }
    progress.step(
        "terminal sets Xf and switch-robust sets T (Fig. 1)",
        candidates.len() as u64,
    );
    let inputs = TerminalInputs {
        spec,
        g,
        local,
        e,
        eu,
        tubes: &tubes,
    };
    let mut best: Option<(f64, Vec<SubsystemDesign>)> = None;
    let mut last_err = None;
    for rho in candidates {
        progress.budget()?;
        let r_sets: Vec<Vec<Polytope>> = full
            .iter()
            .zip(&rho)
            .map(|(v, r)| v.iter().map(|p| p.scale(*r)).collect())
            .collect();
        match terminal_with(&inputs, &rho, &r_sets, progress) {
            Ok(subs) => {
                let score: f64 = subs
                    .iter()
                    .enumerate()
                    .map(|(i, sd)| {
                        sd.modes
                            .iter()
                            .map(|md| radius(&md.t) / full_r[i])
                            .sum::<f64>()
                    })
                    .sum();
                progress.note(&format!(
                    "reference bound rho = {}: terminal-set score {score:.4}",
                    show_rho(&rho)
                ));
                if best.as_ref().is_none_or(|b| score > b.0) {
                    best = Some((score, subs));
                }
            }
            Err(err @ DesignError::Budget { .. }) => return Err(err),
            Err(err) => {
                progress.note(&format!("reference bound rho = {}: {err}", show_rho(&rho)));
                last_err = Some(err);
            }
        }
        progress.tick();
    }
    progress.done();
    match best {
        Some((_, subs)) => Ok(subs),
        None => Err(last_err
            .unwrap_or_else(|| DesignError::at(None, None, "T", "no reference bound tried"))),
    }
}

/// The reference scalings for a progress line: all of them for a small
/// plant, a summary for a large one.
fn show_rho(rho: &[f64]) -> String {
    if rho.len() <= 8 {
        return format!("{rho:.3?}");
    }
    let below = rho.iter().filter(|r| **r < 1.0).count();
    let min = rho.iter().copied().fold(f64::INFINITY, f64::min);
    format!("{below} of {} below 1, smallest {min:.3}", rho.len())
}
