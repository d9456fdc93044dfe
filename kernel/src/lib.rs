//! dswmpc-kernel: the code that runs on every node's microcontroller.
//!
//! `no_std`, no allocator. This crate owns the layout of the static tables that
//! `dswmpc-codegen` emits ([`tables`]), the dense QP solver ([`qp`]), and builds
//! the controller step of Eq. 35 ([`controller`]), the frame codec
//! ([`frames`]), the node ([`Node`]) and the plant side of the bus
//! ([`Coordinator`]) on them.
//!
//! A firmware image embeds a node in a loop like this one, with the node
//! type of its generated tables crate (`dswmpc_tables::Node<f32>`: the
//! capacities are the tables', no generic parameters to write). It is
//! `tables/examples/embed.rs`, which the test command builds and runs:
//!
//! ```ignore
#![doc = include_str!("../../tables/examples/embed.rs")]
//! ```
#![no_std]
#![forbid(unsafe_code)]

pub mod controller;
pub mod coordinator;
pub mod frames;
pub mod linalg;
pub mod node;
pub mod qp;
pub mod real;
pub mod replan;
pub mod tables;

pub use controller::{Settings, SetupError, StepOutput, StepStatus};
pub use coordinator::{Coordinator, CoordinatorStats, InputSource, PlantInput};
pub use node::{Node, NodeStats, RxEvent};
pub use tables::{PlantTable, TablesDigest};
