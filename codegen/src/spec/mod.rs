//! Plant spec: the validated model of a distributed switched plant (paper Eqs. 9-11)
//! and its controller parameters. Indices are 0-based here and 1-based in every
//! file a user reads or writes, as in the paper.

pub mod generate;
mod raw;
mod validate;

pub use validate::{parse_spec, read_spec};

use crate::poly::Polytope;
use nalgebra::{DMatrix, DVector};

/// An error in a spec file: names the file and the field (a TOML path).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {}{message}", in_field(.field))]
pub struct SpecError {
    /// The spec file.
    pub file: String,
    /// The field at fault (a TOML path), empty if the whole file is.
    pub field: String,
    /// What is wrong with it.
    pub message: String,
}

/// "field `f`: " or nothing for an empty field.
fn in_field(field: &str) -> String {
    if field.is_empty() {
        String::new()
    } else {
        format!("field `{field}`: ")
    }
}

/// How a deviation set E_i or E_i^u is chosen.
#[derive(Debug, Clone)]
pub enum DeviationChoice {
    /// Chosen by the design LP (a scaling of X_i or U_i).
    Auto,
    /// A fixed scaling of X_i (or U_i).
    Scale(f64),
    /// A user-given polytope.
    Set(Polytope),
}

#[derive(Debug, Clone)]
pub struct Subsystem {
    pub name: String,
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub x: Polytope,
    pub u: Polytope,
    pub q: DMatrix<f64>,
    pub r: DMatrix<f64>,
    pub x0: Option<DVector<f64>>,
    pub e: DeviationChoice,
    pub eu: DeviationChoice,
}

impl Subsystem {
    pub fn nx(&self) -> usize {
        self.a.nrows()
    }
    pub fn nu(&self) -> usize {
        self.b.ncols()
    }
}

/// The coupling of subsystem `to` (i) on subsystem `from` (j): A_ij, B_ij of Eq. 2.
#[derive(Debug, Clone)]
pub struct Coupling {
    pub to: usize,
    pub from: usize,
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
}

/// One network topology: the neighbour set N_i of every subsystem (sorted, 0-based).
#[derive(Debug, Clone, PartialEq)]
pub struct Topology {
    pub name: String,
    pub neighbors: Vec<Vec<usize>>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Transitions {
    /// Every switch between two different topologies is allowed.
    Any,
    /// Directed edges (from, to) between topology indices.
    Edges(Vec<(usize, usize)>),
}

impl Transitions {
    pub fn allows(&self, from: usize, to: usize) -> bool {
        match self {
            Transitions::Any => from != to,
            Transitions::Edges(e) => e.contains(&(from, to)),
        }
    }
}

/// Tuning of the offline design; every field has a default.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignParams {
    /// Fraction of E_i (and E_i^u) reserved for dE_i (dU_i): the design LP asks
    /// Z_i inside (1 - margin) E_i.
    pub deviation_margin: f64,
    /// The factor on the automatic deviation sets (the LP's largest scalings;
    /// every condition of the LP is homogeneous, so any factor in (0, 1]
    /// keeps them). None: the design tries
    /// [`crate::design::DEVIATION_SCALES`] and keeps the one with the largest
    /// start set (`design::choose_scale`).
    pub deviation_scale: Option<f64>,
    /// Largest share of X_i that the tube Z_i may take (per facet).
    pub max_state_tightening: f64,
    /// Largest share of U_i that K_i Z_i may take (per facet).
    pub max_input_tightening: f64,
    /// Accuracy of the outer epsilon-approximation of the minimal RPI set.
    pub rpi_epsilon: f64,
    /// Bound on the number of terms of the RPI sum.
    pub rpi_max_terms: usize,
    /// Bound on the iterations of the switch-RCI algorithm (paper Fig. 1).
    pub rci_max_iterations: usize,
    /// Most rows of a tube Z in dimension 3 and up (the template RPI set of
    /// `poly::template_rpi`; the QP's Eq. 35c block has this many rows at most).
    pub max_tube_rows: usize,
    /// Most rows of a terminal set Xf or T: where the invariant-set iteration
    /// would exceed it, the set is replaced by a sound inner approximation with
    /// at most this many rows, and the report says so.
    pub max_set_rows: usize,
    /// Bound on the iterations of the centralized invariant-set computation.
    pub centralized_max_iterations: usize,
    /// The centralized baseline is designed only up to this many states in all
    /// (its terminal set lives in the collective state space).
    pub centralized_max_states: usize,
    /// Most regions of the exact iteration-count certificate per local mode
    /// and remaining dwell time (`lower::certify::tree`); where a subsystem's
    /// partition needs more, its QP cap stays sampled. 0: not attempted.
    pub certify_max_regions: usize,
    /// zeta: the SDP for P aims at F'PF - P <= -(1 + zeta)(Q + K'RK), so
    /// the Lyapunov inequality that `verify` checks holds with
    /// zeta lambda_min(Q + K'RK) to spare. That slack is what the dwell-time
    /// certificate's rate is made of (`verify::dwell`); it costs a larger P
    /// (and jump factor mu), about (1 + zeta) times. 0: only the margin of
    /// the checks.
    pub lyapunov_slack: f64,
    /// A dwell time that the stability certificate must cover: verify fails
    /// the design if mu_J (1 - gamma)^d >= 1 at this d. None: the
    /// certificate is only reported.
    pub certify_dwell: Option<usize>,
}

