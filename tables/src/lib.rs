//! The static DSwMPC tables of one plant, generated at build time from the spec
//! named in this crate's `package.metadata.dswmpc.spec` (or by `DSWMPC_SPEC`).
//!
//! `PLANT_F32` and `PLANT_F64` have the layout of `dswmpc_kernel::tables`;
//! `START_F32` and `START_F64` are the start-up plan from the spec's x0.
#![no_std]
#![forbid(unsafe_code)]

include!(concat!(env!("OUT_DIR"), "/tables.rs"));

pub use generated::{PLANT_F32, PLANT_F64, START_F32, START_F64};
