//! `dswmpc-sim replay`.

use super::tables_source;
use clap::Args;
use dswmpc_sim::app::AppError;
use dswmpc_sim::replay::{replay_command, ReplayOptions};
use std::path::PathBuf;

/// Re-run a candump -L log of a bus run through fresh nodes and report
/// where their outputs differ from the logged ones. Exit code 5 if any
/// differ, 2 for a bad log line (named FILE:LINE).
#[derive(Args)]
pub struct ReplayArgs {
    /// The candump -L log (`run --candump`, `plant --candump`).
    log: PathBuf,
    /// The tables file of the run (`dswmpc-sim lower SPEC --out tables.bin`).
    #[arg(long, conflicts_with = "spec", required_unless_present = "spec")]
    tables: Option<PathBuf>,
    /// Or the run's spec, designed here.
    #[arg(long)]
    spec: Option<PathBuf>,
    /// The nodes in f64 (for a run with --f64).
    #[arg(long)]
    f64: bool,
    /// Write the full report as JSON (atomically).
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
}

pub fn run(a: ReplayArgs) -> Result<(), AppError> {
    let r = replay_command(&ReplayOptions {
        log: a.log,
        tables: tables_source(a.tables, a.spec),
        f64: a.f64,
        out: a.out,
    })?;
    println!("{}", r.lines());
    if r.all_match() {
        Ok(())
    } else {
        // its own message: the one of a failed guarantee run is about guarantees
        Err(AppError::ReplayDiffers(
            "the replayed outputs differ from the log".into(),
        ))
    }
}
