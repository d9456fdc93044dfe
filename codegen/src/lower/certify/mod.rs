//! The certified iteration bound of the kernel's QP: for every subsystem,
//! local mode and remaining dwell time, the exact worst-case number of
//! active-set changes of the kernel's cold-start Goldfarb-Idnani method over
//! the parameters the design guarantees ([`tree`] does the partition).
//!
//! The parameters of subsystem i's QP in mode m at remaining dwell delta
//! (every other datum is a table constant) are its measured state x, its own
//! reference window x~_i(t+k), u~_i(t+k) and the couplings c_k = sum_j A_ij
//! x~_j(t+k) + B_ij u~_j(t+k), k < N. The QP's linear term and right-hand sides
//! are affine in them; they are read off the kernel's own row generator
//! (`Controller::with_qp_at`) at the zero parameter and the unit vectors, and
//! checked to be affine at random points.
//!
//! The parameter set, Theta, holds every parameter of a fault-free closed loop
//! (a superset: the certificate bounds more than is used):
//! - x - x~_i(t) in Z_m: the tube (35c) and its invariance F Z + W in Z,
//!   across switches too (the verifier's checks);
//! - the window is a nominal trajectory: x~_i(t+k+1) = A x~_i(t+k) +
//!   B u~_i(t+k) + c_k for k < N-1, so the free parameters are
//!   e = x - x~_i(t), x~_i(t), u~_i(t..t+N-1), c. This holds for the start
//!   plan and the re-plan's windows, but not in general: each entry is the
//!   terminal state of a different plan, and x~_i(s+N) - (A x~_i(s+N-1) +
//!   B u~_i(s+N-1) + c) = A dx + B du with dx = x^_i(N-1|s) - x~_i(s+N-1) in
//!   dE and du = u^_i(N-1|s) - u~_i(s+N-1) in dU, zero only where the plan
//!   at s kept the shifted candidate's last step. So Theta misses closed-loop
//!   parameters, and a cap certified over it is not a bound for them
//!   (docs/notes.md, "Iteration bound of the QP"); a Theta with a deviation
//!   in A dE + B dU per step would contain them;
//! - x~_i(t+k) in X_i and u~_i(t+k) in U_i (a former plan satisfies (35f),
//!   and (35g) with K T in U^ at its end; X^ in X, U^ in U);
//! - c_k in the box of sum_j A_ij X_j + B_ij U_j over the mode's neighbours
//!   (their references lie in their own X_j, U_j).
//!
//! Outside Theta (a lost frame, a restart, a state outside the start set) the
//! cap still ends every solve and the kernel's fallback takes over.
//!
//! Status: the partition is exact and tested against the kernel on small
//! random mp-QPs and on a small plant (codegen/tests/certify.rs: the kernel
//! never exceeds the certificate on a grid, takes the certified path at the
//! witness, and every sequence it follows at 3,000 draws per (mode, delta)
//! is a leaf). The design attempts it on every subsystem ([`attempt`]) and,
//! where every (mode, delta) is partitioned within
//! `design.certify_max_regions`, makes the certified worst case the tables'
//! cap (`examples/small/scalar-pair.toml`: 8 and 6 changes, attained by the
//! controller at the worst regions' centers, where 20,000 uniform draws per
//! (mode, delta) saw 4 and the local search 6). On the paper's subsystems
//! Theta has 19 dimensions and 96-172 rows and the partition is out of
//! reach by orders of magnitude, though the search now visits about 3,000
//! regions a second: Knuth's estimate ([`estimate`]) puts one (mode, delta)
//! of Example 1 at about 2e11 regions, and the exhaustive search of it had
//! visited 2.8 million (1.4 million sequences) in 27 minutes without leaving
//! the first of the root's 66 children (`scripts/bench-certify.sh
//! --estimate` gives the figures of every (mode, delta)). Their caps stay
//! sampled ([`super::bound`]); sampled on closed-loop-like draws alone, a
//! cap did not hold on Theta (a local search found 63 changes against 43 on
//! Example 1), so the bound also samples Theta itself ([`ThetaSampler`]).
//! Beyond the cap the kernel falls back to its previous plan shifted by one
//! step and closed with the terminal law: the candidate of the
//! recursive-feasibility argument. The cap bounds the time of a step; a step
//! that reaches it is not Optimal.

// Index loops mirror the matrices' rows and columns.
#![allow(clippy::needless_range_loop)]

pub mod attempt;
mod mpqp;
pub mod simplex;
pub mod tree;

