//! The two baselines of the paper's Section 6.2 as run-time controllers.
//!
//! - [`central`]: CSwMPC, one switched MPC (Eq. 27) of the whole plant, condensed
//!   on the host and solved by the kernel's QP solver.
//! - DeSwMPC: each subsystem alone, its neighbours a disturbance over their whole
//!   constraint sets. It runs on the kernel `Controller` itself, with the tables
//!   of `dswmpc_codegen::lower::plant_data_decentralized` (no neighbours, no consistency constraints, so
//!   nothing is exchanged; the own reference window must still be filled, as for
//!   the DSwMPC, since the controller's step requires it).

pub mod central;

pub use central::{CentralError, CentralQp, CentralStep, Centralized};
