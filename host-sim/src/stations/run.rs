//! A whole run over a real bus: the plant in this process, one process per
//! node (`dswmpc-sim node`), the nodes' step records merged into the rows the
//! plant saw, so the outputs are those of an in-process run.

use super::node::NodeTiming;
use super::plant::{run_plant, PlantJob, PlantStats, PlantTiming};
use super::{StepRecord, READY_LINE, STATS_PREFIX};
use crate::bus::{candump::Logged, BusSpec, Transport};
use crate::record::Run;
use crate::record::{BusReport, StationCounts, Summary};
use dswmpc_host::data::PlantData;
use dswmpc_kernel::real::Real;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// How a bus run is set up.
pub struct BusRun {
    pub bus: BusSpec,
    /// The `dswmpc-sim` executable that runs the nodes.
    pub exe: PathBuf,
    /// Where the tables file, the nodes' records and logs go.
    pub work: PathBuf,
    pub node: NodeTiming,
    pub plant: PlantTiming,
    /// Run the nodes' kernels in f64.
    pub f64: bool,
    /// The plant's candump log of the whole bus.
    pub candump: Option<Box<dyn Write + Send>>,
    /// How long the nodes may take to open the bus.
    pub ready_timeout: Duration,
    /// Every station on its own segment ([`BusSpec::station`]); something
    /// else (a gateway) must forward between them.
    pub isolate: bool,
    /// The nodes that run as firmware images (`dswmpc-sim pil`).
    pub pil: PilNodes,
}

/// The nodes of a run that are firmware images on the emulated core
/// (`--pil K=IMAGE`), and the emulator.
#[derive(Debug, Clone, Default)]
pub struct PilNodes {
    /// Subsystem (1-based) to its `dswmpc-pil` image.
    pub images: std::collections::BTreeMap<usize, PathBuf>,
    /// The `qemu-system-arm` executable (`None`: found on PATH).
    pub qemu: Option<PathBuf>,
}

impl PilNodes {
    /// The image of node `k` (1-based): its own, or the one for all (key 0).
    pub fn image(&self, k: usize) -> Option<&PathBuf> {
        self.images.get(&k).or_else(|| self.images.get(&0))
    }
}

impl BusRun {
    fn station(&self, k: usize) -> Result<BusSpec, String> {
        if self.isolate {
            self.bus.station(k)
        } else {
            Ok(self.bus.clone())
        }
    }
}

/// The node processes of a run; killed if the run fails.
struct Nodes {
    children: Vec<Child>,
    logs: Vec<PathBuf>,
}

impl Nodes {
    fn log_tail(&self, i: usize) -> String {
        let text = std::fs::read_to_string(&self.logs[i]).unwrap_or_default();
        let lines: Vec<&str> = text.lines().collect();
        lines[lines.len().saturating_sub(5)..].join("\n")
    }

    /// Until every node said it is on the bus (its ready line), or
    /// `o.ready_timeout`, or a node exited.
    fn wait_ready(&mut self, rx: &mpsc::Receiver<Said>, o: &BusRun) -> Result<(), String> {
        let m = self.children.len();
        let until = Instant::now() + o.ready_timeout;
        let mut ready = vec![false; m];
        while ready.iter().any(|r| !r) {
            for (i, c) in self.children.iter_mut().enumerate() {
                if let Ok(Some(status)) = c.try_wait() {
                    return Err(format!(
                        "node {} exited ({status}) before it was ready:\n{}",
                        i + 1,
                        self.log_tail(i)
                    ));
                }
            }
            let left = until.saturating_duration_since(Instant::now());
            if left.is_zero() {
                let late: Vec<String> = (0..m)
                    .filter(|&i| !ready[i])
                    .map(|i| (i + 1).to_string())
                    .collect();
                return Err(format!(
                    "nodes {} did not open {} within {:?}",
                    late.join(", "),
                    o.bus,
                    o.ready_timeout
                ));
            }
            if let Ok(Said::Ready(i)) = rx.recv_timeout(left.min(Duration::from_millis(100))) {
                ready[i] = true;
            }
        }
        Ok(())
    }

