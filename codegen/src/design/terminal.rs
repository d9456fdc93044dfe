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
use super::modes::{mode_name, LocalModes};
use super::tube::{check_interior, Tube};
use super::{mt_a, ModeDesign, Progress, SubsystemDesign, Support, SET_MARGIN};
use crate::error::DesignError;
use crate::lp::{maximize, LpStatus};
use crate::poly::{fourier_motzkin, template_invariant_inner, Polytope};
use crate::spec::Spec;
use nalgebra::{DMatrix, DVector};
use std::time::Instant;

/// Tolerance of the switch-RCI fixed point: Omega^(k+1) (inside Omega^k by
/// construction) is taken as equal to Omega^k when Omega^k sticks out of it by
/// at most this (per unit row). The LPs' own error is about 1e-9, so a tighter
/// value can leave a converged iteration running (the ring of 4 with one tube
/// per subsystem sat at a margin of -1.05e-9 forever); `verify` checks the
/// result's invariance independently.
const RCI_TOL: f64 = 1e-8;

/// The tube index of each local mode of subsystem i.
fn tube_of_mode(spec: &Spec, local: &LocalModes, tubes: &[Tube], i: usize) -> Vec<usize> {
    local.sets[i]
        .iter()
        .map(|_| {
            let cover = super::modes::tube_cover(spec, i);
            tubes.iter().position(|t| t.cover == cover).unwrap_or(0)
        })
        .collect()
}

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

/// The subsystem-local data of the terminal-law operators of subsystem i.
struct LawOps<'a> {
    f: DMatrix<f64>,
    /// The reference bound R, as emitted.
    r: Polytope,
    /// R shrunk by [`SET_MARGIN`]: where Xf and T are kept ("Xf inside R",
    /// and every intermediate state of "T reaches T within d steps", with
    /// that margin).
    r_in: Polytope,
    /// Per local mode: (A_ij + B_ij K_j) of each active neighbour j.
    gains_to: Vec<Vec<(usize, DMatrix<f64>)>>,
    /// Supports of every subsystem's R_j (one per tube).
    sr: &'a [Vec<Support>],
}

impl LawOps<'_> {
    fn hd(&self, mode: usize, a: &[f64]) -> f64 {
        self.gains_to[mode]
            .iter()
            .map(|(j, mj)| {
                let aj = mt_a(mj, a);
                self.sr[*j]
                    .iter()
                    .map(|sp| sp.eval(&aj))
                    .fold(f64::NEG_INFINITY, f64::max)
            })
            .sum()
    }
    /// Pre aiming at `s` shrunk by [`SET_MARGIN`]: a fixed point of the
    /// iterations is then invariant with that margin, whatever the
    /// iteration's own stopping tolerance (RCI_TOL, a hundredth of it).
    fn pre(&self, mode: usize, s: &Polytope) -> Polytope {
        law_pre(
            &self.f,
            s,
            &|a: &[f64]| self.hd(mode, a) + SET_MARGIN,
            &self.r_in,
        )
    }
    /// Pre_mode^steps(s).
    fn pre_n(&self, mode: usize, s: &Polytope, steps: usize) -> Polytope {
        let mut r = s.clone();
        for _ in 0..steps {
            r = self.pre(mode, &r);
        }
        r
    }
}

