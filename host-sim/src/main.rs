//! The `dswmpc-sim` command: parses the arguments and runs the subcommand
//! (one module of [`commands`] each).
#![forbid(unsafe_code)]

mod commands;

use clap::{Parser, Subcommand};
use commands::*;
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

/// The subcommands; their help is their arguments' (commands/*.rs).
#[derive(Subcommand)]
enum Command {
    Run(run::RunArgs),
    Montecarlo(montecarlo::McArgs),
    Falsify(falsify::FalsifyArgs),
    Tables(tables::TablesArgs),
    Node(node::NodeArgs),
    Pil(pil::PilArgs),
    Plant(plant::PlantArgs),
    Lower(lower::LowerArgs),
    Faults(faults::FaultsArgs),
    Dbc(dbc::DbcArgs),
    Busload(busload::BusloadArgs),
    Busplan(busplan::BusplanArgs),
    Replay(replay::ReplayArgs),
    Trace(trace::TraceArgs),
}

fn main() -> ExitCode {
    // argument errors in the same form as every other refusal of the command
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => e.exit(), // --help, --version
        Err(e) => {
            let text = e.render().to_string();
            eprint!(
                "dswmpc-sim: {}",
                text.strip_prefix("error: ").unwrap_or(&text)
            );
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Command::Run(a) => run::run(a),
        Command::Montecarlo(a) => montecarlo::run(a),
        Command::Falsify(a) => falsify::run(a),
        Command::Tables(a) => tables::run(a),
        Command::Node(a) => node::run(a),
        Command::Pil(a) => pil::run(a),
        Command::Plant(a) => plant::run(a),
        Command::Lower(a) => lower::run(a),
        Command::Faults(a) => faults::run(a),
        Command::Dbc(a) => dbc::run(a),
        Command::Busload(a) => busload::run(a),
        Command::Busplan(a) => busplan::run(a),
        Command::Replay(a) => replay::run(a),
        Command::Trace(a) => trace::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("dswmpc-sim: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
