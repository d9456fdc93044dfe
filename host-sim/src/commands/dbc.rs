//! `dswmpc-sim dbc`.

use super::print;
use clap::Args;
use dswmpc_sim::app::AppError;
use dswmpc_sim::protocol::dbc::dbc_command;
use std::path::PathBuf;

/// Write the DBC file of SPEC's bus (every frame of a run, for cantools,
/// SavvyCAN, Wireshark), from the kernel's frame layouts; no design.
#[derive(Args)]
pub struct DbcArgs {
    spec: PathBuf,
    /// The DBC file to write (atomically).
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
}

pub fn run(a: DbcArgs) -> Result<(), AppError> {
    print(dbc_command(&a.spec, &a.out)?)
}
