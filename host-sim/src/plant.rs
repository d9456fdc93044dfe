//! The plant: the coupled switched system of the paper's Eqs. 9-11 in f64,
//!
//!   x_i(t+1) = A_ii x_i(t) + B_ii u_i(t) + sum_{j in N_i^sigma(t)} (A_ij x_j(t) + B_ij u_j(t)),
//!
//! with the neighbour sets of the topology in force, and the local constraints
//! x_i in X_i, u_i in U_i (Eq. 11) it checks.

use dswmpc_codegen::poly::Polytope;
use dswmpc_codegen::spec::Spec;
use nalgebra::{DMatrix, DVector};

/// Slack allowed when checking a constraint: the rounding of the f64 check
/// itself. The f32 kernel's QP tolerance and the f32 frames are covered by the
/// design, whose enforced sets lie `QP_BACKOFF` inside the exact ones
/// (`dswmpc_codegen::design::tube::QP_BACKOFF`).
pub const CONSTRAINT_TOL: f64 = 1e-9;

/// A neighbour j of a subsystem in one topology: (j, A_ij, B_ij).
type Neighbour = (usize, DMatrix<f64>, DMatrix<f64>);

pub struct Plant {
    a: Vec<DMatrix<f64>>,
    b: Vec<DMatrix<f64>>,
    x_set: Vec<Polytope>,
    u_set: Vec<Polytope>,
    /// Per topology, per subsystem: (j, A_ij, B_ij) of its neighbours.
    coupling: Vec<Vec<Vec<Neighbour>>>,
}

impl Plant {
    pub fn new(spec: &Spec) -> Plant {
        let coupling = spec
            .topologies
            .iter()
            .map(|top| {
                top.neighbors
                    .iter()
                    .enumerate()
                    .map(|(i, nbrs)| {
                        nbrs.iter()
                            .map(|&j| {
                                let (nx, nxj, nuj) = (
                                    spec.subsystems[i].nx(),
                                    spec.subsystems[j].nx(),
                                    spec.subsystems[j].nu(),
                                );
                                match spec.coupling(i, j) {
                                    Some(c) => (j, c.a.clone(), c.b.clone()),
                                    None => (j, DMatrix::zeros(nx, nxj), DMatrix::zeros(nx, nuj)),
                                }
                            })
                            .collect()
                    })
                    .collect()
            })
            .collect();
        Plant {
            a: spec.subsystems.iter().map(|s| s.a.clone()).collect(),
            b: spec.subsystems.iter().map(|s| s.b.clone()).collect(),
            x_set: spec.subsystems.iter().map(|s| s.x.clone()).collect(),
            u_set: spec.subsystems.iter().map(|s| s.u.clone()).collect(),
            coupling,
        }
    }

    pub fn len(&self) -> usize {
        self.a.len()
    }

    pub fn is_empty(&self) -> bool {
        self.a.is_empty()
    }

    /// One step of the whole plant in `topology`.
    pub fn step(
        &self,
        topology: usize,
        x: &[DVector<f64>],
        u: &[DVector<f64>],
    ) -> Vec<DVector<f64>> {
        (0..self.len())
            .map(|i| {
                let mut next = &self.a[i] * &x[i] + &self.b[i] * &u[i];
                for (j, aij, bij) in &self.coupling[topology][i] {
                    next += aij * &x[*j] + bij * &u[*j];
                }
                next
            })
            .collect()
    }

    /// Largest violation of x_i in X_i (positive: outside by that much).
    pub fn state_violation(&self, i: usize, x: &DVector<f64>) -> f64 {
        violation(&self.x_set[i], x)
    }

    pub fn input_violation(&self, i: usize, u: &DVector<f64>) -> f64 {
        violation(&self.u_set[i], u)
    }

    /// True if x_i is in X_i and u_i in U_i, within [`CONSTRAINT_TOL`].
    pub fn admissible(&self, i: usize, x: &DVector<f64>, u: &DVector<f64>) -> bool {
        self.state_violation(i, x) <= CONSTRAINT_TOL && self.input_violation(i, u) <= CONSTRAINT_TOL
    }
}

fn violation(p: &Polytope, v: &DVector<f64>) -> f64 {
    let hv = &p.hm * v;
    hv.iter()
        .zip(p.h.iter())
        .map(|(a, b)| a - b)
        .fold(f64::NEG_INFINITY, f64::max)
}
