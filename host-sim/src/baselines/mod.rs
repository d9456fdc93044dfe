//! The two baselines of the paper's Section 6.2 as run-time controllers.
//!
//! - [`central`]: CSwMPC, one switched MPC (Eq. 27) of the whole plant, condensed
//!   on the host and solved by the kernel's QP solver.
//! - DeSwMPC: each subsystem alone, its neighbours a disturbance over their whole
//!   constraint sets. It runs on the kernel `Controller` itself, with the tables
//!   of [`decentralized_tables`] (no neighbours, no consistency constraints, so
//!   nothing is exchanged; the own reference window must still be filled, as for
//!   the DSwMPC, since the controller's step requires it).

pub mod central;

pub use central::{CentralError, CentralQp, CentralStep, Centralized};

use dswmpc_codegen::design::Design;
use dswmpc_codegen::emit::plant::plant_data_decentralized;
use dswmpc_codegen::DesignError;
use dswmpc_kernel::real::Real;
use dswmpc_kernel::tables::PlantTable;

/// The DeSwMPC of a design as `'static` kernel tables in the float type T
/// (leaked: for a process that designs once and runs). The design's error if
/// the DeSwMPC is infeasible (Example 3: subsystem, mode and set named).
pub fn decentralized_tables<T: Real>(d: &Design) -> Result<&'static PlantTable<T>, DesignError> {
    Ok(plant_data_decentralized(d)?.leak())
}
