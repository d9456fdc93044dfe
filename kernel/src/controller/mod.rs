//! The local robust switched MPC of one subsystem (the paper's Eq. 35) as a
//! sans-IO state machine: references and measurements in, an input and the new
//! reference entry out. Time (the tick) and the topology come from the caller;
//! the controller owns no clock and no socket.
//!
//! Reference bookkeeping (Farina and Scattolini, with the terminal law): after the
//! solve at time t the node publishes x~_i(t+N) := x^_i(N|t) and
//! u~_i(t+N) := K_i x^_i(N|t); earlier entries are never changed. Each node keeps
//! windows x~_j(t..t+N-1), u~_j(t..t+N-1) for every potential neighbour j and
//! x~_i(t..t+N), u~_i(t..t+N) for itself.

#![allow(clippy::needless_range_loop)] // index loops over small fixed arrays, clamped to the capacities

use crate::qp::{QpResult, QpSetupError, QpSolver, QpStatus};
use crate::real::Real;
use crate::tables::{PlantTable, SubsystemTable};
use core::mem::MaybeUninit;

mod cost;
mod export;
mod project;
mod references;
mod rows;
mod step;
pub mod wcet;
mod window;

pub use cost::PlanCost;
use export::LastQpData;
pub use export::{LastQp, QpAt};
pub(crate) use references::{add_coupling, coupling_rows};
use rows::{Block, RowKey};
use window::Window;

/// Settings of a controller (plain data, with defaults: every field's own).
#[derive(Debug, Clone, Copy, Default)]
pub struct Settings {
    /// Cap on the QP's active-set changes; `None`: the bound stored in the tables.
    pub max_iterations: Option<u16>,
    /// Remaining dwell time assumed at start-up (Eq. 24); d means "the mode has
    /// just begun".
    pub initial_dwell: Option<usize>,
    /// Warm-start each QP with the previous step's active set, shifted by one
    /// step of the horizon (same local mode only). Default off: the cold
    /// start is the method whose paths the offline analysis follows, and on
    /// the paper's examples it costs about the same (hinted rows are often
    /// added only to be dropped again: on Example 1's loop, the self-test's,
    /// 1.02 active-set changes per step cold, at most 7, against 1.38 warm,
    /// at most 8, with the same solutions; `tables/examples/warm_cold.rs`).
    pub warm_start: bool,
}

/// Setup errors (a small `Copy` enum; the step itself never fails).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SetupError {
    /// Subsystem index not in the tables.
    NoSuchSubsystem,
    /// The tables exceed the const-generic capacities (NX, NU, NB, NZ, NK).
    Capacity,
    /// The tables are inconsistent (lengths that do not match the dimensions).
    Tables,
    Qp(QpSetupError),
}

impl core::fmt::Display for SetupError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SetupError::NoSuchSubsystem => f.write_str("no such subsystem in the tables"),
            SetupError::Capacity => f.write_str(
                "the tables exceed the node's capacities (NX, NU, NB, NZ, NK or the node index)",
            ),
            SetupError::Tables => {
                f.write_str("inconsistent tables (lengths that do not match the dimensions)")
            }
            SetupError::Qp(e) => write!(f, "QP setup: {e}"),
        }
    }
}

impl core::error::Error for SetupError {}

/// What a step did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum StepStatus {
    /// The QP of Eq. 35 was solved.
    Optimal = 0,
    /// The QP hit its iteration cap or was infeasible: the shifted previous plan
    /// with the terminal law was applied instead.
    FallbackQp = 1,
    /// A neighbour's reference (or the own) was missing: shifted plan applied.
    FallbackReference = 2,
    /// No plan to fall back on (the first step's QP failed): the input is the
    /// terminal law u = K x, scaled back into U if it leaves it; alarm.
    NoPlan = 3,
    /// Unknown topology index or non-finite measurement: u = 0.
    BadInput = 4,
}

/// How a re-plan began ([`Controller::replan_begin`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReplanOrigin {
    /// y(0) is the last plan's x^(1|tau-1).
    pub from_plan: bool,
    /// Without a plan, y(0) is the point of T (of the mode before) with
    /// x - y(0) in Z nearest to the measured state x: the lemma's premises
    /// hold as well. False with neither: y(0) = x, not covered.
    pub projected: bool,
    /// The remaining dwell time at tau - 1 was at most 1 (Eq. 24): the lemma's
    /// premise x^(1|tau-1) in T holds.
    pub admissible: bool,
}

