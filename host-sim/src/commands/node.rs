//! `dswmpc-sim node`: one subsystem's node on a real bus, as its own process.

use super::print;
use super::station::{Station, StationArgs};
use clap::Args;
use dswmpc_kernel::controller::Settings;
use dswmpc_sim::app::AppError;
use dswmpc_sim::bus::Queue;
use dswmpc_sim::stations::node::{run_node, NodeSummary};
use dswmpc_sim::stations::node_counts;

/// One subsystem's node on a real bus, as its own process: it steps on
/// the plant's Sync and exits on its end-of-run Sync.
#[derive(Args)]
pub struct NodeArgs {
    #[command(flatten)]
    station: StationArgs,
    /// Run the node's kernel in f64 (default f32, as on the target).
    #[arg(long)]
    f64: bool,
}

/// Run one node until the end of the run.
pub fn run(a: NodeArgs) -> Result<(), AppError> {
    let timing = a.station.timing();
    let id = a.station.id;
    let mut station = Station::open(&a.station, Queue::Deep)?;
    let arena = bumpalo::Bump::new();
    let index = id - 1;
    let settings = Settings::default();
    let summary = station
        .run(timing, |data, io| {
            if a.f64 {
                run_node(data.tables_in::<f64>(&arena), index, settings, io)
            } else {
                run_node(data.tables_in::<f32>(&arena), index, settings, io)
            }
        })
        .map_err(|e| AppError::io(format!("node {id}: {e}")))?;
    station.finish(&node_counts(id, &summary))?;
    print(report(id, &summary))
}

/// The node's last line: its steps and counters.
fn report(id: usize, summary: &NodeSummary) -> String {
    let s = summary.node;
    format!(
        "node {}: {} steps ({} forced), frames used {} ignored {} stale {} early {} rejected {} ({}), re-plans {} ({} late), error frames {}, frames dropped {}, send errors {}, rejoins {}",
        id,
        summary.steps,
        s.forced,
        s.used,
        s.ignored,
        s.stale,
        s.early,
        s.rejected,
        s.rejects,
        s.replans,
        s.replans_late,
        summary.transport.error_frames,
        summary.transport.dropped,
        summary.send_errors,
        s.rejoins
    )
}
