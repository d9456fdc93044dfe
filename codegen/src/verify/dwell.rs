//! The dwell-time certificate (docs/notes.md, "Stability: what is proved",
//! Theorem 2): the constants of a Lyapunov function of the whole controller,
//! J = S + alpha E, that falls by a factor (1 - gamma) at every tick between
//! switches and rises by at most mu_J (1 - gamma) at a switch, so that every
//! admissible signal whose dwell time is at least d* drives it to zero.
//!
//! - S = sum_i V_i, the summed plan costs (Lemmas 1 and 2).
//! - E = sum_j sum_{k<N} (k+1) |w_j(t+k)|^2, the window energy: every
//!   published reference entry w = (x~, u~), weighted by how long it stays.
//! - eps = -lambda_max(F'PF - P + Qbar) over the topologies: the Lyapunov
//!   slack that pays for the entries each tick publishes.
//! - alpha = eps / (N k_max), k_max = max_j lambda_max(I + K_j'K_j).
//! - The growth bound: V_i <= c_i |theta_i|^2 for every parameter theta_i =
//!   (x^_i(0), couplings c_k, own window) of a feasible QP ([`growth`]); with
//!   kappa = 1 + max_m ||G^m||^2 (G^m the off-diagonal couplings of topology
//!   m), S <= c_S (|x^(0)|^2 + kappa sum|w|^2).
//! - gamma = min(q_min / c_S, alpha / (c_S kappa + alpha N)).
//! - mu_J = mu (1 + alpha N omega), omega = lambda_max(I + K'K relative to
//!   Qbar): the window energy of the re-planned trajectory per |p|^2_P.
//!
//! The condition at dwell time d is mu_J (1 - gamma)^d < 1; d* is the least d
//! that meets it. Every constant is computed here from the design and the
//! kernel's own QP rows; nothing is sampled.

use super::stability::{min_eig, relative_max};
use crate::design::gains::{collective, offsets};
use crate::design::Design;
use crate::lower::certify::support;
use crate::lower::{HostController, PlantData};
use crate::qpdump::dense;
use dswmpc_kernel::controller::QpAt;
use dswmpc_kernel::controller::Settings;
use dswmpc_kernel::tables::{PlantTable, SetTable};
use nalgebra::{DMatrix, DVector};

/// The growth bound of one subsystem's QP value, at its worst (mode, delta).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Growth {
    /// c_i: V_i <= c_i |theta_i|^2 on every feasible parameter.
    pub constant: f64,
    /// lambda_max of the unconstrained value's quadratic form.
    pub quadratic: f64,
    /// The largest cost of any feasible plan (the box bounds of X^, U^, T).
    pub largest_cost: f64,
    /// The radius of the ball of parameters in which no row is active at the
    /// unconstrained minimizer.
    pub radius: f64,
    /// Where the constant is attained.
    pub mode: usize,
    pub delta: usize,
}

/// The certificate's constants and verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct DwellCertificate {
    /// eps: the Lyapunov slack (> 0 needed).
    pub lyapunov_slack: f64,
    /// alpha, the weight of the window energy in J.
    pub window_weight: f64,
    /// c_S = max_i c_i, and each subsystem's bound.
    pub growth: f64,
    pub per_subsystem: Vec<Growth>,
    /// kappa: the couplings' share of the parameters.
    pub coupling_gain: f64,
    /// gamma: J(t+1) <= (1 - gamma) J(t) between switches.
    pub rate: f64,
    /// mu_J: J(tau) <= mu_J (1 - gamma) J(tau - 1) at a switch.
    pub jump: f64,
    /// The spec's dwell time d.
    pub dwell_time: usize,
    /// 1 - mu_J (1 - gamma)^d: > 0 iff the condition holds at d.
    pub margin: f64,
    /// d*, the least dwell time the certificate covers (None if gamma = 0).
    pub certified_dwell: Option<f64>,
    /// A lower bound of mu over every P that meets the Lyapunov inequality
    /// with these gains: P >= X_m, the collective Lyapunov solution
    /// X_m = F'X_m F + Qbar of each topology, so mu >= max_m max_i
    /// lambda_max((X_m)_ii relative to Q_i).
    pub jump_floor: f64,
    /// The least dwell time that any certificate of this form could give
    /// with these gains: gamma < 1/N whatever alpha and c_S are, so
    /// d* > ln(jump_floor) / -ln(1 - 1/N).
    pub dwell_floor: f64,
}

