//! `dswmpc-sim tables`.

use super::print;
use clap::Args;
use dswmpc_sim::app::AppError;
use dswmpc_sim::paper::{tables_command, TablesOptions};
use std::path::PathBuf;

/// The paper's Tables 2 and 3 (state square errors on Examples 1-3), ours
/// beside the paper's, as GitHub markdown on stdout.
#[derive(Args)]
pub struct TablesArgs {
    /// The directory holding example1.toml .. example3.toml.
    #[arg(long, default_value = "examples/paper")]
    examples: PathBuf,
    /// Run the nodes' kernels in f64 (default f32, as on the target).
    #[arg(long)]
    f64: bool,
    /// Seed of the random switching signal of an example that scripts none (Example 2), as in `run`.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Also write the markdown to FILE (atomically).
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
}

pub fn run(a: TablesArgs) -> Result<(), AppError> {
    print(tables_command(&TablesOptions {
        examples: a.examples,
        f64: a.f64,
        seed: a.seed,
        out: a.out,
        progress: true,
    })?)
}
