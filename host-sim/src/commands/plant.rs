//! `dswmpc-sim plant`: the plant, the switching signal and the coordinator
//! on a real bus.

use super::{open_bus, plant_timing, print, LoopArgs};
use clap::Args;
use dswmpc_sim::app::{design, iteration_bound, read_inputs, AppError, RunOptions, TablesSource};
use dswmpc_sim::bus::BusSpec;
use dswmpc_sim::output::{check_output_dir, commit, staging, summarize, write_run};
use dswmpc_sim::plant::Plant;
use dswmpc_sim::stations::plant::{run_plant, PlantJob, PlantStats};
use std::path::PathBuf;
use std::time::Duration;

/// The plant, the switching signal and the coordinator on a real bus:
/// the time master of the nodes (`dswmpc-sim node`, one per subsystem).
#[derive(Args)]
pub struct PlantArgs {
    spec: PathBuf,
    /// `socketcan:IFACE` or `udp-multicast[:GROUP:PORT]`.
    #[arg(long)]
    bus: BusSpec,
    /// The tables file (default: the spec designed here).
    #[arg(long)]
    tables: Option<PathBuf>,
    #[command(flatten)]
    inputs: LoopArgs,
    /// The control period; 0: the next tick as soon as every node answered.
    #[arg(long, default_value_t = 0)]
    period_ms: u64,
    /// From the Sync to the tick's deadline (default: the period, or 1000 ms without one).
    #[arg(long)]
    deadline_ms: Option<u64>,
    /// Wait before the first Sync, for the nodes to join.
    #[arg(long, default_value_t = 1000)]
    wait_ms: u64,
    /// Log the whole bus (candump -L).
    #[arg(long)]
    candump: Option<PathBuf>,
    #[arg(long)]
    out: PathBuf,
}

/// Run the plant on the bus; write trajectory.csv and summary.json (the rows
/// as the plant saw them: no nominal states, no QP status) to `--out`.
pub fn run(a: PlantArgs) -> Result<(), AppError> {
    let timing = plant_timing(a.period_ms, a.deadline_ms)?;
    let mut o = RunOptions::new(a.spec, a.out);
    a.inputs.apply(&mut o);
    o.candump = a.candump;
    o.plots = false;
    o.progress = true;
    if o.steps == 0 {
        return Err(AppError::input("--steps must be at least 1"));
    }
    check_output_dir(&o.out)?;
    let p = read_inputs(&o)?;
    let data = match a.tables {
        Some(f) => TablesSource::File(f).load()?,
        None => design(&p.spec, false)?.lowered.plant,
    };
    let arena = bumpalo::Bump::new();
    let tables = data.tables_in::<f32>(&arena);
    let plan = dswmpc_host::startup::plan(tables, p.signal.at(0), &p.x0, tables.dwell_time).ok();
    let mut bus = open_bus(&a.bus, o.candump.as_ref(), dswmpc_sim::bus::Queue::Deep)?;
    std::thread::sleep(Duration::from_millis(a.wait_ms));
    let plant = Plant::new(&p.spec);
    let steps = p.signal.len();
    let mut progress = |t: usize| {
        if o.progress && (t + 1).is_multiple_of(100) {
            eprintln!("plant: tick {} of {steps}", t + 1);
        }
    };
    let job = PlantJob {
        controller: "dswmpc",
        tables,
        plant: &plant,
        signal: &p.signal,
        x0: &p.x0,
        start: plan.as_ref(),
    };
    let (run, stats) = run_plant(&job, bus.as_mut(), timing, &mut progress)
        .map_err(|e| AppError::io(e.to_string()))?;
    let s = summarize(&run, &plant, iteration_bound(tables));
    let tmp = staging(&o.out)?;
    write_run(&tmp, Some(&run), &s)?;
    commit(&tmp, &o.out)?;
    print(report(&stats, &s, &o.out))
}

/// The plant's report: its counters, and where the outputs are.
fn report(stats: &PlantStats, s: &dswmpc_sim::record::Summary, out: &std::path::Path) -> String {
    let c = stats.coordinator;
    format!(
        "plant: {} ticks, SSE {:.4}, violations {}, actuations missing {} late {} duplicated {}, frames rejected {} ({}), unknown ids {}, restarts {} ({} without a plan), ticks on the deadline {}, error frames {}, frames dropped {}, rejoins {} ({} refused), tick wall time mean {:.0} us max {} us\noutputs in {}",
        c.ticks,
        s.sse.total,
        s.violations,
        c.missing,
        c.late,
        c.duplicates,
        c.rejected,
        c.rejects,
        c.unknown_ids,
        stats.restarts,
        stats.restarts_failed,
        stats.deadline_ticks,
        stats.transport.error_frames,
        stats.transport.dropped,
        c.rejoins,
        c.rejoins_refused,
        s.mean_tick_us,
        s.max_tick_us,
        out.display()
    )
}
