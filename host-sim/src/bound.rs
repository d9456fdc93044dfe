//! The clairvoyant lower bound of the paper's sum of squared errors.
//!
//! No controller can get a smaller SSE = sum over t = 0..S-1 of |x(t)|^2 than the
//! one that knows the whole switching signal in advance, has no input cost,
//! and only has to keep x(t) in X and u(t) in U: one convex QP over the whole
//! run (the plant of Eqs. 9-11 with the topology of each step). x(0) is counted,
//! as in every SSE this crate reports.

use crate::signal::Signal;
use dswmpc_codegen::design::gains::{collective, offsets};
use dswmpc_codegen::lp::{LpStatus, SparseQp};
use dswmpc_codegen::spec::Spec;
use nalgebra::DVector;

/// min over u(0..S-2) of sum_{t=0}^{S-1} |x(t)|^2 with x(t) in X (t >= 1), u in U,
/// x(t+1) = A^sigma(t) x(t) + B^sigma(t) u(t), from the given x(0).
pub fn clairvoyant_sse(
    spec: &Spec,
    signal: &Signal,
    x0: &[DVector<f64>],
    steps: usize,
) -> Result<f64, LpStatus> {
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
    for v in 0..nxv {
        qp.p.push((v, v, 2.0));
    }
    let models: Vec<_> = (0..spec.topologies.len())
        .map(|t| collective(spec, t))
        .collect();
    for t in 0..steps - 1 {
        let (a, b) = &models[signal.at(t)];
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
    let tail: f64 = z[..nxv].iter().map(|v| v * v).sum();
    Ok(x0.iter().map(|v| v * v).sum::<f64>() + tail)
}
