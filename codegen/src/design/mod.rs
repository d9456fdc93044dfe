//! The DSwMPC design, per subsystem and local mode, in the order of the paper and
//! of the design notes: gains and weights ([`gains`]), deviation sets
//! ([`deviation`]), disturbance sets and tubes ([`tube`]), tightened sets, terminal
//! and switch-RCI sets ([`terminal`]), and the two baselines ([`baselines`]).
//!
//! A *local mode* of subsystem i is one neighbour set N_i that some topology gives
//! it; the topologies that give it that set are the mode's topologies. Local mode
//! transitions come from the topology graph; a local mode lasts at least as long as
//! a topology, so the dwell time d carries over.

pub mod baselines;
pub mod certify;
pub mod deviation;
pub mod gains;
pub mod modes;
pub mod qp;
pub mod terminal;
pub mod tube;

use crate::error::DesignError;
use crate::poly::Polytope;
use crate::spec::Spec;
use nalgebra::DMatrix;

/// Everything designed for one local mode of one subsystem.
#[derive(Debug, Clone)]
pub struct ModeDesign {
    pub name: String,
    /// Topology indices in which this mode is in force.
    pub topologies: Vec<usize>,
    /// The neighbours actually coupled in this mode (the nominal model, Eq. 32).
    pub active: Vec<usize>,
    /// The neighbours the disturbance set covers: `active` if the next topology is
    /// known, every possible neighbour otherwise.
    pub cover: Vec<usize>,
    /// W_i^m: disturbance set (Eq. 31).
    pub w: Polytope,
    /// Z_i^m: RPI tube (outer epsilon-approximation of the minimal RPI set).
    pub z: Polytope,
    /// Number of terms s and contraction alpha of the RPI approximation.
    pub z_terms: usize,
    pub z_alpha: f64,
    /// dE_i^m, dU_i^m: consistency sets (Eqs. 35d, 35e).
    pub de: Polytope,
    pub du: Polytope,
    /// Tightened constraint sets (Eqs. 33, 34).
    pub xhat: Polytope,
    pub uhat: Polytope,
    /// R_i, the reference bound: inside X^ with K R_i inside U^; every reference
    /// of subsystem i lies in it (terminal states of plans, re-planned states).
    pub law: Polytope,
    /// Xf_i^m: maximal robust positively invariant set of mode m under the
    /// terminal law, the neighbours' references bounded by their R_j.
    pub xf: Polytope,
    /// Iterations the invariant-set recursion of Xf took.
    pub xf_iterations: usize,
    /// Switch-robust terminal set (paper Fig. 1 started from Xf), Eq. 35g.
    pub t: Polytope,
    /// The last Fig. 1 iteration that shrank this mode's set (0: T = Xf).
    pub t_shrunk_until: usize,
}

/// Everything designed for one subsystem.
#[derive(Debug, Clone)]
pub struct SubsystemDesign {
    pub k: DMatrix<f64>,
    pub p: DMatrix<f64>,
    pub e: Polytope,
    pub eu: Polytope,
    pub modes: Vec<ModeDesign>,
    /// Local mode of each topology (index into `modes`).
    pub mode_of_topology: Vec<usize>,
    /// Allowed local mode transitions (from, to).
    pub transitions: Vec<(usize, usize)>,
    /// Iterations the switch-RCI algorithm (Fig. 1) took.
    pub rci_iterations: usize,
    /// rho of the reference bound R_i = rho (X^_i intersected with {K_i x in U^_i}).
    pub reference_scale: f64,
}

/// The design of the whole plant.
#[derive(Debug, Clone)]
pub struct Design {
    pub spec: Spec,
    pub subsystems: Vec<SubsystemDesign>,
    /// Spectral radius of each collective F^m = A^m + B^m K (Assumption 1 ii).
    pub collective_radius: Vec<f64>,
    /// Largest eigenvalue of F'PF - P + Q + K'RK over all topologies (<= 0).
    pub lyapunov_margin: f64,
    pub centralized: Result<baselines::Centralized, DesignError>,
    pub decentralized: Result<baselines::Decentralized, DesignError>,
    /// Bound on the kernel QP's iterations per subsystem ([`certify`]).
    pub iteration_bounds: Vec<certify::IterationBound>,
    /// The factor on the automatic deviation sets, and how it was chosen.
    pub deviation_scale: ScaleChoice,
}

/// Progress reporting, so long steps can show a bar without the design knowing
/// about terminals.
pub trait Progress {
    fn step(&self, name: &str, total: u64);
    fn tick(&self);
    fn done(&self);
    /// A line about the step in progress (what was just finished, with sizes and times).
    fn note(&self, _line: &str) {}
}

pub struct NoProgress;
impl Progress for NoProgress {
    fn step(&self, _: &str, _: u64) {}
    fn tick(&self) {}
    fn done(&self) {}
}

/// Support function of a fixed polytope: by its vertices in low dimension (fast,
/// exact), by LP otherwise.
#[derive(Debug, Clone)]
pub struct Support {
    poly: Polytope,
    verts: Option<Vec<Vec<f64>>>,
}

