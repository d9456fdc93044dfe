//! The DSwMPC design, per subsystem and local mode, in the order of the paper and
//! of the design notes: gains and weights ([`gains`]), deviation sets
//! ([`deviation`]), disturbance sets and tubes ([`tube`]), tightened sets, terminal
//! and switch-RCI sets ([`terminal`]), and the two baselines ([`baselines`]).
//!
//! A *local mode* of subsystem i is one neighbour set N_i that some topology gives
//! it; the topologies that give it that set are the mode's topologies. Local mode
//! transitions come from the topology graph; a local mode lasts at least as long as
//! a topology, so the dwell time d carries over.
//!
//! The design is the first stage of the pipeline and knows nothing of the
//! later ones (lowering into tables, the sampled iteration bound, the start-up
//! plan, the outputs): [`crate::pipeline`] runs [`basis`], [`design_sets`] per
//! deviation scale and [`assemble`], and lowers in between.

pub mod baselines;
pub mod deviation;
pub mod gains;
pub mod modes;
pub mod qp;
pub mod terminal;
mod terminal_sets;
pub mod tube;

use crate::error::DesignError;
use crate::poly::Polytope;
use crate::spec::Spec;
use nalgebra::DMatrix;

/// Everything designed for one local mode of one subsystem.
#[derive(Debug, Clone)]
pub struct ModeDesign {
    pub name: String,
    /// Topology indices in which this mode is in force.
    pub topologies: Vec<usize>,
    /// The neighbours actually coupled in this mode (the nominal model, Eq. 32).
    pub active: Vec<usize>,
    /// The neighbours the disturbance set covers: `active` if the next topology is
    /// known, every possible neighbour otherwise.
    pub cover: Vec<usize>,
    /// W_i^m: disturbance set (Eq. 31), by its support (exact).
    pub w_sum: crate::poly::ImageSum,
    /// W_i^m in half-space form: exact in the plane, an outer approximation
    /// in the tube's template directions from dimension 3.
    pub w: Polytope,
    /// Z_i^m: RPI tube (outer approximation of the minimal RPI set).
    pub z: Polytope,
    /// How Z was computed (exact epsilon-approximation or template).
    pub z_form: tube::TubeForm,
    /// dE_i^m, dU_i^m: consistency sets (Eqs. 35d, 35e).
    pub de: Polytope,
    pub du: Polytope,
    /// Tightened constraint sets (Eqs. 33, 34).
    pub xhat: Polytope,
    pub uhat: Polytope,
    /// R_i, the reference bound: inside X^ with K R_i inside U^; every reference
    /// of subsystem i lies in it (terminal states of plans, re-planned states).
    pub law: Polytope,
    /// Xf_i^m: maximal robust positively invariant set of mode m under the
    /// terminal law, the neighbours' references bounded by their R_j.
    pub xf: Polytope,
    /// Iterations the invariant-set recursion of Xf took.
    pub xf_iterations: usize,
    /// True if the recursion would have exceeded design.max_set_rows and Xf
    /// is the template inner approximation (`poly::template_invariant_inner`).
    pub xf_capped: bool,
    /// Switch-robust terminal set (paper Fig. 1 started from Xf), Eq. 35g.
    pub t: Polytope,
    /// The last Fig. 1 iteration that shrank this mode's set (0: T = Xf).
    pub t_shrunk_until: usize,
}

impl ModeDesign {
    /// Rows of this mode's QP (Eq. 35c-g) at its largest, with the terminal
    /// constraint (35g) on every step k = 0..N (remaining dwell time 0): Z
    /// once, dE, dU, X^, U^ on N steps, T on N + 1. What the kernel scans per
    /// iteration; bounded by the row caps of the sets.
    pub fn qp_rows(&self, horizon: usize) -> usize {
        self.z.len()
            + horizon * (self.de.len() + self.du.len() + self.xhat.len() + self.uhat.len())
            + (horizon + 1) * self.t.len()
    }
}

impl SubsystemDesign {
    /// The largest [`ModeDesign::qp_rows`] over the modes.
    pub fn qp_rows(&self, horizon: usize) -> usize {
        self.modes
            .iter()
            .map(|m| m.qp_rows(horizon))
            .max()
            .unwrap_or(0)
    }
}