impl Default for DesignParams {
    fn default() -> Self {
        DesignParams {
            deviation_margin: 0.3,
            deviation_scale: None,
            max_state_tightening: 0.5,
            max_input_tightening: 0.5,
            rpi_epsilon: 1e-3,
            rpi_max_terms: 200,
            rci_max_iterations: 50,
            max_tube_rows: 64,
            max_set_rows: 96,
            centralized_max_iterations: 200,
            centralized_max_states: 16,
            certify_max_regions: 20_000,
            lyapunov_slack: 0.0,
            certify_dwell: None,
        }
    }
}

#[derive(Debug, Clone)]
pub struct Spec {
    /// The file the spec was read from (for messages).
    pub file: String,
    pub name: String,
    pub horizon: usize,
    pub dwell_time: usize,
    /// True when the next topology is known (Example 1); false when the sets must
    /// cover every possible neighbour (Examples 2 and 3).
    pub next_known: bool,
    pub subsystems: Vec<Subsystem>,
    pub couplings: Vec<Coupling>,
    pub topologies: Vec<Topology>,
    /// Union over topologies of each subsystem's neighbours (sorted, 0-based).
    pub possible_neighbors: Vec<Vec<usize>>,
    pub transitions: Transitions,
    /// The scripted switching signal of the spec's optional `switching` field:
    /// (step t, 0-based topology index) pairs, each topology in force from step t
    /// on. Admissible by [`Spec::check_schedule`].
    pub switching: Option<Vec<(usize, usize)>>,
    pub design: DesignParams,
}

/// A switching schedule that breaks a rule of the switching signals (paper
/// Eqs. 24-25): `index` is the 0-based entry at fault.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScheduleError {
    pub index: usize,
    pub rule: ScheduleRule,
    pub message: String,
}

/// Which rule of [`Spec::check_schedule`] an entry breaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScheduleRule {
    /// The schedule has no entry.
    Empty,
    /// The topology index is not one of the spec's.
    Topology,
    /// The first entry is not at t = 0.
    Start,
    /// t does not increase strictly.
    Order,
    /// The same topology as the entry before.
    Repeat,
    /// The switch from the entry before is not an edge of the mode graph.
    Transition,
    /// The entry's topology holds for fewer steps than the dwell time.
    DwellTime,
}

impl ScheduleRule {
    /// Whether the rule is about the step t of the entry (else its topology).
    pub fn is_about_time(self) -> bool {
        matches!(
            self,
            ScheduleRule::Empty
                | ScheduleRule::Start
                | ScheduleRule::Order
                | ScheduleRule::DwellTime
        )
    }
}

impl std::fmt::Display for ScheduleError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "entry {}: {}", self.index + 1, self.message)
    }
}

impl std::error::Error for ScheduleError {}

