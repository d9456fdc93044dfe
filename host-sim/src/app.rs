//! `dswmpc-sim run`: design the spec, run the chosen controllers in closed
//! loop, write their trajectories, summaries and plots.

use crate::baselines::Centralized;
use crate::bus::InProcessBus;
use crate::output::{infeasible_summary, staging, summarize, write_run};
use crate::plant::Plant;
use crate::record::{Run, Summary};
use crate::signal::Signal;
use dswmpc_codegen::design::Design;
use dswmpc_codegen::lower::{plant_data_decentralized, Lowered};
use dswmpc_codegen::spec::Spec;
use dswmpc_codegen::Verified;
use dswmpc_host::data::PlantData;
use nalgebra::DVector;
use std::io::Write;
use std::path::{Path, PathBuf};

pub use crate::error::AppError;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Dswmpc,
    Cswmpc,
    Deswmpc,
}

impl Kind {
    pub const ALL: [Kind; 3] = [Kind::Dswmpc, Kind::Cswmpc, Kind::Deswmpc];
    pub fn name(self) -> &'static str {
        match self {
            Kind::Dswmpc => "dswmpc",
            Kind::Cswmpc => "cswmpc",
            Kind::Deswmpc => "deswmpc",
        }
    }
}

/// Options of `run`.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub spec: PathBuf,
    pub controllers: Vec<Kind>,
    pub switching: Option<PathBuf>,
    pub x0: Option<PathBuf>,
    pub steps: usize,
    pub seed: u64,
    pub f64: bool,
    pub dump_qp: Option<PathBuf>,
    pub candump: Option<PathBuf>,
    pub out: PathBuf,
    pub plots: bool,
    pub progress: bool,
    /// The node controllers on a real bus (`None`: the in-process bus).
    pub bus: Option<RealBus>,
    /// The nodes' tables file (`dswmpc-sim lower`) instead of a design.
    pub tables: Option<PathBuf>,
}

impl RunOptions {
    /// DSwMPC on `spec` for the paper's 15 steps, outputs in `out`, every
    /// other option at its default (the spec's switching signal and x0, seed 1,
    /// f32 nodes, the in-process bus, plots, no progress bars).
    pub fn new(spec: impl Into<PathBuf>, out: impl Into<PathBuf>) -> Self {
        RunOptions {
            spec: spec.into(),
            controllers: vec![Kind::Dswmpc],
            switching: None,
            x0: None,
            steps: 15,
            seed: 1,
            f64: false,
            dump_qp: None,
            candump: None,
            out: out.into(),
            plots: true,
            progress: false,
            bus: None,
            tables: None,
        }
    }
}

/// A real bus for the node controllers: which, its clocks, and the
/// `dswmpc-sim` executable that runs each node as a process.
#[derive(Debug, Clone)]
pub struct RealBus {
    pub spec: crate::bus::BusSpec,
    pub plant: crate::stations::plant::PlantTiming,
    pub node: crate::stations::node::NodeTiming,
    pub exe: PathBuf,
    /// Every station on its own segment (a gateway forwards; see
    /// [`crate::bus::BusSpec::station`]).
    pub isolate: bool,
    /// The nodes run as firmware images on the emulated core
    /// ([`crate::stations::pil`]) in place of host processes.
    pub pil: crate::stations::run::PilNodes,
}

/// The inputs of a run, resolved.
pub struct Prepared {
    pub spec: Spec,
    pub design: Design,
    /// The design's tables, with the sampled QP iteration bounds.
    pub lowered: Lowered,
    pub signal: Signal,
    pub x0: Vec<DVector<f64>>,
}

/// The inputs of a run without its design: the spec, the switching signal, x0.
pub struct Inputs {
    pub spec: Spec,
    pub signal: Signal,
    pub x0: Vec<DVector<f64>>,
}