pub use attempt::{certify_subsystem, crowded, Outcome};
pub use mpqp::mpqp_of;
pub use tree::{certify, estimate, Certificate, CertifyError, CertifySettings, Estimate, MpQp};

use super::HostController;
use crate::lp::{maximize, LpStatus};
use dswmpc_kernel::controller::QpAt;
use dswmpc_kernel::controller::Settings;
use dswmpc_kernel::tables::{PlantTable, SetTable};
use nalgebra::DMatrix;

/// Where each kind of parameter sits in the certificate's parameter vector.
#[derive(Debug, Clone)]
pub struct Layout {
    pub nx: usize,
    pub nu: usize,
    pub horizon: usize,
    /// Coupling components that are free (the others are fixed at zero: no
    /// neighbour acts on them in this mode), as (k, row).
    pub coupling: Vec<(usize, usize)>,
}

impl Layout {
    /// e, x~(t), u~(t..t+N-1), then the free couplings.
    pub fn dim(&self) -> usize {
        2 * self.nx + self.horizon * self.nu + self.coupling.len()
    }

    /// The kernel's parameters (x, x~(t+k), u~(t+k), c_k) of `th`: the window
    /// rolled forward by the nominal model (A, B row-major).
    #[allow(clippy::type_complexity)]
    pub fn expand(
        &self,
        a: &[f64],
        b: &[f64],
        th: &[f64],
    ) -> (Vec<f64>, Vec<Vec<f64>>, Vec<Vec<f64>>, Vec<Vec<f64>>) {
        let (nx, nu, n) = (self.nx, self.nu, self.horizon);
        let e = &th[..nx];
        let x0 = &th[nx..2 * nx];
        let mut uref = vec![vec![0.0; nu]; n];
        for k in 0..n {
            for j in 0..nu {
                uref[k][j] = th[2 * nx + k * nu + j];
            }
        }
        let mut c = vec![vec![0.0; nx]; n];
        for (idx, &(k, r)) in self.coupling.iter().enumerate() {
            c[k][r] = th[2 * nx + n * nu + idx];
        }
        let mut xref = vec![x0.to_vec()];
        for k in 0..n.saturating_sub(1) {
            let prev = &xref[k];
            let next: Vec<f64> = (0..nx)
                .map(|r| {
                    (0..nx).map(|s| a[r * nx + s] * prev[s]).sum::<f64>()
                        + (0..nu).map(|s| b[r * nu + s] * uref[k][s]).sum::<f64>()
                        + c[k][r]
                })
                .collect();
            xref.push(next);
        }
        let x: Vec<f64> = (0..nx).map(|r| x0[r] + e[r]).collect();
        (x, xref, uref, c)
    }
}

/// The controller's arguments (x, couplings, x~, u~) at host capacity, in T.
type KernelParams<T> = (
    [T; super::HOST_CAPACITY.nx],
    [[T; super::HOST_CAPACITY.nx]; super::HOST_CAPACITY.nk],
    [[T; super::HOST_CAPACITY.nx]; super::HOST_CAPACITY.nk],
    [[T; super::HOST_CAPACITY.nu]; super::HOST_CAPACITY.nk],
);

impl Layout {
    /// [`Layout::expand`] into the fixed arrays `Controller::with_qp_at` takes
    /// at host capacity; Err if the subsystem does not fit them.
    fn kernel_params<T: dswmpc_kernel::real::Real>(
        &self,
        a: &[f64],
        b: &[f64],
        th: &[f64],
    ) -> Result<KernelParams<T>, String> {
        let c = super::HOST_CAPACITY;
        let (nx, nu, n) = (self.nx, self.nu, self.horizon);
        if n + 1 > c.nk || nx > c.nx || nu > c.nu {
            return Err("the subsystem exceeds the host capacity".into());
        }
        let (x, xref, uref, cp) = self.expand(a, b, th);
        let mut xa = [T::ZERO; { super::HOST_CAPACITY.nx }];
        let mut ca = [[T::ZERO; { super::HOST_CAPACITY.nx }]; { super::HOST_CAPACITY.nk }];
        let mut xr = ca;
        let mut ur = [[T::ZERO; { super::HOST_CAPACITY.nu }]; { super::HOST_CAPACITY.nk }];
        for r in 0..nx {
            xa[r] = T::from_f64(x[r]);
        }
        for k in 0..n {
            for r in 0..nx {
                ca[k][r] = T::from_f64(cp[k][r]);
                xr[k][r] = T::from_f64(xref[k][r]);
            }
            for r in 0..nu {
                ur[k][r] = T::from_f64(uref[k][r]);
            }
        }
        Ok((xa, ca, xr, ur))
    }
}

