//! The `dswmpc-sim` command: `run` (the closed loop of one spec).
#![forbid(unsafe_code)]

use clap::{Args, Parser, Subcommand, ValueEnum};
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
    Run(RunArgs),
}

#[derive(Args)]
struct RunArgs {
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
}

impl RunArgs {
    fn options(self) -> RunOptions {
        let controllers = match self.controller {
            ControllerArg::Dswmpc => vec![Kind::Dswmpc],
            ControllerArg::Cswmpc => vec![Kind::Cswmpc],
            ControllerArg::Deswmpc => vec![Kind::Deswmpc],
            ControllerArg::All => Kind::ALL.to_vec(),
        };
        RunOptions {
            spec: self.spec,
            controllers,
            switching: self.switching,
            x0: self.x0,
            steps: self.steps,
            seed: self.seed,
            f64: self.f64,
            dump_qp: self.dump_qp,
            candump: self.candump,
            out: self.out,
            plots: !self.no_plots,
            progress: true,
        }
    }
}

fn main() -> ExitCode {
    let Command::Run(args) = Cli::parse().command;
    match run_command(&args.options()) {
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
