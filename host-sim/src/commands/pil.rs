//! `dswmpc-sim pil`: one subsystem's node as the firmware image on the
//! emulated Cortex-M4F, a station on a real bus (processor in the loop).

use super::print;
use super::station::{Station, StationArgs};
use clap::Args;
use dswmpc_sim::app::AppError;
use dswmpc_sim::bus::Queue;
use dswmpc_sim::stations::node_counts;
use dswmpc_sim::stations::pil::{run_pil, PilJob, PilSummary, BOARD_HZ};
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
    /// The station (`--tables`: the acceptance filter, and the digest the
    /// image's tables must have; `--deadline-ms` on the emulated core's
    /// clock, one instruction a nanosecond; `--record`: a step's time is its
    /// instructions).
    #[command(flatten)]
    station: StationArgs,
    /// The emulator.
    #[arg(long, default_value = "qemu-system-arm")]
    qemu: PathBuf,
}

/// Run the image as one node until the end of the run.
pub fn run(a: PilArgs) -> Result<(), AppError> {
    let timing = a.station.timing();
    let id = a.station.id;
    if !a.image.is_file() {
        return Err(AppError::input(format!(
            "--image {}: no such file (scripts/pil-image.sh builds it)",
            a.image.display()
        )));
    }
    let mut station = Station::open(&a.station, Queue::Kernel)?;
    let arena = bumpalo::Bump::new();
    let job = PilJob {
        image: a.image,
        qemu: a.qemu,
        start_timeout: Duration::from_secs(20),
    };
    let summary = station
        .run(timing, |data, io| {
            run_pil(data.tables_in::<f32>(&arena), id - 1, &job, io)
        })
        .map_err(|e| AppError::io(format!("PIL node {id}: {e}")))?;
    let mut counts = node_counts(id, &summary.node);
    counts.station = format!("node {id} (PIL)");
    counts.instructions_worst = Some(summary.image.worst);
    counts.instructions_mean = Some(summary.image.mean);
    station.finish(&counts)?;
    print(report(id, &summary))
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
