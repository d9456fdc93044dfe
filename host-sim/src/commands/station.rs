//! What a node process opens before it runs, shared by `node` (the kernel
//! node on the host) and `pil` (the firmware image): its tables, its bus,
//! its step records; and what it says to its parent (`run`): the ready line
//! once it is on the bus, the stats line at its end.

use super::{open_bus, tables_source};
use clap::Args;
use dswmpc_host::data::PlantData;
use dswmpc_sim::app::AppError;
use dswmpc_sim::bus::{BusSpec, Queue, Transport};
use dswmpc_sim::record::StationCounts;
use dswmpc_sim::stations::node::{NodeIo, NodeTiming};
use dswmpc_sim::stations::{StepRecord, READY_LINE, STATS_PREFIX};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;
use std::time::Duration;

/// The arguments every node process takes (`node` and `pil`).
#[derive(Args)]
pub struct StationArgs {
    /// The tables file a run wrote (`tables.bin`).
    #[arg(long, conflicts_with = "spec", required_unless_present = "spec")]
    pub tables: Option<PathBuf>,
    /// Or a spec, designed by the process itself (seconds).
    #[arg(long)]
    pub spec: Option<PathBuf>,
    /// The subsystem, 1-based.
    #[arg(long)]
    pub id: usize,
    /// `socketcan:IFACE` or `udp-multicast[:GROUP:PORT]`.
    #[arg(long)]
    pub bus: BusSpec,
    /// From the Sync to the node's forced step (with what it has), on the
    /// node's own clock.
    #[arg(long, default_value_t = 500)]
    pub deadline_ms: u64,
    /// Exit with an error after this long without a Sync.
    #[arg(long, default_value_t = 30)]
    pub idle_timeout_s: u64,
    /// Write every step as JSON lines.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Log what the station sent and received (candump -L).
    #[arg(long)]
    pub candump: Option<PathBuf>,
}

impl StationArgs {
    pub fn timing(&self) -> NodeTiming {
        NodeTiming {
            deadline: Duration::from_millis(self.deadline_ms.max(1)),
            idle_timeout: Duration::from_secs(self.idle_timeout_s.max(1)),
        }
    }
}

/// A node process's tables, bus and record file, opened.
pub struct Station {
    pub data: PlantData,
    bus: Box<dyn Transport>,
    record: Option<BufWriter<File>>,
}

impl Station {
    /// Load the tables (refusing an id the plant has not), create the record
    /// file and open the bus with `queue`.
    pub fn open(a: &StationArgs, queue: Queue) -> Result<Station, AppError> {
        let data = tables_source(a.tables.clone(), a.spec.clone()).load()?;
        let m = data.subsystems.len();
        if a.id == 0 || a.id > m {
            return Err(AppError::input(format!(
                "--id {}: the plant {} has subsystems 1..={m}",
                a.id, data.name
            )));
        }
        let record = match &a.record {
            Some(p) => {
                Some(BufWriter::new(File::create(p).map_err(|e| {
                    AppError::io(format!("{}: {e}", p.display()))
                })?))
            }
            None => None,
        };
        let bus = open_bus(&a.bus, a.candump.as_ref(), queue)?;
        Ok(Station { data, bus, record })
    }

    /// Run `f` on the station's tables and its [`NodeIo`]: the ready line on
    /// stdout, every step a JSON line of the record file.
    pub fn run<R>(&mut self, timing: NodeTiming, f: impl FnOnce(&PlantData, NodeIo<'_>) -> R) -> R {
        let Station { data, bus, record } = self;
        let mut ready = || {
            println!("{READY_LINE}");
            let _ = std::io::stdout().flush();
        };
        let mut rec = |r: &StepRecord| {
            if let Some(w) = record.as_mut() {
                let _ = writeln!(w, "{}", serde_json::to_string(r).unwrap_or_default());
            }
        };
        let io = NodeIo {
            bus: bus.as_mut(),
            timing,
            ready: &mut ready,
            record: &mut rec,
        };
        f(data, io)
    }

    /// The end: the record file flushed, the stats line for the parent.
    pub fn finish(mut self, counts: &StationCounts) -> Result<(), AppError> {
        if let Some(w) = self.record.as_mut() {
            w.flush()
                .map_err(|e| AppError::io(format!("--record: {e}")))?;
        }
        println!(
            "{STATS_PREFIX}{}",
            serde_json::to_string(counts).unwrap_or_default()
        );
        Ok(())
    }
}