impl Support {
    pub fn new(p: &Polytope) -> Self {
        let verts = if p.dim() <= 3 {
            let v = crate::poly::vertices_of(&p.minimal());
            (!v.is_empty()).then_some(v)
        } else {
            None
        };
        Support {
            poly: p.clone(),
            verts,
        }
    }
    pub fn eval(&self, a: &[f64]) -> f64 {
        match &self.verts {
            Some(v) => v
                .iter()
                .map(|x| x.iter().zip(a).map(|(p, q)| p * q).sum::<f64>())
                .fold(f64::NEG_INFINITY, f64::max),
            None => self.poly.support(a),
        }
    }
}

/// h_{M P}(a) = h_P(M' a).
pub fn mt_a(m: &DMatrix<f64>, a: &[f64]) -> Vec<f64> {
    (0..m.ncols())
        .map(|c| (0..m.nrows()).map(|r| m[(r, c)] * a[r]).sum())
        .collect()
}

/// The factors on the automatic deviation sets the design tries when the
/// spec leaves `design.deviation_scale` out, largest first.
pub const DEVIATION_SCALES: [f64; 4] = [1.0, 0.5, 0.25, 0.1];

/// A smaller deviation scale is kept only if its start set is larger by at
/// least this share of X: where the start set barely grows, the larger scale
/// leaves the nodes' QPs more room (dE, dU) to re-optimize.
pub const SCALE_MIN_GAIN: f64 = 0.01;

/// Points of the start-share estimate per topology ([`crate::startup::start_share`]).
pub const SHARE_POINTS: usize = 200;

/// How the deviation scale was chosen (report.md, design.json).
#[derive(Debug, Clone, PartialEq)]
pub struct ScaleChoice {
    pub chosen: f64,
    /// Every scale tried with the share of X from which the start plan exists
    /// (estimated on [`SHARE_POINTS`] points per topology), or why its design
    /// failed; empty if the spec fixed the scale.
    pub candidates: Vec<(f64, Result<f64, String>)>,
    /// The share of X from which any controller of horizon N keeps the
    /// constraints for N steps, on the same points
    /// ([`crate::startup::admissible_share`]): what a centralized MPC is
    /// limited by. None if the spec fixed the scale.
    pub admissible: Option<f64>,
}

/// The sets of one deviation scale: deviation sets, tubes, tightened and
/// terminal sets.
fn design_sets(
    spec: &Spec,
    g: &gains::Gains,
    local: &modes::LocalModes,
    scale: f64,
    progress: &dyn Progress,
) -> Result<Vec<SubsystemDesign>, DesignError> {
    let (e, eu) = deviation::choose_deviation_sets(spec, g, local, scale)?;
    let tubes = tube::design_tubes(spec, g, local, &e, &eu, progress)?;
    terminal::design_terminal(spec, g, local, &e, &eu, tubes, progress)
}

/// Run the whole design.
pub fn design(spec: &Spec, progress: &dyn Progress) -> Result<Design, DesignError> {
    let g = gains::design_gains(spec, progress)?;
    let local = modes::local_modes(spec);
    let bare = |subsystems: Vec<SubsystemDesign>| Design {
        spec: spec.clone(),
        subsystems,
        collective_radius: g.collective_radius.clone(),
        lyapunov_margin: g.lyapunov_margin,
        centralized: Err(DesignError::at(
            None,
            None,
            "centralized",
            "not designed yet",
        )),
        decentralized: Err(DesignError::at(
            None,
            None,
            "decentralized",
            "not designed yet",
        )),
        iteration_bounds: Vec::new(),
        deviation_scale: ScaleChoice {
            chosen: 1.0,
            candidates: Vec::new(),
            admissible: None,
        },
    };
    let (subsystems, choice) = match spec.design.deviation_scale {
        Some(c) => (
            design_sets(spec, &g, &local, c, progress)?,
            ScaleChoice {
                chosen: c,
                candidates: Vec::new(),
                admissible: None,
            },
        ),
        None => {
            // the deviation sets trade the start set (and the tightening) for
            // the nodes' room to re-optimize: try each scale, keep the start set
            let mut best: Option<(f64, f64, Vec<SubsystemDesign>)> = None;
            let mut first_error = None;
            let mut candidates = Vec::new();
            for &c in &DEVIATION_SCALES {
                let t0 = std::time::Instant::now();
                let share = design_sets(spec, &g, &local, c, progress).and_then(|subs| {
                    let d = bare(subs);
                    crate::startup::start_share(&d, SHARE_POINTS).map(|s| (s, d.subsystems))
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
                    Err(e) => {
                        progress.note(&format!("deviation scale {c}: {e}"));
                        candidates.push((c, Err(e.to_string())));
                        first_error.get_or_insert(e);
                    }
                }
            }
            match (best, first_error) {
                (Some((c, _, subs)), _) => (
                    subs,
                    ScaleChoice {
                        chosen: c,
                        candidates,
                        admissible: Some(crate::startup::admissible_share(spec, SHARE_POINTS)),
                    },
                ),
                (None, Some(e)) => return Err(e),
                (None, None) => {
                    return Err(DesignError::at(
                        None,
                        None,
                        "E",
                        "no deviation scale to try",
                    ))
                }
            }
        }
    };
    let centralized = baselines::centralized(spec, &g, progress);
    let decentralized = baselines::decentralized(spec, &g, &local, progress);
    let mut d = bare(subsystems);
    d.centralized = centralized;
    d.decentralized = decentralized;
    d.deviation_scale = choice;
    progress.step("QP iteration bounds (sampling)", 1);
    d.iteration_bounds = certify::iteration_bounds(&d, 1)?;
    progress.tick();
    progress.done();
    Ok(d)
}
