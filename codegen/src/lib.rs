//! dswmpc-codegen: the offline half of DSwMPC.
//!
//! Pipeline ([`pipeline`]): [`spec`] (read and check a plant) -> [`design`]
//! (gains, weights, deviation sets, tubes, tightened and terminal sets,
//! switch-RCI sets, per subsystem and mode) -> [`lower`] (the kernel's table
//! data, the QP iteration bound sampled on it) -> [`verify`] (independent
//! checks of every set) -> [`emit`] (design.json, static tables, report,
//! plots). [`startup`] plans the
//! nodes' first references from a measured state (the coordinator's job, on the
//! host).
#![forbid(unsafe_code)]

extern crate openblas_src;

pub mod design;
pub mod emit;
pub mod error;
pub mod linalg;
pub mod lower;
pub mod lp;
pub mod pipeline;
pub mod poly;
pub mod qp;
pub mod qpdump;
pub mod spec;
pub mod startup;
pub mod verify;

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
/// design began.
pub struct Lines {
    start: std::time::Instant,
    state: std::cell::RefCell<LineState>,
}

#[derive(Default)]
struct LineState {
    name: String,
    total: u64,
    pos: u64,
    last: Option<std::time::Instant>,
}

impl Lines {
    /// The most time between two tick lines of a step.
    pub const EVERY: std::time::Duration = std::time::Duration::from_secs(2);

    pub fn new() -> Self {
        Lines {
            start: std::time::Instant::now(),
            state: std::cell::RefCell::new(LineState::default()),
        }
    }
    fn line(&self, text: &str) {
        eprintln!("[{:8.2} s] {text}", self.start.elapsed().as_secs_f64());
    }
}

impl Default for Lines {
    fn default() -> Self {
        Self::new()
    }
}

impl design::Progress for Lines {
    fn step(&self, name: &str, total: u64) {
        {
            let mut st = self.state.borrow_mut();
            *st = LineState {
                name: name.to_string(),
                total,
                pos: 0,
                last: Some(std::time::Instant::now()),
            };
        }
        self.line(&format!("{name}: 0/{total}"));
    }
    fn tick(&self) {
        let text = {
            let mut st = self.state.borrow_mut();
            st.pos += 1;
            let due = st.last.is_none_or(|t| t.elapsed() >= Self::EVERY) || st.pos == st.total;
            if !due {
                return;
            }
            st.last = Some(std::time::Instant::now());
            format!("{}: {}/{}", st.name, st.pos, st.total)
        };
        self.line(&text);
    }
    fn done(&self) {}
    fn note(&self, line: &str) {
        self.line(&format!("  {line}"));
    }
}

/// Design the spec at `spec_path`, verify it and write every output into `out`.
/// Returns a short summary for the terminal.
pub fn run_design(
    spec_path: &std::path::Path,
    out: &std::path::Path,
    plots: bool,
    progress: bool,
    max_seconds: Option<f64>,
) -> Result<String, DesignError> {
    let spec = spec::read_spec(spec_path)?;
    emit::check_output_dir(out)?;
    let t0 = std::time::Instant::now();
    use std::io::IsTerminal;
    let (bars, lines, none) = (Bars::new(), Lines::new(), design::NoProgress);
    let shown: &dyn design::Progress = if progress && std::io::stderr().is_terminal() {
        &bars
    } else if progress {
        &lines
    } else {
        &none
    };
    let v = match max_seconds {
        Some(s) => design_and_verify(
            &spec,
            &design::Budgeted::new(shown, std::time::Duration::from_secs_f64(s)),
        )?,
        None => design_and_verify(&spec, shown)?,
    };
    let elapsed = t0.elapsed();
    emit::write_outputs(&v, out, plots)?;
    let (d, checks) = (&v.design, &v.checks);
    let modes: usize = d.subsystems.iter().map(|s| s.modes.len()).sum();
    Ok(format!(
        "{}: designed {} subsystems, {} local modes, {} topologies in {:.2} s; {} checks passed (smallest margin {:.2e}); CSwMPC {}, DeSwMPC {}; outputs in {}",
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