impl DwellCertificate {
    /// The condition holds at the spec's dwell time.
    pub fn holds(&self) -> bool {
        self.margin > 0.0
    }

    /// 1 - mu_J (1 - gamma)^d: > 0 iff every admissible signal whose dwell
    /// time is at least d is certified.
    pub fn margin_at(&self, d: usize) -> f64 {
        1.0 - self.jump * (1.0 - self.rate).powf(d as f64)
    }
}

/// The certificate of `d` on its lowered tables; Err names what could not be
/// computed (a subsystem the host controller refuses, an unbounded set).
pub fn certificate(d: &Design, plant: &PlantData) -> Result<DwellCertificate, String> {
    let spec = &d.spec;
    let n = spec.horizon;
    let k: Vec<DMatrix<f64>> = d.subsystems.iter().map(|s| s.k.clone()).collect();
    let kbig = crate::linalg::block_diag(&k);
    let pbig =
        crate::linalg::block_diag(&d.subsystems.iter().map(|s| s.p.clone()).collect::<Vec<_>>());
    let qbar = crate::design::gains::closed_loop_weight(spec, &k);
    // eps, kappa
    let mut lyap = f64::NEG_INFINITY;
    let mut jump_floor: f64 = 0.0;
    let mut kappa: f64 = 1.0;
    let (xo, uo) = offsets(spec);
    for t in 0..spec.topologies.len() {
        let (a, b) = collective(spec, t);
        let f = &a + &b * &kbig;
        let m = f.transpose() * &pbig * &f - &pbig + &qbar;
        let x = lyapunov_series(&f, &qbar);
        for (i, s) in spec.subsystems.iter().enumerate() {
            let xi = x.view((xo[i], xo[i]), (s.nx(), s.nx())).into_owned();
            jump_floor = jump_floor.max(relative_max(&xi, &s.q));
        }
        lyap = lyap.max(
            ((&m + m.transpose()) * 0.5)
                .symmetric_eigen()
                .eigenvalues
                .max(),
        );
        // the couplings alone: [A - diag A_ii, B - diag B_ii]
        let mut g = DMatrix::zeros(a.nrows(), a.ncols() + b.ncols());
        g.view_mut((0, 0), a.shape()).copy_from(&a);
        g.view_mut((0, a.ncols()), b.shape()).copy_from(&b);
        for (i, s) in spec.subsystems.iter().enumerate() {
            g.view_mut((xo[i], xo[i]), (s.nx(), s.nx())).fill(0.0);
            g.view_mut((xo[i], a.ncols() + uo[i]), (s.nx(), s.nu()))
                .fill(0.0);
        }
        let norm = g.singular_values().max();
        kappa = kappa.max(1.0 + norm * norm);
    }
    let eps = -lyap;
    let ikk = crate::linalg::block_diag(
        &k.iter()
            .map(|kj| DMatrix::identity(kj.ncols(), kj.ncols()) + kj.transpose() * kj)
            .collect::<Vec<_>>(),
    );
    let k_max = ikk.clone().symmetric_eigen().eigenvalues.max();
    let omega = relative_max(&ikk, &qbar);
    let alpha = eps.max(0.0) / (n as f64 * k_max);
    let q_min = spec
        .subsystems
        .iter()
        .map(|s| min_eig(&s.q))
        .fold(f64::INFINITY, f64::min);
    let mu = super::stability::figures(d).jump_factor;
    let arena = bumpalo::Bump::new();
    let tables = plant.tables_in::<f64>(&arena);
    let per_subsystem = (0..spec.subsystems.len())
        .map(|i| growth(d, tables, i))
        .collect::<Result<Vec<_>, _>>()?;
    let c_s = per_subsystem.iter().map(|g| g.constant).fold(0.0, f64::max);
    let rate = if eps > 0.0 && c_s.is_finite() && c_s > 0.0 {
        (q_min / c_s)
            .min(alpha / (c_s * kappa + alpha * n as f64))
            .min(1.0)
    } else {
        0.0
    };
    let jump = mu * (1.0 + alpha * n as f64 * omega);
    let dwell = spec.dwell_time;
    let margin = 1.0 - jump * (1.0 - rate).powf(dwell as f64);
    let certified_dwell = (rate > 0.0).then(|| {
        // least d with jump (1 - rate)^d < 1
        (jump.ln() / -(1.0 - rate).ln()).floor().max(0.0) + 1.0
    });
    Ok(DwellCertificate {
        lyapunov_slack: eps,
        window_weight: alpha,
        growth: c_s,
        per_subsystem,
        coupling_gain: kappa,
        rate,
        jump,
        dwell_time: dwell,
        margin,
        certified_dwell,
        jump_floor,
        dwell_floor: jump_floor.max(1.0).ln() / -(1.0 - 1.0 / n.max(2) as f64).ln(),
    })
}

