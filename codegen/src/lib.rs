//! dswmpc-codegen: the offline half of DSwMPC.
//!
//! Pipeline: [`spec`] (read and check a plant) -> [`design`] (gains, weights,
//! deviation sets, tubes, tightened and terminal sets, switch-RCI sets, per
//! subsystem and mode) -> [`verify`] (independent checks of every set) ->
//! [`emit`] (design.json, static tables, report, plots).
#![forbid(unsafe_code)]

extern crate openblas_src;

pub mod design;
pub mod error;
pub mod linalg;
pub mod lp;
pub mod poly;
pub mod spec;

pub use error::DesignError;

/// Design the spec at `spec_path`, verify it and write every output into `out`.
/// Returns a one-paragraph summary for the terminal.
pub fn run_design(
    spec_path: &std::path::Path,
    out: &std::path::Path,
    plots: bool,
    progress: bool,
) -> Result<String, DesignError> {
    let _ = (spec_path, out, plots, progress);
    Err(DesignError::Io("design pipeline under construction".into()))
}
