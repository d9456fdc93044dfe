//! CSwMPC: the centralized switched MPC baseline of the paper's Section 6.2,
//! Eq. 27 for the whole plant as one system.
//!
//! At each step, with the topology m in force and the remaining dwell time delta
//! (Eq. 24, kept here), the controller solves
//!
//! ```text
//! min  sum_{k<N} x(k)'Q x(k) + u(k)'R u(k) + x(N)'P x(N)
//! s.t. x(k+1) = A^m x(k) + B^m u(k)   (the collective model of m, held constant)
//!      x(k) in X, u(k) in U            k = 0..N-1
//!      x(k) in T                       k >= delta
//! ```
//!
//! with x(0) the measured collective state, Q, R, P, K block-diagonal from the
//! subsystems, X, U the products of the local sets and T the design's terminal
//! set ([`dswmpc_codegen::design::baselines::Centralized`]: the maximal set
//! invariant under every topology's closed loop x+ = (A^m + B^m K) x inside X
//! and K x in U, hence switch-RCI for any dwell time). The QP is condensed on
//! the host (decision u(0..N-1)), each topology's Hessian factored once
//! (nalgebra's Cholesky), and solved by the kernel's Goldfarb-Idnani solver,
//! the same `QpSolver` as the nodes, on dense rows ([`DenseConstraints`]).
//!
//! Rows that do not depend on the decision (the constraints on x(0) itself:
//! x(0) in X, and x(0) in T when delta = 0) are left out: x(0) is measured, not
//! chosen. If the QP is not optimal the shifted previous plan is applied
//! (closed with u(N-1) = K x(N)), else the terminal law u = K x; the step's
//! status says which.

use dswmpc_codegen::design::gains::offsets;
use dswmpc_codegen::design::qp::{cost_matrix, predictions};
use dswmpc_codegen::design::Design;
use dswmpc_codegen::poly::Polytope;
use dswmpc_kernel::controller::StepStatus;
use dswmpc_kernel::qp::{DenseConstraints, QpResult, QpSetupError, QpSolver, QpStatus};
use nalgebra::{DMatrix, DVector};
use std::time::Instant;

/// Capacity of the QP solver: decision variables N * (total inputs). Example 1
/// has 4 inputs and N = 5: 20.
pub const NZ: usize = 64;

/// Cap on the QP's active-set changes (a host baseline: generous).
pub const MAX_ITERATIONS: u16 = 1000;

/// Why a CSwMPC cannot be built.
#[derive(Debug, Clone, PartialEq)]
pub enum CentralError {
    /// The offline design has no CSwMPC for this spec (the design's reason:
    /// the next topology is not known in advance, too many states, or the
    /// terminal set did not converge).
    Unavailable { spec: String, reason: String },
    /// More decision variables than the solver's capacity [`NZ`].
    Capacity { nz: usize, capacity: usize },
    /// A topology's condensed Hessian is not positive definite (check Q, R).
    Hessian { topology: String },
    /// The kernel solver rejected a topology's factor.
    Setup {
        topology: String,
        error: QpSetupError,
    },
}

impl std::fmt::Display for CentralError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CentralError::Unavailable { spec, reason } => write!(
                f,
                "CSwMPC unavailable for `{spec}`: the offline design has no centralized switched MPC ({reason})"
            ),
            CentralError::Capacity { nz, capacity } => write!(
                f,
                "CSwMPC: the condensed QP has {nz} decision variables, above the solver capacity {capacity}"
            ),
            CentralError::Hessian { topology } => write!(
                f,
                "CSwMPC: the condensed Hessian of topology `{topology}` is not positive definite (check Q, R)"
            ),
            CentralError::Setup { topology, error } => write!(
                f,
                "CSwMPC: the QP solver rejected the Hessian factor of topology `{topology}`: {error:?}"
            ),
        }
    }
}

impl std::error::Error for CentralError {}

/// The condensed QP of one step: minimize 0.5 z'Hz + f'z subject to A z <= b,
/// z = (u(0), ..., u(N-1)) stacked (every subsystem's input at each step).
#[derive(Debug, Clone, PartialEq)]
pub struct CentralQp {
    pub topology: usize,
    pub delta: usize,
    pub n: usize,
    /// H, row-major n x n.
    pub hessian: Vec<f64>,
    pub f: Vec<f64>,
    /// A, row-major (rows x n).
    pub a: Vec<f64>,
    pub b: Vec<f64>,
}

