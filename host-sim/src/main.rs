//! The `dswmpc-sim` command: `run` (the closed loop of one spec).
#![forbid(unsafe_code)]

use clap::{Parser, Subcommand, ValueEnum};
use dswmpc_sim::app::{run_command, Kind, RunOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "dswmpc-sim",
    about = "Host simulator of distributed switched MPC"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum ControllerArg {
    Dswmpc,
    Cswmpc,
    Deswmpc,
    /// The three in turn, each in DIR/<controller>/, and a comparison plot.
    All,
}

#[derive(Subcommand)]
enum Command {
    /// Design SPEC and run it in closed loop; write trajectory.csv, summary.json and plots.
    Run {
        spec: PathBuf,
        #[arg(long, value_enum, default_value = "dswmpc")]
        controller: ControllerArg,
        /// Switching signal, CSV `t,mode` (default: the spec's `switching`, else random with --seed).
        #[arg(long)]
        switching: Option<PathBuf>,
        /// Initial states, CSV `subsystem,x1..xn` (default: the spec's x0).
        #[arg(long)]
        x0: Option<PathBuf>,
        #[arg(long, default_value_t = 15)]
        steps: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Run the nodes' kernels in f64 (default f32, as on the target).
        #[arg(long)]
        f64: bool,
        /// Write every QP the nodes solved as JSON lines.
        #[arg(long)]
        dump_qp: Option<PathBuf>,
        /// Write the DSwMPC bus traffic as a candump -L log.
        #[arg(long)]
        candump: Option<PathBuf>,
        #[arg(long)]
        no_plots: bool,
        #[arg(long)]
        out: PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Run {
            spec,
            controller,
            switching,
            x0,
            steps,
            seed,
            f64,
            dump_qp,
            candump,
            no_plots,
            out,
        } => {
            let controllers = match controller {
                ControllerArg::Dswmpc => vec![Kind::Dswmpc],
                ControllerArg::Cswmpc => vec![Kind::Cswmpc],
                ControllerArg::Deswmpc => vec![Kind::Deswmpc],
                ControllerArg::All => Kind::ALL.to_vec(),
            };
            let o = RunOptions {
                spec,
                controllers,
                switching,
                x0,
                steps,
                seed,
                f64,
                dump_qp,
                candump,
                out,
                plots: !no_plots,
                progress: true,
            };
            match run_command(&o) {
                Ok(report) => {
                    println!("{report}");
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("dswmpc-sim: {}", e.message);
                    ExitCode::from(e.code)
                }
            }
        }
    }
}
