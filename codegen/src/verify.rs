//! Independent checks of every designed set.
//!
//! The design computes supports by vertex enumeration and projections by
//! Fourier-Motzkin; these checks use neither: every support function here is an
//! LP (Clarabel) on the emitted half-space form, and every "there is an input"
//! condition is an LP per vertex. A check passes when its margin (the smallest
//! slack, in the units of the normalized constraint rows) is >= -[`CHECK_TOL`].

use crate::design::gains::collective;
use crate::design::tube::QP_BACKOFF;
use crate::design::{mt_a, Design};
use crate::linalg::{block_diag, spectral_radius};
use crate::lp::{maximize, LpStatus};
use crate::poly::{vertices_of, Polytope};
use nalgebra::DMatrix;
use std::collections::HashMap;

pub const CHECK_TOL: f64 = 1e-7;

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
        self.margin >= -CHECK_TOL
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

/// Smallest offset of the normalized rows: > 0 iff the origin is interior.
fn origin_margin(p: &Polytope) -> f64 {
    let n = p.normalized();
    n.h.iter().copied().fold(f64::INFINITY, f64::min)
}

/// Largest s such that some u in `uset` has H (A v + B u) + s <= h - hd(H_r) for
/// every row of the target: the margin of "v can be steered into target (-) D".
fn steer_margin(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    v: &[f64],
    target: &Polytope,
    hd: &dyn Fn(&[f64]) -> f64,
    uset: &Polytope,
) -> f64 {
    let t = target.normalized();
    let us = uset.normalized();
    let m = b.ncols();
    let av = a * nalgebra::DVector::from_column_slice(v);
    let rows = t.len() + us.len() + 1;
    let mut g = DMatrix::zeros(rows, m + 1);
    let mut rhs = vec![0.0; rows];
    let tb = &t.hm * b;
    for r in 0..t.len() {
        for c in 0..m {
            g[(r, c)] = tb[(r, c)];
        }
        g[(r, m)] = 1.0;
        rhs[r] = t.h[r] - hd(&t.row(r)) - t.hm.row(r).dot(&av.transpose());
    }
    for r in 0..us.len() {
        for c in 0..m {
            g[(t.len() + r, c)] = us.hm[(r, c)];
        }
        g[(t.len() + r, m)] = 1.0;
        rhs[t.len() + r] = us.h[r];
    }
    g[(rows - 1, m)] = 1.0;
    rhs[rows - 1] = 1.0;
    let mut c = vec![0.0; m + 1];
    c[m] = 1.0;
    let r = maximize(&c, &g, &rhs, None);
    match r.status {
        LpStatus::Optimal => r.value,
        _ => f64::NEG_INFINITY,
    }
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
    let qbar = block_diag(
        &spec
            .subsystems
            .iter()
            .zip(&k)
            .map(|(s, ki)| &s.q + ki.transpose() * &s.r * ki)
            .collect::<Vec<_>>(),
    );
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

    // support of every terminal set in a direction, cached: used by the invariance
    // and the reference-bound checks
    let mut xf_cache: HashMap<(usize, usize, Vec<u64>), f64> = HashMap::new();
    let mut h_xf = |j: usize, mode: usize, a: &[f64]| -> f64 {
        let key = (j, mode, a.iter().map(|v| v.to_bits()).collect());
        *xf_cache
            .entry(key)
            .or_insert_with(|| d.subsystems[j].modes[mode].xf.support(a))
    };
    let coupled = |i: usize, j: usize| -> DMatrix<f64> {
        match spec.coupling(i, j) {
            Some(c) => &c.a + &c.b * &k[j],
            None => DMatrix::zeros(spec.subsystems[i].nx(), spec.subsystems[j].nx()),
        }
    };

    for i in 0..msub {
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
            let w_margin = if md.cover.is_empty() {
                0.0
            } else {
                sum_inside(&md.w, &pr)
            };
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
                sum_inside(&md.z, &[(&f, &md.z), (&id(n), &md.w)]),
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
                    sum_inside(&sd.modes[to].z, &[(&f, &md.z), (&id(n), &md.w)]),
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
            // Xf invariant for the coupled nominal system in each topology of this mode
            // (the neighbours' terminal sets in force in that topology)
            let xfn = md.xf.normalized();
            let mut seen: Vec<Vec<(usize, usize)>> = Vec::new();
            let mut inv = f64::INFINITY;
            for &tp in &md.topologies {
                let cfg: Vec<(usize, usize)> = spec.topologies[tp].neighbors[i]
                    .iter()
                    .map(|&j| (j, d.subsystems[j].mode_of_topology[tp]))
                    .collect();
                if seen.contains(&cfg) {
                    continue;
                }
                for r in 0..xfn.len() {
                    let a = xfn.row(r);
                    let mut lhs = h_xf(i, mi, &mt_a(&f, &a));
                    for &(j, mj) in &cfg {
                        lhs += h_xf(j, mj, &mt_a(&coupled(i, j), &a));
                    }
                    inv = inv.min(xfn.h[r] - lhs);
                }
                seen.push(cfg);
            }
            push(
                &mut out,
                Some(i),
                mode,
                "Xf invariant: F Xf_i + sum_j (A_ij + B_ij K_j) Xf_j inside Xf_i",
                inv,
            );
        }
        // switch-RCI conditions of Definition 1, with the reference bound D
        let nm = sd.modes.len();
        let hd_mode =
            |mi: usize, a: &[f64], h_xf: &mut dyn FnMut(usize, usize, &[f64]) -> f64| -> f64 {
                sd.modes[mi]
                    .active
                    .iter()
                    .map(|&j| {
                        let aj = mt_a(&coupled(i, j), a);
                        (0..d.subsystems[j].modes.len())
                            .map(|mj| h_xf(j, mj, &aj))
                            .fold(f64::NEG_INFINITY, f64::max)
                    })
                    .sum()
            };
        for mi in 0..nm {
            let md = &sd.modes[mi];
            let tn = md.t.normalized();
            let hd_rows: Vec<f64> = (0..tn.len())
                .map(|r| hd_mode(mi, &tn.row(r), &mut h_xf))
                .collect();
            let lookup = |a: &[f64]| -> f64 {
                (0..tn.len())
                    .find(|&r| tn.row(r).iter().zip(a).all(|(p, q)| (p - q).abs() < 1e-12))
                    .map(|r| hd_rows[r])
                    .unwrap_or(f64::INFINITY)
            };
            let margin = vertices_of(&md.t)
                .iter()
                .map(|v| steer_margin(&s.a, &s.b, v, &md.t, &lookup, &md.uhat))
                .fold(f64::INFINITY, f64::min);
            push(
                &mut out,
                Some(i),
                Some(&md.name),
                "T control invariant: T inside Pre(T) with the reference bound D",
                margin,
            );
        }
        let mut chain_done: Vec<usize> = Vec::new();
        for ((from, to), chain) in &sd.reach_chains {
            let mt = &sd.modes[*to];
            let mut margin = sum_inside(&chain[0], &[(&id(n), &mt.t)])
                .min(sum_inside(&mt.t, &[(&id(n), &chain[0])]));
            if !chain_done.contains(to) {
                for step in 1..chain.len() {
                    let target = chain[step - 1].normalized();
                    let hd_rows: Vec<f64> = (0..target.len())
                        .map(|r| hd_mode(*to, &target.row(r), &mut h_xf))
                        .collect();
                    let lookup = |a: &[f64]| -> f64 {
                        (0..target.len())
                            .find(|&r| {
                                target
                                    .row(r)
                                    .iter()
                                    .zip(a)
                                    .all(|(p, q)| (p - q).abs() < 1e-12)
                            })
                            .map(|r| hd_rows[r])
                            .unwrap_or(f64::INFINITY)
                    };
                    for v in vertices_of(&chain[step]) {
                        margin =
                            margin.min(steer_margin(&s.a, &s.b, &v, &target, &lookup, &mt.uhat));
                        let xh = mt.xhat.normalized();
                        for r in 0..xh.len() {
                            margin = margin.min(
                                xh.h[r] - xh.row(r).iter().zip(&v).map(|(p, q)| p * q).sum::<f64>(),
                            );
                        }
                    }
                }
                chain_done.push(*to);
            }
            let last = chain.last().unwrap_or(&mt.t);
            margin = margin.min(sum_inside(last, &[(&id(n), &sd.modes[*from].t)]));
            push(
                &mut out,
                Some(i),
                Some(&sd.modes[*from].name),
                &format!(
                    "T reaches T of mode {} within d steps: T inside Pre^d(T_next)",
                    mt.name
                ),
                margin,
            );
        }
    }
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
                push(
                    &mut out,
                    Some(i),
                    Some(&mode),
                    "Z is RPI: F Z + W inside Z",
                    sum_inside(&md.z, &[(&f, &md.z), (&id(n), &md.w)]),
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