/// Outputs of one step.
#[derive(Debug, Clone, Copy)]
pub struct StepOutput<T: Real, const NX: usize, const NU: usize> {
    pub status: StepStatus,
    /// The input to apply, u_i(t) = u^(0) + K (x - x^(0)) (Eq. 16).
    pub u: [T; NU],
    /// The new reference entry x~_i(t+N) and u~_i(t+N), to send to the neighbours.
    pub x_ref: [T; NX],
    pub u_ref: [T; NU],
    /// Its time index t + N.
    pub ref_tick: u32,
    /// The nominal initial state x^(0|t).
    pub x_nominal: [T; NX],
    /// The packet for the next tick, v = u^(1|t) - K x^(1|t) (u^(1|t) is
    /// K x^(1|t) when N = 1): the plant's input at t + 1 is v + K x(t+1), the
    /// shifted plan's tube input, if the next Actuation does not come.
    pub offset: [T; NU],
    pub qp: QpResult,
    /// Local mode in force and remaining dwell time after this step's update.
    pub mode: u8,
    pub dwell: u8,
}

/// The controller of one subsystem. Capacities: NX, NU (largest state and input
/// dimension of any subsystem), NB (potential neighbours), NZ (decision
/// variables nx + N nu), NK (window length, at least N + 1).
#[derive(Debug, Clone)]
pub struct Controller<
    't,
    T: Real,
    const NX: usize,
    const NU: usize,
    const NB: usize,
    const NZ: usize,
    const NK: usize,
> {
    plant: &'t PlantTable<'t, T>,
    sub: &'t SubsystemTable<'t, T>,
    settings: Settings,
    qp: QpSolver<T, NZ>,
    own: Window<T, NX, NU, NK>,
    nbr: [Window<T, NX, NU, NK>; NB],
    nbr_index: [usize; NB],
    nbr_count: usize,
    mode: usize,
    dwell: usize,
    started: bool,
    /// The last plan: x^(k|t'), k = 0..N, and u^(k|t'), k = 0..N-1, made at `plan_tick`.
    plan_x: [[T; NX]; NK],
    plan_u: [[T; NU]; NK],
    plan_tick: Option<u32>,
    /// The shifted candidate of the last step's tick `alt_tick` (the previous
    /// plan shifted by one step and closed with the terminal law): the plan
    /// the node takes instead when the plant reports that it applied this
    /// candidate's input ([`Controller::adopt_shifted`]).
    alt_x: [[T; NX]; NK],
    alt_u: [[T; NU]; NK],
    alt_tick: Option<u32>,
    /// The last input of a plan taken from a window ([`Controller::replan_finish`]):
    /// the window's u~(t+N-1), which the next shift keeps in place of K x^(N-1).
    tail_u: Option<[T; NU]>,
    /// The active rows of the last optimal QP, for the warm start, and its mode.
    warm: [RowKey; NZ],
    warm_len: usize,
    warm_mode: usize,
    /// The data of the last QP (for export and checks; see [`Controller::last_qp`]).
    last: LastQpData<T, NX, NU, NZ, NK>,
}

