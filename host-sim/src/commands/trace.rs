//! `dswmpc-sim trace`.

use super::{print, steps_arg};
use clap::Args;
use dswmpc_sim::app::AppError;
use dswmpc_sim::trace::{trace_command, Loss, TraceOptions};
use std::path::PathBuf;

/// Record a closed-loop run of the f32 nodes frame by frame (every frame
/// each node received, every poll, every frame sent and step output) under
/// the spec's switching signal with one frame lost, for the firmware
/// replay harness (postcard). Refused unless the run has a switch, a
/// fallback and the lost frame.
#[derive(Args)]
pub struct TraceArgs {
    spec: PathBuf,
    /// The recording (written atomically).
    #[arg(long)]
    out: PathBuf,
    /// Steps (ticks) of the run.
    #[arg(long, default_value_t = 15, value_parser = steps_arg)]
    steps: usize,
    /// Seed of the random switching signal of a spec that scripts none.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The frame lost: KIND:NODE@TICK (node from 1; KIND sync, measurement,
    /// actuation, reference, replan, heartbeat) or sync@TICK.
    #[arg(long, default_value = "actuation:1@1")]
    lose: String,
    /// Also write a copy with one step's u one ulp off (the replay must fail on it).
    #[arg(long, value_name = "FILE")]
    corrupt_out: Option<PathBuf>,
    /// Cap the nodes' QP iterations below the tables' bound (the QP falls
    /// back past it), for a replay image built with the same cap
    /// (DSWMPC_REPLAY_CAP): the capped solves' exits and the fallbacks.
    #[arg(long)]
    max_iterations: Option<u16>,
}

pub fn run(a: TraceArgs) -> Result<(), AppError> {
    let loss = Loss::parse(&a.lose)?;
    print(trace_command(&TraceOptions {
        spec: a.spec,
        out: a.out,
        steps: a.steps,
        seed: a.seed,
        loss,
        corrupt_out: a.corrupt_out,
        max_iterations: a.max_iterations,
    })?)
}
