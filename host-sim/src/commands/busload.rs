//! `dswmpc-sim busload`.

use super::print;
use clap::Args;
use dswmpc_sim::app::AppError;
use dswmpc_sim::protocol::busload::{busload_command, BusloadOptions};
use std::path::PathBuf;

/// Frames, bits, bus time and utilisation per control period, and the
/// worst-case response time of the lowest-priority frame, on CAN FD and on
/// classic CAN; no design.
#[derive(Args)]
pub struct BusloadArgs {
    specs: Vec<PathBuf>,
    /// Also a generated ring of M subsystems (as the scale benchmark's), repeatable.
    #[arg(long = "ring", value_name = "M")]
    rings: Vec<usize>,
    /// The control period in ms (default 10: specs have no sampling period).
    #[arg(long)]
    period_ms: Option<f64>,
}

pub fn run(a: BusloadArgs) -> Result<(), AppError> {
    print(busload_command(&BusloadOptions {
        specs: a.specs,
        rings: a.rings,
        period_ms: a.period_ms,
    })?)
}