/// What one step did.
#[derive(Debug, Clone, PartialEq)]
pub struct CentralStep {
    /// The input of each subsystem.
    pub u: Vec<Vec<f64>>,
    /// What was applied: `Optimal` (the QP's u(0)), `FallbackQp` (the shifted
    /// previous plan), `NoPlan` (u = K x) or `BadInput` (unknown topology or a
    /// bad measurement: u = 0).
    pub status: StepStatus,
    /// The QP's own status (`BadInput` if no QP was solved).
    pub qp: QpStatus,
    /// The QP's active-set changes.
    pub iterations: u16,
    /// Wall time of the QP solve alone, and of the whole step.
    pub solve_ns: u64,
    pub step_ns: u64,
    /// Remaining dwell time used by this step (Eq. 24).
    pub delta: usize,
}

/// One topology's condensed data.
struct TopologyQp {
    name: String,
    /// Collective A^m, B^m.
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    /// x(k) = ax[k] x(0) + bu[k] z, k = 0..N.
    ax: Vec<DMatrix<f64>>,
    bu: Vec<DMatrix<f64>>,
    hessian: DMatrix<f64>,
    /// f = lin x(0).
    lin: DMatrix<f64>,
    solver: Box<QpSolver<f64, NZ>>,
}

/// The last plan: x(0..N), u(0..N-1).
#[derive(Debug, Clone)]
struct Plan {
    x: Vec<DVector<f64>>,
    u: Vec<DVector<f64>>,
}

/// The CSwMPC of a design (see the module documentation).
pub struct Centralized {
    horizon: usize,
    dwell_time: usize,
    nx: Vec<usize>,
    nu: Vec<usize>,
    x_off: Vec<usize>,
    u_off: Vec<usize>,
    nx_all: usize,
    nu_all: usize,
    k: DMatrix<f64>,
    x_set: Polytope,
    u_set: Polytope,
    terminal: Polytope,
    topologies: Vec<TopologyQp>,
    initial_dwell: Option<usize>,
    mode: Option<usize>,
    delta: usize,
    plan: Option<Plan>,
}

impl std::fmt::Debug for Centralized {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Centralized")
            .field("horizon", &self.horizon)
            .field("dwell_time", &self.dwell_time)
            .field("states", &self.nx_all)
            .field("inputs", &self.nu_all)
            .field("terminal_rows", &self.terminal.len())
            .field("topologies", &self.topologies.len())
            .field("mode", &self.mode)
            .field("delta", &self.delta)
            .finish()
    }
}

fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    (0..m.nrows())
        .flat_map(|r| (0..m.ncols()).map(move |c| m[(r, c)]))
        .collect()
}

impl Centralized {
    /// Condense and factor the CSwMPC of every topology of the design. Errors if
    /// the design has no CSwMPC (Examples 2 and 3: the next topology is not known).
    pub fn new(d: &Design) -> Result<Self, CentralError> {
        let c = d
            .centralized
            .as_ref()
            .map_err(|e| CentralError::Unavailable {
                spec: d.spec.name.clone(),
                reason: e.to_string(),
            })?;
        let spec = &d.spec;
        let n = spec.horizon;
        let nx: Vec<usize> = spec.subsystems.iter().map(|s| s.nx()).collect();
        let nu: Vec<usize> = spec.subsystems.iter().map(|s| s.nu()).collect();
        let (x_off, u_off) = offsets(spec);
        let (nx_all, nu_all) = (nx.iter().sum::<usize>(), nu.iter().sum::<usize>());
        let nz = n * nu_all;
        if nz == 0 || nz > NZ {
            return Err(CentralError::Capacity { nz, capacity: NZ });
        }
        let mut topologies = Vec::new();
        for (m, (a, b)) in c.a.iter().zip(&c.b).enumerate() {
            let name = spec
                .topologies
                .get(m)
                .map_or_else(|| format!("#{}", m + 1), |t| t.name.clone());
            // x(k) = ax[k] x(0) + bu[k] z: the codegen's condenser on the
            // collective model, its columns split into x(0) and the inputs
            let phi = predictions(a, b, n);
            let ax: Vec<DMatrix<f64>> = phi
                .iter()
                .map(|f| f.columns(0, nx_all).into_owned())
                .collect();
            let bu: Vec<DMatrix<f64>> = phi
                .iter()
                .map(|f| f.columns(nx_all, nz).into_owned())
                .collect();
            // the cost z' S z over (x(0), u): x(0) is measured, so the QP keeps
            // the input block as its Hessian and the cross block as f = lin x(0)
            let s = cost_matrix(&phi, &c.q, &c.r, &c.p);
            let h = s.view((nx_all, nx_all), (nz, nz)).into_owned();
            let h = &h + h.transpose(); // 2 x the symmetric part: 0.5 z'Hz = cost
            let lin = s.view((nx_all, 0), (nz, nx_all)).into_owned() * 2.0;
            let chol = h
                .clone()
                .cholesky()
                .ok_or_else(|| CentralError::Hessian {
                    topology: name.clone(),
                })?
                .l();
            let solver = QpSolver::<f64, NZ>::new(nz, &row_major(&chol)).map_err(|error| {
                CentralError::Setup {
                    topology: name.clone(),
                    error,
                }
            })?;
            topologies.push(TopologyQp {
                name,
                a: a.clone(),
                b: b.clone(),
                ax,
                bu,
                hessian: h,
                lin,
                solver: Box::new(solver),
            });
        }
        Ok(Centralized {
            horizon: n,
            dwell_time: spec.dwell_time,
            nx,
            nu,
            x_off,
            u_off,
            nx_all,
            nu_all,
            k: c.k.clone(),
            x_set: c.x.clone(),
            u_set: c.u.clone(),
            terminal: c.terminal.clone(),
            topologies,
            initial_dwell: None,
            mode: None,
            delta: 0,
            plan: None,
        })
    }

