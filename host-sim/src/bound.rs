//! The clairvoyant lower bound of the paper's sum of squared errors, and the
//! SSE of the spec's own cost optimum.
//!
//! No controller can get a smaller SSE = sum over t = 0..S-1 of |x(t)|^2 than the
//! one that knows the whole switching signal in advance, has no input cost,
//! and only has to keep x(t) in X and u(t) in U: one convex QP over the whole
//! run (the plant of Eqs. 9-11 with the topology of each step). x(0) is counted,
//! as in every SSE this crate reports.
//!
//! A controller that minimizes the spec's cost sum x'Qx + u'Ru aims at another
//! trajectory: [`Cost::Spec`] gives the SSE of the trajectory that minimizes
//! that cost with the switching known, over the run and a tail (the last
//! topology held) that stands for the infinite horizon. It is not a bound on
//! any controller's SSE, but it is what the MPCs of the spec's weights
//! approximate.

use crate::signal::Signal;
use dswmpc_codegen::design::gains::{collective, offsets};
use dswmpc_codegen::spec::Spec;
use dswmpc_host::lp::LpStatus;
use dswmpc_host::qp::SparseQp;
use nalgebra::DVector;

/// What the clairvoyant trajectory minimizes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cost {
    /// The SSE itself over the run (no input cost): the lower bound.
    Sse,
    /// The spec's sum x'Q_i x + u'R_i u over the run and `tail` more steps.
    Spec { tail: usize },
}

/// min over u(0..S-2) of sum_{t=0}^{S-1} |x(t)|^2 with x(t) in X (t >= 1), u in U,
/// x(t+1) = A^sigma(t) x(t) + B^sigma(t) u(t), from the given x(0).
pub fn clairvoyant_sse(
    spec: &Spec,
    signal: &Signal,
    x0: &[DVector<f64>],
    steps: usize,
) -> Result<f64, LpStatus> {
    optimal_sse(spec, signal, x0, steps, Cost::Sse)
}

/// The SSE over t = 0..S-1 of the trajectory that minimizes `cost` with the
/// switching known, x in X and u in U.
pub fn optimal_sse(
    spec: &Spec,
    signal: &Signal,
    x0: &[DVector<f64>],
    run: usize,
    cost: Cost,
) -> Result<f64, LpStatus> {
    let steps = match cost {
        Cost::Sse => run,
        Cost::Spec { tail } => run + tail,
    };
    let topology_at = |t: usize| signal.at(t.min(signal.len().saturating_sub(1)));
    let (xo, uo) = offsets(spec);
    let nx: usize = spec.subsystems.iter().map(|s| s.nx()).sum();
    let nu: usize = spec.subsystems.iter().map(|s| s.nu()).sum();
    let x0: Vec<f64> = x0.iter().flat_map(|v| v.iter().copied()).collect();
    if steps < 2 || x0.len() != nx {
        return Ok(x0.iter().map(|v| v * v).sum());
    }
    // z = (x(1), ..., x(S-1), u(0), ..., u(S-2))
    let nxv = (steps - 1) * nx;
    let xv = |t: usize, k: usize| (t - 1) * nx + k; // t >= 1
    let uv = |t: usize, k: usize| nxv + t * nu + k;
    let mut qp = SparseQp {
        n: nxv + (steps - 1) * nu,
        q: vec![0.0; nxv + (steps - 1) * nu],
        ..SparseQp::default()
    };
    match cost {
        Cost::Sse => {
            for v in 0..nxv {
                qp.p.push((v, v, 2.0));
            }
        }
        Cost::Spec { .. } => {
            // upper triangles of 2 Q_i and 2 R_i
            for (i, s) in spec.subsystems.iter().enumerate() {
                for t in 1..steps {
                    for r in 0..s.nx() {
                        for c in r..s.nx() {
                            qp.p.push((xv(t, xo[i] + r), xv(t, xo[i] + c), 2.0 * s.q[(r, c)]));
                        }
                    }
                }
                for t in 0..steps - 1 {
                    for r in 0..s.nu() {
                        for c in r..s.nu() {
                            qp.p.push((uv(t, uo[i] + r), uv(t, uo[i] + c), 2.0 * s.r[(r, c)]));
                        }
                    }
                }
            }
        }
    }
    let models: Vec<_> = (0..spec.topologies.len())
        .map(|t| collective(spec, t))
        .collect();
    for t in 0..steps - 1 {
        let (a, b) = &models[topology_at(t)];
        for r in 0..nx {
            let row = qp.beq.len();
            // x(t+1) - A x(t) - B u(t) = 0, with A x(0) on the right at t = 0
            qp.eq.push((row, xv(t + 1, r), 1.0));
            let mut rhs = 0.0;
            for c in 0..nx {
                if a[(r, c)] != 0.0 {
                    if t == 0 {
                        rhs += a[(r, c)] * x0[c];
                    } else {
                        qp.eq.push((row, xv(t, c), -a[(r, c)]));
                    }
                }
            }
            for c in 0..nu {
                if b[(r, c)] != 0.0 {
                    qp.eq.push((row, uv(t, c), -b[(r, c)]));
                }
            }
            qp.beq.push(rhs);
        }
    }
    for (i, s) in spec.subsystems.iter().enumerate() {
        for t in 1..steps {
            for r in 0..s.x.len() {
                let row = qp.b.len();
                for c in 0..s.nx() {
                    qp.ineq.push((row, xv(t, xo[i] + c), s.x.hm[(r, c)]));
                }
                qp.b.push(s.x.h[r]);
            }
        }
        for t in 0..steps - 1 {
            for r in 0..s.u.len() {
                let row = qp.b.len();
                for c in 0..s.nu() {
                    qp.ineq.push((row, uv(t, uo[i] + c), s.u.hm[(r, c)]));
                }
                qp.b.push(s.u.h[r]);
            }
        }
    }
    let z = qp.solve()?;
    // x(1..run-1) are the first (run - 1) nx entries
    let tail: f64 = z[..(run - 1) * nx].iter().map(|v| v * v).sum();
    Ok(x0.iter().map(|v| v * v).sum::<f64>() + tail)
}