pub(crate) fn support(set: &SetTable<'_, f64>, dir: &[f64]) -> Result<f64, String> {
    if dir.iter().all(|v| *v == 0.0) {
        return Ok(0.0);
    }
    let a = DMatrix::from_row_slice(set.rows, set.cols, set.h_mat);
    let res = maximize(dir, &a, set.h, None);
    match res.status {
        LpStatus::Optimal => Ok(res.value),
        _ => Err("a neighbour's constraint set is unbounded or empty".into()),
    }
}

/// The kernel's own cold solve of subsystem `i`'s QP in `mode` at remaining
/// dwell `delta` at parameters of `layout` (as [`mpqp_of`] made it): the
/// controller's rows and scan (`Controller::with_qp_at`), in the float type of
/// the tables. Built once per (subsystem, mode, delta), solved per parameter.
pub struct KernelAt<'t, T: dswmpc_kernel::real::Real> {
    ctl: HostController<'t, T>,
    solver: Box<dswmpc_kernel::qp::QpSolver<T, { super::HOST_CAPACITY.nz }>>,
    a: Vec<f64>,
    b: Vec<f64>,
    mode: usize,
    delta: usize,
    layout: Layout,
}

impl<'t, T: dswmpc_kernel::real::Real> KernelAt<'t, T> {
    pub fn new(
        plant: &'t PlantTable<'t, T>,
        i: usize,
        mode: usize,
        delta: usize,
        layout: Layout,
    ) -> Result<Self, String> {
        let sub = plant.subsystems.get(i).ok_or("no such subsystem")?;
        let ctl: HostController<'t, T> =
            HostController::new(plant, i, Settings::default()).map_err(|e| e.to_string())?;
        let solver = Box::new(
            dswmpc_kernel::qp::QpSolver::new(sub.nz, sub.hessian_chol)
                .map_err(|e| format!("{e:?}"))?,
        );
        let to64 = |v: &[T]| v.iter().map(|x| x.to_f64()).collect::<Vec<f64>>();
        Ok(KernelAt {
            ctl,
            solver,
            a: to64(sub.a),
            b: to64(sub.b),
            mode,
            delta,
            layout,
        })
    }

    /// (status, active-set changes) of the cold solve at `th`, capped at `cap`.
    pub fn solve(
        &mut self,
        th: &[f64],
        cap: u16,
    ) -> Result<(dswmpc_kernel::qp::QpStatus, u16), String> {
        self.solve_traced(th, cap, &mut |_| {})
    }

    /// [`Self::solve`], reporting each active-set change to `event`.
    pub fn solve_traced(
        &mut self,
        th: &[f64],
        cap: u16,
        event: &mut dyn FnMut(dswmpc_kernel::qp::QpEvent),
    ) -> Result<(dswmpc_kernel::qp::QpStatus, u16), String> {
        let (xa, ca, xr, ur) = self.layout.kernel_params::<T>(&self.a, &self.b, th)?;
        let solver = &mut self.solver;
        let r = self
            .ctl
            .with_qp_at(
                QpAt {
                    mode: self.mode,
                    delta: self.delta,
                    x: &xa,
                    coupling: &ca,
                    xref: &xr,
                    uref: &ur,
                },
                |qp| {
                    let mut z = [T::ZERO; { super::HOST_CAPACITY.nz }];
                    solver.solve_traced(qp.f, qp, cap, &mut z, &[], &mut |e| event(e))
                },
            )
            .ok_or("no such mode")?;
        Ok((r.status, r.iterations))
    }
}

/// [`KernelAt`] for one parameter.
pub fn kernel_at<T: dswmpc_kernel::real::Real>(
    plant: &PlantTable<'_, T>,
    i: usize,
    mode: usize,
    delta: usize,
    layout: &Layout,
    th: &[f64],
    cap: u16,
) -> Result<(dswmpc_kernel::qp::QpStatus, u16), String> {
    KernelAt::new(plant, i, mode, delta, layout.clone())?.solve(th, cap)
}

/// The kernel's cold solve of an [`MpQp`]'s dense rows at a parameter (the
/// method [`certify`] follows, on the rows as given), with a solver built once.
pub struct DenseKernel {
    solver: Box<dswmpc_kernel::qp::QpSolver<f64, { super::HOST_CAPACITY.nz }>>,
    /// A, row-major.
    a: Vec<f64>,
}

