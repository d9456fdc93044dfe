//! Independent checks of every designed set.
//!
//! The design computes supports by vertex enumeration and projections by
//! Fourier-Motzkin; these checks use neither: every support function here is an
//! LP (Clarabel) on the emitted half-space form, and every "there is an input"
//! condition is an LP per vertex. A check passes when its margin (the smallest
//! slack, in the units of the normalized constraint rows) is at least
//! [`MIN_MARGIN`], a positive amount: the design builds every set with
//! [`crate::design::SET_MARGIN`] of slack, ten times as much, so a verdict
//! never rests on the LPs' tolerance.

use crate::design::gains::collective;
use crate::design::tube::QP_BACKOFF;
use crate::design::{mt_a, Design};
use crate::linalg::{block_diag, spectral_radius};
use crate::poly::Polytope;
use nalgebra::DMatrix;
use std::collections::HashMap;

pub mod dwell;
pub mod stability;

/// The margin every check must have (units of normalized rows; for the
/// eigenvalue checks, of the matrices' entries).
pub const MIN_MARGIN: f64 = 1e-7;

/// How far the tables' f_map may be from the gradient found by simulation,
/// relative to its largest entry: both are f64 sums of a few hundred
/// products (errors near 1e-16 on the paper's examples), so an error near
/// this is a wrong table. The check's margin is the share of it left,
/// 1 - error / F_MAP_TOL.
pub const F_MAP_TOL: f64 = 1e-10;

#[derive(Debug, Clone)]
pub struct Check {
    /// 0-based subsystem, if local.
    pub subsystem: Option<usize>,
    pub mode: Option<String>,
    /// What is checked, for example "Z is RPI: F Z + W inside Z".
    pub name: String,
    pub margin: f64,
}

impl Check {
    pub fn passed(&self) -> bool {
        self.margin >= MIN_MARGIN
    }
}

/// min over facets (a, b) of `outer` of b - sum_k h_{P_k}(M_k' a): the margin of
/// "sum_k M_k P_k inside outer". Every support is an LP.
fn sum_inside(outer: &Polytope, parts: &[(&DMatrix<f64>, &Polytope)]) -> f64 {
    let o = outer.normalized();
    (0..o.len())
        .map(|r| {
            let a = o.row(r);
            o.h[r]
                - parts
                    .iter()
                    .map(|(m, p)| p.support(&mt_a(m, &a)))
                    .sum::<f64>()
        })
        .fold(f64::INFINITY, f64::min)
}

/// `a` followed by `b`: a sum's terms, for [`sum_inside`].
fn with<'a>(
    a: &[(&'a DMatrix<f64>, &'a Polytope)],
    b: &[(&'a DMatrix<f64>, &'a Polytope)],
) -> Vec<(&'a DMatrix<f64>, &'a Polytope)> {
    a.iter().chain(b).copied().collect()
}

/// Smallest offset of the normalized rows: > 0 iff the origin is interior.
fn origin_margin(p: &Polytope) -> f64 {
    let n = p.normalized();
    n.h.iter().copied().fold(f64::INFINITY, f64::min)
}

/// Margin of "sum_k M_k P_k + D_R^mode inside outer", with D_R the support of
/// sum_{j active} (A_ij + B_ij K_j) R_j.
fn robust_step_margin(
    outer: &Polytope,
    parts: &[(&DMatrix<f64>, &Polytope)],
    active: &[usize],
    coupled: &dyn Fn(usize, usize) -> DMatrix<f64>,
    i: usize,
    h_r: &mut dyn FnMut(usize, &[f64]) -> f64,
) -> f64 {
    let o = outer.normalized();
    let mut margin = f64::INFINITY;
    for r in 0..o.len() {
        let a = o.row(r);
        let mut lhs: f64 = parts.iter().map(|(m, p)| p.support(&mt_a(m, &a))).sum();
        for &j in active {
            lhs += h_r(j, &mt_a(&coupled(i, j), &a));
        }
        margin = margin.min(o.h[r] - lhs);
    }
    margin
}

fn push(out: &mut Vec<Check>, i: Option<usize>, mode: Option<&str>, name: &str, margin: f64) {
    out.push(Check {
        subsystem: i,
        mode: mode.map(str::to_string),
        name: name.to_string(),
        margin,
    });
}

