//! dswmpc-host: what a host runs with a design's tables, without designing.
//!
//! - [`data`]: the tables as owned data ([`data::PlantData`]), laid out for
//!   the kernel in an arena ([`data::PlantData::tables_in`]);
//! - [`mod@file`]: the tables file the bus processes load, with its digest;
//! - [`capacity`]: the host's kernel types ([`capacity::HostNode`],
//!   [`capacity::HostCoordinator`]) at one capacity for every plant;
//! - [`startup`]: the coordinated start-up plan from a measured state;
//! - [`qpdump`]: a node's last QP as JSON;
//! - [`lp`], [`qp`]: Clarabel's LPs and QPs (the start-up plan's, the
//!   design's polytope engine's, the centralized baseline's);
//! - [`parallel`]: independent work over the cores, results in order.
//!
//! The design crate (`dswmpc-codegen`) lowers a plant into [`data::PlantData`];
//! a host tool reads tables and builds nodes through this crate alone:
//!
//! ```no_run
//! use dswmpc_host::capacity::HostNode;
//! use dswmpc_kernel::controller::Settings;
//!
//! let data = dswmpc_host::file::read("example1.tables".as_ref())?;
//! let arena = bumpalo::Bump::new();
//! let plant = data.tables_in::<f32>(&arena);
//! let node = HostNode::<f32>::new(plant, 0, Settings::default()).map_err(|e| format!("{e:?}"))?;
//! # let _ = node;
//! # Ok::<(), String>(())
//! ```
#![forbid(unsafe_code)]

// The BLAS and LAPACK symbols of Clarabel's SDP cone, the same bits on every CPU.
extern crate dswmpc_lapack;

pub mod capacity;
pub mod data;
pub mod file;
pub mod lp;
pub mod parallel;
pub mod qp;
pub mod qpdump;
pub mod startup;
