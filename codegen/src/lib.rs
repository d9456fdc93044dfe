//! dswmpc-codegen: the offline half of DSwMPC.
//!
//! Pipeline ([`pipeline`]): [`spec`] (read and check a plant) -> [`design`]
//! (gains, weights, deviation sets, tubes, tightened and terminal sets,
//! switch-RCI sets, per subsystem and mode) -> [`lower`] (the kernel's table
//! data, `dswmpc_host::data::PlantData`, with the QP's iteration cap
//! certified or sampled on it) -> [`verify`] (independent checks of every
//! set) -> [`emit`] (design.json, static tables, report, plots).
//!
//! What a host runs with the tables (the tables file, the host's node and
//! coordinator types, the start-up plan, QP dumps) is `dswmpc-host`'s; this
//! crate shares its Clarabel glue ([`lp`], [`qp`]) and [`parallel`] map, and
//! [`startup`] estimates from how much of X a design can start.
#![forbid(unsafe_code)]

// The BLAS and LAPACK symbols of Clarabel's SDP cone, the same bits on every CPU.
extern crate dswmpc_lapack;

pub mod campaign;
pub mod design;
pub mod emit;
pub mod error;
pub mod linalg;
pub mod lower;
pub mod pipeline;
pub mod poly;
pub mod spec;
pub mod startup;
pub mod verify;

// The host's modules the design shares (the Clarabel glue, the parallel map)
// and the start-up plan's, under their old paths.
pub use dswmpc_host::{lp, parallel, qp, qpdump};

pub use error::DesignError;
pub use pipeline::{design_and_verify, Verified};

/// Progress bars on the terminal for the long design steps.
pub struct Bars {
    bar: std::cell::RefCell<Option<indicatif::ProgressBar>>,
}

impl Bars {
    pub fn new() -> Self {
        Bars {
            bar: std::cell::RefCell::new(None),
        }
    }
}

impl Default for Bars {
    fn default() -> Self {
        Self::new()
    }
}

impl design::Progress for Bars {
    fn step(&self, name: &str, total: u64) {
        let bar = indicatif::ProgressBar::new(total);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{msg:45} [{bar:30}] {pos}/{len} {elapsed}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        bar.set_message(name.to_string());
        *self.bar.borrow_mut() = Some(bar);
    }
    fn tick(&self) {
        if let Some(b) = self.bar.borrow().as_ref() {
            b.inc(1);
        }
    }
    fn done(&self) {
        if let Some(b) = self.bar.borrow_mut().take() {
            b.finish();
        }
    }
    fn note(&self, line: &str) {
        if let Some(b) = self.bar.borrow().as_ref() {
            b.println(line);
        }
    }
}

/// Progress as plain lines on stderr, for when it is not a terminal (CI, a
/// pipe, a log file): each step's start, a line per tick at most every
/// [`Lines::EVERY`] (and always the last), each note, with the time since the
/// design began; and, from a watcher thread, a "still in" line whenever
/// nothing was printed for [`Lines::QUIET`] (a long SDP or LP batch).
pub struct Lines {
    shared: std::sync::Arc<std::sync::Mutex<LineState>>,
    stop: Option<std::sync::mpsc::Sender<()>>,
    watcher: Option<std::thread::JoinHandle<()>>,
}

struct LineState {
    start: std::time::Instant,
    name: String,
    total: u64,
    pos: u64,
    /// The last tick line, and the last line of any kind.
    last_tick: std::time::Instant,
    last_line: std::time::Instant,
}

impl LineState {
    fn line(&mut self, text: &str) {
        eprintln!("[{:8.2} s] {text}", self.start.elapsed().as_secs_f64());
        self.last_line = std::time::Instant::now();
    }
}

impl Lines {
    /// The most time between two tick lines of a step.
    pub const EVERY: std::time::Duration = std::time::Duration::from_secs(2);
    /// The most time without any line.
    pub const QUIET: std::time::Duration = std::time::Duration::from_secs(10);

