//! The kernel QP's iteration bound on the lowered tables: the exact
//! certificate of [`super::certify`] where its partition is within reach
//! ([`super::certify::attempt`]: the certified worst case, or a larger count
//! seen on a draw outside Theta), else sampled, with a margin. Over the full
//! parameter set of Eq. 35 (19 parameters for the paper's subsystems) the
//! partition is far too large (see that module), and the sampled bound is
//! what draws of the closed loop and of that parameter set were seen to
//! need: evidence, not proof (`scripts/bench-certify.sh` searches for more).
//!
//! Sampling (always run; the cap where the certificate is not): for every subsystem, draw
//! `SAMPLES` parameter sets over all its local modes, every remaining dwell time
//! 0..=d and every topology of the mode. Each reference window is a nominal
//! trajectory, as a former plan is: it starts at a point of a terminal set
//! (scaled 0.3-1.4; each neighbour in one of its modes), steps by the terminal
//! law (inputs near it) for a neighbour and by the prediction model with the
//! mode's neighbours' references for the subsystem itself, each step perturbed
//! by a point of 0.3 dE. The state is the first reference plus a point of 1.2 Z
//! (one draw in six far away, in a corner of E, which is mostly infeasible;
//! the draws are [`super::sample`]'s). The kernel controller itself (the same code as the firmware) then
//! builds and solves each QP in f64 and in f32, with a generous cap, at t = 0
//! and, where that was optimal, again at t = 1 from the advanced state
//! ([`Draw::advance`]; with the default settings both are cold starts, and a
//! warm start at t = 1 when `Settings::warm_start` is on). Then, for every
//! local mode and remaining dwell time, [`THETA_SAMPLES`] uniform draws of
//! the certificate's parameter set Theta (`certify::mpqp_of`: the set the
//! design guarantees, a superset of what the closed loop presents), solved
//! cold by the controller's own rows and scan in f64 and f32: Theta's draws
//! need more iterations than closed-loop-like draws, and a cap from those
//! alone would not hold on all of Theta (docs/benchmarks.md, "Iteration cap:
//! the census"). The stored bound is twice the largest
//! count seen plus 5; the tests check that no solve, in sampling with other
//! seeds and in the closed loops, exceeds it.

use super::certify::attempt::Crowded;
use super::certify::{certify_subsystem, crowded, Outcome};
use super::sample::{Draw, Sampler};
use super::{HostController, PlantData, HOST_CAPACITY};
use crate::design::{Design, Progress};
use crate::error::{Capacity, DesignError};
use dswmpc_kernel::controller::SetupError;
use dswmpc_kernel::qp::{QpEvent, QpStatus};
use dswmpc_kernel::real::Real;
use dswmpc_kernel::tables::PlantTable;

/// Samples per subsystem.
pub const SAMPLES: usize = 1500;
/// Cap during sampling (also the tables' `max_iterations` before the bound
/// is sampled).
pub(crate) const SAMPLING_CAP: u16 = 1000;

/// The sampled iteration bound of one subsystem's QP.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IterationBound {
    /// Parameter sets drawn (each solved in f64 and in f32).
    pub samples: usize,
    /// The largest iteration count seen.
    pub max_seen: u16,
    /// Draws of Theta, the parameter set of `lower::certify` (uniform, every
    /// mode and remaining dwell time; each solved in f64 and in f32).
    pub theta_samples: usize,
    /// The largest iteration count seen on them.
    pub theta_max_seen: u16,
    /// The exact certificate's outcome ([`super::certify::attempt`]).
    pub certificate: Outcome,
    /// The bound stored in the tables: where the certificate holds, the
    /// certified worst case (or the largest count seen, if a draw outside
    /// Theta needed more); else 2 max(`max_seen`, `theta_max_seen`) + 5.
    pub bound: u16,
}

impl IterationBound {
    /// The tables' cap from the counts seen and the certificate.
    fn cap(max_seen: u16, theta_max_seen: u16, certificate: &Outcome) -> u16 {
        let seen = max_seen.max(theta_max_seen);
        match certificate.certified() {
            Some(worst) => worst.max(seen),
            None => seen.saturating_mul(2).saturating_add(5),
        }
    }
}

