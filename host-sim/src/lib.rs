//! dswmpc-sim: the host simulator of DSwMPC (issue 4).
//!
//! The closed loop of a designed plant on the host: the plant of the spec, one
//! kernel controller per subsystem, the bus between them. This part reads its
//! inputs: [`signal`] is the switching signal (scripted in the spec or a CSV file,
//! or random and admissible), [`inputs`] the initial states and the errors of
//! every input file (file, line, field).
#![forbid(unsafe_code)]

pub mod app;
pub mod baselines;
pub mod bound;
pub mod bus;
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
