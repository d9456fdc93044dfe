//! The static DSwMPC tables of one plant, generated at build time from the spec
//! named in this crate's `package.metadata.dswmpc.spec` (or by `DSWMPC_SPEC`).
//!
//! `PLANT_F32` and `PLANT_F64` have the layout of `dswmpc_kernel::tables`.
#![no_std]
#![forbid(unsafe_code)]

include!(concat!(env!("OUT_DIR"), "/tables.rs"));

pub use generated::{PLANT_F32, PLANT_F64};
