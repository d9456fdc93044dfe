//! `dswmpc-sim faults`.

use super::{checked, steps_arg, threads};
use clap::Args;
use dswmpc_sim::app::AppError;
use dswmpc_sim::faults::{faults_command, single::single_command, Fault, FaultOptions, Target};
use std::path::PathBuf;

/// The fault campaign: frames of one kind dropped, corrupted or
/// duplicated at given rates on the in-process bus, the same runs per
/// cell; a table of violations and fallbacks. Exit code 5 if a
/// constraint broke.
#[derive(Args)]
pub struct FaultsArgs {
    spec: PathBuf,
    #[arg(long, default_value_t = 100)]
    runs: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Steps per run (at most 1,000,000).
    #[arg(long, default_value_t = 30, value_parser = steps_arg)]
    steps: usize,
    /// Fault probabilities per frame.
    #[arg(long, value_delimiter = ',', default_value = "0.01,0.05,0.1,0.2")]
    rates: Vec<f64>,
    /// Frames hit: sync, measurement, actuation, reference, replan, all.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "sync,measurement,actuation,reference,replan,all"
    )]
    targets: Vec<String>,
    /// drop, corrupt, duplicate.
    #[arg(long, value_delimiter = ',', default_value = "drop,corrupt,duplicate")]
    faults: Vec<String>,
    /// Worker threads (default: the available cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Instead of the campaign: the spec's x0 and signal (else run's random
    /// one of --seed), once per frame of the run with exactly that frame lost,
    /// once with it late, and once per node and tick with that node restarted
    /// (reported, not covered); exit 5 if a lost or late frame breaks a
    /// constraint or leaves a QP infeasible (--steps and --seed apply;
    /// --runs, --rates, --targets, --faults and --threads do not).
    #[arg(long)]
    single: bool,
}

pub fn run(a: FaultsArgs) -> Result<(), AppError> {
    if a.single {
        let r = single_command(&a.spec, a.steps, a.seed, true)?;
        return checked(r.lines(), r.guarantees_hold());
    }
    let r = faults_command(&options(a)?)?;
    checked(r.lines(), r.constraints_hold())
}

/// The options of the campaign, its names checked.
fn options(a: FaultsArgs) -> Result<FaultOptions, AppError> {
    let bad = |what: &str, v: &str| AppError::input(format!("--{what}: unknown `{v}`"));
    let targets = a
        .targets
        .iter()
        .map(|t| {
            Target::ALL
                .into_iter()
                .find(|k| k.name().eq_ignore_ascii_case(t) || (t == "all" && *k == Target::All))
                .ok_or_else(|| bad("targets", t))
        })
        .collect::<Result<_, _>>()?;
    let faults = a
        .faults
        .iter()
        .map(|f| {
            Fault::ALL
                .into_iter()
                .find(|k| k.name() == f)
                .ok_or_else(|| bad("faults", f))
        })
        .collect::<Result<_, _>>()?;
    Ok(FaultOptions {
        spec: a.spec,
        runs: a.runs,
        seed: a.seed,
        steps: a.steps,
        rates: a.rates,
        targets,
        faults,
        threads: threads(a.threads),
        progress: true,
    })
}