    /// Remaining dwell time assumed at the first step (default: d, "the mode
    /// has just begun"), as the kernel's `Settings::initial_dwell`.
    pub fn with_initial_dwell(mut self, delta: usize) -> Self {
        self.initial_dwell = Some(delta);
        self
    }

    /// Forget the mode, the dwell time and the plan (a fresh start).
    pub fn reset(&mut self) {
        self.mode = None;
        self.delta = 0;
        self.plan = None;
    }

    /// Decision variables N * (total inputs).
    pub fn nz(&self) -> usize {
        self.horizon * self.nu_all
    }

    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// Collective state and input dimensions.
    pub fn dims(&self) -> (usize, usize) {
        (self.nx_all, self.nu_all)
    }

    /// Half-spaces of the terminal set.
    pub fn terminal_rows(&self) -> usize {
        self.terminal.len()
    }

    /// Topology names, in the design's order.
    pub fn topology_names(&self) -> Vec<&str> {
        self.topologies.iter().map(|t| t.name.as_str()).collect()
    }

    /// The remaining dwell time of the last step.
    pub fn delta(&self) -> usize {
        self.delta
    }

    /// The QP of Eq. 27 for topology `topology`, remaining dwell time `delta` and
    /// collective state `x`; None for an unknown topology or a wrong length.
    pub fn qp(&self, topology: usize, delta: usize, x: &[f64]) -> Option<CentralQp> {
        let t = self.topologies.get(topology)?;
        if x.len() != self.nx_all {
            return None;
        }
        let n = self.horizon;
        let nz = self.nz();
        let x0 = DVector::from_column_slice(x);
        let f = &t.lin * &x0;
        let mut a = Vec::new();
        let mut b = Vec::new();
        let mut state_rows = |set: &Polytope, k: usize| {
            let hg = &set.hm * &t.bu[k];
            let rhs = &set.h - &set.hm * (&t.ax[k] * &x0);
            for r in 0..set.len() {
                a.extend(hg.row(r).iter().copied());
                b.push(rhs[r]);
            }
        };
        // (27c) x(k) in X, k = 1..N-1 (x(0) is measured)
        for k in 1..n {
            state_rows(&self.x_set, k);
        }
        // (27d) x(k) in T for k >= delta (k >= 1)
        for k in delta.max(1)..=n {
            state_rows(&self.terminal, k);
        }
        // (27c) u(k) in U, k = 0..N-1
        for k in 0..n {
            for r in 0..self.u_set.len() {
                let mut row = vec![0.0; nz];
                for c in 0..self.nu_all {
                    row[k * self.nu_all + c] = self.u_set.hm[(r, c)];
                }
                a.extend(row);
                b.push(self.u_set.h[r]);
            }
        }
        Some(CentralQp {
            topology,
            delta,
            n: nz,
            hessian: row_major(&t.hessian),
            f: f.iter().copied().collect(),
            a,
            b,
        })
    }

