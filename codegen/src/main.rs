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
        /// No progress bars (or lines, when stderr is not a terminal).
        #[arg(long, short)]
        quiet: bool,
        /// Stop the design after this many seconds (exit 5), naming the
        /// phase it was in and what to change.
        #[arg(long, value_parser = parse_seconds)]
        max_seconds: Option<f64>,
        /// Stop the design when one phase has taken this many seconds (exit
        /// 5), naming the phase and what to change.
        #[arg(long, default_value_t = dswmpc_codegen::design::DEFAULT_PHASE_SECONDS, value_parser = parse_seconds)]
        phase_seconds: f64,
    },
    /// Design and verify generated plants (seeds 1..=SEEDS for every nx of the
    /// range) under a budget each; print how many designed, how many were
    /// infeasible and why, the time per subsystem and the QP rows against nx.
    Campaign {
        #[arg(long, default_value = "2..6", value_parser = parse_range)]
        nx: (usize, usize),
        #[arg(long, default_value = "1..3", value_parser = parse_range)]
        nu: (usize, usize),
        #[arg(long, default_value_t = 3)]
        subsystems: usize,
        #[arg(long, default_value_t = 5)]
        seeds: u64,
        /// Budget per plant.
        #[arg(long, default_value_t = 300.0, value_parser = parse_seconds)]
        max_seconds: f64,
        /// Unknown next topology.
        #[arg(long)]
        unknown: bool,
        /// The family users bring instead (plants 1..=SEEDS: 3-5 subsystems,
        /// nx 2-4 and nu 1-2 per subsystem, next topology known for odd
        /// seeds, unknown for even): counts designed, refused, over budget.
        #[arg(long)]
        users: bool,
    },
    /// Print a random plant spec (seeded) on stdout: subsystems on a ring with
    /// nx, nu drawn from the ranges, state and input couplings.
    Generate {
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value_t = 5)]
        subsystems: usize,
        /// State dimensions, MIN..MAX or one value.
        #[arg(long, default_value = "2..6", value_parser = parse_range)]
        nx: (usize, usize),
        /// Input dimensions, MIN..MAX or one value (at most nx).
        #[arg(long, default_value = "1..3", value_parser = parse_range)]
        nu: (usize, usize),
        /// Number of topologies (known next topology, cyclic mode graph).
        #[arg(long, default_value_t = 3)]
        topologies: usize,
        /// Unknown next topology: every combination of the ring neighbours.
        #[arg(long)]
        unknown: bool,
        /// Largest coupling entry.
        #[arg(long, default_value_t = 0.03)]
        coupling: f64,
        /// No input couplings B_ij.
        #[arg(long)]
        no_input_coupling: bool,
    },
}

/// A positive, finite number of seconds.
fn parse_seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("`{s}`: need a positive number of seconds")),
    }
}

/// "A..B" or "A" as an inclusive range.
fn parse_range(s: &str) -> Result<(usize, usize), String> {
    let parse = |t: &str| t.trim().parse::<usize>().map_err(|e| format!("`{t}`: {e}"));
    let (a, b) = match s.split_once("..") {
        Some((a, b)) => (parse(a)?, parse(b.trim_start_matches('='))?),
        None => (parse(s)?, parse(s)?),
    };
    if a == 0 || a > b {
        return Err(format!("`{s}`: need 1 <= MIN <= MAX"));
    }
    Ok((a, b))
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
        Command::Campaign {
            nx,
            nu,
            subsystems,
            seeds,
            max_seconds,
            unknown,
            users,
        } => {
            if users {
                let t0 = std::time::Instant::now();
                let out = dswmpc_codegen::campaign::run_users(1..=seeds, max_seconds, &mut |l| {
                    eprintln!("[{:8.1} s] {l}", t0.elapsed().as_secs_f64())
                });
                println!("Design campaign: the users' family (3-5 subsystems, nx 2-4, nu 1-2, state and input couplings, next topology known or unknown), plants 1..{seeds}, budget {max_seconds} s per plant\n");
                print!("{}", dswmpc_codegen::campaign::users_table(&out));
                return ExitCode::SUCCESS;
            }
            let set = dswmpc_codegen::campaign::CampaignSettings {
                nx,
                nu,
                subsystems,
                seeds,
                max_seconds,
                unknown,
            };
            let t0 = std::time::Instant::now();
            let out = dswmpc_codegen::campaign::run_campaign(&set, &mut |l| {
                eprintln!("[{:8.1} s] {l}", t0.elapsed().as_secs_f64())
            });
            println!(
                "Design campaign: {} subsystems per plant on a ring (2 neighbours each), nu {}..{}, {} topologies, next topology {}, seeds 1..{}, budget {} s per plant\n",
                subsystems,
                nu.0,
                nu.1,
                if unknown { "all".to_string() } else { "3".to_string() },
                if unknown { "unknown" } else { "known" },
                seeds,
                max_seconds
            );
            print!("{}", dswmpc_codegen::campaign::table(&set, &out));
            ExitCode::SUCCESS
        }
        Command::Generate {
            seed,
            subsystems,
            nx,
            nu,
            topologies,
            unknown,
            coupling,
            no_input_coupling,
        } => {
            let shape = dswmpc_codegen::spec::generate::RandomPlant {
                seed,
                subsystems,
                nx,
                nu,
                coupling,
                input_coupling: !no_input_coupling,
                topologies,
                next_known: !unknown,
                ..Default::default()
            };
            print!("{}", dswmpc_codegen::spec::generate::random_spec(&shape));
            ExitCode::SUCCESS
        }
        Command::Design {
            spec,
            out,
            no_plots,
            quiet,
            max_seconds,
            phase_seconds,
        } => {
            let budget = dswmpc_codegen::DesignBudget {
                max_seconds,
                phase_seconds,
            };
            match dswmpc_codegen::run_design(&spec, &out, !no_plots, !quiet, &budget) {
                Ok(summary) => {
                    println!("{summary}");
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(e.exit_code())
                }
            }
        }
    }
}
