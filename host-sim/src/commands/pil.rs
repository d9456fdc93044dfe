//! `dswmpc-sim pil`: one subsystem's node as the firmware image on the
//! emulated Cortex-M4F, a station on a real bus (processor in the loop).

use super::{open_bus, print, tables_source};
use clap::Args;
use dswmpc_sim::app::AppError;
use dswmpc_sim::bus::BusSpec;
use dswmpc_sim::stations::node::{NodeIo, NodeTiming};
use dswmpc_sim::stations::pil::{run_pil, PilJob, PilSummary, BOARD_HZ};
use dswmpc_sim::stations::{node_counts, StepRecord, READY_LINE, STATS_PREFIX};
use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

/// One subsystem's node as the `dswmpc-pil` firmware image under QEMU
/// (mps2-an386, -icount shift=0), its serial CAN link bridged to the bus: it
/// steps on the plant's Sync and ends on its end-of-run Sync, as `node` does.
#[derive(Args)]
pub struct PilArgs {
    /// The `dswmpc-pil` ELF, built with the tables of this plant.
    #[arg(long)]
    image: PathBuf,
    /// The tables file a run wrote (`tables.bin`): the acceptance filter, and
    /// the digest the image's tables must have.
    #[arg(long, conflicts_with = "spec", required_unless_present = "spec")]
    tables: Option<PathBuf>,
    /// Or a spec, designed here (seconds).
    #[arg(long)]
    spec: Option<PathBuf>,
    /// The subsystem, 1-based.
    #[arg(long)]
    id: usize,
    /// `socketcan:IFACE` or `udp-multicast[:GROUP:PORT]`.
    #[arg(long)]
    bus: BusSpec,
    /// From the Sync to the node's forced step, on the emulated core's clock
    /// (one instruction a nanosecond).
    #[arg(long, default_value_t = 500)]
    deadline_ms: u64,
    /// Exit with an error after this long without a frame.
    #[arg(long, default_value_t = 30)]
    idle_timeout_s: u64,
    /// The emulator.
    #[arg(long, default_value = "qemu-system-arm")]
    qemu: PathBuf,
    /// Write every step as JSON lines (its time: the step's instructions).
    #[arg(long)]
    record: Option<PathBuf>,
    /// Log what the bridge sent and received (candump -L).
    #[arg(long)]
    candump: Option<PathBuf>,
}

/// Run the image as one node until the end of the run.
pub fn run(a: PilArgs) -> Result<(), AppError> {
    let timing = NodeTiming {
        deadline: Duration::from_millis(a.deadline_ms.max(1)),
        idle_timeout: Duration::from_secs(a.idle_timeout_s.max(1)),
    };
    if !a.image.is_file() {
        return Err(AppError::input(format!(
            "--image {}: no such file (scripts/pil-image.sh builds it)",
            a.image.display()
        )));
    }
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
    let job = PilJob {
        image: a.image,
        qemu: a.qemu,
        start_timeout: Duration::from_secs(20),
    };
    let io = NodeIo {
        bus: bus.as_mut(),
        timing,
        ready: &mut ready,
        record: &mut rec,
    };
    let summary = run_pil(data.tables_in::<f32>(&arena), a.id - 1, &job, io)
        .map_err(|e| AppError::io(format!("PIL node {}: {e}", a.id)))?;
    if let Some(w) = record.as_mut() {
        w.flush()
            .map_err(|e| AppError::io(format!("--record: {e}")))?;
    }
    let mut counts = node_counts(a.id, &summary.node);
    counts.station = format!("node {} (PIL)", a.id);
    counts.instructions_worst = Some(summary.image.worst);
    counts.instructions_mean = Some(summary.image.mean);
    println!(
        "{STATS_PREFIX}{}",
        serde_json::to_string(&counts).unwrap_or_default()
    );
    print(report(a.id, &summary))
}

/// The station's last line: its steps, their instructions, its counters.
fn report(id: usize, s: &PilSummary) -> String {
    let us = |insns: u64| insns as f64 * 1e6 / BOARD_HZ as f64;
    let n = s.node.node;
    format!(
        "PIL node {}: {} steps ({} forced), instructions per step worst {} ({:.1} us at 170 MHz) mean {} ({:.1} us), re-plans {} ({} late), rejected {}, stale {}, link: malformed {} closed {} unsendable {}, send errors {}",
        id,
        s.node.steps,
        n.forced,
        s.image.worst,
        us(s.image.worst),
        s.image.mean,
        us(s.image.mean),
        n.replans,
        n.replans_late,
        n.rejected,
        n.stale,
        s.image.malformed,
        s.image.closed,
        s.image.unsendable,
        s.node.send_errors
    )
}