impl Design {
    /// The largest [`SubsystemDesign::qp_rows`] of the plant.
    pub fn qp_rows(&self) -> usize {
        self.subsystems
            .iter()
            .map(|s| s.qp_rows(self.spec.horizon))
            .max()
            .unwrap_or(0)
    }
}

/// Everything designed for one subsystem.
#[derive(Debug, Clone)]
pub struct SubsystemDesign {
    pub k: DMatrix<f64>,
    pub p: DMatrix<f64>,
    pub e: Polytope,
    pub eu: Polytope,
    pub modes: Vec<ModeDesign>,
    /// Local mode of each topology (index into `modes`).
    pub mode_of_topology: Vec<usize>,
    /// Allowed local mode transitions (from, to).
    pub transitions: Vec<(usize, usize)>,
    /// Iterations the switch-RCI algorithm (Fig. 1) took.
    pub rci_iterations: usize,
    /// rho of the reference bound R_i = rho (X^_i intersected with {K_i x in U^_i}).
    pub reference_scale: f64,
}

/// The design of the whole plant.
#[derive(Debug, Clone)]
pub struct Design {
    pub spec: Spec,
    pub subsystems: Vec<SubsystemDesign>,
    /// Spectral radius of each collective F^m = A^m + B^m K (Assumption 1 ii).
    pub collective_radius: Vec<f64>,
    /// Largest eigenvalue of F'PF - P + Q + K'RK over all topologies (<= 0).
    pub lyapunov_margin: f64,
    pub centralized: Result<baselines::Centralized, DesignError>,
    pub decentralized: Result<baselines::Decentralized, DesignError>,
    /// The factor on the automatic deviation sets, and how it was chosen.
    pub deviation_scale: ScaleChoice,
}

/// Progress reporting, so long steps can show a bar without the design knowing
/// about terminals.
pub trait Progress {
    fn step(&self, name: &str, total: u64);
    fn tick(&self);
    fn done(&self);
    /// A line about the step in progress (what was just finished, with sizes and times).
    fn note(&self, _line: &str) {}
    /// Err once the design's time budget is spent ([`Budgeted`]); the long
    /// loops call it between their steps.
    fn budget(&self) -> Result<(), DesignError> {
        Ok(())
    }
    /// When the budget runs out, for work on other threads (which cannot
    /// call [`Progress::budget`]); None without a budget.
    fn deadline(&self) -> Option<std::time::Instant> {
        None
    }
}

pub struct NoProgress;
impl Progress for NoProgress {
    fn step(&self, _: &str, _: u64) {}
    fn tick(&self) {}
    fn done(&self) {}
}

/// Seconds each phase (progress step name, summed over its repeats, one per
/// deviation scale) may take by default: a spec that would run on without
/// an answer stops with a message naming the phase and what to change.
/// The paper's examples spend at most a few seconds in any phase.
pub const DEFAULT_PHASE_SECONDS: f64 = 600.0;

/// A time budget around another [`Progress`]: [`Progress::budget`] fails
/// once `limit` has passed since [`Budgeted::new`], or once the step in
/// progress has taken `phase_limit` in all, naming the step and what to
/// change.
pub struct Budgeted<'a> {
    inner: &'a dyn Progress,
    start: std::time::Instant,
    limit: std::time::Duration,
    phase_limit: std::time::Duration,
    phase: std::cell::RefCell<String>,
    /// Seconds spent per step name, and when the current step began.
    spent: std::cell::RefCell<(Vec<(String, f64)>, std::time::Instant)>,
}

impl<'a> Budgeted<'a> {
    /// A total budget of `limit` (and no limit per phase).
    pub fn new(inner: &'a dyn Progress, limit: std::time::Duration) -> Self {
        Budgeted {
            inner,
            start: std::time::Instant::now(),
            limit,
            phase_limit: std::time::Duration::MAX,
            phase: std::cell::RefCell::new("set-up".into()),
            spent: std::cell::RefCell::new((Vec::new(), std::time::Instant::now())),
        }
    }

    /// The default: [`DEFAULT_PHASE_SECONDS`] per phase, no total.
    pub fn per_phase_default(inner: &'a dyn Progress) -> Self {
        Self::new(inner, std::time::Duration::MAX)
            .with_phase_limit(std::time::Duration::from_secs_f64(DEFAULT_PHASE_SECONDS))
    }

    /// The same budget with `phase_limit` per phase as well.
    pub fn with_phase_limit(mut self, phase_limit: std::time::Duration) -> Self {
        self.phase_limit = phase_limit;
        self
    }

