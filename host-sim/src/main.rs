//! The `dswmpc-sim` command: `run` (the closed loop of one spec).
#![forbid(unsafe_code)]

use clap::{Args, Parser, Subcommand, ValueEnum};
use dswmpc_sim::app::{run_command, Kind, RealBus, RunOptions};
use dswmpc_sim::bus::BusSpec;
use dswmpc_sim::falsify::{falsify_command, FalsifyOptions};
use dswmpc_sim::montecarlo::{montecarlo_command, McOptions};
use dswmpc_sim::paper::{tables_command, TablesOptions};
use dswmpc_sim::protocol::busload::{busload_command, BusloadOptions};
use dswmpc_sim::protocol::dbc::dbc_command;
use dswmpc_sim::stations::commands::{
    node_command, plant_command, NodeOptions, PlantOptions, TablesSource,
};
use dswmpc_sim::stations::{node::NodeTiming, plant::PlantTiming};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Parser)]
#[command(
    name = "dswmpc-sim",
    about = "Host simulator of distributed switched MPC"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum ControllerArg {
    Dswmpc,
    Cswmpc,
    Deswmpc,
    /// The three in turn, each in DIR/<controller>/, and a comparison plot.
    All,
}

#[derive(Subcommand)]
enum Command {
    /// Design SPEC and run it in closed loop; write trajectory.csv, summary.json and plots.
    Run(RunArgs),
    /// Guarantee runs: many closed loops with random admissible switching
    /// signals and random initial states from the set where DSwMPC can start.
    /// Exit code 5 if any run violates a constraint, meets an infeasible QP or
    /// falls back.
    Montecarlo(McArgs),
    /// Adversarial switching: from points on the boundary of the start set,
    /// at each admissible instant the topology whose QPs come nearest to
    /// infeasible (greedy, and switching at the earliest instant). Exit code 5
    /// on a counterexample (a violation, infeasible QP, fallback or alarm).
    Falsify(FalsifyArgs),
    /// The paper's Tables 2 and 3 (state square errors on Examples 1-3), ours
    /// beside the paper's, as GitHub markdown on stdout.
    Tables(TablesArgs),
    /// One subsystem's node on a real bus, as its own process: it steps on
    /// the plant's Sync and exits on its end-of-run Sync.
    Node(NodeArgs),
    /// The plant, the switching signal and the coordinator on a real bus:
    /// the time master of the nodes (`dswmpc-sim node`, one per subsystem).
    Plant(PlantArgs),
    /// Design SPEC and write its tables file (for `node --tables` and `plant --tables`).
    Lower(LowerArgs),
    /// The fault campaign: frames of one kind dropped, corrupted or
    /// duplicated at given rates on the in-process bus, the same runs per
    /// cell; a table of violations and fallbacks. Exit code 5 if a
    /// constraint broke.
    Faults(FaultsArgs),
    /// Write the DBC file of SPEC's bus (every frame of a run, for cantools,
    /// SavvyCAN, Wireshark), from the kernel's frame layouts; no design.
    Dbc(DbcArgs),
    /// Frames, bits, bus time and utilisation per control period, and the
    /// worst-case response time of the lowest-priority frame, on CAN FD and on
    /// classic CAN; no design.
    Busload(BusloadArgs),
    /// Re-run a candump -L log of a bus run through fresh nodes and report
    /// where their outputs differ from the logged ones. Exit code 5 if any
    /// differ, 2 for a bad log line (named FILE:LINE).
    Replay(ReplayArgs),
    /// Record a closed-loop run of the f32 nodes frame by frame (every frame
    /// each node received, every poll, every frame sent and step output) under
    /// the spec's switching signal with one frame lost, for the firmware
    /// replay harness (postcard). Refused unless the run has a switch, a
    /// fallback and the lost frame.
    Trace(TraceArgs),
}

