//! The offline pipeline, one stage after the other: [`crate::design`] (sets and
//! gains per deviation scale) -> [`crate::lower`] (the kernel's tables) -> the
//! kernel QP's iteration bound sampled on the lowered tables
//! ([`crate::lower::bound`]) -> [`crate::verify`]. The start-up plan
//! ([`crate::startup`]) runs on the lowered tables, and [`crate::emit`] writes
//! what this module returns.
//!
//! The one loop back is the choice of the deviation scale: it needs the start
//! set of each candidate design, a start share on its lowered tables, so it
//! lives here and not in the design.

use crate::design::{self, Design, Progress, ScaleChoice, SubsystemDesign};
use crate::error::DesignError;
use crate::lower::{self, Lowered};
use crate::spec::Spec;
use crate::verify::{self, Check};

/// The factors on the automatic deviation sets the pipeline tries when the
/// spec leaves `design.deviation_scale` out, largest first.
pub const DEVIATION_SCALES: [f64; 4] = [1.0, 0.5, 0.25, 0.1];

/// A smaller deviation scale is kept only if its start set is larger by at
/// least this share of X: where the start set barely grows, the larger scale
/// leaves the nodes' QPs more room (dE, dU) to re-optimize.
pub const SCALE_MIN_GAIN: f64 = 0.01;

/// Above this many states in all the start share is not estimated: uniform
/// draws in the box X of a plant this large almost never hold a start point,
/// so the estimate cannot tell the scales apart, and it costs minutes
/// (docs/benchmarks.md, "Design: a plant of 64 subsystems").
pub const SHARE_MAX_STATES: usize = 32;

/// The progress step of the start-share estimates (a plant-wide step).
pub const START_SHARE_STEP: &str = "start share (start-up plans on sample points)";

/// Points of the start-share estimate per topology ([`crate::startup::start_share`]).
pub const SHARE_POINTS: usize = 200;

/// A designed, lowered and verified plant: what [`crate::emit`] writes and
/// what the host tools run.
#[derive(Debug, Clone)]
pub struct Verified {
    /// The sets, gains and baselines.
    pub design: Design,
    /// The kernel's tables of the design, with the sampled iteration bounds.
    pub lowered: Lowered,
    /// Every independent check of the design's sets, all passed.
    pub checks: Vec<Check>,
    /// The dwell-time stability certificate ([`verify::dwell`]), or why it
    /// could not be computed.
    pub dwell: Result<verify::dwell::DwellCertificate, String>,
}

/// The design of `spec` at the deviation scale the spec fixes, or else at the
/// one of [`DEVIATION_SCALES`] with the largest start set
/// ([`SCALE_MIN_GAIN`]); not yet lowered.
pub fn design(spec: &Spec, progress: &dyn Progress) -> Result<Design, DesignError> {
    let basis = design::basis(spec, progress)?;
    let (subsystems, choice) = match spec.design.deviation_scale {
        Some(c) => (
            design::design_sets(spec, &basis, c, progress)?,
            ScaleChoice::fixed(c),
        ),
        None => choose_scale(spec, &basis, progress)?,
    };
    let d = design::assemble(spec, &basis, subsystems, choice, progress);
    // a baseline that ran out of time is kept as its error: stop here
    progress.budget()?;
    Ok(d)
}