/// Read the spec and the inputs (no design).
pub fn read_inputs(o: &RunOptions) -> Result<Inputs, AppError> {
    let spec =
        dswmpc_codegen::spec::read_spec(&o.spec).map_err(|e| AppError::input(e.to_string()))?;
    let signal = match &o.switching {
        Some(p) => {
            Signal::read_csv(p, &spec, o.steps).map_err(|e| AppError::input(e.to_string()))?
        }
        None => match Signal::from_spec(&spec, o.steps)
            .map_err(|e| AppError::input(format!("{}: field `switching`: {e}", spec.file)))?
        {
            Some(s) => s,
            None => Signal::random(&spec, o.steps, o.seed, None),
        },
    };
    let x0 = match &o.x0 {
        Some(p) => crate::inputs::read_x0(p, &spec).map_err(|e| AppError::input(e.to_string()))?,
        None => spec
            .subsystems
            .iter()
            .enumerate()
            .map(|(i, s)| {
                s.x0.clone().ok_or_else(|| {
                    AppError::input(format!(
                        "{}: field `subsystem[{i}].x0`: no initial state in the spec; give one or pass --x0 FILE",
                        spec.file
                    ))
                })
            })
            .collect::<Result<_, _>>()?,
    };
    Ok(Inputs { spec, signal, x0 })
}

/// Read the spec and the inputs, design (with verification).
pub fn prepare(o: &RunOptions) -> Result<Prepared, AppError> {
    let Inputs { spec, signal, x0 } = read_inputs(o)?;
    let v = design(&spec, o.progress)?;
    Ok(Prepared {
        spec,
        design: v.design,
        lowered: v.lowered,
        signal,
        x0,
    })
}

/// Design, lower and verify `spec` (progress bars on the terminal if `progress`).
///
/// A process designs each spec once: the design is a function of the spec
/// alone (the same bytes on every run and machine, scripts/check-determinism.sh),
/// so a later call with an equal spec gets a copy of the first one's result
/// (a campaign's or a test suite's runs of one plant; a CLI command designs
/// once anyway). Failures are not kept.
pub fn design(spec: &Spec, progress: bool) -> Result<Verified, AppError> {
    use std::sync::{Arc, Mutex};
    type Slot = Arc<Mutex<Option<Verified>>>;
    static DESIGNED: Mutex<Vec<(String, Slot)>> = Mutex::new(Vec::new());
    let key = format!("{spec:?}");
    let slot = {
        let mut all = DESIGNED.lock().unwrap_or_else(|e| e.into_inner());
        match all.iter().find(|(k, _)| *k == key) {
            Some((_, s)) => s.clone(),
            None => {
                let s = Slot::default();
                all.push((key, s.clone()));
                s
            }
        }
    };
    // held while designing: another thread with the same spec waits for it
    let mut kept = slot.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(v) = kept.as_ref() {
        return Ok(v.clone());
    }
    let v = if progress {
        dswmpc_codegen::design_and_verify(spec, &dswmpc_codegen::Bars::new())
    } else {
        dswmpc_codegen::design_and_verify(spec, &dswmpc_codegen::design::NoProgress)
    }
    .map_err(|e| AppError::design(e.to_string()))?;
    *kept = Some(v.clone());
    Ok(v)
}

/// The largest QP iteration bound of the tables (the nodes' default cap).
pub fn iteration_bound<T>(tables: &dswmpc_kernel::tables::PlantTable<T>) -> u16 {
    tables
        .subsystems
        .iter()
        .map(|s| s.max_iterations)
        .max()
        .unwrap_or(0)
}

/// Where a node's or a replay's tables come from.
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
            TablesSource::File(p) => dswmpc_host::file::read(p).map_err(AppError::input),
            TablesSource::Spec(p) => {
                let spec = dswmpc_codegen::spec::read_spec(p)
                    .map_err(|e| AppError::input(e.to_string()))?;
                Ok(design(&spec, false)?.lowered.plant)
            }
        }
    }
}

/// Where a run's side outputs go and which bus its nodes use; the default:
/// none, on the in-process bus.
#[derive(Default)]
pub struct RunSinks<'a> {
    /// Every QP, as JSON (`--dump-qp`).
    pub dump: crate::sim::QpSink<'a>,
    /// The bus's frames, as a candump log (`--candump`).
    pub candump: Option<Box<dyn Write + Send>>,
    /// A real bus for the nodes (CSwMPC reads the whole state: it has none).
    pub bus: Option<&'a RealBus>,
}

