//! `dswmpc-sim run`.

use super::{plant_timing, print, LoopArgs};
use clap::{Args, ValueEnum};
use dswmpc_sim::app::{run_command, AppError, Kind, RealBus, RunOptions};
use dswmpc_sim::bus::BusSpec;
use dswmpc_sim::stations::node::NodeTiming;
use dswmpc_sim::stations::run::PilNodes;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

#[derive(Clone, Copy, ValueEnum)]
pub enum ControllerArg {
    Dswmpc,
    Cswmpc,
    Deswmpc,
    /// The three in turn, each in DIR/<controller>/, and a comparison plot.
    All,
}

/// Design SPEC and run it in closed loop; write trajectory.csv, summary.json and plots.
#[derive(Args)]
pub struct RunArgs {
    spec: PathBuf,
    #[arg(long, value_enum, default_value = "dswmpc")]
    controller: ControllerArg,
    #[command(flatten)]
    inputs: LoopArgs,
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
    /// The nodes' bus: `inproc` (one process), `socketcan:IFACE` or
    /// `udp-multicast[:GROUP:PORT]` (one process per node, the plant here).
    #[arg(long, default_value = "inproc")]
    bus: BusSpec,
    /// On a real bus: the control period (0: the next tick once every node answered).
    #[arg(long, default_value_t = 0)]
    period_ms: u64,
    /// On a real bus: the plant's deadline after the Sync (default: the period, or 1000 ms).
    #[arg(long)]
    deadline_ms: Option<u64>,
    /// On a real bus: the nodes' deadline after the Sync (their forced step).
    #[arg(long)]
    node_deadline_ms: Option<u64>,
    /// On a real bus: the plant on segment 0 and node i on segment i (UDP
    /// port + i, or vcanN + i); a gateway (tests/python's fault injector)
    /// forwards between them.
    #[arg(long)]
    isolate: bool,
    /// On a real bus: node K as the firmware image IMAGE (`dswmpc-pil`, built
    /// with this spec's tables) on the emulated Cortex-M4F in place of a host
    /// process; repeat for more nodes, or `all=IMAGE` for every node.
    #[arg(long, value_name = "K=IMAGE")]
    pil: Vec<String>,
    /// The emulator of --pil.
    #[arg(long)]
    qemu: Option<PathBuf>,
    /// The nodes' tables file (`dswmpc-sim lower`) instead of designing SPEC
    /// here (for a machine or VM that should not design; DSwMPC or DeSwMPC only).
    #[arg(long)]
    tables: Option<PathBuf>,
}

impl RunArgs {
    fn options(self) -> Result<RunOptions, AppError> {
        let controllers = match self.controller {
            ControllerArg::Dswmpc => vec![Kind::Dswmpc],
            ControllerArg::Cswmpc => vec![Kind::Cswmpc],
            ControllerArg::Deswmpc => vec![Kind::Deswmpc],
            ControllerArg::All => Kind::ALL.to_vec(),
        };
        let bus = match self.bus {
            BusSpec::InProcess if !self.pil.is_empty() => {
                return Err(AppError::input(
                    "--pil needs a real bus (--bus udp-multicast or socketcan:IFACE)",
                ))
            }
            BusSpec::InProcess => None,
            spec => {
                let plant = plant_timing(self.period_ms, self.deadline_ms)?;
                // the nodes step before the plant's deadline
                let node_ms = self
                    .node_deadline_ms
                    .unwrap_or((plant.deadline.as_millis() as u64 / 2).max(1));
                Some(RealBus {
                    spec,
                    plant,
                    node: NodeTiming {
                        deadline: Duration::from_millis(node_ms),
                        ..NodeTiming::default()
                    },
                    exe: std::env::current_exe().map_err(|e| AppError::input(e.to_string()))?,
                    isolate: self.isolate,
                    pil: PilNodes {
                        images: pil_images(&self.pil)?,
                        qemu: self.qemu.clone(),
                    },
                })
            }
        };
        let mut o = RunOptions::new(self.spec, self.out);
        self.inputs.apply(&mut o);
        o.controllers = controllers;
        o.f64 = self.f64;
        o.dump_qp = self.dump_qp;
        o.candump = self.candump;
        o.plots = !self.no_plots;
        o.progress = true;
        o.bus = bus;
        o.tables = self.tables;
        Ok(o)
    }
}

/// `--pil K=IMAGE` (or `all=IMAGE`) as subsystem to image; `all` is kept
/// as subsystem 0, expanded once the plant's size is known.
fn pil_images(args: &[String]) -> Result<BTreeMap<usize, PathBuf>, AppError> {
    let mut images = BTreeMap::new();
    for a in args {
        let bad = || AppError::input(format!("--pil {a}: expected K=IMAGE or all=IMAGE"));
        let (k, image) = a.split_once('=').ok_or_else(bad)?;
        let k = match k {
            "all" => 0,
            k => k.parse::<usize>().ok().filter(|&k| k > 0).ok_or_else(bad)?,
        };
        if images.insert(k, PathBuf::from(image)).is_some() {
            return Err(AppError::input(format!("--pil {a}: node {k} given twice")));
        }
    }
    Ok(images)
}

pub fn run(args: RunArgs) -> Result<(), AppError> {
    print(run_command(&args.options()?)?)
}