/// Draws of Theta per (mode, remaining dwell time) of a subsystem.
pub const THETA_SAMPLES: usize = 300;

/// The kernel's cold solves, in f64 and in f32, at [`THETA_SAMPLES`] draws of
/// Theta (`certify::mpqp_of`, `certify::ThetaSampler`) for every local mode
/// and remaining dwell time 0..=d of subsystem `i`: (draws, largest count,
/// the certificate's screen: the first (mode, delta) whose f64 solves follow
/// too many sequences of their own, [`crowded`], with that number).
fn sample_theta(
    p64: &PlantTable<'_, f64>,
    p32: &PlantTable<'_, f32>,
    i: usize,
    seed: u64,
    label: Option<&'static str>,
    progress: &dyn Progress,
) -> Result<(usize, u16, Option<Crowded>), DesignError> {
    use super::certify::{mpqp_of, KernelAt, ThetaSampler};
    use std::collections::HashMap;
    let mut screen = None;
    let modes = p64.subsystems.get(i).map_or(0, |s| s.modes.len());
    let (mut draws, mut max_seen) = (0usize, 0u16);
    for mode in 0..modes {
        for delta in 0..=p64.dwell_time {
            progress.budget()?;
            let err = |e: String| {
                DesignError::at(
                    Some(i),
                    label,
                    "QP",
                    format!("the parameter set of mode {mode}, remaining dwell {delta}: {e}"),
                )
            };
            let (qp, layout) = mpqp_of(p64, i, mode, delta).map_err(err)?;
            let key = seed ^ ((i as u64) << 40) ^ ((mode as u64) << 20) ^ delta as u64;
            let mut theta = ThetaSampler::new(&qp, key).map_err(err)?;
            let mut k64 = KernelAt::new(p64, i, mode, delta, layout.clone()).map_err(err)?;
            let mut k32 = KernelAt::new(p32, i, mode, delta, layout).map_err(err)?;
            let mut seen: HashMap<Vec<QpEvent>, u32> = HashMap::new();
            for _ in 0..THETA_SAMPLES {
                let th = theta.draw();
                let mut path = Vec::new();
                let s64 = k64
                    .solve_traced(th, SAMPLING_CAP, &mut |e| path.push(e))
                    .map_err(err)?;
                *seen.entry(path).or_insert(0) += 1;
                for (status, it) in [s64, k32.solve(th, SAMPLING_CAP).map_err(err)?] {
                    if status == QpStatus::IterationCap {
                        return Err(err(format!(
                            "a QP of a draw needed more than {SAMPLING_CAP} iterations"
                        )));
                    }
                    max_seen = max_seen.max(it);
                }
                draws += 1;
            }
            let unique = seen.values().filter(|&&c| c == 1).count();
            if screen.is_none() && crowded(unique, THETA_SAMPLES) {
                screen = Some(Crowded {
                    mode,
                    delta,
                    unique,
                });
            }
        }
    }
    Ok((draws, max_seen, screen))
}

/// Load a draw into a fresh controller and step twice: a cold start at t = 0
/// and, if it was optimal, a second step at t = 1 ([`Draw::advance`]). Returns
/// each QP's status and iteration count, or why the kernel refused the tables
/// (they exceed [`HOST_CAPACITY`] or are inconsistent).
pub fn solve_draw<'t, T: Real>(
    sampler: &mut Sampler,
    plant: &'t PlantTable<'t, T>,
    draw: &Draw,
    cap: Option<u16>,
) -> Result<Vec<(QpStatus, u16)>, SetupError> {
    let mut c: HostController<'t, T> = draw.controller(plant, cap)?;
    let out = c.step(0, draw.topology, &draw.state::<T>());
    let mut solves = vec![(out.qp.status, out.qp.iterations)];
    if out.qp.status == QpStatus::Optimal {
        let x1 = draw.advance(sampler, plant, &mut c, &out.u);
        let out1 = c.step(1, draw.topology, &x1);
        if c.last_qp().is_some() {
            solves.push((out1.qp.status, out1.qp.iterations));
        }
    }
    Ok(solves)
}