#[derive(Args)]
struct TraceArgs {
    spec: PathBuf,
    /// The recording (written atomically).
    #[arg(long)]
    out: PathBuf,
    /// Steps (ticks) of the run.
    #[arg(long, default_value_t = 15, value_parser = steps_arg)]
    steps: usize,
    /// Seed of the random switching signal of a spec that scripts none.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The frame lost: KIND:NODE@TICK (node from 1; KIND sync, measurement,
    /// actuation, reference, replan, heartbeat) or sync@TICK.
    #[arg(long, default_value = "actuation:1@1")]
    lose: String,
    /// Also write a copy with one step's u one ulp off (the replay must fail on it).
    #[arg(long, value_name = "FILE")]
    corrupt_out: Option<PathBuf>,
}

#[derive(Args)]
struct ReplayArgs {
    /// The candump -L log (`run --candump`, `plant --candump`).
    log: PathBuf,
    /// The tables file of the run (`dswmpc-sim lower SPEC --out tables.bin`).
    #[arg(long, conflicts_with = "spec", required_unless_present = "spec")]
    tables: Option<PathBuf>,
    /// Or the run's spec, designed here.
    #[arg(long)]
    spec: Option<PathBuf>,
    /// The nodes in f64 (for a run with --f64).
    #[arg(long)]
    f64: bool,
    /// Write the full report as JSON (atomically).
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
}

#[derive(Args)]
struct FaultsArgs {
    spec: PathBuf,
    #[arg(long, default_value_t = 100)]
    runs: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Steps per run (at most 1,000,000).
    #[arg(long, default_value_t = 30, value_parser = steps_arg)]
    steps: usize,
    /// Fault probabilities per frame.
    #[arg(long, value_delimiter = ',', default_value = "0.01,0.05,0.1,0.2")]
    rates: Vec<f64>,
    /// Frames hit: sync, measurement, actuation, reference, replan, all.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "sync,measurement,actuation,reference,replan,all"
    )]
    targets: Vec<String>,
    /// drop, corrupt, duplicate.
    #[arg(long, value_delimiter = ',', default_value = "drop,corrupt,duplicate")]
    faults: Vec<String>,
    /// Worker threads (default: the available cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Instead of the campaign: the spec's x0 and signal (else run's random
    /// one of --seed), once per frame of the run with exactly that frame lost,
    /// once with it late, and once per node and tick with that node restarted
    /// (reported, not covered); exit 5 if a lost or late frame breaks a
    /// constraint or leaves a QP infeasible (--steps and --seed apply;
    /// --runs, --rates, --targets, --faults and --threads do not).
    #[arg(long)]
    single: bool,
}

#[derive(Args)]
struct LowerArgs {
    spec: PathBuf,
    #[arg(long)]
    out: PathBuf,
    /// The DeSwMPC baseline's tables instead of DSwMPC's.
    #[arg(long)]
    decentralized: bool,
}