/// Run every check on a design.
#[allow(clippy::needless_range_loop)]
pub fn verify(d: &Design) -> Vec<Check> {
    let spec = &d.spec;
    let msub = spec.subsystems.len();
    let mut out = Vec::new();
    let id = |n: usize| DMatrix::<f64>::identity(n, n);
    // Assumption 1 and the Lyapunov inequality, by eigenvalues
    let k: Vec<DMatrix<f64>> = d.subsystems.iter().map(|s| s.k.clone()).collect();
    let kbig = block_diag(&k);
    let pbig = block_diag(&d.subsystems.iter().map(|s| s.p.clone()).collect::<Vec<_>>());
    let qbar = crate::design::gains::closed_loop_weight(spec, &k);
    for (i, s) in spec.subsystems.iter().enumerate() {
        let rho = spectral_radius(&(&s.a + &s.b * &k[i]));
        push(
            &mut out,
            Some(i),
            None,
            "F_ii = A_ii + B_ii K_i is Schur (1 - spectral radius)",
            1.0 - rho,
        );
        let pmin = d.subsystems[i]
            .p
            .clone()
            .symmetric_eigen()
            .eigenvalues
            .min();
        push(
            &mut out,
            Some(i),
            None,
            "P_i is positive definite (smallest eigenvalue)",
            pmin,
        );
        // the convergence theorem: L(t) -> 0 forces x^(0), u^(0) -> 0
        push(
            &mut out,
            Some(i),
            None,
            "Q_i is positive definite (smallest eigenvalue)",
            stability::min_eig(&s.q),
        );
        push(
            &mut out,
            Some(i),
            None,
            "R_i is positive definite (smallest eigenvalue)",
            stability::min_eig(&s.r),
        );
    }
    let mut worst_rho: f64 = 0.0;
    let mut worst_lyap = f64::NEG_INFINITY;
    for t in 0..spec.topologies.len() {
        let (a, b) = collective(spec, t);
        let f = &a + &b * &kbig;
        worst_rho = worst_rho.max(spectral_radius(&f));
        let m = f.transpose() * &pbig * &f - &pbig + &qbar;
        worst_lyap = worst_lyap.max(
            ((&m + m.transpose()) * 0.5)
                .symmetric_eigen()
                .eigenvalues
                .max(),
        );
    }
    push(
        &mut out,
        None,
        None,
        "every collective F^m is Schur (1 - largest spectral radius)",
        1.0 - worst_rho,
    );
    push(
        &mut out,
        None,
        None,
        "F'PF - P + Q + K'RK <= 0 in every topology (minus largest eigenvalue)",
        -worst_lyap,
    );
    // the true state's convergence under any switching (docs/notes.md)
    push(
        &mut out,
        None,
        None,
        "every collective F^m contracts in the P-norm (1 - largest ||P^1/2 F^m P^-1/2||)",
        1.0 - stability::figures(d).contraction,
    );

    // R_j, the emitted reference bound: where every reference of j lies (the
    // terminal states of plans, and the re-planned terminal-law trajectory after
    // a switch, docs/notes.md); checked below to lie in X^_j with K_j R_j in U^_j.
    // Its support in a direction is an LP, cached.
    let r_sets: Vec<Vec<Polytope>> = d
        .subsystems
        .iter()
        .map(|sd| sd.modes.iter().map(|md| md.law.clone()).collect())
        .collect();
    let coupled = |i: usize, j: usize| -> DMatrix<f64> {
        match spec.coupling(i, j) {
            Some(c) => &c.a + &c.b * &k[j],
            None => DMatrix::zeros(spec.subsystems[i].nx(), spec.subsystems[j].nx()),
        }
    };

    // The checks of each subsystem are independent: one worker per core, each
    // a contiguous run of subsystems with its own support cache, the checks
    // in subsystem order (the same list on any number of threads).
    let one = |i: usize| -> Vec<Check> {
        let mut out = Vec::new();
        let mut r_cache: HashMap<(usize, Vec<u64>), f64> = HashMap::new();
        let mut h_r = |j: usize, a: &[f64]| -> f64 {
            let key = (j, a.iter().map(|v| v.to_bits()).collect());
            *r_cache.entry(key).or_insert_with(|| {
                r_sets[j]
                    .iter()
                    .map(|r| r.support(a))
                    .fold(f64::NEG_INFINITY, f64::max)
            })
        };

        let s = &spec.subsystems[i];
        let sd = &d.subsystems[i];
        let f = &s.a + &s.b * &k[i];
        let (n, mu) = (s.nx(), s.nu());
        for (mi, md) in sd.modes.iter().enumerate() {
            let mode = Some(md.name.as_str());
            let mut parts: Vec<(DMatrix<f64>, &Polytope)> = Vec::new();
            for &j in &md.cover {
                if let Some(c) = spec.coupling(i, j) {
                    parts.push((c.a.clone(), &d.subsystems[j].e));
                    parts.push((c.b.clone(), &d.subsystems[j].eu));
                }
            }
            let pr: Vec<(&DMatrix<f64>, &Polytope)> = parts.iter().map(|(m, p)| (m, *p)).collect();
            // with no coupling the sum is {0}: the margin is W's (relaxed
            // by SET_MARGIN around the origin)
            let w_margin = sum_inside(&md.w, &pr);
            push(
                &mut out,
                Some(i),
                mode,
                "W covers the coupling: sum_j A_ij E_j + B_ij Eu_j inside W",
                w_margin,
            );
            push(
                &mut out,
                Some(i),
                mode,
                "Z is RPI: F Z + W inside Z",
                sum_inside(&md.z, &with(&[(&f, &md.z)], &pr)),
            );
            // (35c) across a switch: the error of mode mi, in F Z + W, must
            // lie in the tube of every mode that may follow
            for &(_, to) in sd.transitions.iter().filter(|(from, _)| *from == mi) {
                push(
                    &mut out,
                    Some(i),
                    mode,
                    &format!(
                        "the tube survives the switch to {}: F Z + W inside its Z",
                        sd.modes[to].name
                    ),
                    sum_inside(&sd.modes[to].z, &with(&[(&f, &md.z)], &pr)),
                );
            }
            push(
                &mut out,
                Some(i),
                mode,
                "dE + Z inside E, with the QP back-off",
                sum_inside(&sd.e, &[(&id(n), &md.de), (&id(n), &md.z)]) - QP_BACKOFF,
            );
            push(
                &mut out,
                Some(i),
                mode,
                "dU + K Z inside Eu, with the QP back-off",
                sum_inside(&sd.eu, &[(&id(mu), &md.du), (&k[i], &md.z)]) - QP_BACKOFF,
            );
            push(
                &mut out,
                Some(i),
                mode,
                "X^ + Z inside X, with the QP back-off",
                sum_inside(&s.x, &[(&id(n), &md.xhat), (&id(n), &md.z)]) - QP_BACKOFF,
            );
            push(
                &mut out,
                Some(i),
                mode,
                "U^ + K Z inside U, with the QP back-off",
                sum_inside(&s.u, &[(&id(mu), &md.uhat), (&k[i], &md.z)]) - QP_BACKOFF,
            );
            for (set, name) in [
                (&md.de, "dE"),
                (&md.du, "dU"),
                (&md.xhat, "X^"),
                (&md.uhat, "U^"),
                (&md.xf, "Xf"),
                (&md.t, "T"),
            ] {
                push(
                    &mut out,
                    Some(i),
                    mode,
                    &format!("{name} keeps the origin in its interior"),
                    origin_margin(set),
                );
            }
            push(
                &mut out,
                Some(i),
                mode,
                "Xf inside X^",
                sum_inside(&md.xhat, &[(&id(n), &md.xf)]),
            );
            push(
                &mut out,
                Some(i),
                mode,
                "K Xf inside U^",
                sum_inside(&md.uhat, &[(&k[i], &md.xf)]),
            );
            push(
                &mut out,
                Some(i),
                mode,
                "T inside Xf",
                sum_inside(&md.xf, &[(&id(n), &md.t)]),
            );
            push(
                &mut out,
                Some(i),
                mode,
                "R (reference bound) inside X^",
                sum_inside(&md.xhat, &[(&id(n), &md.law)]),
            );
            push(
                &mut out,
                Some(i),
                mode,
                "K R inside U^",
                sum_inside(&md.uhat, &[(&k[i], &md.law)]),
            );
            push(
                &mut out,
                Some(i),
                mode,
                "Xf inside R",
                sum_inside(&md.law, &[(&id(n), &md.xf)]),
            );
            for (set, name) in [
                (
                    &md.xf,
                    "Xf invariant under the terminal law: F Xf + D_R inside Xf",
                ),
                (
                    &md.t,
                    "T invariant under the terminal law: F T + D_R inside T",
                ),
            ] {
                let margin =
                    robust_step_margin(set, &[(&f, set)], &md.active, &coupled, i, &mut h_r);
                push(&mut out, Some(i), mode, name, margin);
            }
        }
        // the switch condition of Fig. 1 (Definition 1), as the re-plan at a
        // switch uses it: from T of the old mode, the terminal law of the new mode
        // (neighbour terms in D_R of the new mode) stays in R (so in X^ and U^)
        // for d steps and is in T of the new mode after d. Checked step by step on the closed form
        // x(l) = F^l x(0) + sum_{l' < l} F^(l-1-l') c(l'), every support an LP.
        for &(from, to) in &sd.transitions {
            let (mf, mt) = (&sd.modes[from], &sd.modes[to]);
            let mut margin = f64::INFINITY;
            let mut fl = id(n);
            let mut powers = vec![id(n)];
            for l in 1..=spec.dwell_time {
                fl = &f * &fl;
                powers.push(fl.clone());
                let target = if l < spec.dwell_time { &mt.law } else { &mt.t };
                {
                    let tn = target.normalized();
                    for r in 0..tn.len() {
                        let a = tn.row(r);
                        let mut lhs = mf.t.support(&mt_a(&powers[l], &a));
                        for lp in 0..l {
                            let al = mt_a(&powers[l - 1 - lp], &a);
                            for &j in &mt.active {
                                lhs += h_r(j, &mt_a(&coupled(i, j), &al));
                            }
                        }
                        margin = margin.min(tn.h[r] - lhs);
                    }
                }
            }
            push(
                &mut out,
                Some(i),
                Some(&mf.name),
                &format!(
                    "T reaches T of mode {} within d steps under its terminal law, inside R",
                    mt.name
                ),
                margin,
            );
        }
        out
    };
    let indices: Vec<usize> = (0..msub).collect();
    let local: Vec<Check> = crate::parallel::map_ordered(&indices, &|&i| one(i))
        .into_iter()
        .flatten()
        .collect();
    out.extend(local);
    // baselines
    if let Ok(c) = &d.centralized {
        let mut m = f64::INFINITY;
        for (a, b) in c.a.iter().zip(&c.b) {
            let f = a + b * &c.k;
            m = m.min(sum_inside(&c.terminal, &[(&f, &c.terminal)]));
        }
        push(
            &mut out,
            None,
            Some("CSwMPC"),
            "terminal set invariant under every F^m",
            m,
        );
        push(
            &mut out,
            None,
            Some("CSwMPC"),
            "terminal set inside X",
            sum_inside(&c.x, &[(&id(c.x.dim()), &c.terminal)]),
        );
        push(
            &mut out,
            None,
            Some("CSwMPC"),
            "K terminal set inside U",
            sum_inside(&c.u, &[(&c.k, &c.terminal)]),
        );
    }
    if let Ok(dec) = &d.decentralized {
        for (i, modes) in dec.modes.iter().enumerate() {
            let s = &spec.subsystems[i];
            let f = &s.a + &s.b * &k[i];
            let n = s.nx();
            for md in modes {
                let mode = format!("DeSwMPC {}", md.name);
                // W = sum_j A_ij X_j + B_ij U_j over the cover, term by term
                let mut parts: Vec<(DMatrix<f64>, &Polytope)> = Vec::new();
                for &j in &md.cover {
                    if let Some(c) = spec.coupling(i, j) {
                        parts.push((c.a.clone(), &spec.subsystems[j].x));
                        parts.push((c.b.clone(), &spec.subsystems[j].u));
                    }
                }
                let pr: Vec<(&DMatrix<f64>, &Polytope)> =
                    parts.iter().map(|(m, p)| (m, *p)).collect();
                push(
                    &mut out,
                    Some(i),
                    Some(&mode),
                    "Z is RPI: F Z + W inside Z",
                    sum_inside(&md.z, &with(&[(&f, &md.z)], &pr)),
                );
                push(
                    &mut out,
                    Some(i),
                    Some(&mode),
                    "X^ + Z inside X, with the QP back-off",
                    sum_inside(&s.x, &[(&id(n), &md.xhat), (&id(n), &md.z)]) - QP_BACKOFF,
                );
                push(
                    &mut out,
                    Some(i),
                    Some(&mode),
                    "Xf invariant under F",
                    sum_inside(&md.xf, &[(&f, &md.xf)]),
                );
                push(
                    &mut out,
                    Some(i),
                    Some(&mode),
                    "T inside Xf",
                    sum_inside(&md.xf, &[(&id(n), &md.t)]),
                );
            }
        }
    }
    out
}

