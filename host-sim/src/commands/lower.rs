//! `dswmpc-sim lower`.

use super::print;
use clap::Args;
use dswmpc_sim::app::{design, AppError};
use std::path::PathBuf;

/// Design SPEC and write its tables file (for `node --tables` and `plant --tables`).
#[derive(Args)]
pub struct LowerArgs {
    spec: PathBuf,
    #[arg(long)]
    out: PathBuf,
    /// The DeSwMPC baseline's tables instead of DSwMPC's.
    #[arg(long)]
    decentralized: bool,
}

/// Design the spec and write its tables file.
pub fn run(a: LowerArgs) -> Result<(), AppError> {
    let s = dswmpc_codegen::spec::read_spec(&a.spec).map_err(|e| AppError::input(e.to_string()))?;
    let v = design(&s, false)?;
    let data = if a.decentralized {
        dswmpc_codegen::lower::plant_data_decentralized(&v.design)
            .map_err(|e| AppError::design(e.to_string()))?
    } else {
        v.lowered.plant
    };
    dswmpc_host::file::write(&a.out, &data).map_err(|e| AppError::io(e.to_string()))?;
    print(format!(
        "tables of {} ({} subsystems) in {}",
        data.name,
        data.subsystems.len(),
        a.out.display()
    ))
}