/// One controller's run, or why its design is infeasible.
pub fn run_one(
    p: &Prepared,
    kind: Kind,
    f64_nodes: bool,
    sinks: RunSinks<'_>,
) -> Result<(Run, u16), String> {
    let plant = Plant::new(&p.spec);
    let dims: Vec<(usize, usize)> = p.spec.subsystems.iter().map(|s| (s.nx(), s.nu())).collect();
    match kind {
        Kind::Dswmpc | Kind::Deswmpc => {
            let data = match kind {
                Kind::Dswmpc => Ok(p.lowered.plant.clone()),
                _ => plant_data_decentralized(&p.design),
            }
            .map_err(|e| e.to_string())?;
            let inputs = (&p.spec, &p.signal, &p.x0[..]);
            run_tables(kind, &data, inputs, f64_nodes, sinks)
        }
        Kind::Cswmpc => {
            let mut c = Centralized::new(&p.design).map_err(|e| e.to_string())?;
            let names = p.spec.topologies.iter().map(|t| t.name.clone()).collect();
            let run = crate::sim::run_central(
                &mut c,
                &p.spec.name,
                names,
                dims,
                &plant,
                &p.signal,
                &p.x0,
            );
            Ok((run, crate::baselines::central::MAX_ITERATIONS))
        }
    }
}

/// The node controllers of `data` (DSwMPC's or DeSwMPC's tables) in closed
/// loop on the spec's plant from x0 under the signal, on the in-process bus or
/// on `sinks.bus`; the run and the tables' iteration bound.
pub fn run_tables(
    kind: Kind,
    data: &PlantData,
    (spec, signal, x0): (&Spec, &Signal, &[DVector<f64>]),
    f64_nodes: bool,
    sinks: RunSinks<'_>,
) -> Result<(Run, u16), String> {
    let RunSinks {
        dump,
        mut candump,
        bus: real,
    } = sinks;
    let plant = Plant::new(spec);
    macro_rules! go {
        ($t:ty) => {{
            let arena = bumpalo::Bump::new();
            let tables = data.tables_in::<$t>(&arena);
            let bound = iteration_bound(tables);
            // the host coordinates the start; from an x0 it cannot plan
            // for, the nodes start alone (and the summary says so)
            let plan = dswmpc_host::startup::plan(tables, signal.at(0), x0, tables.dwell_time).ok();
            let run = match real {
                None => {
                    let mut bus = InProcessBus::new();
                    if let Some(w) = candump.take() {
                        bus = bus.with_log(w);
                    }
                    crate::sim::run_nodes(
                        kind.name(),
                        crate::sim::LoopSetup {
                            tables,
                            plant: &plant,
                            signal,
                            x0,
                            start: plan.as_ref(),
                        },
                        &mut bus,
                        dump,
                    )?
                }
                Some(real) => {
                    let work = tempdir()?;
                    let o = crate::stations::run::BusRun {
                        bus: real.spec.clone(),
                        exe: real.exe.clone(),
                        work: work.clone(),
                        node: real.node,
                        plant: real.plant,
                        f64: f64_nodes,
                        candump: candump.take(),
                        ready_timeout: std::time::Duration::from_secs(30),
                        isolate: real.isolate,
                        pil: real.pil.clone(),
                    };
                    let job = crate::stations::plant::PlantJob {
                        controller: kind.name(),
                        tables,
                        plant: &plant,
                        signal,
                        x0,
                        start: plan.as_ref(),
                    };
                    let r = crate::stations::run::run_over_bus(&job, data, o, &mut |_| {});
                    let _ = std::fs::remove_dir_all(&work);
                    r?.0
                }
            };
            Ok((run, bound))
        }};
    }
    if f64_nodes {
        go!(f64)
    } else {
        go!(f32)
    }
}