/// A partial sum of X = sum_k F'^k Qbar F^k (doubling: X += G'XG, G = G^2),
/// from below: every partial sum is <= X <= P for any P with
/// F'PF - P <= -Qbar.
fn lyapunov_series(f: &DMatrix<f64>, qbar: &DMatrix<f64>) -> DMatrix<f64> {
    let mut x = qbar.clone();
    let mut g = f.clone();
    for _ in 0..60 {
        let add = g.transpose() * &x * &g;
        let done = add.abs().max() <= 1e-15 * x.abs().max();
        x += add;
        if done {
            break;
        }
        g = &g * &g;
    }
    x
}

/// Box bound of max |x|^2_W over a set: the largest W-norm of the corners of
/// its bounding box (exact for the box; the set lies inside it).
fn largest_norm(set: &SetTable<'_, f64>, w: &DMatrix<f64>) -> Result<f64, String> {
    let nx = set.cols;
    let mut lo = vec![0.0; nx];
    let mut hi = vec![0.0; nx];
    for r in 0..nx {
        let mut e = vec![0.0; nx];
        e[r] = 1.0;
        hi[r] = support(set, &e)?;
        e[r] = -1.0;
        lo[r] = -support(set, &e)?;
    }
    if nx > 16 {
        let corner: f64 = (0..nx).map(|r| lo[r].abs().max(hi[r].abs()).powi(2)).sum();
        return Ok(w.clone().symmetric_eigen().eigenvalues.max() * corner);
    }
    let mut best: f64 = 0.0;
    for mask in 0u32..(1 << nx) {
        let v = DVector::from_fn(nx, |r, _| if mask >> r & 1 == 1 { hi[r] } else { lo[r] });
        best = best.max((v.transpose() * w * &v)[(0, 0)]);
    }
    Ok(best)
}

