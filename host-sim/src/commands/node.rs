//! `dswmpc-sim node`: one subsystem's node on a real bus, as its own process.

use super::{open_bus, print, tables_source};
use clap::Args;
use dswmpc_kernel::controller::Settings;
use dswmpc_sim::app::AppError;
use dswmpc_sim::bus::BusSpec;
use dswmpc_sim::stations::node::{run_node, NodeIo, NodeSummary, NodeTiming};
use dswmpc_sim::stations::{node_counts, StepRecord, READY_LINE, STATS_PREFIX};
use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

/// One subsystem's node on a real bus, as its own process: it steps on
/// the plant's Sync and exits on its end-of-run Sync.
#[derive(Args)]
pub struct NodeArgs {
    /// The tables file a run wrote (`tables.bin`).
    #[arg(long, conflicts_with = "spec", required_unless_present = "spec")]
    tables: Option<PathBuf>,
    /// Or a spec, designed by the node itself (seconds).
    #[arg(long)]
    spec: Option<PathBuf>,
    /// The subsystem, 1-based.
    #[arg(long)]
    id: usize,
    /// `socketcan:IFACE` or `udp-multicast[:GROUP:PORT]`.
    #[arg(long)]
    bus: BusSpec,
    /// From the Sync to the node's forced step (with what it has).
    #[arg(long, default_value_t = 500)]
    deadline_ms: u64,
    /// Exit with an error after this long without a Sync.
    #[arg(long, default_value_t = 30)]
    idle_timeout_s: u64,
    #[arg(long)]
    f64: bool,
    /// Write every step as JSON lines.
    #[arg(long)]
    record: Option<PathBuf>,
    /// Log what the node sent and received (candump -L).
    #[arg(long)]
    candump: Option<PathBuf>,
}

/// Run one node until the end of the run.
pub fn run(a: NodeArgs) -> Result<(), AppError> {
    let timing = NodeTiming {
        deadline: Duration::from_millis(a.deadline_ms.max(1)),
        idle_timeout: Duration::from_secs(a.idle_timeout_s.max(1)),
    };
    let data = tables_source(a.tables, a.spec).load()?;
    let m = data.subsystems.len();
    if a.id == 0 || a.id > m {
        return Err(AppError::input(format!(
            "--id {}: the plant {} has subsystems 1..={m}",
            a.id, data.name
        )));
    }
    let mut record = match &a.record {
        Some(p) => Some(std::io::BufWriter::new(
            std::fs::File::create(p).map_err(|e| AppError::io(format!("{}: {e}", p.display())))?,
        )),
        None => None,
    };
    let mut bus = open_bus(&a.bus, a.candump.as_ref())?;
    let mut ready = || {
        println!("{READY_LINE}");
        let _ = std::io::stdout().flush();
    };
    let mut rec = |r: &StepRecord| {
        if let Some(w) = record.as_mut() {
            let _ = writeln!(w, "{}", serde_json::to_string(r).unwrap_or_default());
        }
    };
    let arena = bumpalo::Bump::new();
    let index = a.id - 1;
    let settings = Settings::default();
    let io = NodeIo {
        bus: bus.as_mut(),
        timing,
        ready: &mut ready,
        record: &mut rec,
    };
    let summary = if a.f64 {
        run_node(data.tables_in::<f64>(&arena), index, settings, io)
    } else {
        run_node(data.tables_in::<f32>(&arena), index, settings, io)
    }
    .map_err(|e| AppError::io(format!("node {}: {e}", a.id)))?;
    if let Some(w) = record.as_mut() {
        w.flush()
            .map_err(|e| AppError::io(format!("--record: {e}")))?;
    }
    let counts = node_counts(a.id, &summary);
    println!(
        "{STATS_PREFIX}{}",
        serde_json::to_string(&counts).unwrap_or_default()
    );
    print(report(a.id, &summary))
}

/// The node's last line: its steps and counters.
fn report(id: usize, summary: &NodeSummary) -> String {
    let s = summary.node;
    format!(
        "node {}: {} steps ({} forced), frames used {} ignored {} stale {} rejected {} ({}), re-plans {} ({} late), error frames {}, send errors {}, rejoins {}",
        id,
        summary.steps,
        s.forced,
        s.used,
        s.ignored,
        s.stale,
        s.rejected,
        s.rejects,
        s.replans,
        s.replans_late,
        summary.transport.error_frames,
        summary.send_errors,
        s.rejoins
    )
}
