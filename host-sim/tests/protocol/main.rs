//! The protocol tools: the DBC generator (`dswmpc-sim dbc`) against the
//! kernel's codec, the committed docs/dswmpc.dbc against the generator, and
//! the bus-load figures (`dswmpc-sim busload`) against hand-computed frame
//! bit counts and response times.

use dswmpc_kernel::frames::*;
use dswmpc_sim::protocol::busload::*;
use dswmpc_sim::protocol::dbc::{dbc, dbc_command};
use dswmpc_sim::protocol::BusPlant;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::{Path, PathBuf};

mod busload;
mod busplan;
mod dbc;
mod response_time;

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/..");

/// A fresh directory of this test process.
fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dswmpc-protocol-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
