//! dswmpc-sim: the host simulator of DSwMPC, and the host's stations on a
//! real bus.
//!
//! The pipeline, spec -> design -> tables -> kernel -> bus -> simulation,
//! reaches this crate at its last two steps. By stage:
//! - inputs: [`inputs`] (initial states and the errors of every input file),
//!   [`signal`] (the switching signal: scripted, from a CSV file, or random
//!   and admissible);
//! - the closed loop: [`plant`] (the coupled switched system in f64),
//!   [`sim`] (the plant as time master, one kernel node per subsystem, the
//!   kernel's coordinator), [`bus`] (the in-process bus, SocketCAN and
//!   python-can's UDP multicast, `candump -L` logs), [`stations`] (a node
//!   and the plant as processes on a real bus), [`baselines`] (the paper's
//!   CSwMPC and DeSwMPC);
//! - what a run records and proves: [`record`], [`output`], [`stability`]
//!   (the witness of the stability argument), [`bound`] (the clairvoyant
//!   lower bound of the SSE), [`plot`];
//! - campaigns: [`montecarlo`], [`falsify`], [`faults`] (random and single
//!   faults), [`scale`] (many subsystems on several cores);
//! - the bus described and checked for others: [`protocol`] (DBC, bus load,
//!   the plan over several buses), [`trace`] and [`replay`] (recorded runs,
//!   logs re-run through fresh nodes);
//! - [`app`] (`run` and the shared plumbing of the commands), [`error`]
//!   (the commands' error and its exit codes) and [`paper`] (the paper's
//!   tables and figures).
#![forbid(unsafe_code)]

pub mod app;
pub mod baselines;
pub mod bound;
pub mod bus;
pub mod error;
pub mod falsify;
pub mod faults;
pub mod inputs;
pub mod montecarlo;
pub mod output;
pub mod paper;
pub mod plant;
pub mod plot;
pub mod protocol;
pub mod record;
pub mod replay;
pub mod scale;
pub mod signal;
pub mod sim;
pub mod stability;
pub mod stations;
pub mod trace;
