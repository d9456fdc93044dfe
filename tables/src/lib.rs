//! The static DSwMPC tables of one plant, generated at build time from the spec
//! named in this crate's `package.metadata.dswmpc.spec` (or by `DSWMPC_SPEC`).
//!
//! `PLANT_F32` and `PLANT_F64` have the layout of `dswmpc_kernel::tables`;
//! `NODES_F32[i]` is node i's own view of them (its subsystem in full, the
//! others by their dimensions: what a node's image links);
//! `START_F32` and `START_F64` are the start-up plan from the spec's x0;
//! `CAPACITY`, `Node` and `Frame` the node type and frames a target builds
//! for this plant (checked at compile time to hold every subsystem).
#![no_std]
#![forbid(unsafe_code)]

include!(concat!(env!("OUT_DIR"), "/tables.rs"));

pub use generated::{
    Coordinator, Frame, Node, CAPACITY, NODES_F32, PLANT_F32, PLANT_F64, START_F32, START_F64,
    SUBSYSTEMS,
};