    /// Seconds spent per step name so far, in the order the steps began.
    pub fn spent(&self) -> Vec<(String, f64)> {
        self.charge();
        self.spent.borrow().0.clone()
    }

    /// Seconds spent in the current phase, its earlier runs included.
    fn in_phase(&self) -> f64 {
        self.charge();
        let phase = self.phase.borrow();
        self.spent
            .borrow()
            .0
            .iter()
            .find(|(p, _)| *p == *phase)
            .map_or(0.0, |e| e.1)
    }

    /// Charge the time since the current step began to it.
    fn charge(&self) {
        let phase = self.phase.borrow().clone();
        let mut spent = self.spent.borrow_mut();
        let dt = spent.1.elapsed().as_secs_f64();
        spent.1 = std::time::Instant::now();
        match spent.0.iter_mut().find(|(p, _)| *p == phase) {
            Some(e) => e.1 += dt,
            None => spent.0.push((phase, dt)),
        }
    }

    /// The budget error for the phase in progress.
    fn exceeded(&self, elapsed: f64, limit: f64, what: &str) -> DesignError {
        self.charge();
        let phase = self.phase.borrow().clone();
        let spent = self.spent.borrow();
        let mut by_time = spent.0.clone();
        by_time.sort_by(|a, b| b.1.total_cmp(&a.1));
        let heaviest = by_time.first().map_or(phase.clone(), |(p, _)| p.clone());
        let times: Vec<String> = by_time
            .iter()
            .take(4)
            .map(|(p, t)| format!("{p} {t:.1} s"))
            .collect();
        DesignError::Budget {
            hint: format!(
                "{what}; most time went to: {}; {}",
                times.join(", "),
                budget_hint(&heaviest)
            ),
            phase,
            elapsed,
            limit,
        }
    }
}

/// What to change when the budget runs out in a step (by the step's name).
fn budget_hint(phase: &str) -> &'static str {
    if phase.starts_with("tubes") {
        "lower design.max_tube_rows or raise design.rpi_epsilon (a coarser tube)"
    } else if phase.starts_with("terminal sets") {
        "lower design.max_set_rows or design.rci_max_iterations, or fix design.deviation_scale so that one scale is designed instead of four"
    } else if phase.starts_with("CSwMPC") {
        "lower design.centralized_max_states to skip the centralized baseline"
    } else if phase.starts_with("DeSwMPC") {
        "lower design.max_set_rows (the decentralized baseline's sets)"
    } else if phase.starts_with("QP iteration") || phase.starts_with("verification") {
        "these steps grow with the rows of the sets: lower design.max_tube_rows and design.max_set_rows"
    } else {
        "fix design.deviation_scale (one scale instead of four), or raise --max-seconds or --phase-seconds"
    }
}

impl Progress for Budgeted<'_> {
    fn step(&self, name: &str, total: u64) {
        self.charge();
        *self.phase.borrow_mut() = name.to_string();
        self.inner.step(name, total);
    }
    fn tick(&self) {
        self.inner.tick();
    }
    fn done(&self) {
        self.inner.done();
    }
    fn note(&self, line: &str) {
        self.inner.note(line);
    }
    fn deadline(&self) -> Option<std::time::Instant> {
        let own = self.own_deadline();
        match (own, self.inner.deadline()) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }
    fn budget(&self) -> Result<(), DesignError> {
        // a budget inside another (the caller's total, the default per phase)
        self.inner.budget()?;
        self.own_budget()
    }
}

impl Budgeted<'_> {
    fn own_deadline(&self) -> Option<std::time::Instant> {
        let total = self.start.checked_add(self.limit);
        let left = self.phase_limit.as_secs_f64() - self.in_phase();
        let phase = std::time::Instant::now()
            .checked_add(std::time::Duration::from_secs_f64(left.clamp(0.0, 1e9)));
        match (total, phase) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }
    fn own_budget(&self) -> Result<(), DesignError> {
        let total = self.start.elapsed();
        if total > self.limit {
            return Err(self.exceeded(
                total.as_secs_f64(),
                self.limit.as_secs_f64(),
                "the total budget (--max-seconds)",
            ));
        }
        let phase_limit = self.phase_limit.as_secs_f64();
        let in_phase = self.in_phase();
        if in_phase > phase_limit {
            return Err(self.exceeded(
                in_phase,
                phase_limit,
                &format!("this phase took more than its {phase_limit:.0} s (--phase-seconds)"),
            ));
        }
        Ok(())
    }
}

