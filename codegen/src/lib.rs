//! dswmpc-codegen: the offline half of DSwMPC.
//!
//! Pipeline: [`spec`] (read and check a plant) -> [`design`] (gains, weights,
//! deviation sets, tubes, tightened and terminal sets, switch-RCI sets, per
//! subsystem and mode) -> [`verify`] (independent checks of every set) ->
//! [`emit`] (design.json, static tables, report, plots).
#![forbid(unsafe_code)]

extern crate openblas_src;

pub mod linalg;
pub mod lp;
pub mod poly;
pub mod spec;