    /// The nodes end on the plant's end-of-run Sync: each must exit with
    /// success within 10 s.
    fn wait_end(&mut self) -> Result<(), String> {
        let until = Instant::now() + Duration::from_secs(10);
        for i in 0..self.children.len() {
            loop {
                match self.children[i].try_wait() {
                    Ok(Some(s)) if s.success() => break,
                    Ok(Some(s)) => {
                        return Err(format!(
                            "node {} failed ({s}):\n{}",
                            i + 1,
                            self.log_tail(i)
                        ))
                    }
                    _ if Instant::now() > until => {
                        return Err(format!("node {} did not end with the run", i + 1))
                    }
                    _ => std::thread::sleep(Duration::from_millis(10)),
                }
            }
        }
        Ok(())
    }
}

impl Drop for Nodes {
    fn drop(&mut self) {
        for c in &mut self.children {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// What a node process said on stdout.
enum Said {
    Ready(usize),
    Stats(usize, Box<StationCounts>),
}

/// Start node process i; `said` gets [`READY_LINE`] and its stats line.
fn spawn(
    o: &BusRun,
    tables: &Path,
    i: usize,
    said: mpsc::Sender<Said>,
) -> Result<(Child, PathBuf), String> {
    let log = o.work.join(format!("node-{}.log", i + 1));
    let err = std::fs::File::create(&log).map_err(|e| format!("{}: {e}", log.display()))?;
    let mut cmd = Command::new(&o.exe);
    let image = o.pil.image(i + 1);
    cmd.arg(if image.is_some() { "pil" } else { "node" })
        .arg("--tables")
        .arg(tables)
        .args(["--id", &(i + 1).to_string()])
        .args(["--bus", &o.station(i + 1)?.to_string()])
        .arg("--record")
        .arg(o.work.join(format!("node-{}.jsonl", i + 1)))
        .args(["--deadline-ms", &o.node.deadline.as_millis().to_string()])
        .args([
            "--idle-timeout-s",
            &o.node.idle_timeout.as_secs().max(1).to_string(),
        ])
        .stdout(Stdio::piped())
        .stderr(err)
        .stdin(Stdio::null());
    match image {
        Some(image) => {
            cmd.arg("--image").arg(image);
            if let Some(q) = &o.pil.qemu {
                cmd.arg("--qemu").arg(q);
            }
        }
        None if o.f64 => {
            cmd.arg("--f64");
        }
        None => {}
    }
    let mut child = cmd
        .spawn()
        .map_err(|e| format!("{}: cannot start a node: {e}", o.exe.display()))?;
    let out = child.stdout.take().ok_or("no stdout of the node")?;
    std::thread::spawn(move || {
        for line in BufReader::new(out).lines().map_while(Result::ok) {
            if line.trim() == READY_LINE {
                let _ = said.send(Said::Ready(i));
            } else if let Some(json) = line.strip_prefix(STATS_PREFIX) {
                if let Ok(c) = serde_json::from_str(json) {
                    let _ = said.send(Said::Stats(i, Box::new(c)));
                }
            }
        }
    });
    Ok((child, log))
}

/// Run `data`'s plant (`job`, its tables) over `o.bus`: the nodes as
/// processes, the plant here.
pub fn run_over_bus<T: Real>(
    job: &PlantJob<'_, T>,
    data: &PlantData,
    mut o: BusRun,
    progress: &mut dyn FnMut(usize),
) -> Result<(Run, PlantStats), String> {
    std::fs::create_dir_all(&o.work).map_err(|e| format!("{}: {e}", o.work.display()))?;
    let file = o.work.join("tables.bin");
    dswmpc_host::file::write(&file, data).map_err(|e| e.to_string())?;
    // the plant joins the bus first: nothing a node sends is lost
    let plant_bus = o.station(0)?;
    let mut bus: Box<dyn Transport> = crate::bus::open(&plant_bus, crate::bus::Queue::Deep)
        .map_err(|e| format!("{plant_bus}: {e}"))?;
    if let Some(log) = o.candump.take() {
        bus = Box::new(Logged::new(bus, log));
    }
    let m = job.tables.subsystems.len();
    if let Some(k) = o.pil.images.keys().find(|&&k| k > m) {
        return Err(format!("--pil {k}=...: the plant has subsystems 1..={m}"));
    }
    let (tx, rx) = mpsc::channel();
    let mut nodes = Nodes {
        children: Vec::new(),
        logs: Vec::new(),
    };
    for i in 0..m {
        let (child, log) = spawn(&o, &file, i, tx.clone())?;
        nodes.children.push(child);
        nodes.logs.push(log);
    }
    drop(tx); // the channel closes when the last node's stdout does
    nodes.wait_ready(&rx, &o)?;
    let (mut run, stats) =
        run_plant(job, bus.as_mut(), o.plant, progress).map_err(|e| e.to_string())?;
    nodes.wait_end()?;
    let mut report = BusReport {
        bus: o.bus.to_string(),
        plant: super::plant_counts(&stats),
        nodes: (0..m)
            .map(|i| StationCounts {
                station: format!("node {} (no stats line)", i + 1),
                ..Default::default()
            })
            .collect(),
    };
    // the reader threads end with the processes' stdout
    while let Ok(msg) = rx.recv_timeout(Duration::from_millis(200)) {
        if let Said::Stats(i, c) = msg {
            report.nodes[i] = *c;
        }
    }
    run.bus = Some(report);
    for i in 0..m {
        let path = o.work.join(format!("node-{}.jsonl", i + 1));
        let text =
            std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        for (k, line) in text.lines().enumerate() {
            let r: StepRecord = serde_json::from_str(line)
                .map_err(|e| format!("{}:{}: {e}", path.display(), k + 1))?;
            merge(&mut run, i, &r);
        }
    }
    Ok((run, stats))
}

/// Complete the plant's row of node i at the record's tick with what only
/// the node knows.
pub fn merge(run: &mut Run, i: usize, r: &StepRecord) {
    let m = run.dims.len();
    if let Some(row) = run.rows.get_mut(r.t * m + i) {
        debug_assert_eq!((row.t, row.subsystem), (r.t, i));
        row.x_nominal = r.x_nominal.clone();
        row.qp_status = r.qp_status;
        row.iterations = r.iterations;
        row.solve_ns = r.solve_ns;
    }
}

/// The lines a run over a real bus adds to its summary: the tick times and
/// the stations' counters, and each PIL node's worst step at the board's
/// clock, as a share of the period.
pub fn report_lines(real: &crate::app::RealBus, s: &Summary, bus: &BusReport) -> Vec<String> {
    let p = &bus.plant;
    let nodes = |f: fn(&StationCounts) -> u64| bus.nodes.iter().map(f).sum::<u64>();
    let mut lines = vec![format!(
        "{:8} on {}: tick wall time mean {:.0} us, max {} us; plant: actuations missing {} late {} duplicated {}, rejected {}, unknown ids {}, error frames {}, dropped {}; nodes: rejected {}, stale {}, forced steps {}, error frames {}, dropped {} (bus.json)",
        "",
        real.spec,
        s.mean_tick_us,
        s.max_tick_us,
        p.missing,
        p.late,
        p.duplicates,
        p.rejected,
        p.unknown_ids,
        p.error_frames,
        p.dropped,
        nodes(|c| u64::from(c.rejected)),
        nodes(|c| u64::from(c.stale)),
        nodes(|c| u64::from(c.forced)),
        nodes(|c| c.error_frames),
        nodes(|c| c.dropped),
    )];
    let period = real.plant.period;
    for (c, worst) in bus
        .nodes
        .iter()
        .filter_map(|c| Some((c, c.instructions_worst?)))
    {
        let us = worst as f64 * 1e6 / super::pil::BOARD_HZ as f64;
        let share = if period.is_zero() {
            "no period".to_string()
        } else {
            format!(
                "{:.2} % of the {} ms period",
                100.0 * super::pil::share_of_period(worst, period),
                period.as_millis()
            )
        };
        lines.push(format!(
            "{:8} {}: worst step {} instructions ({:.1} us at 170 MHz, {}), mean {}, forced steps {}",
            "",
            c.station,
            worst,
            us,
            share,
            c.instructions_mean.unwrap_or(0),
            c.forced
        ));
    }
    lines
}
