//! `dswmpc-sim falsify`.

use super::{checked, steps_arg, threads};
use clap::Args;
use dswmpc_sim::app::AppError;
use dswmpc_sim::falsify::{falsify_command, FalsifyOptions};
use std::path::PathBuf;

/// Adversarial switching: from points on the boundary of the start set,
/// at each admissible instant the topology whose QPs come nearest to
/// infeasible (greedy, and switching at the earliest instant). Exit code 5
/// on a counterexample (a violation, infeasible QP, fallback or alarm).
#[derive(Args)]
pub struct FalsifyArgs {
    spec: PathBuf,
    /// Initial states on the boundary of the start set (each searched with both policies).
    #[arg(long, default_value_t = 20)]
    starts: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Steps per run (at most 1,000,000).
    #[arg(long, default_value_t = 30, value_parser = steps_arg)]
    steps: usize,
    /// Ticks each choice is simulated ahead before it is judged.
    #[arg(long, default_value_t = 2)]
    lookahead: usize,
    /// Successor topologies judged per admissible instant (a seeded sample
    /// where the mode graph offers more).
    #[arg(long, default_value_t = 4)]
    max_choices: usize,
    /// Worker threads (default: the available cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Write falsify.json, and every counterexample's x0.csv and switching.csv.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Fault injection: cap the nodes' QP iterations below the tables' bound
    /// (the falsifier must then report the fallbacks).
    #[arg(long)]
    max_iterations: Option<u16>,
}

pub fn run(a: FalsifyArgs) -> Result<(), AppError> {
    let r = falsify_command(&FalsifyOptions {
        spec: a.spec,
        starts: a.starts,
        seed: a.seed,
        steps: a.steps,
        lookahead: a.lookahead,
        max_iterations: a.max_iterations,
        max_choices: a.max_choices,
        threads: threads(a.threads),
        out: a.out,
        progress: true,
    })?;
    checked(r.lines(), r.guarantees_hold())
}