/// A fresh directory for a bus run's tables, records and node logs.
fn tempdir() -> Result<PathBuf, String> {
    let base = std::env::temp_dir();
    for k in 0..1000u32 {
        let dir = base.join(format!("dswmpc-bus-{}-{k}", std::process::id()));
        if std::fs::create_dir(&dir).is_ok() {
            return Ok(dir);
        }
    }
    Err(format!("{}: cannot make a work directory", base.display()))
}

/// `dswmpc-sim run`: returns the lines to print.
pub fn run_command(o: &RunOptions) -> Result<String, AppError> {
    if o.steps == 0 {
        return Err(AppError::input("--steps must be at least 1"));
    }
    crate::output::check_output_dir(&o.out)?;
    // the side files are written beside their destination and renamed with the run
    let side: Vec<&PathBuf> = o.dump_qp.iter().chain(&o.candump).collect();
    for path in &side {
        let parent = path
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        if !parent.is_dir() {
            return Err(AppError::io(format!(
                "{}: the directory {} does not exist",
                path.display(),
                parent.display()
            )));
        }
        if path.is_dir() {
            return Err(AppError::io(format!("{}: is a directory", path.display())));
        }
    }
    let tmp;
    let result = match &o.tables {
        // the nodes' tables as given: no design (a VM, a target's tables)
        Some(file) => {
            if o.controllers.contains(&Kind::Cswmpc) || o.controllers.len() != 1 {
                return Err(AppError::input(
                    "--tables: the tables drive the node controllers only (--controller dswmpc or deswmpc)",
                ));
            }
            let inputs = read_inputs(o)?;
            let data = dswmpc_host::file::read(file).map_err(AppError::input)?;
            tmp = staging(&o.out)?;
            let mut runner: Box<Runner<'_>> = Box::new(|kind, dump, candump| {
                let i = (&inputs.spec, &inputs.signal, &inputs.x0[..]);
                let sinks = RunSinks {
                    dump: dump.map(|d| -> &mut dyn FnMut(serde_json::Value) { d }),
                    candump,
                    bus: o.bus.as_ref(),
                };
                run_tables(kind, &data, i, o.f64, sinks)
            });
            write_all(o, &inputs.spec, runner.as_mut(), &tmp)
        }
        None => {
            let p = prepare(o)?;
            tmp = staging(&o.out)?;
            let mut runner: Box<Runner<'_>> = Box::new(|kind, dump, candump| {
                let sinks = RunSinks {
                    dump: dump.map(|d| -> &mut dyn FnMut(serde_json::Value) { d }),
                    candump,
                    bus: o.bus.as_ref(),
                };
                run_one(&p, kind, o.f64, sinks)
            });
            write_all(o, &p.spec, runner.as_mut(), &tmp)
        }
    };
    let discard = |tmp: Option<&Path>| {
        if let Some(tmp) = tmp {
            let _ = std::fs::remove_dir_all(tmp);
        }
        for path in &side {
            let _ = std::fs::remove_file(partial(path));
        }
    };
    match result {
        Ok((report, deferred)) => {
            if let Err(e) = crate::output::commit(&tmp, &o.out) {
                discard(Some(&tmp));
                return Err(e);
            }
            for path in &side {
                let from = partial(path);
                if from.exists() {
                    if let Err(e) = std::fs::rename(&from, path) {
                        discard(None);
                        return Err(AppError::io(format!("{}: {e}", path.display())));
                    }
                }
            }
            match deferred {
                Some(e) => Err(e),
                None => Ok(report),
            }
        }
        Err(e) => {
            discard(Some(&tmp));
            Err(e)
        }
    }
}

/// One controller's run for `write_all`: the kind, the QP sink, the candump log.
type Runner<'a> = dyn FnMut(Kind, crate::sim::QpSink<'_>, Option<Box<dyn Write + Send>>) -> Result<(Run, u16), String>
    + 'a;

/// Where a side file (--dump-qp, --candump) is written until the run succeeds.
fn partial(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "file".into());
    path.with_file_name(format!(".{name}.partial-{}", std::process::id()))
}