/// A hard error, before any sampling, if some subsystem of `data` exceeds
/// [`HOST_CAPACITY`] (the sampling controller could not be built, and no
/// bound can be sampled): it names the subsystem, the capacity and its limit.
pub fn check_host_capacity(
    data: &PlantData,
    tables: Option<&'static str>,
) -> Result<(), DesignError> {
    let cap = HOST_CAPACITY;
    let exceeded = |subsystem, capacity, need, limit| DesignError::Capacity {
        subsystem,
        tables,
        capacity,
        need,
        limit,
    };
    if data.horizon + 1 > cap.nk {
        return Err(exceeded(None, Capacity::Window, data.horizon + 1, cap.nk));
    }
    for (i, s) in data.subsystems.iter().enumerate() {
        for (what, need, limit) in [
            (Capacity::Nx, s.nx, cap.nx),
            (Capacity::Nu, s.nu, cap.nu),
            (Capacity::Neighbours, s.potential_neighbors.len(), cap.nb),
            (Capacity::Nz, s.nz, cap.nz),
        ] {
            if need > limit {
                return Err(exceeded(Some(i + 1), what, need, limit));
            }
        }
    }
    Ok(())
}

/// The iteration bound of every subsystem of `data`, tables lowered from the
/// design `d` (the DSwMPC's of [`super::lower`], or the DeSwMPC's of
/// [`super::plant_data_decentralized`]), by the method of this module;
/// `label` names the tables in errors (e.g. `DeSwMPC`). Tables that exceed
/// [`HOST_CAPACITY`] are an error ([`check_host_capacity`]), as is a sampled
/// QP that hits the sampling cap.
pub fn sample_bounds(
    d: &Design,
    data: &PlantData,
    seed: u64,
    label: Option<&'static str>,
    progress: &dyn Progress,
) -> Result<Vec<IterationBound>, DesignError> {
    check_host_capacity(data, label)?;
    let arena = bumpalo::Bump::new();
    let p64: &PlantTable<f64> = data.tables_in(&arena);
    let p32: &PlantTable<f32> = data.tables_in(&arena);
    let mut sampler = Sampler::new(d, seed);
    let mut out = Vec::new();
    for i in 0..p64.subsystems.len() {
        let refused = |e: SetupError| {
            DesignError::at(
                Some(i),
                label,
                "tables",
                format!("the sampling controller refuses the tables: {e}"),
            )
        };
        let mut max_seen = 0u16;
        let t0 = std::time::Instant::now();
        for inst in 0..SAMPLES {
            if inst % 100 == 0 {
                progress.budget()?;
            }
            let draw = sampler.draw(p64, i, inst);
            let solves64 =
                solve_draw(&mut sampler, p64, &draw, Some(SAMPLING_CAP)).map_err(refused)?;
            let solves32 =
                solve_draw(&mut sampler, p32, &draw, Some(SAMPLING_CAP)).map_err(refused)?;
            for (status, it) in solves64.into_iter().chain(solves32) {
                if status == QpStatus::IterationCap {
                    return Err(DesignError::at(
                        Some(i),
                        label,
                        "QP",
                        format!("a sampled QP needed more than {SAMPLING_CAP} iterations"),
                    ));
                }
                max_seen = max_seen.max(it);
            }
        }
        let (theta_samples, theta_max_seen, screen) =
            sample_theta(p64, p32, i, seed, label, progress)?;
        let certificate = certify_subsystem(
            p64,
            i,
            d.spec.design.certify_max_regions,
            screen,
            label,
            progress,
        )?;
        progress.note(&format!(
            "subsystem {}: {} sampled QPs, largest count {max_seen}; {theta_samples} draws of Theta, largest {theta_max_seen}; {}; {:.2} s",
            i + 1,
            SAMPLES,
            certificate.describe(),
            t0.elapsed().as_secs_f64()
        ));
        progress.tick();
        out.push(IterationBound {
            samples: SAMPLES,
            max_seen,
            theta_samples,
            theta_max_seen,
            bound: IterationBound::cap(max_seen, theta_max_seen, &certificate),
            certificate,
        });
    }
    Ok(out)
}