#[derive(Args)]
struct NodeArgs {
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

#[derive(Args)]
struct PlantArgs {
    spec: PathBuf,
    /// `socketcan:IFACE` or `udp-multicast[:GROUP:PORT]`.
    #[arg(long)]
    bus: BusSpec,
    /// The tables file (default: the spec designed here).
    #[arg(long)]
    tables: Option<PathBuf>,
    #[arg(long)]
    switching: Option<PathBuf>,
    #[arg(long)]
    x0: Option<PathBuf>,
    /// Steps of the run (at most 1,000,000).
    #[arg(long, default_value_t = 15, value_parser = steps_arg)]
    steps: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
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

/// The options of `faults`, its names checked.
fn faults_options(
    a: FaultsArgs,
) -> Result<dswmpc_sim::faults::FaultOptions, dswmpc_sim::app::AppError> {
    use dswmpc_sim::faults::{Fault, Target};
    let bad =
        |what: &str, v: &str| dswmpc_sim::app::AppError::input(format!("--{what}: unknown `{v}`"));
    let targets = a
        .targets
        .iter()
        .map(|t| {
            Target::ALL
                .into_iter()
                .find(|k| k.name().eq_ignore_ascii_case(t) || (t == "all" && *k == Target::All))
                .ok_or_else(|| bad("targets", t))
        })
        .collect::<Result<_, _>>()?;
    let faults = a
        .faults
        .iter()
        .map(|f| {
            Fault::ALL
                .into_iter()
                .find(|k| k.name() == f)
                .ok_or_else(|| bad("faults", f))
        })
        .collect::<Result<_, _>>()?;
    Ok(dswmpc_sim::faults::FaultOptions {
        spec: a.spec,
        runs: a.runs,
        seed: a.seed,
        steps: a.steps,
        rates: a.rates,
        targets,
        faults,
        threads: a
            .threads
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
        progress: true,
    })
}

/// The plant's clocks from `--period-ms` and `--deadline-ms`.
fn plant_timing(period_ms: u64, deadline_ms: Option<u64>) -> Result<PlantTiming, String> {
    let deadline = deadline_ms.unwrap_or(if period_ms == 0 { 1000 } else { period_ms });
    if period_ms != 0 && deadline > period_ms {
        return Err(format!(
            "--deadline-ms {deadline} is after the period (--period-ms {period_ms})"
        ));
    }
    if deadline == 0 {
        return Err("--deadline-ms must be at least 1".into());
    }
    Ok(PlantTiming {
        period: Duration::from_millis(period_ms),
        deadline: Duration::from_millis(deadline),
    })
}

#[derive(Args)]
struct DbcArgs {
    spec: PathBuf,
    /// The DBC file to write (atomically).
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
}

#[derive(Args)]
struct BusloadArgs {
    specs: Vec<PathBuf>,
    /// Also a generated ring of M subsystems (as the scale benchmark's), repeatable.
    #[arg(long = "ring", value_name = "M")]
    rings: Vec<usize>,
    /// The control period in ms (default 10: specs have no sampling period).
    #[arg(long)]
    period_ms: Option<f64>,
}

#[derive(Args)]
struct TablesArgs {
    /// The directory holding example1.toml .. example3.toml.
    #[arg(long, default_value = "examples/paper")]
    examples: PathBuf,
    /// Run the nodes' kernels in f64 (default f32, as on the target).
    #[arg(long)]
    f64: bool,
    /// Seed of the random switching signal of an example that scripts none (Example 2), as in `run`.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Also write the markdown to FILE (atomically).
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
}

#[derive(Args)]
struct McArgs {
    spec: PathBuf,
    #[arg(long, default_value_t = 1000)]
    runs: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Steps per run (at most 1,000,000).
    #[arg(long, default_value_t = 30, value_parser = steps_arg)]
    steps: usize,
    /// Run the nodes' kernels in f64 (default f32, as on the target).
    #[arg(long)]
    f64: bool,
    /// Worker threads (default: the available cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Write montecarlo.json, and every failing run's x0.csv and switching.csv.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Start every other run on the boundary of the start set (x(0) pushed
    /// out along its ray to within 1% of the last scaling with a plan).
    #[arg(long)]
    boundary: bool,
}

#[derive(Args)]
struct FalsifyArgs {
    spec: PathBuf,
    /// Initial states on the boundary of the start set (each searched with both policies).
    #[arg(long, default_value_t = 20)]
    starts: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Steps per run (at most 1,000,000).
    #[arg(long, default_value_t = 30, value_parser = steps_arg)]
    steps: usize,
    /// Ticks each choice is simulated ahead before it is judged.
    #[arg(long, default_value_t = 2)]
    lookahead: usize,
    /// Successor topologies judged per admissible instant (a seeded sample
    /// where the mode graph offers more).
    #[arg(long, default_value_t = 4)]
    max_choices: usize,
    /// Worker threads (default: the available cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Write falsify.json, and every counterexample's x0.csv and switching.csv.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Fault injection: cap the nodes' QP iterations below the tables' bound
    /// (the falsifier must then report the fallbacks).
    #[arg(long)]
    max_iterations: Option<u16>,
}

#[derive(Args)]
struct RunArgs {
    spec: PathBuf,
    #[arg(long, value_enum, default_value = "dswmpc")]
    controller: ControllerArg,
    /// Switching signal, CSV `t,mode` (default: the spec's `switching`, else random with --seed).
    #[arg(long)]
    switching: Option<PathBuf>,
    /// Initial states, CSV `subsystem,x1..xn` (default: the spec's x0).
    #[arg(long)]
    x0: Option<PathBuf>,
    /// Steps of the run (at most 1,000,000).
    #[arg(long, default_value_t = 15, value_parser = steps_arg)]
    steps: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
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
    /// The nodes' tables file (`dswmpc-sim lower`) instead of designing SPEC
    /// here (for a machine or VM that should not design; DSwMPC or DeSwMPC only).
    #[arg(long)]
    tables: Option<PathBuf>,
}

/// The most steps of one run: every step records a row per subsystem (about
/// 200 bytes each, kept in memory until the run is written), so a million steps
/// of a 64-subsystem plant is already some 13 GB.
const MAX_STEPS: usize = 1_000_000;

/// `--steps`: a count of at most MAX_STEPS, refused with a clear message
/// otherwise (instead of an allocation failure deep in the run). Zero steps
/// are refused by each command with its own message.
fn steps_arg(s: &str) -> Result<usize, String> {
    let n: usize = s
        .parse()
        .map_err(|_| format!("`{s}` is not a number of steps"))?;
    if n > MAX_STEPS {
        return Err(format!("{n} steps: at most {MAX_STEPS}"));
    }
    Ok(n)
}

impl RunArgs {
    fn options(self) -> Result<RunOptions, String> {
        let controllers = match self.controller {
            ControllerArg::Dswmpc => vec![Kind::Dswmpc],
            ControllerArg::Cswmpc => vec![Kind::Cswmpc],
            ControllerArg::Deswmpc => vec![Kind::Deswmpc],
            ControllerArg::All => Kind::ALL.to_vec(),
        };
        let bus = match self.bus {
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
                    exe: std::env::current_exe().map_err(|e| e.to_string())?,
                    isolate: self.isolate,
                })
            }
        };
        Ok(RunOptions {
            spec: self.spec,
            controllers,
            switching: self.switching,
            x0: self.x0,
            steps: self.steps,
            seed: self.seed,
            f64: self.f64,
            dump_qp: self.dump_qp,
            candump: self.candump,
            out: self.out,
            plots: !self.no_plots,
            progress: true,
            bus,
            tables: self.tables,
        })
    }
}

