//! The cost of the last plan (Eq. 35a) and of its first stage: what the
//! stability argument of docs/notes.md ("Stability: what is proved") sums over
//! the nodes. Read on demand by a host (the simulator's witness); the step
//! itself never computes it, so the firmware's step costs nothing more.

use super::Controller;
use crate::linalg::{dot_from, matvec};
use crate::real::Real;

/// The cost of a plan x^(0..N|t), u^(0..N-1|t) made at `tick`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanCost<T: Real> {
    /// The tick the plan was made at.
    pub tick: u32,
    /// V_i(t) = sum_{k<N} |x^(k)|^2_Q + |u^(k)|^2_R + |x^(N)|^2_P (Eq. 35a).
    pub cost: T,
    /// l_i(t) = |x^(0)|^2_Q + |u^(0)|^2_R, what the shifted candidate no
    /// longer pays at t + 1.
    pub stage: T,
    /// |x~_i(t)|^2_P, the P-weight of the own reference at the plan's tick:
    /// at a switch, whose re-plan set x~_i(tau) = x^_i(1|tau-1), the bound
    /// the re-plan lemma puts on the summed costs.
    pub reference_weight: T,
}

/// x'Mx with M row-major n x n (n <= NX), by the kernel's own products.
fn quadratic<T: Real, const NX: usize>(m: &[T], n: usize, x: &[T]) -> T {
    let n = n.min(NX).min(x.len());
    let mut mx = [T::ZERO; NX];
    matvec(m, n, n, x, &mut mx);
    dot_from(
        T::ZERO,
        x.get(..n).unwrap_or(&[]),
        mx.get(..n).unwrap_or(&[]),
    )
}

impl<
        't,
        T: Real,
        const NX: usize,
        const NU: usize,
        const NB: usize,
        const NZ: usize,
        const NK: usize,
    > Controller<'t, T, NX, NU, NB, NZ, NK>
{
    /// The cost of the last plan, None before the first plan (or after a
    /// step with no plan).
    pub fn plan_cost(&self) -> Option<PlanCost<T>> {
        let tick = self.plan_tick?;
        let sub = self.sub;
        let (nx, nu) = (sub.nx.min(NX), sub.nu.min(NU));
        let n = self.plant.horizon.min(NK.saturating_sub(1));
        let stage = |k: usize| {
            let x = self.plan_x.get(k).and_then(|v| v.get(..nx)).unwrap_or(&[]);
            let u = self.plan_u.get(k).and_then(|v| v.get(..nu)).unwrap_or(&[]);
            quadratic::<T, NX>(sub.q, nx, x) + quadratic::<T, NU>(sub.r, nu, u)
        };
        let mut cost = T::ZERO;
        for k in 0..n {
            cost += stage(k);
        }
        let xn = self.plan_x.get(n).and_then(|v| v.get(..nx)).unwrap_or(&[]);
        cost += quadratic::<T, NX>(sub.p, nx, xn);
        let reference_weight = match self.own.get(tick) {
            Some((x, _)) => quadratic::<T, NX>(sub.p, nx, x),
            None => T::ZERO,
        };
        Some(PlanCost {
            tick,
            cost,
            stage: stage(0),
            reference_weight,
        })
    }
}