impl Spec {
    /// The coupling A_ij, B_ij, if the spec gives one.
    pub fn coupling(&self, to: usize, from: usize) -> Option<&Coupling> {
        self.couplings.iter().find(|c| c.to == to && c.from == from)
    }

    pub fn topology_index(&self, name: &str) -> Option<usize> {
        self.topologies.iter().position(|t| t.name == name)
    }

    /// Which topologies there are, for a message about an unknown name: every
    /// name if there are few, else the count and the first and last name.
    pub fn topology_names_hint(&self) -> String {
        let names: Vec<&str> = self.topologies.iter().map(|t| t.name.as_str()).collect();
        match names.as_slice() {
            [] => "the spec has no topologies".into(),
            few if few.len() <= 12 => format!("the spec has {}", few.join(", ")),
            [first, .., last] => format!(
                "the spec has {} topologies, named by their neighbour sets from `{first}` to `{last}`",
                names.len()
            ),
            _ => unreachable!("a slice of more than 12 has a first and a last"),
        }
    }

    /// Whether a switching schedule is admissible: `switches` are (step t, 0-based
    /// topology index) pairs, each topology in force from step t on. The rules of
    /// the paper's switching signals (Eqs. 24-25): the first entry is at t = 0; t
    /// increases strictly; each entry switches to another topology, along an edge
    /// of the mode graph; every topology but the last holds for at least the dwell
    /// time d (t_{k+1} - t_k >= d). The last one holds on without end.
    ///
    /// The one place these rules live: the spec's `switching` field and the
    /// simulator's switching-signal files are both checked here.
    pub fn check_schedule(&self, switches: &[(usize, usize)]) -> Result<(), ScheduleError> {
        let err = |index: usize, rule: ScheduleRule, message: String| {
            Err(ScheduleError {
                index,
                rule,
                message,
            })
        };
        let n = self.topologies.len();
        if switches.is_empty() {
            return err(
                0,
                ScheduleRule::Empty,
                "the schedule is empty: it needs an entry at t = 0 (the topology in force from the start)".into(),
            );
        }
        for (k, &(t, top)) in switches.iter().enumerate() {
            if top >= n {
                return err(
                    k,
                    ScheduleRule::Topology,
                    format!("topology index {top} is out of range (the spec has {n} topologies)"),
                );
            }
            let name = &self.topologies[top].name;
            if k == 0 {
                if t != 0 {
                    return err(
                        0,
                        ScheduleRule::Start,
                        format!("the first entry must be at t = 0 (the topology in force from the start), it is at t = {t}"),
                    );
                }
                continue;
            }
            let (tp, prev) = switches[k - 1];
            let prev_name = &self.topologies[prev].name;
            if t <= tp {
                return err(
                    k,
                    ScheduleRule::Order,
                    format!("t = {t} does not come after t = {tp} of the entry before: t must increase strictly"),
                );
            }
            if top == prev {
                return err(
                    k,
                    ScheduleRule::Repeat,
                    format!("topology `{name}` again: each entry must switch to another topology than the one before"),
                );
            }
            if !self.transitions.allows(prev, top) {
                let next: Vec<&str> = (0..n)
                    .filter(|&j| self.transitions.allows(prev, j))
                    .map(|j| self.topologies[j].name.as_str())
                    .collect();
                let allowed = if next.is_empty() {
                    format!("`{prev_name}` has no successor")
                } else {
                    format!("from `{prev_name}` it allows {}", next.join(", "))
                };
                return err(
                    k,
                    ScheduleRule::Transition,
                    format!("no transition {prev_name} -> {name} in the mode graph ({allowed})"),
                );
            }
            let held = t - tp;
            if held < self.dwell_time {
                return err(
                    k - 1,
                    ScheduleRule::DwellTime,
                    format!(
                        "topology `{prev_name}` holds for {held} step{} (t = {tp} to {}), less than the dwell time {}: the next switch may come at t = {} at the earliest",
                        if held == 1 { "" } else { "s" },
                        t - 1,
                        self.dwell_time,
                        tp + self.dwell_time
                    ),
                );
            }
        }
        Ok(())
    }
}
