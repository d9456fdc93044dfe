//! `dswmpc-sim node` and `dswmpc-sim plant`: one station of a real bus per
//! process.

use super::node::{run_node, NodeTiming};
use super::plant::{run_plant, PlantTiming};
use super::READY_LINE;
use crate::app::{read_inputs, AppError, RunOptions};
use crate::bus::{candump::Logged, BusSpec, Transport};
use crate::output::{staging, summarize, write_run};
use crate::plant::Plant;
use dswmpc_codegen::lower::PlantData;
use dswmpc_kernel::controller::Settings;
use std::io::Write;
use std::path::PathBuf;

/// Where a node's or a plant's tables come from.
#[derive(Debug, Clone)]
pub enum TablesSource {
    /// A tables file (`lower::file`), as `run` writes it.
    File(PathBuf),
    /// A spec, designed here.
    Spec(PathBuf),
}

impl TablesSource {
    /// The tables: read from the file, or the spec designed here.
    pub fn load(&self) -> Result<PlantData, AppError> {
        match self {
            TablesSource::File(p) => dswmpc_codegen::lower::file::read(p).map_err(AppError::input),
            TablesSource::Spec(p) => {
                let spec = dswmpc_codegen::spec::read_spec(p)
                    .map_err(|e| AppError::input(e.to_string()))?;
                Ok(crate::app::design(&spec, false)?.lowered.plant)
            }
        }
    }
}

/// `dswmpc-sim lower`: design `spec` and write its tables file to `out`.
pub fn lower_command(
    spec: &std::path::Path,
    out: &std::path::Path,
    decentralized: bool,
) -> Result<String, AppError> {
    let s = dswmpc_codegen::spec::read_spec(spec).map_err(|e| AppError::input(e.to_string()))?;
    let v = crate::app::design(&s, false)?;
    let data = if decentralized {
        dswmpc_codegen::lower::plant_data_decentralized(&v.design)
            .map_err(|e| AppError::design(e.to_string()))?
    } else {
        v.lowered.plant
    };
    dswmpc_codegen::lower::file::write(out, &data).map_err(|e| AppError::io(e.to_string()))?;
    Ok(format!(
        "tables of {} ({} subsystems) in {}",
        data.name,
        data.subsystems.len(),
        out.display()
    ))
}

/// Options of `dswmpc-sim node`.
#[derive(Debug, Clone)]
pub struct NodeOptions {
    pub tables: TablesSource,
    /// 1-based subsystem number.
    pub id: usize,
    pub bus: BusSpec,
    pub timing: NodeTiming,
    pub f64: bool,
    /// JSON lines of every step.
    pub record: Option<PathBuf>,
    pub candump: Option<PathBuf>,
}

fn open_bus(spec: &BusSpec, candump: Option<&PathBuf>) -> Result<Box<dyn Transport>, AppError> {
    let bus = crate::bus::open(spec).map_err(|e| AppError::io(format!("{spec}: {e}")))?;
    Ok(match candump {
        Some(path) => {
            let f = std::fs::File::create(path)
                .map_err(|e| AppError::io(format!("{}: {e}", path.display())))?;
            Box::new(Logged::new(bus, Box::new(std::io::BufWriter::new(f))))
        }
        None => bus,
    })
}