/// Checks of the lowered tables that the set checks above do not reach: each
/// subsystem's `f_map`, the linear term of the QP as a map of the couplings
/// (`design::qp::linear_map`), against the cost's gradient at z = 0 found by
/// simulating the model, not from the prediction matrices: column (j, i) of
/// the map must be f for the unit coupling c_j = e_i, i.e.
/// 2 sum_k x_k(e_r)' W_k psi_k for each unit decision e_r, where x_k(e_r)
/// runs x+ = A x + B u from z = e_r and psi_k runs psi+ = A psi + c from 0.
/// The margin is minus the largest error, relative to the largest entry.
pub fn verify_tables(d: &Design, plant: &crate::lower::PlantData) -> Vec<Check> {
    let spec = &d.spec;
    let n = spec.horizon;
    let mut out = Vec::new();
    for (i, (s, sd)) in spec.subsystems.iter().zip(&d.subsystems).enumerate() {
        let (nx, nu) = (s.nx(), s.nu());
        let nz = nx + n * nu;
        let Some(table) = plant.subsystems.get(i) else {
            push(
                &mut out,
                Some(i),
                None,
                "f_map: subsystem in the tables",
                -1.0,
            );
            continue;
        };
        if table.f_map.len() != nz * n * nx {
            push(&mut out, Some(i), None, "f_map: size nz x N nx", -1.0);
            continue;
        }
        // x_k(e_r), k = 0..N, for every unit decision e_r
        let sens: Vec<Vec<nalgebra::DVector<f64>>> = (0..nz)
            .map(|r| {
                let mut z = nalgebra::DVector::zeros(nz);
                z[r] = 1.0;
                let mut x = z.rows(0, nx).into_owned();
                let mut xs = vec![x.clone()];
                for k in 0..n {
                    x = &s.a * &x + &s.b * z.rows(nx + k * nu, nu);
                    xs.push(x.clone());
                }
                xs
            })
            .collect();
        let mut worst: f64 = 0.0;
        let mut scale: f64 = 0.0;
        for j in 0..n {
            for c in 0..nx {
                let mut psi = nalgebra::DVector::zeros(nx);
                let mut grad = vec![0.0; nz];
                for k in 0..n {
                    psi = &s.a * &psi;
                    if k == j {
                        psi[c] += 1.0;
                    }
                    // psi is now psi_{k+1}
                    let w = if k + 1 < n { &s.q } else { &sd.p };
                    let wpsi = w * &psi;
                    for (r, g) in grad.iter_mut().enumerate() {
                        *g += 2.0 * sens[r][k + 1].dot(&wpsi);
                    }
                }
                for (r, g) in grad.iter().enumerate() {
                    let got = table.f_map[r * n * nx + j * nx + c];
                    worst = worst.max((got - g).abs());
                    scale = scale.max(g.abs());
                }
            }
        }
        push(
            &mut out,
            Some(i),
            None,
            "f_map is the cost's gradient in the couplings (by simulation): 1 - relative error / 1e-10",
            1.0 - worst / scale.max(1.0) / F_MAP_TOL,
        );
    }
    out
}