/// Try every deviation scale: design the sets, lower them, estimate the start
/// share; keep the largest start set (a smaller scale only if it gains
/// [`SCALE_MIN_GAIN`]). The deviation sets trade the start set (and the
/// tightening) for the nodes' room to re-optimize.
fn choose_scale(
    spec: &Spec,
    basis: &design::Basis,
    progress: &dyn Progress,
) -> Result<(Vec<SubsystemDesign>, ScaleChoice), DesignError> {
    let states: usize = spec.subsystems.iter().map(|s| s.nx()).sum();
    if states > SHARE_MAX_STATES {
        let why = format!(
            "{states} states, above {SHARE_MAX_STATES}: uniform draws in X find no start point"
        );
        let mut first_error = None;
        for &c in &DEVIATION_SCALES {
            progress.budget()?;
            match design::design_sets(spec, basis, c, progress) {
                Ok(subs) => {
                    progress.note(&format!(
                        "deviation scale {c}: designed (start share not estimated: {why})"
                    ));
                    return Ok((
                        subs,
                        ScaleChoice {
                            chosen: c,
                            candidates: Vec::new(),
                            admissible: None,
                            unestimated: Some(why),
                        },
                    ));
                }
                Err(e @ DesignError::Budget { .. }) => return Err(e),
                Err(e) => {
                    progress.note(&format!("deviation scale {c}: {e}"));
                    first_error.get_or_insert(e);
                }
            }
        }
        return Err(first_error
            .unwrap_or_else(|| DesignError::at(None, None, "E", "no deviation scale to try")));
    }
    let mut best: Option<(f64, f64, Vec<SubsystemDesign>)> = None;
    let mut first_error = None;
    let mut candidates = Vec::new();
    for &c in &DEVIATION_SCALES {
        progress.budget()?;
        let t0 = std::time::Instant::now();
        let share = design::design_sets(spec, basis, c, progress).and_then(|subs| {
            let data = lower::unbounded(spec, &subs)?;
            progress.step(START_SHARE_STEP, 1);
            let share = crate::startup::start_share(spec, &data, SHARE_POINTS);
            progress.tick();
            progress.done();
            Ok((share, subs))
        });
        match share {
            Ok((s, subs)) => {
                progress.note(&format!(
                    "deviation scale {c}: start set {:.1}% of X ({:.1} s)",
                    100.0 * s,
                    t0.elapsed().as_secs_f64()
                ));
                candidates.push((c, Ok(s)));
                if best.as_ref().is_none_or(|b| s >= b.1 + SCALE_MIN_GAIN) {
                    best = Some((c, s, subs));
                }
            }
            Err(e @ DesignError::Budget { .. }) => return Err(e),
            Err(e) => {
                progress.note(&format!("deviation scale {c}: {e}"));
                candidates.push((c, Err(e.to_string())));
                first_error.get_or_insert(e);
            }
        }
    }
    match (best, first_error) {
        (Some((c, _, subs)), _) => Ok((
            subs,
            ScaleChoice {
                chosen: c,
                candidates,
                admissible: {
                    progress.step("admissible share (LPs on sample points)", 1);
                    let a = crate::startup::admissible_share(spec, SHARE_POINTS);
                    progress.tick();
                    progress.done();
                    Some(a)
                },
                unestimated: None,
            },
        )),
        (None, Some(e)) => Err(e),
        (None, None) => Err(DesignError::at(
            None,
            None,
            "E",
            "no deviation scale to try",
        )),
    }
}

/// Design a spec, lower it (sampling the iteration bounds) and verify every
/// set; a failed check is an error naming the subsystem, the mode and the
/// check. Every phase has [`design::DEFAULT_PHASE_SECONDS`] (a budget error
/// names the phase and what to change); a budget of the caller's in
/// `progress` holds as well.
pub fn design_and_verify(spec: &Spec, progress: &dyn Progress) -> Result<Verified, DesignError> {
    design_and_verify_within(spec, progress, design::DEFAULT_PHASE_SECONDS)
}

/// [`design_and_verify`] with `phase_seconds` per phase (infinite: none).
pub fn design_and_verify_within(
    spec: &Spec,
    progress: &dyn Progress,
    phase_seconds: f64,
) -> Result<Verified, DesignError> {
    let per_phase = if phase_seconds.is_finite() {
        std::time::Duration::from_secs_f64(phase_seconds.max(0.0))
    } else {
        std::time::Duration::MAX
    };
    let budgeted =
        design::Budgeted::new(progress, std::time::Duration::MAX).with_phase_limit(per_phase);
    designed_and_verified(spec, &budgeted)
}

fn designed_and_verified(spec: &Spec, progress: &dyn Progress) -> Result<Verified, DesignError> {
    let design = design(spec, progress)?;
    progress.step(
        "QP iteration bounds (sampling)",
        design.subsystems.len() as u64,
    );
    let lowered = lower::lower(&design, progress)?;
    progress.done();
    progress.budget()?;
    progress.step("verification (independent checks)", 1);
    let mut checks = verify::verify(&design);
    checks.extend(verify::verify_tables(&design, &lowered.plant));
    let dwell = verify::dwell::certificate(&design, &lowered.plant);
    if let Some(at) = spec.design.certify_dwell {
        checks.push(verify::dwell::check(&dwell, at));
    }
    progress.tick();
    progress.done();
    progress.budget()?;
    if let Some(c) = checks.iter().find(|c| !c.passed()) {
        return Err(DesignError::Infeasible {
            subsystem: c.subsystem.map(|i| i + 1),
            mode: c.mode.clone(),
            set: "check",
            message: format!("verification failed: {} (margin {:.3e})", c.name, c.margin),
        });
    }
    Ok(Verified {
        design,
        lowered,
        checks,
        dwell,
    })
}
