//! The coordinated start-up: one plan for every node's first references.
//!
//! At the first tick t0 every node's QP (Eq. 35) reads the references
//! x~_j(t0..t0+N-1), u~_j(same) of itself and its neighbours. They must form a
//! collectively feasible nominal trajectory (design notes, Section 2): if they
//! obey the coupled nominal model of the topology in force,
//!
//! ```text
//! x~_i(k+1) = A_ii x~_i(k) + B_ii u~_i(k) + sum_{j in N_i} (A_ij x~_j(k) + B_ij u~_j(k)),
//! ```
//!
//! start in the tube around the measured state (x_i(t0) - x~_i(0) in Z_i, Eq.
//! 35c), keep the tightened sets (x~ in X^_i, u~ in U^_i, Eq. 35f) and reach the
//! terminal set from the remaining dwell time on (x~(k) in T_i for k >= delta,
//! Eq. 35g), then x^ = x~, u^ = u~ is a feasible point of every node's first QP
//! (dE and dU hold with zero deviation). The coordinator (the host; on a real
//! bus any station that knows x(t0) and the tables) finds such a trajectory as
//! one sparse QP over all subsystems with the nodes' own cost, and sends it as
//! Reference frames on each node's id ([`SYNC_FLAG_START_PLAN`], docs/frames.md;
//! the simulator's `sim::run_nodes`). The tables also carry the plan from the
//! spec's x0 ([`dswmpc_kernel::tables::StartTable`]) for self-tests on the
//! target.
//!
//! The QP's inequalities are backed off by [`MARGIN`] (times the row's norm) so
//! that the f32 rounding of the frames does not push a reference over a bound.
//! An infeasible plan means x(t0) is outside the set from which DSwMPC can
//! start: the first QP of some node would then have no solution either.
//!
//! [`SYNC_FLAG_START_PLAN`]: dswmpc_kernel::frames::SYNC_FLAG_START_PLAN

use crate::lp::LpStatus;
use crate::qp::SparseQp;
use dswmpc_kernel::real::Real;
use dswmpc_kernel::tables::{PlantTable, SetTable};
use nalgebra::DVector;

/// Back-off of the plan's inequalities, per unit of row norm.
pub const MARGIN: f64 = 1e-4;

/// The start-up references of every subsystem.
#[derive(Debug, Clone, PartialEq)]
pub struct StartPlan {
    /// Per subsystem: x~_i(0..N) (N + 1 states; the first N are sent).
    pub x: Vec<Vec<Vec<f64>>>,
    /// Per subsystem: u~_i(0..N-1).
    pub u: Vec<Vec<Vec<f64>>>,
    /// The plan's cost (the nodes' stage and terminal weights, summed).
    pub cost: f64,
}

/// Why there is no plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StartError {
    /// No trajectory meets the constraints from this x(t0).
    Infeasible,
    /// The solver stopped without an answer.
    Failed,
    /// The topology index or x(t0) does not fit the tables.
    BadInput,
}

impl std::fmt::Display for StartError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            StartError::Infeasible => {
                "no coupled start-up plan exists from this initial state (it is outside the set where DSwMPC can start)"
            }
            StartError::Failed => "the start-up QP solver stopped without an answer",
            StartError::BadInput => "the topology or the initial state does not fit the tables",
        })
    }
}

fn f<T: Real>(v: &[T], i: usize) -> f64 {
    v.get(i).map_or(0.0, |x| x.to_f64())
}

/// Rows H (var) <= h - margin for `set` on the variables starting at `col`,
/// with an offset `shift` subtracted from the right-hand side as H shift
/// (`sign` = -1 turns it into H (shift - var) <= h).
fn add_set<T: Real>(
    qp: &mut SparseQp,
    set: &SetTable<T>,
    col: usize,
    sign: f64,
    shift: Option<&[f64]>,
) {
    for r in 0..set.rows {
        let row = qp.b.len();
        let mut norm = 0.0;
        let mut hs = 0.0;
        for c in 0..set.cols {
            let h = f(set.h_mat, r * set.cols + c);
            norm += h * h;
            qp.ineq.push((row, col + c, sign * h));
            if let Some(s) = shift {
                hs += h * s.get(c).copied().unwrap_or(0.0);
            }
        }
        qp.b.push(f(set.h, r) - hs - MARGIN * norm.sqrt());
    }
}