/// A controller's line of the report: its SSE and counters.
fn summary_line(kind: Kind, s: &Summary) -> String {
    format!(
        "{:8} SSE {:.4}  violations {}  infeasible QPs {}  fallbacks {}  re-plans {}  alarms {}  final |x|inf {:.2e}  max iterations {} (bound {})",
        kind.name(),
        s.sse.total,
        s.violations,
        s.infeasible,
        s.fallbacks,
        s.replans,
        s.alarms,
        s.final_norm,
        s.max_iterations,
        s.iteration_bound
    )
}

/// Write every output into `tmp`; the report, and an error to return once the
/// outputs are in place (a single controller whose design is infeasible).
fn write_all(
    o: &RunOptions,
    spec: &Spec,
    run: &mut Runner<'_>,
    tmp: &Path,
) -> Result<(String, Option<AppError>), AppError> {
    let single = o.controllers.len() == 1;
    let mut dump_file = match &o.dump_qp {
        Some(path) => Some(std::io::BufWriter::new(
            std::fs::File::create(partial(path))
                .map_err(|e| AppError::io(format!("{}: {e}", path.display())))?,
        )),
        None => None,
    };
    let mut lines = Vec::new();
    let mut runs: Vec<Run> = Vec::new();
    let mut summaries: Vec<Summary> = Vec::new();
    let mut infeasible_design = None;
    let bounds = crate::plot::bounds_of(spec);
    for &kind in &o.controllers {
        let dir = if single {
            tmp.to_path_buf()
        } else {
            tmp.join(kind.name())
        };
        let mut sink_fn = |v: serde_json::Value| {
            if let Some(f) = dump_file.as_mut() {
                let _ = writeln!(f, "{v}");
            }
        };
        let sink: crate::sim::QpSink<'_> = if o.dump_qp.is_some() && kind != Kind::Cswmpc {
            Some(&mut sink_fn)
        } else {
            None
        };
        let candump: Option<Box<dyn Write + Send>> = match &o.candump {
            Some(path) if kind == Kind::Dswmpc => Some(Box::new(std::io::BufWriter::new(
                std::fs::File::create(partial(path))
                    .map_err(|e| AppError::io(format!("{}: {e}", path.display())))?,
            ))),
            _ => None,
        };
        match run(kind, sink, candump) {
            Ok((run, bound)) => {
                let s = summarize(&run, &Plant::new(spec), bound);
                write_run(&dir, Some(&run), &s)?;
                if o.plots {
                    crate::plot::plot_run(&run, &bounds, &dir).map_err(AppError::io)?;
                }
                lines.push(summary_line(kind, &s));
                if let Some(w) = &s.stability {
                    lines.push(format!("{:8} {}", "", w.line()));
                }
                if let (Some(real), Some(bus)) = (&o.bus, &run.bus) {
                    lines.extend(crate::stations::run::report_lines(real, &s, bus));
                }
                summaries.push(s);
                runs.push(run);
            }
            Err(e) => {
                let s = infeasible_summary(kind.name(), &spec.name, e.clone());
                write_run(&dir, None, &s)?;
                lines.push(format!(
                    "{:8} design infeasible for this spec: {e}",
                    kind.name()
                ));
                infeasible_design = Some(e);
                summaries.push(s);
            }
        }
    }
    if !single {
        let text =
            serde_json::to_string_pretty(&summaries).map_err(|e| AppError::io(e.to_string()))?;
        std::fs::write(tmp.join("runs.json"), text + "\n")
            .map_err(|e| AppError::io(format!("runs.json: {e}")))?;
        if o.plots && runs.len() > 1 {
            let refs: Vec<&Run> = runs.iter().collect();
            crate::plot::plot_comparison(&refs, &bounds, tmp, "comparison.png")
                .map_err(AppError::io)?;
        }
    }
    // a single controller whose design is infeasible: the summary says so, and the exit code
    let deferred = infeasible_design.filter(|_| single).map(|e| {
        AppError::design(format!(
            "{}: {e} (summary in {})",
            o.controllers[0].name(),
            o.out.join("summary.json").display()
        ))
    });
    lines.push(format!("outputs in {}", o.out.display()));
    Ok((lines.join("\n"), deferred))
}