    /// Solve a QP of [`Centralized::qp`] with the kernel solver (cold start,
    /// cap [`MAX_ITERATIONS`]); returns the result and z (first n entries).
    pub fn solve(&mut self, qp: &CentralQp) -> (QpResult, Vec<f64>) {
        let mut f = [0.0; NZ];
        for (d, s) in f.iter_mut().zip(&qp.f) {
            *d = *s;
        }
        let mut z = [0.0; NZ];
        let res = match self.topologies.get_mut(qp.topology) {
            Some(t) if qp.n == t.solver.dim() => {
                let cons = DenseConstraints {
                    a: &qp.a,
                    b: &qp.b,
                    n: qp.n,
                    norms: &[],
                };
                t.solver.solve(&f, &cons, MAX_ITERATIONS, &mut z)
            }
            _ => QpResult {
                status: QpStatus::BadInput,
                iterations: 0,
                active: 0,
            },
        };
        (res, z[..qp.n.min(NZ)].to_vec())
    }

    /// One control step with the topology in force and each subsystem's
    /// measured state. Never panics; always returns an input per subsystem.
    pub fn step(&mut self, topology: usize, x: &[Vec<f64>]) -> CentralStep {
        let start = Instant::now();
        let zero_u: Vec<Vec<f64>> = self.nu.iter().map(|&m| vec![0.0; m]).collect();
        let mut out = CentralStep {
            u: zero_u,
            status: StepStatus::BadInput,
            qp: QpStatus::BadInput,
            iterations: 0,
            solve_ns: 0,
            step_ns: 0,
            delta: self.delta,
        };
        let shapes_ok = x.len() == self.nx.len()
            && x.iter().zip(&self.nx).all(|(v, &n)| v.len() == n)
            && x.iter().flatten().all(|v| v.is_finite());
        if topology >= self.topologies.len() || !shapes_ok {
            self.plan = None;
            out.step_ns = start.elapsed().as_nanos() as u64;
            return out;
        }
        let mut xs = DVector::zeros(self.nx_all);
        for (i, xi) in x.iter().enumerate() {
            for (r, v) in xi.iter().enumerate() {
                xs[self.x_off[i] + r] = *v;
            }
        }
        // remaining dwell time, Eq. 24
        let d = self.dwell_time;
        self.delta = match self.mode {
            None => self.initial_dwell.unwrap_or(d).min(d),
            Some(m) if m != topology => d,
            Some(_) => self.delta.saturating_sub(1),
        };
        self.mode = Some(topology);
        out.delta = self.delta;

        let u0 = match self.qp(topology, self.delta, xs.as_slice()) {
            Some(qp) => {
                let t0 = Instant::now();
                let (res, z) = self.solve(&qp);
                out.solve_ns = t0.elapsed().as_nanos() as u64;
                out.qp = res.status;
                out.iterations = res.iterations;
                if res.status == QpStatus::Optimal {
                    let t = &self.topologies[topology];
                    let zv = DVector::from_column_slice(&z);
                    let plan = Plan {
                        x: (0..=self.horizon)
                            .map(|k| &t.ax[k] * &xs + &t.bu[k] * &zv)
                            .collect(),
                        u: (0..self.horizon)
                            .map(|k| zv.rows(k * self.nu_all, self.nu_all).into_owned())
                            .collect(),
                    };
                    let u = plan.u[0].clone();
                    self.plan = Some(plan);
                    out.status = StepStatus::Optimal;
                    Some(u)
                } else {
                    None
                }
            }
            None => None,
        };
        let u = match u0 {
            Some(u) => u,
            None => match self.plan.take() {
                // the previous plan, one step on, closed with the terminal law
                // (in the model of the topology now in force), with the
                // deviation of the measured state fed back through K
                Some(mut plan) => {
                    let t = &self.topologies[topology];
                    let xn = plan.x[self.horizon].clone();
                    let un = &self.k * &xn;
                    let xnext = &t.a * &xn + &t.b * &un;
                    plan.x.remove(0);
                    plan.x.push(xnext);
                    plan.u.remove(0);
                    plan.u.push(un);
                    let u = &plan.u[0] + &self.k * (&xs - &plan.x[0]);
                    self.plan = Some(plan);
                    out.status = StepStatus::FallbackQp;
                    u
                }
                None => {
                    out.status = StepStatus::NoPlan;
                    &self.k * &xs
                }
            },
        };
        out.u = self
            .nu
            .iter()
            .zip(&self.u_off)
            .map(|(&m, &o)| u.rows(o, m).iter().copied().collect())
            .collect();
        out.step_ns = start.elapsed().as_nanos() as u64;
        out
    }
}
