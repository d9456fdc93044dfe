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
use crate::spec::Spec;
use nalgebra::DMatrix;

pub mod dwell;
mod local;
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

fn push(out: &mut Vec<Check>, i: Option<usize>, mode: Option<&str>, name: &str, margin: f64) {
    out.push(Check {
        subsystem: i,
        mode: mode.map(str::to_string),
        name: name.to_string(),
        margin,
    });
}

fn id(n: usize) -> DMatrix<f64> {
    DMatrix::identity(n, n)
}

/// The terms A_ij S_j, B_ij S^u_j of the coupling into subsystem i from the
/// neighbours in `cover` that drive it, with (S_j, S^u_j) = sets(j).
fn coupling_terms<'a>(
    spec: &Spec,
    i: usize,
    cover: &[usize],
    sets: impl Fn(usize) -> (&'a Polytope, &'a Polytope),
) -> Vec<(DMatrix<f64>, &'a Polytope)> {
    let mut parts = Vec::new();
    for &j in cover {
        if let Some(c) = spec.coupling(i, j) {
            let (x, u) = sets(j);
            parts.push((c.a.clone(), x));
            parts.push((c.b.clone(), u));
        }
    }
    parts
}

/// What every phase of [`verify`] reads: the design and its gains.
struct Ctx<'a> {
    d: &'a Design,
    spec: &'a Spec,
    /// K_i of each subsystem.
    k: Vec<DMatrix<f64>>,
}

impl<'a> Ctx<'a> {
    fn new(d: &'a Design) -> Self {
        Ctx {
            d,
            spec: &d.spec,
            k: d.subsystems.iter().map(|s| s.k.clone()).collect(),
        }
    }

    /// F_ii = A_ii + B_ii K_i.
    fn closed_loop(&self, i: usize) -> DMatrix<f64> {
        let s = &self.spec.subsystems[i];
        &s.a + &s.b * &self.k[i]
    }

    /// A_ij + B_ij K_j, zero if j does not drive i.
    fn coupled(&self, i: usize, j: usize) -> DMatrix<f64> {
        match self.spec.coupling(i, j) {
            Some(c) => &c.a + &c.b * &self.k[j],
            None => DMatrix::zeros(self.spec.subsystems[i].nx(), self.spec.subsystems[j].nx()),
        }
    }
}

/// Run every check on a design: the gains (Assumption 1 and the Lyapunov
/// inequality, by eigenvalues), each subsystem's sets, then the baselines.
pub fn verify(d: &Design) -> Vec<Check> {
    let ctx = Ctx::new(d);
    let mut out = Vec::new();
    check_local_gains(&ctx, &mut out);
    check_collective(&ctx, &mut out);
    out.extend(local::check_subsystems(&ctx));
    check_centralized(d, &mut out);
    check_decentralized(&ctx, &mut out);
    out
}

/// Each F_ii is Schur and P_i, Q_i, R_i are positive definite.
fn check_local_gains(ctx: &Ctx, out: &mut Vec<Check>) {
    for (i, s) in ctx.spec.subsystems.iter().enumerate() {
        let rho = spectral_radius(&ctx.closed_loop(i));
        push(
            out,
            Some(i),
            None,
            "F_ii = A_ii + B_ii K_i is Schur (1 - spectral radius)",
            1.0 - rho,
        );
        let pmin = ctx.d.subsystems[i]
            .p
            .clone()
            .symmetric_eigen()
            .eigenvalues
            .min();
        push(
            out,
            Some(i),
            None,
            "P_i is positive definite (smallest eigenvalue)",
            pmin,
        );
        // the convergence theorem: L(t) -> 0 forces x^(0), u^(0) -> 0
        push(
            out,
            Some(i),
            None,
            "Q_i is positive definite (smallest eigenvalue)",
            stability::min_eig(&s.q),
        );
        push(
            out,
            Some(i),
            None,
            "R_i is positive definite (smallest eigenvalue)",
            stability::min_eig(&s.r),
        );
    }
}

/// In every topology the collective F^m is Schur, meets the Lyapunov
/// inequality and contracts in the P-norm.
fn check_collective(ctx: &Ctx, out: &mut Vec<Check>) {
    let spec = ctx.spec;
    let kbig = block_diag(&ctx.k);
    let pbig = block_diag(
        &ctx.d
            .subsystems
            .iter()
            .map(|s| s.p.clone())
            .collect::<Vec<_>>(),
    );
    let qbar = crate::design::gains::closed_loop_weight(spec, &ctx.k);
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
        out,
        None,
        None,
        "every collective F^m is Schur (1 - largest spectral radius)",
        1.0 - worst_rho,
    );
    push(
        out,
        None,
        None,
        "F'PF - P + Q + K'RK <= 0 in every topology (minus largest eigenvalue)",
        -worst_lyap,
    );
    // the true state's convergence under any switching (docs/notes.md)
    push(
        out,
        None,
        None,
        "every collective F^m contracts in the P-norm (1 - largest ||P^1/2 F^m P^-1/2||)",
        1.0 - stability::figures(ctx.d).contraction,
    );
}

/// The CSwMPC baseline's terminal set, if it was designed.
fn check_centralized(d: &Design, out: &mut Vec<Check>) {
    let Ok(c) = &d.centralized else {
        return;
    };
    let mut m = f64::INFINITY;
    for (a, b) in c.a.iter().zip(&c.b) {
        let f = a + b * &c.k;
        m = m.min(sum_inside(&c.terminal, &[(&f, &c.terminal)]));
    }
    push(
        out,
        None,
        Some("CSwMPC"),
        "terminal set invariant under every F^m",
        m,
    );
    push(
        out,
        None,
        Some("CSwMPC"),
        "terminal set inside X",
        sum_inside(&c.x, &[(&id(c.x.dim()), &c.terminal)]),
    );
    push(
        out,
        None,
        Some("CSwMPC"),
        "K terminal set inside U",
        sum_inside(&c.u, &[(&c.k, &c.terminal)]),
    );
}

/// The DeSwMPC baseline's sets, if it was designed.
fn check_decentralized(ctx: &Ctx, out: &mut Vec<Check>) {
    let Ok(dec) = &ctx.d.decentralized else {
        return;
    };
    let spec = ctx.spec;
    for (i, modes) in dec.modes.iter().enumerate() {
        let s = &spec.subsystems[i];
        let f = ctx.closed_loop(i);
        let n = s.nx();
        for md in modes {
            let mode = format!("DeSwMPC {}", md.name);
            // W = sum_j A_ij X_j + B_ij U_j over the cover, term by term
            let parts = coupling_terms(spec, i, &md.cover, |j| {
                (&spec.subsystems[j].x, &spec.subsystems[j].u)
            });
            let pr: Vec<(&DMatrix<f64>, &Polytope)> = parts.iter().map(|(m, p)| (m, *p)).collect();
            push(
                out,
                Some(i),
                Some(&mode),
                "Z is RPI: F Z + W inside Z",
                sum_inside(&md.z, &with(&[(&f, &md.z)], &pr)),
            );
            push(
                out,
                Some(i),
                Some(&mode),
                "X^ + Z inside X, with the QP back-off",
                sum_inside(&s.x, &[(&id(n), &md.xhat), (&id(n), &md.z)]) - QP_BACKOFF,
            );
            push(
                out,
                Some(i),
                Some(&mode),
                "Xf invariant under F",
                sum_inside(&md.xf, &[(&f, &md.xf)]),
            );
            push(
                out,
                Some(i),
                Some(&mode),
                "T inside Xf",
                sum_inside(&md.xf, &[(&id(n), &md.t)]),
            );
        }
    }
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
