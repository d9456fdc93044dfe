//! The subcommands of `dswmpc-sim`, one module each: its arguments (clap) and
//! its `run`, which prints the command's report on stdout or returns why it
//! failed (the error's kind gives the exit code).

pub mod busload;
pub mod busplan;
pub mod dbc;
pub mod falsify;
pub mod faults;
pub mod lower;
pub mod montecarlo;
pub mod node;
pub mod pil;
pub mod plant;
pub mod replay;
pub mod run;
pub mod station;
pub mod tables;
pub mod trace;

use dswmpc_sim::app::{AppError, TablesSource};
use dswmpc_sim::bus::{candump::Logged, BusSpec, Queue, Transport};
use dswmpc_sim::stations::plant::PlantTiming;
use std::path::PathBuf;
use std::time::Duration;

/// The most steps of one run: every step records a row per subsystem (about
/// 200 bytes each, kept in memory until the run is written), so a million steps
/// of a 64-subsystem plant is already some 13 GB.
const MAX_STEPS: usize = 1_000_000;

/// `--steps`: a count of at most MAX_STEPS, refused with a clear message
/// otherwise (instead of an allocation failure deep in the run). Zero steps
/// are refused by each command with its own message.
pub fn steps_arg(s: &str) -> Result<usize, String> {
    let n: usize = s
        .parse()
        .map_err(|_| format!("`{s}` is not a number of steps"))?;
    if n > MAX_STEPS {
        return Err(format!("{n} steps: at most {MAX_STEPS}"));
    }
    Ok(n)
}

/// What a closed loop runs on: the switching signal, the initial states,
/// the steps and the seed (`run` and `plant`).
#[derive(clap::Args)]
pub struct LoopArgs {
    /// Switching signal, CSV `t,mode` (default: the spec's `switching`, else random with --seed).
    #[arg(long)]
    switching: Option<PathBuf>,
    /// Initial states, CSV `subsystem,x1..xn` (default: the spec's x0).
    #[arg(long)]
    x0: Option<PathBuf>,
    /// Steps of the run (at most 1,000,000).
    #[arg(long, default_value_t = 15, value_parser = steps_arg)]
    steps: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

impl LoopArgs {
    /// Into the options of a run.
    pub fn apply(self, o: &mut dswmpc_sim::app::RunOptions) {
        o.switching = self.switching;
        o.x0 = self.x0;
        o.steps = self.steps;
        o.seed = self.seed;
    }
}

/// The plant's clocks from `--period-ms` and `--deadline-ms`.
pub fn plant_timing(period_ms: u64, deadline_ms: Option<u64>) -> Result<PlantTiming, AppError> {
    let deadline = deadline_ms.unwrap_or(if period_ms == 0 { 1000 } else { period_ms });
    if period_ms != 0 && deadline > period_ms {
        return Err(AppError::input(format!(
            "--deadline-ms {deadline} is after the period (--period-ms {period_ms})"
        )));
    }
    if deadline == 0 {
        return Err(AppError::input("--deadline-ms must be at least 1"));
    }
    Ok(PlantTiming {
        period: Duration::from_millis(period_ms),
        deadline: Duration::from_millis(deadline),
    })
}

/// `--threads`, by default the available cores.
pub fn threads(n: Option<usize>) -> usize {
    n.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// `--tables FILE` or `--spec SPEC` (clap requires one).
pub fn tables_source(tables: Option<PathBuf>, spec: Option<PathBuf>) -> TablesSource {
    match (tables, spec) {
        (Some(t), _) => TablesSource::File(t),
        (None, Some(s)) => TablesSource::Spec(s),
        (None, None) => unreachable!("clap requires one"),
    }
}

/// Print a guarantee run's report; exit code 5 if the guarantees failed.
pub fn checked(report: String, hold: bool) -> Result<(), AppError> {
    println!("{report}");
    if hold {
        Ok(())
    } else {
        Err(AppError::Guarantee(
            "guarantees violated (the report above; montecarlo and falsify write the failing runs to montecarlo.json or falsify.json with --out)".into(),
        ))
    }
}

/// Print a command's report.
pub fn print(report: String) -> Result<(), AppError> {
    println!("{report}");
    Ok(())
}

/// A station's bus with its receive queue, its traffic logged to `candump`
/// (candump -L) if given.
pub fn open_bus(
    spec: &BusSpec,
    candump: Option<&PathBuf>,
    queue: Queue,
) -> Result<Box<dyn Transport>, AppError> {
    let bus =
        dswmpc_sim::bus::open(spec, queue).map_err(|e| AppError::io(format!("{spec}: {e}")))?;
    Ok(match candump {
        Some(path) => {
            let f = std::fs::File::create(path)
                .map_err(|e| AppError::io(format!("{}: {e}", path.display())))?;
            Box::new(Logged::new(bus, Box::new(std::io::BufWriter::new(f))))
        }
        None => bus,
    })
}