    pub fn new() -> Self {
        let now = std::time::Instant::now();
        let shared = std::sync::Arc::new(std::sync::Mutex::new(LineState {
            start: now,
            name: "set-up".into(),
            total: 0,
            pos: 0,
            last_tick: now,
            last_line: now,
        }));
        let (stop, rx) = std::sync::mpsc::channel::<()>();
        let watched = std::sync::Arc::clone(&shared);
        let watcher = std::thread::spawn(move || {
            while let Err(std::sync::mpsc::RecvTimeoutError::Timeout) =
                rx.recv_timeout(std::time::Duration::from_secs(1))
            {
                if let Ok(mut st) = watched.lock() {
                    if st.last_line.elapsed() >= Self::QUIET {
                        let text = format!("  still in {} ({}/{})", st.name, st.pos, st.total);
                        st.line(&text);
                    }
                }
            }
        });
        Lines {
            shared,
            stop: Some(stop),
            watcher: Some(watcher),
        }
    }

    fn with(&self, f: impl FnOnce(&mut LineState)) {
        if let Ok(mut st) = self.shared.lock() {
            f(&mut st);
        }
    }
}

impl Drop for Lines {
    fn drop(&mut self) {
        drop(self.stop.take());
        if let Some(w) = self.watcher.take() {
            let _ = w.join();
        }
    }
}

impl Default for Lines {
    fn default() -> Self {
        Self::new()
    }
}

impl design::Progress for Lines {
    fn step(&self, name: &str, total: u64) {
        self.with(|st| {
            st.name = name.to_string();
            st.total = total;
            st.pos = 0;
            st.last_tick = std::time::Instant::now();
            st.line(&format!("{name}: 0/{total}"));
        });
    }
    fn tick(&self) {
        self.with(|st| {
            st.pos += 1;
            if st.last_tick.elapsed() >= Self::EVERY || st.pos == st.total {
                st.last_tick = std::time::Instant::now();
                let text = format!("{}: {}/{}", st.name, st.pos, st.total);
                st.line(&text);
            }
        });
    }
    fn done(&self) {}
    fn note(&self, line: &str) {
        self.with(|st| st.line(&format!("  {line}")));
    }
}

/// The time a design may take: in all (none by default) and per phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignBudget {
    /// Seconds in all (`--max-seconds`).
    pub max_seconds: Option<f64>,
    /// Seconds per phase (`--phase-seconds`), its repeats summed.
    pub phase_seconds: f64,
}

impl Default for DesignBudget {
    fn default() -> Self {
        DesignBudget {
            max_seconds: None,
            phase_seconds: design::DEFAULT_PHASE_SECONDS,
        }
    }
}

/// Design the spec at `spec_path`, verify it and write every output into `out`.
/// Returns a short summary for the terminal.
pub fn run_design(
    spec_path: &std::path::Path,
    out: &std::path::Path,
    plots: bool,
    progress: bool,
    budget: &DesignBudget,
) -> Result<String, DesignError> {
    let spec = spec::read_spec(spec_path)?;
    emit::check_output_dir(out)?;
    let t0 = std::time::Instant::now();
    use std::io::IsTerminal;
    // Lines has a watcher thread: made only when it is the one shown
    let (bars, none) = (Bars::new(), design::NoProgress);
    let lines = (progress && !std::io::stderr().is_terminal()).then(Lines::new);
    let shown: &dyn design::Progress = match &lines {
        Some(l) => l,
        None if progress => &bars,
        None => &none,
    };
    let v = match budget.max_seconds {
        Some(s) => pipeline::design_and_verify_within(
            &spec,
            &design::Budgeted::new(shown, std::time::Duration::from_secs_f64(s)),
            budget.phase_seconds,
        )?,
        None => pipeline::design_and_verify_within(&spec, shown, budget.phase_seconds)?,
    };
    let elapsed = t0.elapsed();
    emit::write_outputs(&v, out, plots)?;
    let (d, checks) = (&v.design, &v.checks);
    let modes: usize = d.subsystems.iter().map(|s| s.modes.len()).sum();
    let rows = d.qp_rows();
    Ok(format!(
        "{}: designed {} subsystems, {} local modes, {} topologies in {:.2} s; QP rows at most {rows}; {} checks passed (smallest margin {:.2e}); CSwMPC {}, DeSwMPC {}; outputs in {}",
        spec.name,
        spec.subsystems.len(),
        modes,
        spec.topologies.len(),
        elapsed.as_secs_f64(),
        checks.len(),
        checks.iter().map(|c| c.margin).fold(f64::INFINITY, f64::min),
        if d.centralized.is_ok() { "designed" } else { "not designable" },
        if d.decentralized.is_ok() { "designed" } else { "infeasible" },
        out.display()
    ))
}