fn with_iteration(e: DesignError, what: &str, k: usize) -> DesignError {
    match e {
        DesignError::Infeasible {
            subsystem,
            mode,
            set,
            message,
        } => DesignError::Infeasible {
            subsystem,
            mode,
            set,
            message: format!("{what} iteration {k}: {message}"),
        },
        other => other,
    }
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
    let mut best: Option<(f64, Vec<SubsystemDesign>)> = None;
    let mut last_err = None;
    for rho in candidates {
        progress.budget()?;
        let r_sets: Vec<Vec<Polytope>> = full
            .iter()
            .zip(&rho)
            .map(|(v, r)| v.iter().map(|p| p.scale(*r)).collect())
            .collect();
        match terminal_with(spec, g, local, e, eu, &tubes, &rho, r_sets, progress) {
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

#[allow(clippy::too_many_arguments)]
#[allow(clippy::needless_range_loop)]
fn terminal_with(
    spec: &Spec,
    g: &Gains,
    local: &LocalModes,
    e: &[Polytope],
    eu: &[Polytope],
    tubes: &[Vec<Tube>],
    rho: &[f64],
    r_sets: Vec<Vec<Polytope>>,
    progress: &dyn Progress,
) -> Result<Vec<SubsystemDesign>, DesignError> {
    let m = spec.subsystems.len();
    let d = spec.dwell_time;
    let cap = spec.design.rci_max_iterations;
    // the support of R_j: the largest over its tubes' sets (one tube in DSwMPC)
    let sr: Vec<Vec<Support>> = r_sets
        .iter()
        .map(|v| v.iter().map(Support::new).collect())
        .collect();
    // The subsystems' sets are independent given the reference bounds: one
    // worker per core, each a contiguous run of subsystems, results in order
    // (the same sets on any number of threads). A worker sees the budget only
    // as a deadline; the full budget error is made here, after the join.
    let deadline = progress.deadline();
    let over = || deadline.is_some_and(|dl| Instant::now() > dl);
    let one = |i: usize| -> Result<(SubsystemDesign, Vec<String>), DesignError> {
        let mut notes: Vec<String> = Vec::new();
        let started = Instant::now();
        let s = &spec.subsystems[i];
        let tom = tube_of_mode(spec, local, &tubes[i], i);
        let nmodes = local.sets[i].len();
        let names: Vec<String> = local.sets[i].iter().map(|n| mode_name(n)).collect();
        let ops: Vec<LawOps> = (0..tubes[i].len())
            .map(|ti| LawOps {
                f: &s.a + &s.b * &g.k[i],
                r: r_sets[i][ti].clone(),
                r_in: r_sets[i][ti].shrunk(SET_MARGIN).minimal(),
                gains_to: local.sets[i]
                    .iter()
                    .map(|n| {
                        n.iter()
                            .map(|&j| (j, coupled_gain(spec, g, i, j)))
                            .collect()
                    })
                    .collect(),
                sr: &sr,
            })
            .collect();
        let op = |k: usize| &ops[tom[k]];
        // Xf^m: the maximal robust positively invariant set of mode m inside R_i
        let mut xf = Vec::new();
        let mut xf_iterations = Vec::new();
        let mut xf_capped = Vec::new();
        let row_cap = spec.design.max_set_rows;
        for k in 0..nmodes {
            let mut omega = op(k).r_in.clone();
            let mut it = 0;
            let mut capped = false;
            loop {
                it += 1;
                if over() {
                    return Err(budget_marker());
                }
                if it > cap {
                    return Err(DesignError::at(
                        Some(i),
                        Some(&names[k]),
                        "Xf",
                        format!("the invariant-set iteration did not converge in {cap} iterations (design.rci_max_iterations)"),
                    ));
                }
                let next = omega.intersect(&op(k).pre(k, &omega)).minimal();
                check_interior(&next, i, &names[k], "Xf")
                    .map_err(|e| with_iteration(e, "invariant-set", it))?;
                if next.len() > row_cap {
                    // the exact set needs more rows than the cap: a sound inner
                    // approximation, invariant by its multiplier certificate
                    let hd = |a: &[f64]| op(k).hd(k, a) + SET_MARGIN;
                    let inner =
                        template_invariant_inner(&op(k).f, &hd, &omega).ok_or_else(
                            || {
                                DesignError::at(
                                    Some(i),
                                    Some(&names[k]),
                                    "Xf",
                                    format!("the invariant set needs more than {row_cap} rows at iteration {it}, and no set with the rows of iteration {} is certified invariant (raise design.max_set_rows)", it - 1),
                                )
                            },
                        )?;
                    check_interior(&inner, i, &names[k], "Xf")?;
                    notes.push(format!(
                        "subsystem {} mode {}: Xf would exceed {row_cap} rows at iteration {it}: template inner set of {} rows",
                        i + 1,
                        names[k],
                        inner.len()
                    ));
                    omega = inner;
                    capped = true;
                    break;
                }
                let same = next.containment_margin(&omega) >= -RCI_TOL;
                omega = next;
                if same {
                    break;
                }
            }
            xf.push(omega);
            xf_iterations.push(it);
            xf_capped.push(capped);
        }
        // T^m by Fig. 1, started from Omega^0 = Xf^m shrunk by SET_MARGIN
        // (so "T inside Xf" has that margin where the iteration keeps Omega^0)
        let mut omega: Vec<Polytope> = xf.iter().map(|x| x.shrunk(SET_MARGIN).minimal()).collect();
        let mut last_change = vec![0usize; nmodes];
        let mut iterations = 0;
        loop {
            iterations += 1;
            if over() {
                return Err(budget_marker());
            }
            if iterations > cap {
                return Err(DesignError::at(
                    Some(i),
                    None,
                    "T",
                    format!("the switch-RCI algorithm did not converge in {cap} iterations (design.rci_max_iterations)"),
                ));
            }
            let reach: Vec<Polytope> = (0..nmodes).map(|j| op(j).pre_n(j, &omega[j], d)).collect();
            let mut next = Vec::new();
            for k in 0..nmodes {
                let mut set = omega[k].intersect(&op(k).pre(k, &omega[k]));
                for &(from, to) in &local.transitions[i] {
                    if from == k {
                        set = set.intersect(&reach[to]);
                    }
                }
                let set = set.minimal();
                check_interior(&set, i, &names[k], "T")
                    .map_err(|e| with_iteration(e, "switch-RCI", iterations))?;
                if set.len() > row_cap {
                    return Err(DesignError::at(
                        Some(i),
                        Some(&names[k]),
                        "T",
                        format!("switch-RCI iteration {iterations}: T needs {} rows, more than design.max_set_rows = {row_cap} (raise it)", set.len()),
                    ));
                }
                next.push(set);
            }
            let mut same = true;
            for k in 0..nmodes {
                if next[k].containment_margin(&omega[k]) < -RCI_TOL {
                    same = false;
                    last_change[k] = iterations;
                }
            }
            omega = next;
            if same {
                break;
            }
        }
        let modes = (0..nmodes)
            .map(|k| {
                let t = &tubes[i][tom[k]];
                ModeDesign {
                    name: names[k].clone(),
                    topologies: (0..spec.topologies.len())
                        .filter(|&tp| local.of_topology[i][tp] == k)
                        .collect(),
                    active: local.sets[i][k].clone(),
                    cover: t.cover.clone(),
                    w_sum: t.w_sum.clone(),
                    w: t.w.clone(),
                    z: t.z.clone(),
                    z_form: t.form,
                    de: t.de.clone(),
                    du: t.du.clone(),
                    xhat: t.xhat.clone(),
                    uhat: t.uhat.clone(),
                    law: op(k).r.clone(),
                    xf: xf[k].clone(),
                    xf_iterations: xf_iterations[k],
                    xf_capped: xf_capped[k],
                    t: omega[k].clone(),
                    t_shrunk_until: last_change[k],
                }
            })
            .collect();
        let sd = SubsystemDesign {
            k: g.k[i].clone(),
            p: g.p[i].clone(),
            e: e[i].clone(),
            eu: eu[i].clone(),
            modes,
            mode_of_topology: local.of_topology[i].clone(),
            transitions: local.transitions[i].clone(),
            rci_iterations: iterations,
            reference_scale: rho[i],
        };
        notes.push(format!(
            "subsystem {}: Xf in {:?} iterations, T in {} (Fig. 1), {:.2} s",
            i + 1,
            xf_iterations,
            iterations,
            started.elapsed().as_secs_f64()
        ));
        Ok((sd, notes))
    };
    let indices: Vec<usize> = (0..m).collect();
    let results = crate::parallel::map_ordered(&indices, &|&i| one(i));
    let mut out = Vec::with_capacity(m);
    for r in results {
        match r {
            Ok((sd, notes)) => {
                for n in notes {
                    progress.note(&n);
                }
                out.push(sd);
            }
            Err(DesignError::Budget { .. }) => {
                progress.budget()?;
                return Err(budget_marker());
            }
            Err(e) => return Err(e),
        }
    }
    Ok(out)
}

/// What a worker returns when the deadline passed (replaced by the full
/// [`Progress::budget`] error after the join).
fn budget_marker() -> DesignError {
    DesignError::Budget {
        phase: "terminal sets".into(),
        elapsed: 0.0,
        limit: 0.0,
        hint: String::new(),
    }
}