fn main() -> ExitCode {
    // argument errors in the same form as every other refusal of the command
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => e.exit(), // --help, --version
        Err(e) => {
            let text = e.render().to_string();
            eprint!(
                "dswmpc-sim: {}",
                text.strip_prefix("error: ").unwrap_or(&text)
            );
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Command::Run(args) => args
            .options()
            .map_err(dswmpc_sim::app::AppError::input)
            .and_then(|o| run_command(&o))
            .map(|r| (r, true)),
        Command::Faults(a) if a.single => {
            dswmpc_sim::faults::single::single_command(&a.spec, a.steps, a.seed, true)
                .map(|r| (r.lines(), r.guarantees_hold()))
        }
        Command::Faults(a) => faults_options(a)
            .and_then(|o| dswmpc_sim::faults::faults_command(&o))
            .map(|r| (r.lines(), r.constraints_hold())),
        Command::Lower(a) => {
            dswmpc_sim::stations::commands::lower_command(&a.spec, &a.out, a.decentralized)
                .map(|r| (r, true))
        }
        Command::Node(a) => node_command(&NodeOptions {
            tables: match (a.tables, a.spec) {
                (Some(t), _) => TablesSource::File(t),
                (None, Some(s)) => TablesSource::Spec(s),
                (None, None) => unreachable!("clap requires one"),
            },
            id: a.id,
            bus: a.bus,
            timing: NodeTiming {
                deadline: Duration::from_millis(a.deadline_ms.max(1)),
                idle_timeout: Duration::from_secs(a.idle_timeout_s.max(1)),
            },
            f64: a.f64,
            record: a.record,
            candump: a.candump,
        })
        .map(|r| (r, true)),
        Command::Plant(a) => plant_timing(a.period_ms, a.deadline_ms)
            .map_err(dswmpc_sim::app::AppError::input)
            .and_then(|timing| {
                let mut run = RunOptions::new(a.spec, a.out);
                run.switching = a.switching;
                run.x0 = a.x0;
                run.steps = a.steps;
                run.seed = a.seed;
                run.candump = a.candump;
                run.plots = false;
                run.progress = true;
                plant_command(&PlantOptions {
                    run,
                    tables: a.tables,
                    bus: a.bus,
                    timing,
                    wait: Duration::from_millis(a.wait_ms),
                })
            })
            .map(|r| (r, true)),
        Command::Montecarlo(a) => {
            let o = McOptions {
                spec: a.spec,
                runs: a.runs,
                seed: a.seed,
                steps: a.steps,
                f64: a.f64,
                threads: a
                    .threads
                    .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
                out: a.out,
                progress: true,
                boundary: a.boundary,
            };
            montecarlo_command(&o).map(|r| (r.lines(), r.guarantees_hold()))
        }
        Command::Falsify(a) => {
            let o = FalsifyOptions {
                spec: a.spec,
                starts: a.starts,
                seed: a.seed,
                steps: a.steps,
                lookahead: a.lookahead,
                max_iterations: a.max_iterations,
                max_choices: a.max_choices,
                threads: a
                    .threads
                    .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
                out: a.out,
                progress: true,
            };
            falsify_command(&o).map(|r| (r.lines(), r.guarantees_hold()))
        }
        Command::Tables(a) => tables_command(&TablesOptions {
            examples: a.examples,
            f64: a.f64,
            seed: a.seed,
            out: a.out,
            progress: true,
        })
        .map(|r| (r, true)),
        Command::Dbc(a) => dbc_command(&a.spec, &a.out).map(|r| (r, true)),
        Command::Busload(a) => busload_command(&BusloadOptions {
            specs: a.specs,
            rings: a.rings,
            period_ms: a.period_ms,
        })
        .map(|r| (r, true)),
        Command::Trace(a) => dswmpc_sim::trace::Loss::parse(&a.lose)
            .map_err(dswmpc_sim::app::AppError::input)
            .and_then(|loss| {
                dswmpc_sim::trace::trace_command(&dswmpc_sim::trace::TraceOptions {
                    spec: a.spec,
                    out: a.out,
                    steps: a.steps,
                    seed: a.seed,
                    loss,
                    corrupt_out: a.corrupt_out,
                })
            })
            .map(|r| (r, true)),
        Command::Replay(a) => {
            let o = dswmpc_sim::replay::ReplayOptions {
                log: a.log,
                tables: match (a.tables, a.spec) {
                    (Some(t), _) => TablesSource::File(t),
                    (None, Some(s)) => TablesSource::Spec(s),
                    (None, None) => unreachable!("clap requires one"),
                },
                f64: a.f64,
                out: a.out,
            };
            match dswmpc_sim::replay::replay_command(&o) {
                // its own message: the generic one of exit code 5 is about guarantees
                Ok(r) if !r.all_match() => {
                    println!("{}", r.lines());
                    eprintln!("dswmpc-sim: the replayed outputs differ from the log");
                    return ExitCode::from(5);
                }
                other => other.map(|r| (r.lines(), true)),
            }
        }
    };
    match result {
        Ok((report, true)) => {
            println!("{report}");
            ExitCode::SUCCESS
        }
        Ok((report, false)) => {
            println!("{report}");
            eprintln!(
                "dswmpc-sim: guarantees violated (the report above; montecarlo and falsify write the failing runs to montecarlo.json or falsify.json with --out)"
            );
            ExitCode::from(5)
        }
        Err(e) => {
            eprintln!("dswmpc-sim: {}", e.message);
            ExitCode::from(e.code)
        }
    }
}
