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
#[derive(Debug, Clone, PartialEq)]
pub struct SpecError {
    pub file: String,
    pub field: String,
    pub message: String,
}

impl std::fmt::Display for SpecError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.field.is_empty() {
            write!(f, "{}: {}", self.file, self.message)
        } else {
            write!(f, "{}: field `{}`: {}", self.file, self.field, self.message)
        }
    }
}

impl std::error::Error for SpecError {}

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
    /// Bound on the iterations of the centralized invariant-set computation.
    pub centralized_max_iterations: usize,
    /// The centralized baseline is designed only up to this many states in all
    /// (its terminal set lives in the collective state space).
    pub centralized_max_states: usize,
}

impl Default for DesignParams {
    fn default() -> Self {
        DesignParams {
            deviation_margin: 0.3,
            max_state_tightening: 0.5,
            max_input_tightening: 0.5,
            rpi_epsilon: 1e-3,
            rpi_max_terms: 200,
            rci_max_iterations: 50,
            centralized_max_iterations: 200,
            centralized_max_states: 16,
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
    pub design: DesignParams,
}

impl Spec {
    /// The coupling A_ij, B_ij, if the spec gives one.
    pub fn coupling(&self, to: usize, from: usize) -> Option<&Coupling> {
        self.couplings.iter().find(|c| c.to == to && c.from == from)
    }

    pub fn topology_index(&self, name: &str) -> Option<usize> {
        self.topologies.iter().position(|t| t.name == name)
    }
}
