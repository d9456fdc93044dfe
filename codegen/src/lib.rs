//! dswmpc-codegen: the offline half of DSwMPC.
//!
//! Pipeline: [`spec`] (read and check a plant) -> [`design`] (gains, weights,
//! deviation sets, tubes, tightened and terminal sets, switch-RCI sets, per
//! subsystem and mode) -> [`lower`] (the kernel's table data) -> [`verify`]
//! (independent checks of every set) -> [`emit`] (design.json, static tables,
//! report, plots). [`startup`] plans the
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
pub mod poly;
pub mod qpdump;
pub mod spec;
pub mod startup;
pub mod verify;

pub use error::DesignError;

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

/// Design a spec and verify every set; a failed check is an error naming the
/// subsystem, the mode and the check.
pub fn design_and_verify(
    spec: &spec::Spec,
    progress: &dyn design::Progress,
) -> Result<(design::Design, Vec<verify::Check>), DesignError> {
    let d = design::design(spec, progress)?;
    progress.step("verification (independent checks)", 1);
    let checks = verify::verify(&d);
    progress.tick();
    progress.done();
    if let Some(c) = checks.iter().find(|c| !c.passed()) {
        return Err(DesignError::Infeasible {
            subsystem: c.subsystem.map(|i| i + 1),
            mode: c.mode.clone(),
            set: "check".into(),
            message: format!("verification failed: {} (margin {:.3e})", c.name, c.margin),
        });
    }
    Ok((d, checks))
}

/// Design the spec at `spec_path`, verify it and write every output into `out`.
/// Returns a short summary for the terminal.
pub fn run_design(
    spec_path: &std::path::Path,
    out: &std::path::Path,
    plots: bool,
    progress: bool,
) -> Result<String, DesignError> {
    let spec = spec::read_spec(spec_path)?;
    emit::check_output_dir(out)?;
    let t0 = std::time::Instant::now();
    let (d, checks) = if progress {
        design_and_verify(&spec, &Bars::new())?
    } else {
        design_and_verify(&spec, &design::NoProgress)?
    };
    let elapsed = t0.elapsed();
    emit::write_outputs(&d, &checks, out, plots)?;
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