/// The growth bound c_i of subsystem `i` (module doc): the worst over its
/// local modes and remaining dwell times of max(lambda_max(M), C / r^2).
pub fn growth(d: &Design, tables: &PlantTable<'_, f64>, i: usize) -> Result<Growth, String> {
    let spec = &d.spec;
    let s = &spec.subsystems[i];
    let sd = &d.subsystems[i];
    let (nx, nu, n) = (s.nx(), s.nu(), spec.horizon);
    let form = cost_form(s, &sd.p, n).ok_or_else(|| {
        format!(
            "subsystem {}: the cost is not positive definite in u",
            i + 1
        )
    })?;
    // the kernel's rows, affine in (x, c, xref, uref)
    let table = tables
        .subsystems
        .get(i)
        .ok_or("no such subsystem in the tables")?;
    let ctl: HostController<'_, f64> =
        HostController::new(tables, i, Settings::default()).map_err(|e| e.to_string())?;
    const CX: usize = crate::lower::HOST_CAPACITY.nx;
    const CU: usize = crate::lower::HOST_CAPACITY.nu;
    const CK: usize = crate::lower::HOST_CAPACITY.nk;
    if nx > CX || nu > CU || n + 1 > CK {
        return Err(format!("subsystem {} exceeds the host capacity", i + 1));
    }
    // parameter layout: x (measured), c_k, xref_k, uref_k
    let np = nx + 2 * n * nx + n * nu;
    let set = |th: &[f64]| {
        let mut x = [0.0; CX];
        let mut c = [[0.0; CX]; CK];
        let mut xr = [[0.0; CX]; CK];
        let mut ur = [[0.0; CU]; CK];
        x[..nx].copy_from_slice(&th[..nx]);
        for kk in 0..n {
            for r in 0..nx {
                c[kk][r] = th[nx + kk * nx + r];
                xr[kk][r] = th[nx + n * nx + kk * nx + r];
            }
            for r in 0..nu {
                ur[kk][r] = th[nx + 2 * n * nx + kk * nu + r];
            }
        }
        (x, c, xr, ur)
    };
    let mut worst: Option<Growth> = None;
    for mode in 0..table.modes.len() {
        let m_tab = &table.modes[mode];
        for delta in 0..=spec.dwell_time.min(n) {
            let probe = |th: &[f64]| {
                let (x, c, xr, ur) = set(th);
                ctl.with_qp_at(
                    QpAt {
                        mode,
                        delta,
                        x: &x,
                        coupling: &c,
                        xref: &xr,
                        uref: &ur,
                    },
                    dense,
                )
                .map(|(_, _, a, b)| (a, b))
                .ok_or_else(|| format!("subsystem {}: no mode {mode}", i + 1))
            };
            let radius = unconstrained_radius(&probe, &form, np)?;
            let cost = n as f64 * largest_norm(&m_tab.xhat, &s.q)?
                + n as f64 * largest_norm(&m_tab.uhat, &s.r)?
                + largest_norm(&m_tab.t, &sd.p)?;
            let constant = if radius > 0.0 {
                form.quadratic.max(cost / (radius * radius))
            } else {
                f64::INFINITY
            };
            let here = Growth {
                constant,
                quadratic: form.quadratic,
                largest_cost: cost,
                radius,
                mode,
                delta,
            };
            if worst.is_none_or(|w| here.constant > w.constant) {
                worst = Some(here);
            }
        }
    }
    worst.ok_or_else(|| format!("subsystem {} has no mode", i + 1))
}

/// The cost of (x^(0), u, c) as a quadratic form V = v' Omega v (by
/// simulating the nominal model over the horizon), minimized over u for a
/// fixed p = (x^(0), c): u* = gain p, and V* = p' M p.
struct CostForm {
    nx: usize,
    nz: usize,
    /// Where u and p sit in v.
    u_idx: Vec<usize>,
    p_idx: Vec<usize>,
    gain: DMatrix<f64>,
    /// lambda_max(M), at least 0.
    quadratic: f64,
}