/// Run one node until the end of the run; the lines to print.
pub fn node_command(o: &NodeOptions) -> Result<String, AppError> {
    let data = o.tables.load()?;
    let m = data.subsystems.len();
    if o.id == 0 || o.id > m {
        return Err(AppError::input(format!(
            "--id {}: the plant {} has subsystems 1..={m}",
            o.id, data.name
        )));
    }
    let mut record = match &o.record {
        Some(p) => Some(std::io::BufWriter::new(
            std::fs::File::create(p).map_err(|e| AppError::io(format!("{}: {e}", p.display())))?,
        )),
        None => None,
    };
    let mut bus = open_bus(&o.bus, o.candump.as_ref())?;
    let mut ready = || {
        println!("{READY_LINE}");
        let _ = std::io::stdout().flush();
    };
    let mut rec = |r: &super::StepRecord| {
        if let Some(w) = record.as_mut() {
            let _ = writeln!(w, "{}", serde_json::to_string(r).unwrap_or_default());
        }
    };
    let arena = bumpalo::Bump::new();
    let index = o.id - 1;
    let summary = if o.f64 {
        let t = data.tables_in::<f64>(&arena);
        run_node(
            t,
            index,
            Settings::default(),
            bus.as_mut(),
            o.timing,
            &mut ready,
            &mut rec,
        )
    } else {
        let t = data.tables_in::<f32>(&arena);
        run_node(
            t,
            index,
            Settings::default(),
            bus.as_mut(),
            o.timing,
            &mut ready,
            &mut rec,
        )
    }
    .map_err(|e| AppError::io(format!("node {}: {e}", o.id)))?;
    if let Some(w) = record.as_mut() {
        w.flush()
            .map_err(|e| AppError::io(format!("--record: {e}")))?;
    }
    let counts = super::node_counts(o.id, &summary);
    println!(
        "{}{}",
        super::STATS_PREFIX,
        serde_json::to_string(&counts).unwrap_or_default()
    );
    let s = summary.node;
    Ok(format!(
        "node {}: {} steps ({} forced), frames used {} ignored {} stale {} rejected {} ({}), re-plans {} ({} late), error frames {}, send errors {}, rejoins {}",
        o.id,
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
    ))
}

/// Options of `dswmpc-sim plant`: the run's inputs as for `run` (spec,
/// switching signal, x0, steps, seed), its bus and clocks.
#[derive(Debug, Clone)]
pub struct PlantOptions {
    pub run: RunOptions,
    /// The tables (default: designed from the spec).
    pub tables: Option<PathBuf>,
    pub bus: BusSpec,
    pub timing: PlantTiming,
    /// Wait this long after opening the bus before the first Sync (the nodes join).
    pub wait: std::time::Duration,
}

/// Run the plant on the bus; write trajectory.csv and summary.json (the rows
/// as the plant saw them: no nominal states, no QP status) to `run.out`.
pub fn plant_command(o: &PlantOptions) -> Result<String, AppError> {
    if o.run.steps == 0 {
        return Err(AppError::input("--steps must be at least 1"));
    }
    crate::output::check_output_dir(&o.run.out).map_err(AppError::io)?;
    let p = read_inputs(&o.run)?;
    let data = match &o.tables {
        Some(f) => TablesSource::File(f.clone()).load()?,
        None => crate::app::design(&p.spec, false)?.lowered.plant,
    };
    let arena = bumpalo::Bump::new();
    let tables = data.tables_in::<f32>(&arena);
    let plan = dswmpc_codegen::startup::plan(tables, p.signal.at(0), &p.x0, tables.dwell_time).ok();
    let mut bus = open_bus(&o.bus, o.run.candump.as_ref())?;
    std::thread::sleep(o.wait);
    let plant = Plant::new(&p.spec);
    let steps = p.signal.len();
    let mut progress = |t: usize| {
        if o.run.progress && (t + 1).is_multiple_of(100) {
            eprintln!("plant: tick {} of {steps}", t + 1);
        }
    };
    let (run, stats) = run_plant(
        "dswmpc",
        tables,
        &plant,
        &p.signal,
        &p.x0,
        plan.as_ref(),
        bus.as_mut(),
        o.timing,
        &mut progress,
    )
    .map_err(|e| AppError::io(e.to_string()))?;
    let s = summarize(&run, &plant, crate::app::iteration_bound(tables));
    let tmp = staging(&o.run.out).map_err(AppError::io)?;
    write_run(&tmp, Some(&run), &s).map_err(AppError::io)?;
    crate::output::commit(&tmp, &o.run.out).map_err(AppError::io)?;
    let c = stats.coordinator;
    Ok(format!(
        "plant: {} ticks, SSE {:.4}, violations {}, actuations missing {} late {} duplicated {}, frames rejected {} ({}), unknown ids {}, restarts {} ({} without a plan), ticks on the deadline {}, error frames {}, rejoins {} ({} refused), tick wall time mean {:.0} us max {} us\noutputs in {}",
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
        c.rejoins,
        c.rejoins_refused,
        s.mean_tick_us,
        s.max_tick_us,
        o.run.out.display()
    ))
}