pub use crate::poly::Support;

/// h_{M P}(a) = h_P(M' a).
/// The slack every construction leaves in each inclusion that
/// [`crate::verify`] checks, in the units of the sets' normalized rows: W is
/// relaxed by it, the tightened and terminal sets are shrunk by it, the
/// invariance iterations aim at their set shrunk by it. So every check has a
/// margin of about this much by construction, and passes at
/// [`crate::verify::MIN_MARGIN`] (a tenth of it): no verdict rests on a
/// tolerance, and a perturbation of the rounding (another machine, another
/// LP path) far below it cannot flip one.
pub const SET_MARGIN: f64 = 1e-6;

pub fn mt_a(m: &DMatrix<f64>, a: &[f64]) -> Vec<f64> {
    (0..m.ncols())
        .map(|c| (0..m.nrows()).map(|r| m[(r, c)] * a[r]).sum())
        .collect()
}

/// How the deviation scale was chosen (report.md, design.json). The design
/// only records it: the choice needs start shares on the lowered tables, so
/// [`crate::pipeline`] makes it.
#[derive(Debug, Clone, PartialEq)]
pub struct ScaleChoice {
    /// The factor on the automatic deviation sets the design was made with.
    pub chosen: f64,
    /// Every scale tried with the share of X from which the start plan exists
    /// (estimated on `pipeline::SHARE_POINTS` points per topology), or why its
    /// design failed; empty if the spec fixed the scale.
    pub candidates: Vec<(f64, Result<f64, String>)>,
    /// The share of X from which any controller of horizon N keeps the
    /// constraints for N steps, on the same points
    /// (`startup::admissible_share`): what a centralized MPC is limited by.
    /// None if the spec fixed the scale.
    pub admissible: Option<f64>,
    /// Why the start shares were not estimated, if they were not (a plant too
    /// large for uniform draws in X): the first scale that designs was kept.
    pub unestimated: Option<String>,
}

impl ScaleChoice {
    /// A scale the spec fixed (`design.deviation_scale`): nothing was tried.
    pub fn fixed(scale: f64) -> Self {
        ScaleChoice {
            chosen: scale,
            candidates: Vec::new(),
            admissible: None,
            unestimated: None,
        }
    }
}

/// What every deviation scale shares: the gains and weights and the local
/// modes (computed once, before the scales are tried).
pub struct Basis {
    gains: gains::Gains,
    local: modes::LocalModes,
}

/// The gains, weights and local modes of `spec`.
pub fn basis(spec: &Spec, progress: &dyn Progress) -> Result<Basis, DesignError> {
    Ok(Basis {
        gains: gains::design_gains(spec, progress)?,
        local: modes::local_modes(spec),
    })
}

/// The sets of one deviation scale: deviation sets, tubes, tightened and
/// terminal sets.
pub fn design_sets(
    spec: &Spec,
    basis: &Basis,
    scale: f64,
    progress: &dyn Progress,
) -> Result<Vec<SubsystemDesign>, DesignError> {
    let (g, local) = (&basis.gains, &basis.local);
    let (e, eu) = deviation::choose_deviation_sets(spec, g, local, scale)?;
    let tubes = tube::design_tubes(spec, g, local, &e, &eu, progress)?;
    terminal::design_terminal(spec, g, local, &e, &eu, tubes, progress)
}

/// The design of the whole plant from the sets of the chosen deviation scale:
/// adds the two baselines (CSwMPC, DeSwMPC), which do not depend on the scale.
pub fn assemble(
    spec: &Spec,
    basis: &Basis,
    subsystems: Vec<SubsystemDesign>,
    deviation_scale: ScaleChoice,
    progress: &dyn Progress,
) -> Design {
    let (g, local) = (&basis.gains, &basis.local);
    let centralized = baselines::centralized(spec, g, progress);
    let decentralized = progress
        .budget()
        .and_then(|()| baselines::decentralized(spec, g, local, progress));
    Design {
        spec: spec.clone(),
        subsystems,
        collective_radius: g.collective_radius.clone(),
        lyapunov_margin: g.lyapunov_margin,
        centralized,
        decentralized,
        deviation_scale,
    }
}