impl<
        't,
        T: Real,
        const NX: usize,
        const NU: usize,
        const NB: usize,
        const NZ: usize,
        const NK: usize,
    > Controller<'t, T, NX, NU, NB, NZ, NK>
{
    /// Check the tables against the capacities and each other.
    ///
    /// Kept out of line: with the early returns of these checks in the same
    /// function as the large stack frame of the construction, LLVM's
    /// shrink-wrapping placed a check before the prologue and the x86-64 inline
    /// stack probe then clobbered a live register (r11), so `new` read past a
    /// slice in optimized host builds (found with valgrind; see docs/notes.md).
    #[inline(never)]
    fn validate(
        plant: &'t PlantTable<'t, T>,
        index: usize,
    ) -> Result<&'t SubsystemTable<'t, T>, SetupError> {
        let sub = plant
            .subsystems
            .get(index)
            .ok_or(SetupError::NoSuchSubsystem)?;
        let n = plant.horizon;
        if sub.nx > NX
            || sub.nu > NU
            || sub.nz > NZ
            || n + 1 > NK
            || sub.potential_neighbors.len() > NB
        {
            return Err(SetupError::Capacity);
        }
        if plant.subsystems.iter().any(|s| s.nx > NX || s.nu > NU) {
            return Err(SetupError::Capacity);
        }
        let tables_ok = sub.a.len() == sub.nx * sub.nx
            && sub.b.len() == sub.nx * sub.nu
            && sub.k.len() == sub.nu * sub.nx
            && sub.nz == sub.nx + n * sub.nu
            && sub.prediction.len() == (n + 1) * sub.nx * sub.nz
            && sub.f_map.len() == sub.nz * n * sub.nx
            && sub.mode_of_topology.len() == plant.topology_count
            && sub
                .mode_of_topology
                .iter()
                .all(|&m| (m as usize) < sub.modes.len())
            && sub.modes.iter().all(|m| {
                [&m.z, &m.de, &m.du, &m.xhat, &m.uhat, &m.t]
                    .iter()
                    .all(|s| s.pairs_hold())
                    && [&m.z, &m.de, &m.xhat, &m.t].iter().all(|s| {
                        s.cols == sub.nx && s.h_mat.len() == s.rows * s.cols && s.h.len() == s.rows
                    })
                    && [&m.du, &m.uhat].iter().all(|s| {
                        s.cols == sub.nu && s.h_mat.len() == s.rows * s.cols && s.h.len() == s.rows
                    })
                    && (m.row_norms.is_empty() || m.row_norms.len() == rows::row_norms_len(m, n))
                    && m.neighbors.iter().all(|nb| {
                        sub.potential_neighbors.contains(&(nb.index as u8))
                            && nb.nx > 0
                            && nb.nu > 0
                            && nb.a.len() == sub.nx * nb.nx
                            && nb.b.len() == sub.nx * nb.nu
                    })
            });
        if !tables_ok {
            return Err(SetupError::Tables);
        }
        Ok(sub)
    }

    /// Set up the controller of subsystem `index` (0-based) from the tables.
    pub fn new(
        plant: &'t PlantTable<'t, T>,
        index: usize,
        settings: Settings,
    ) -> Result<Self, SetupError> {
        let (sub, qp) = Self::prepare(plant, index)?;
        Ok(Self::build(plant, sub, settings, qp))
    }

    /// [`Controller::new`] into `slot` (a static, say), built in place: on a
    /// target with a few KiB of stack the controller is not copied through it
    /// by value (`new` returns a `Result<Self>`, which the caller moves again).
    pub fn new_in<'s>(
        slot: &'s mut MaybeUninit<Self>,
        plant: &'t PlantTable<'t, T>,
        index: usize,
        settings: Settings,
    ) -> Result<&'s mut Self, SetupError> {
        let (sub, qp) = Self::prepare(plant, index)?;
        Ok(slot.write(Self::build(plant, sub, settings, qp)))
    }

    /// The checks and the QP set-up of a construction (all that can fail).
    pub(crate) fn prepare(
        plant: &'t PlantTable<'t, T>,
        index: usize,
    ) -> Result<(&'t SubsystemTable<'t, T>, QpSolver<T, NZ>), SetupError> {
        let sub = Self::validate(plant, index)?;
        let qp = QpSolver::new(sub.nz, sub.hessian_chol).map_err(SetupError::Qp)?;
        Ok((sub, qp))
    }

    /// The construction proper: no early exit, so nothing is live across the
    /// stack probe of its large frame.
    #[inline(never)]
    pub(crate) fn build(
        plant: &'t PlantTable<'t, T>,
        sub: &'t SubsystemTable<'t, T>,
        settings: Settings,
        qp: QpSolver<T, NZ>,
    ) -> Self {
        let mut nbr_index = [usize::MAX; NB];
        for (slot, &j) in nbr_index.iter_mut().zip(sub.potential_neighbors) {
            *slot = j as usize;
        }
        Controller {
            plant,
            sub,
            settings,
            qp,
            own: Window::new(),
            nbr: [Window::new(); NB],
            nbr_index,
            nbr_count: sub.potential_neighbors.len(),
            mode: 0,
            dwell: 0,
            started: false,
            plan_x: [[T::ZERO; NX]; NK],
            plan_u: [[T::ZERO; NU]; NK],
            plan_tick: None,
            alt_x: [[T::ZERO; NX]; NK],
            alt_u: [[T::ZERO; NU]; NK],
            alt_tick: None,
            tail_u: None,
            warm: [RowKey {
                block: Block::Z,
                k: 0,
                r: 0,
            }; NZ],
            warm_len: 0,
            warm_mode: usize::MAX,
            last: LastQpData {
                valid: false,
                mode: 0,
                delta: 0,
                x: [T::ZERO; NX],
                psi: [[T::ZERO; NX]; NK],
                xref: [[T::ZERO; NX]; NK],
                uref: [[T::ZERO; NU]; NK],
                f: [T::ZERO; NZ],
                z: [T::ZERO; NZ],
                result: QpResult {
                    status: QpStatus::BadInput,
                    iterations: 0,
                    active: 0,
                },
            },
        }
    }

    pub fn index(&self) -> usize {
        self.sub.index
    }

    /// The settings, to change at run time (e.g. a lower iteration cap when
    /// the step's time budget shrinks).
    pub fn settings_mut(&mut self) -> &mut Settings {
        &mut self.settings
    }

    /// The tables of this controller's subsystem.
    pub fn subsystem(&self) -> &'t SubsystemTable<'t, T> {
        self.sub
    }

    /// The plant tables.
    pub fn plant(&self) -> &'t PlantTable<'t, T> {
        self.plant
    }
}

#[cfg(test)]
mod tests;
