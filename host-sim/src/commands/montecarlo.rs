//! `dswmpc-sim montecarlo`.

use super::{checked, steps_arg, threads};
use clap::Args;
use dswmpc_sim::app::AppError;
use dswmpc_sim::montecarlo::{montecarlo_command, McOptions};
use std::path::PathBuf;

/// Guarantee runs: many closed loops with random admissible switching
/// signals and random initial states from the set where DSwMPC can start.
/// Exit code 5 if any run violates a constraint, meets an infeasible QP or
/// falls back.
#[derive(Args)]
pub struct McArgs {
    spec: PathBuf,
    #[arg(long, default_value_t = 1000)]
    runs: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Steps per run (at most 1,000,000).
    #[arg(long, default_value_t = 30, value_parser = steps_arg)]
    steps: usize,
    /// Run the nodes' kernels in f64 (default f32, as on the target).
    #[arg(long)]
    f64: bool,
    /// Worker threads (default: the available cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Write montecarlo.json, and every failing run's x0.csv and switching.csv.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Start every other run on the boundary of the start set (x(0) pushed
    /// out along its ray to within 1% of the last scaling with a plan).
    #[arg(long)]
    boundary: bool,
    /// Cap the nodes' QP iterations below the tables' bound (the QP falls
    /// back past it): how often the cap is hit and the cost it adds. With
    /// it, only constraint violations and infeasible QPs fail the run.
    #[arg(long)]
    max_iterations: Option<u16>,
}

pub fn run(a: McArgs) -> Result<(), AppError> {
    let r = montecarlo_command(&McOptions {
        spec: a.spec,
        runs: a.runs,
        seed: a.seed,
        steps: a.steps,
        f64: a.f64,
        threads: threads(a.threads),
        out: a.out,
        progress: true,
        boundary: a.boundary,
        max_iterations: a.max_iterations,
    })?;
    checked(r.lines(), r.guarantees_hold())
}
