//! `dswmpc-codegen`: design DSwMPC for a plant spec, verify it, emit tables.
#![forbid(unsafe_code)]

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "dswmpc-codegen",
    version,
    about = "Offline design of distributed switched MPC"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Validate a plant spec without designing.
    Check { spec: PathBuf },
    /// Design, verify and emit design.json, tables.rs, report.md and plots into DIR.
    Design {
        spec: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Skip the plots (faster).
        #[arg(long)]
        no_plots: bool,
        /// No progress bars.
        #[arg(long, short)]
        quiet: bool,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Check { spec } => match dswmpc_codegen::spec::read_spec(&spec) {
            Ok(s) => {
                println!(
                    "{}: ok: {} subsystems, {} couplings, {} topologies, N = {}, d = {}, next topology {}",
                    spec.display(),
                    s.subsystems.len(),
                    s.couplings.len(),
                    s.topologies.len(),
                    s.horizon,
                    s.dwell_time,
                    if s.next_known { "known" } else { "unknown" }
                );
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
        },
        Command::Design {
            spec,
            out,
            no_plots,
            quiet,
        } => match dswmpc_codegen::run_design(&spec, &out, !no_plots, !quiet) {
            Ok(summary) => {
                println!("{summary}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(e.exit_code())
            }
        },
    }
}