impl DenseKernel {
    pub fn new(qp: &MpQp) -> Result<Self, String> {
        let n = qp.n();
        let chol =
            qp.h.clone()
                .cholesky()
                .ok_or("H is not positive definite")?
                .l();
        let lrow: Vec<f64> = (0..n * n).map(|k| chol[(k / n, k % n)]).collect();
        let solver =
            Box::new(dswmpc_kernel::qp::QpSolver::new(n, &lrow).map_err(|e| format!("{e:?}"))?);
        let a = (0..qp.m() * n).map(|k| qp.a[(k / n, k % n)]).collect();
        Ok(DenseKernel { solver, a })
    }

    /// (status, active-set changes, the changes) at `th`, capped at `cap`.
    pub fn solve(
        &mut self,
        qp: &MpQp,
        th: &[f64],
        cap: u16,
    ) -> (
        dswmpc_kernel::qp::QpStatus,
        u16,
        Vec<dswmpc_kernel::qp::QpEvent>,
    ) {
        let (n, p) = (qp.n(), qp.p());
        let eval = |mat: &DMatrix<f64>, r: usize| {
            (0..p).map(|j| mat[(r, j)] * th[j]).sum::<f64>() + mat[(r, p)]
        };
        let mut f = [0.0; { super::HOST_CAPACITY.nz }];
        for (r, fr) in f.iter_mut().enumerate().take(n) {
            *fr = eval(&qp.f, r);
        }
        let b: Vec<f64> = (0..qp.m()).map(|r| eval(&qp.b, r)).collect();
        let cons = dswmpc_kernel::qp::DenseConstraints {
            a: &self.a,
            b: &b,
            n,
            norms: &[],
        };
        let mut z = [0.0; { super::HOST_CAPACITY.nz }];
        let mut path = Vec::new();
        let r = self
            .solver
            .solve_traced(&f, &cons, cap, &mut z, &[], &mut |e| path.push(e));
        (r.status, r.iterations, path)
    }
}

/// Draws from Theta = {th : G th <= g0} of an [`MpQp`], nearly uniform: a
/// hit-and-run chain from the zero parameter (interior for the Theta of
/// [`mpqp_of`]: every set holds the origin inside), five moves per draw after
/// a burn-in of 1000. Deterministic for a seed.
pub struct ThetaSampler<'a> {
    qp: &'a MpQp,
    th: Vec<f64>,
    state: u64,
}

impl<'a> ThetaSampler<'a> {
    pub fn new(qp: &'a MpQp, seed: u64) -> Result<Self, String> {
        if qp.g0.iter().any(|&v| v <= 0.0) {
            return Err("the zero parameter is not interior to Theta".into());
        }
        let mut s = ThetaSampler {
            qp,
            th: vec![0.0; qp.p()],
            state: seed | 1,
        };
        for _ in 0..1000 {
            s.step();
        }
        Ok(s)
    }

    /// Uniform in [0, 1) (xorshift64*).
    pub fn uniform(&mut self) -> f64 {
        self.state ^= self.state >> 12;
        self.state ^= self.state << 25;
        self.state ^= self.state >> 27;
        (self.state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal (Box-Muller). The libm crate's log and cos, not the
    /// platform's: glibc picks its variants by the CPU, and these draws set
    /// the sampled iteration caps that go into the tables.
    pub fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * libm::log(u)).sqrt() * libm::cos(std::f64::consts::TAU * v)
    }

    /// True if `th` is in Theta.
    pub fn contains(&self, th: &[f64]) -> bool {
        let g = &self.qp.g;
        (0..g.nrows())
            .all(|r| (0..th.len()).map(|j| g[(r, j)] * th[j]).sum::<f64>() <= self.qp.g0[r])
    }

    /// One move: a uniform point of the chord through the current point in a
    /// random direction.
    fn step(&mut self) {
        let p = self.th.len();
        let d: Vec<f64> = (0..p).map(|_| self.normal()).collect();
        let g = &self.qp.g;
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for r in 0..g.nrows() {
            let gd: f64 = (0..p).map(|j| g[(r, j)] * d[j]).sum();
            let slack = self.qp.g0[r] - (0..p).map(|j| g[(r, j)] * self.th[j]).sum::<f64>();
            if gd > 1e-14 {
                hi = hi.min(slack / gd);
            } else if gd < -1e-14 {
                lo = lo.max(slack / gd);
            }
        }
        if lo < hi && lo.is_finite() && hi.is_finite() {
            let t = lo + (hi - lo) * self.uniform();
            for (x, dj) in self.th.iter_mut().zip(&d) {
                *x += t * dj;
            }
        }
    }

    /// The next draw.
    pub fn draw(&mut self) -> &[f64] {
        for _ in 0..5 {
            self.step();
        }
        &self.th
    }
}