/// The coupled start-up plan at a tick whose topology is `topology`, from the
/// measured states `x0`, with remaining dwell time `delta` (the nodes'
/// default is the dwell time d).
pub fn plan<T: Real>(
    tables: &PlantTable<T>,
    topology: usize,
    x0: &[DVector<f64>],
    delta: usize,
) -> Result<StartPlan, StartError> {
    let subs = tables.subsystems;
    let n = tables.horizon;
    if x0.len() != subs.len() || topology >= tables.topology_count {
        return Err(StartError::BadInput);
    }
    // variable layout: per subsystem x(0..N) then u(0..N-1)
    let mut offset = Vec::with_capacity(subs.len());
    let mut total = 0;
    for s in subs {
        offset.push(total);
        total += (n + 1) * s.nx + n * s.nu;
    }
    let xcol = |i: usize, k: usize| offset[i] + k * subs[i].nx;
    let ucol = |i: usize, k: usize| offset[i] + (n + 1) * subs[i].nx + k * subs[i].nu;
    let mut qp = SparseQp {
        n: total,
        q: vec![0.0; total],
        ..SparseQp::default()
    };
    for (i, s) in subs.iter().enumerate() {
        if x0[i].len() != s.nx || x0[i].iter().any(|v| !v.is_finite()) {
            return Err(StartError::BadInput);
        }
        let mode = s
            .mode_of_topology
            .get(topology)
            .and_then(|&m| s.modes.get(usize::from(m)))
            .ok_or(StartError::BadInput)?;
        // cost: sum_k x'Qx + u'Ru + x(N)'P x(N), as 0.5 z'(2W)z
        for k in 0..=n {
            let w = if k < n { s.q } else { s.p };
            for r in 0..s.nx {
                for c in r..s.nx {
                    let v = f(w, r * s.nx + c) + if r != c { f(w, c * s.nx + r) } else { 0.0 };
                    let v = if r == c { 2.0 * v } else { v };
                    qp.p.push((xcol(i, k) + r, xcol(i, k) + c, v));
                }
            }
            if k < n {
                for r in 0..s.nu {
                    for c in r..s.nu {
                        let v =
                            f(s.r, r * s.nu + c) + if r != c { f(s.r, c * s.nu + r) } else { 0.0 };
                        let v = if r == c { 2.0 * v } else { v };
                        qp.p.push((ucol(i, k) + r, ucol(i, k) + c, v));
                    }
                }
            }
        }
        // the coupled nominal model of the topology in force
        for k in 0..n {
            for r in 0..s.nx {
                let row = qp.beq.len();
                qp.eq.push((row, xcol(i, k + 1) + r, 1.0));
                for c in 0..s.nx {
                    qp.eq.push((row, xcol(i, k) + c, -f(s.a, r * s.nx + c)));
                }
                for c in 0..s.nu {
                    qp.eq.push((row, ucol(i, k) + c, -f(s.b, r * s.nu + c)));
                }
                for nb in mode.neighbors {
                    for c in 0..nb.nx {
                        qp.eq
                            .push((row, xcol(nb.index, k) + c, -f(nb.a, r * nb.nx + c)));
                    }
                    for c in 0..nb.nu {
                        qp.eq
                            .push((row, ucol(nb.index, k) + c, -f(nb.b, r * nb.nu + c)));
                    }
                }
                qp.beq.push(0.0);
            }
        }
        // (35c) x_i(t0) - x~_i(0) in Z: -H x~(0) <= h - H x_i(t0)
        let xi: Vec<f64> = x0[i].iter().copied().collect();
        add_set(&mut qp, &mode.z, xcol(i, 0), -1.0, Some(&xi));
        for k in 0..n {
            add_set(&mut qp, &mode.xhat, xcol(i, k), 1.0, None);
            add_set(&mut qp, &mode.uhat, ucol(i, k), 1.0, None);
        }
        for k in delta.min(n)..=n {
            add_set(&mut qp, &mode.t, xcol(i, k), 1.0, None);
        }
    }
    let z = qp.solve().map_err(|e| match e {
        LpStatus::Infeasible => StartError::Infeasible,
        _ => StartError::Failed,
    })?;
    let cost = {
        let mut c = 0.0;
        for &(r, col, v) in &qp.p {
            let term = v * z[r] * z[col];
            c += if r == col { 0.5 * term } else { term };
        }
        c
    };
    let x = (0..subs.len())
        .map(|i| {
            (0..=n)
                .map(|k| z[xcol(i, k)..xcol(i, k) + subs[i].nx].to_vec())
                .collect()
        })
        .collect();
    let u = (0..subs.len())
        .map(|i| {
            (0..n)
                .map(|k| z[ucol(i, k)..ucol(i, k) + subs[i].nu].to_vec())
                .collect()
        })
        .collect();
    Ok(StartPlan { x, u, cost })
}