/// [`CostForm`] of subsystem `s` with terminal weight `p` over `n` steps;
/// None if the cost is not positive definite in u.
fn cost_form(s: &crate::spec::Subsystem, p: &DMatrix<f64>, n: usize) -> Option<CostForm> {
    let (nx, nu) = (s.nx(), s.nu());
    let nz = nx + n * nu;
    let dim = nz + n * nx;
    let mut traj: Vec<DMatrix<f64>> = vec![DMatrix::zeros(nx, dim)];
    for r in 0..nx {
        traj[0][(r, r)] = 1.0;
    }
    for kk in 0..n {
        let mut next = &s.a * &traj[kk];
        for r in 0..nx {
            for c in 0..nu {
                next[(r, nx + kk * nu + c)] += s.b[(r, c)];
            }
            next[(r, nz + kk * nx + r)] += 1.0;
        }
        traj.push(next);
    }
    let mut omega = DMatrix::zeros(dim, dim);
    for kk in 0..n {
        omega += traj[kk].transpose() * &s.q * &traj[kk];
        for a in 0..nu {
            for b in 0..nu {
                omega[(nx + kk * nu + a, nx + kk * nu + b)] += s.r[(a, b)];
            }
        }
    }
    omega += traj[n].transpose() * p * &traj[n];
    // partition into u and p = (x^(0), c)
    let u_idx: Vec<usize> = (nx..nz).collect();
    let p_idx: Vec<usize> = (0..nx).chain(nz..dim).collect();
    let pick = |rows: &[usize], cols: &[usize]| {
        DMatrix::from_fn(rows.len(), cols.len(), |r, c| omega[(rows[r], cols[c])])
    };
    let ouu = pick(&u_idx, &u_idx);
    let oup = pick(&u_idx, &p_idx);
    let opp = pick(&p_idx, &p_idx);
    let ouu_inv = ouu.clone().cholesky()?.inverse();
    let gain = -(&ouu_inv * &oup); // u* = gain p
    let m = &opp - oup.transpose() * &ouu_inv * &oup;
    let quadratic = m.symmetric_eigen().eigenvalues.max().max(0.0);
    Some(CostForm {
        nx,
        nz,
        u_idx,
        p_idx,
        gain,
        quadratic,
    })
}

/// A QP's rows at one parameter: A (flattened, row-major) and b.
type QpRows = (Vec<f64>, Vec<f64>);

/// The radius r of the ball of parameters theta = (x^(0), c, xref, uref)
/// in which the unconstrained optimum u* = gain p satisfies every row of the
/// kernel's QP but the tube row (35c) that fixes x^(0); `probe` gives the
/// rows (A flattened, b) at a theta, whose b is affine in theta.
fn unconstrained_radius(
    probe: &dyn Fn(&[f64]) -> Result<QpRows, String>,
    form: &CostForm,
    np: usize,
) -> Result<f64, String> {
    let (nx, nz) = (form.nx, form.nz);
    let (a0, b0) = probe(&vec![0.0; np])?;
    let rows = b0.len();
    let mut beta = DMatrix::zeros(rows, np);
    for j in 0..np {
        let mut th = vec![0.0; np];
        th[j] = 1.0;
        let (_, b) = probe(&th)?;
        for r in 0..rows {
            beta[(r, j)] = b[r] - b0[r];
        }
    }
    // theta_full = (x^(0), c, xref, uref); p = (x^(0), c) its head
    let mut radius = f64::INFINITY;
    for r in 0..rows {
        if (0..nx).any(|j| beta[(r, j)] != 0.0) {
            continue; // the tube row (35c): x^(0) is fixed in W
        }
        let arow = &a0[r * nz..(r + 1) * nz];
        let mut g = vec![0.0; np];
        for j in 0..nx {
            g[j] += arow[j];
        }
        for (ui, &zi) in form.u_idx.iter().enumerate() {
            for (pj, gj) in g.iter_mut().enumerate().take(form.p_idx.len()) {
                *gj += arow[zi] * form.gain[(ui, pj)];
            }
        }
        for j in nx..np {
            g[j] -= beta[(r, j)];
        }
        let norm = g.iter().map(|v| v * v).sum::<f64>().sqrt();
        let rr = if b0[r] <= 0.0 {
            0.0
        } else if norm == 0.0 {
            f64::INFINITY
        } else {
            b0[r] / norm
        };
        radius = radius.min(rr);
    }
    Ok(radius)
}

/// The check that the spec's `design.certify_dwell` asks for: the
/// certificate covers signals whose dwell time is `at`
/// (margin 1 - mu_J (1 - gamma)^at; -1 if it could not be computed).
pub fn check(cert: &Result<DwellCertificate, String>, at: usize) -> super::Check {
    let (margin, why) = match cert {
        Ok(c) => (c.margin_at(at), String::new()),
        Err(e) => (-1.0, format!(" ({e})")),
    };
    super::Check {
        subsystem: None,
        mode: None,
        name: format!(
            "the dwell-time stability certificate covers dwell {at} (design.certify_dwell): 1 - mu_J (1 - gamma)^{at}{why}"
        ),
        margin,
    }
}
