//! The stability witness: every run checks, tick by tick, the two
//! inequalities the stability argument rests on (docs/notes.md, "Stability:
//! what is proved"), on the nodes' own plans.
//!
//! With S(t) = sum_i V_i(t), the summed plan costs (Eq. 35a), and
//! L(t) = sum_i l_i(x^_i(0|t), u^_i(0|t)), the summed first stages:
//! - **decrease**: between two ticks of one topology with no re-plan,
//!   S(t+1) <= S(t) - L(t) (the shifted candidate costs S(t) - L(t) plus
//!   x^(N)'(F'PF - P + Q + K'RK)x^(N) <= 0, and the optimum costs no more);
//! - **jump**: at a re-plan tick tau, S(tau) <= sum_i |x~_i(tau)|^2_{P_i}
//!   (the re-planned candidate is the collective terminal law from
//!   x~(tau) = x^(1|tau-1), whose cost telescopes to that bound).
//!
//! Both are exact-arithmetic statements; the check allows
//! [`RELATIVE_TOL`] of 1 + S for rounding (the kernel's arithmetic and the
//! f32 samples of the Reference frames). A tick t is checked only when every
//! node solved its QP (status Optimal) at t and at t - 1 and every input of
//! t - 1 reached the plant: then the tube held at t - 1 and the candidate
//! of t is feasible. A missing reference, a lost Actuation, an infeasible QP
//! or a restart is a fault the argument does not cover, and a fallback after
//! a fault is not the candidate it speaks of; such ticks are counted as
//! unchecked (none in a fault-free run).

use dswmpc_kernel::controller::{PlanCost, StepStatus};
use dswmpc_kernel::real::Real;
use serde::Serialize;

/// Rounding allowance of a check, relative to 1 + S(t): the f32 kernel's
/// plans and references round at 6e-8 relative, summed over N stages and the
/// neighbours, so an excess above this is a break of the argument, not
/// rounding. (On the guarantee runs no checked pair exceeded the exact
/// inequality at all: docs/benchmarks.md, "Stability witness".)
pub const RELATIVE_TOL: f64 = 1e-4;

/// Ratios of S are recorded only while S is above this share of the run's
/// first S: near the origin S falls to 1e-40 and its ratios are rounding.
const RATIO_FLOOR: f64 = 1e-9;

/// What one node contributes to a tick's check.
#[derive(Debug, Clone, Copy)]
pub struct NodeTick {
    /// The node solved its QP (status Optimal).
    pub optimal: bool,
    /// Its input reached the plant.
    pub applied: bool,
    /// It re-planned at this tick's switch.
    pub replanned: bool,
    pub cost: Option<(f64, f64, f64)>,
}

impl NodeTick {
    /// From a node's step status, whether its input was applied, its re-plan
    /// flag and its plan's cost at `tick`.
    pub fn of<T: Real>(
        status: Option<StepStatus>,
        applied: bool,
        replanned: bool,
        cost: Option<PlanCost<T>>,
        tick: u32,
    ) -> NodeTick {
        NodeTick {
            optimal: status == Some(StepStatus::Optimal),
            applied,
            replanned,
            cost: cost.filter(|c| c.tick == tick).map(|c| {
                (
                    c.cost.to_f64(),
                    c.stage.to_f64(),
                    c.reference_weight.to_f64(),
                )
            }),
        }
    }
}

/// The counts of a run (summary.json's `stability`).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Stability {
    /// Tick pairs checked for S(t+1) <= S(t) - L(t), and those that failed.
    pub decrease_checked: usize,
    pub decrease_failed: usize,
    /// Largest (S(t+1) - S(t) + L(t)) / (1 + S(t)) over the checked pairs
    /// (negative: every pair decreased by more than L(t)).
    pub worst_decrease: f64,
    /// Re-plan ticks checked for S(tau) <= sum_i |x~_i(tau)|^2_P, and those
    /// that failed.
    pub jumps_checked: usize,
    pub jumps_failed: usize,
    /// Largest (S(tau) - bound) / (1 + bound).
    pub worst_jump: f64,
    /// Largest S(tau) / S(tau - 1) at a re-plan (how much a switch raised
    /// the summed cost; 0 if no switch was checked).
    pub largest_jump_ratio: f64,
    /// Largest S(t+1) / S(t) over the checked pairs between switches: the
    /// decrease rate the runs show (the argument proves only <= 1).
    pub largest_step_ratio: f64,
    /// Largest S(tau') / S(tau) over two successive checked re-plans: below
    /// 1, every switch cycle lowered the summed cost (the dwell-time
    /// condition the argument does not prove, docs/notes.md).
    pub largest_cycle_ratio: f64,
    /// Ticks not checked: a node off its references (a fault) or without a plan.
    pub unchecked: usize,
    /// S at the last tick (merged over runs: the largest).
    pub final_cost: f64,
}

impl Stability {
    /// True if no check failed.
    pub fn holds(&self) -> bool {
        self.decrease_failed == 0 && self.jumps_failed == 0
    }

    /// Sum of two runs' counts (the campaigns).
    pub fn merge(&mut self, o: &Stability) {
        // a worst value counts only where its checks ran
        let worst = |mine: f64, n: usize, theirs: f64, m: usize| match (n, m) {
            (_, 0) => mine,
            (0, _) => theirs,
            _ => mine.max(theirs),
        };
        self.worst_decrease = worst(
            self.worst_decrease,
            self.decrease_checked,
            o.worst_decrease,
            o.decrease_checked,
        );
        self.worst_jump = worst(
            self.worst_jump,
            self.jumps_checked,
            o.worst_jump,
            o.jumps_checked,
        );
        self.decrease_checked += o.decrease_checked;
        self.decrease_failed += o.decrease_failed;
        self.jumps_checked += o.jumps_checked;
        self.jumps_failed += o.jumps_failed;
        self.unchecked += o.unchecked;
        self.largest_jump_ratio = self.largest_jump_ratio.max(o.largest_jump_ratio);
        self.largest_step_ratio = self.largest_step_ratio.max(o.largest_step_ratio);
        self.largest_cycle_ratio = self.largest_cycle_ratio.max(o.largest_cycle_ratio);
        self.final_cost = self.final_cost.max(o.final_cost);
    }

    /// One line for a report.
    pub fn line(&self) -> String {
        format!(
            "stability witness: decrease {} of {} failed (worst {:+.2e}, largest S(t+1)/S(t) {:.3}), jump bound {} of {} failed (worst {:+.2e}, largest S(tau)/S(tau-1) {:.3}, largest cycle S(tau')/S(tau) {:.3}), {} ticks unchecked",
            self.decrease_failed,
            self.decrease_checked,
            self.worst_decrease,
            self.largest_step_ratio,
            self.jumps_failed,
            self.jumps_checked,
            self.worst_jump,
            self.largest_jump_ratio,
            self.largest_cycle_ratio,
            self.unchecked
        )
    }
}

/// The last tick seen: its time, topology, S and L, and whether it counts.
#[derive(Debug, Clone, Copy)]
struct Seen {
    t: usize,
    topology: usize,
    s: f64,
    l: f64,
    /// Every node optimal, and every input applied: a tick the next one
    /// may be judged against.
    sound: bool,
}

/// The witness of one run, fed once per tick after the deadline.
#[derive(Debug, Clone)]
pub struct Witness {
    last: Option<Seen>,
    /// S at the first tick (the scale of [`RATIO_FLOOR`]) and at the last
    /// checked re-plan.
    first: Option<f64>,
    last_replan: Option<f64>,
    counts: Stability,
}

impl Default for Witness {
    fn default() -> Self {
        Witness {
            last: None,
            first: None,
            last_replan: None,
            counts: Stability {
                worst_decrease: f64::NEG_INFINITY,
                worst_jump: f64::NEG_INFINITY,
                ..Stability::default()
            },
        }
    }
}

impl Witness {
    /// Tick `t` in `topology`, with every node's part.
    pub fn observe(&mut self, t: usize, topology: usize, nodes: &[NodeTick]) {
        let optimal = nodes.iter().all(|n| n.optimal && n.cost.is_some());
        let sound = optimal && nodes.iter().all(|n| n.applied);
        let (s, l, bound) = nodes
            .iter()
            .filter_map(|n| n.cost)
            .fold((0.0, 0.0, 0.0), |a, c| (a.0 + c.0, a.1 + c.1, a.2 + c.2));
        let replanned = nodes.iter().any(|n| n.replanned);
        let floor = RATIO_FLOOR * *self.first.get_or_insert(s);
        let c = &mut self.counts;
        let prev = self.last.filter(|p| p.t + 1 == t);
        let judged = prev.filter(|p| p.sound && optimal);
        if prev.is_none() {
            // the first tick: nothing to judge it against
        } else if judged.is_none() {
            c.unchecked += 1;
            self.last_replan = None;
        } else if replanned {
            let excess = (s - bound) / (1.0 + bound);
            c.jumps_checked += 1;
            c.jumps_failed += usize::from(excess > RELATIVE_TOL);
            c.worst_jump = c.worst_jump.max(excess);
            if let Some(p) = judged.filter(|p| p.s > floor) {
                c.largest_jump_ratio = c.largest_jump_ratio.max(s / p.s);
            }
            if let Some(r) = self.last_replan.filter(|r| *r > floor) {
                c.largest_cycle_ratio = c.largest_cycle_ratio.max(s / r);
            }
            self.last_replan = Some(s);
        } else if let Some(p) = judged.filter(|p| p.topology == topology) {
            let excess = (s - p.s + p.l) / (1.0 + p.s);
            c.decrease_checked += 1;
            c.decrease_failed += usize::from(excess > RELATIVE_TOL);
            c.worst_decrease = c.worst_decrease.max(excess);
            if p.s > floor {
                c.largest_step_ratio = c.largest_step_ratio.max(s / p.s);
            }
        } else {
            // a switch without a re-plan
            c.unchecked += 1;
            self.last_replan = None;
        }
        c.final_cost = s;
        self.last = Some(Seen {
            t,
            topology,
            s,
            l,
            sound,
        });
    }

    /// The counts so far.
    pub fn counts(&self) -> Stability {
        let mut c = self.counts.clone();
        for w in [&mut c.worst_decrease, &mut c.worst_jump] {
            if !w.is_finite() {
                *w = 0.0;
            }
        }
        c
    }
}

/// The campaigns' sum of runs' counts ([`Stability::merge`] over them).
impl<'a> FromIterator<&'a Stability> for Stability {
    fn from_iter<I: IntoIterator<Item = &'a Stability>>(runs: I) -> Self {
        runs.into_iter().fold(Stability::default(), |mut a, x| {
            a.merge(x);
            a
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node(cost: f64, stage: f64, weight: f64) -> NodeTick {
        NodeTick {
            optimal: true,
            applied: true,
            replanned: false,
            cost: Some((cost, stage, weight)),
        }
    }

    #[test]
    fn a_decrease_by_the_stage_cost_passes_and_less_fails() {
        let mut w = Witness::default();
        w.observe(0, 0, &[node(10.0, 2.0, 0.0), node(5.0, 1.0, 0.0)]);
        // S: 15 -> 12 = 15 - 3: exactly the stage costs
        w.observe(1, 0, &[node(8.0, 1.0, 0.0), node(4.0, 1.0, 0.0)]);
        assert_eq!(w.counts().decrease_checked, 1);
        assert!(w.counts().holds());
        // S: 12 -> 11 > 12 - 2
        w.observe(2, 0, &[node(7.0, 1.0, 0.0), node(4.0, 1.0, 0.0)]);
        assert_eq!(w.counts().decrease_failed, 1);
        assert!(!w.counts().holds());
    }

    #[test]
    fn a_replan_is_judged_by_its_bound_and_a_fault_is_unchecked() {
        let mut w = Witness::default();
        w.observe(0, 0, &[node(10.0, 2.0, 0.0)]);
        let mut r = node(6.0, 1.0, 5.0);
        r.replanned = true;
        w.observe(1, 1, &[r]);
        assert_eq!((w.counts().jumps_checked, w.counts().jumps_failed), (1, 1));
        let mut f = node(1.0, 0.5, 0.0);
        f.optimal = false;
        w.observe(2, 1, &[f]);
        w.observe(3, 1, &[node(0.5, 0.1, 0.0)]);
        let c = w.counts();
        assert_eq!((c.unchecked, c.decrease_checked), (2, 0));
        // an input lost at t leaves t itself judged, and t + 1 not
        let mut lost = node(0.4, 0.1, 0.0);
        lost.applied = false;
        w.observe(4, 1, &[lost]);
        w.observe(5, 1, &[node(0.35, 0.1, 0.0)]);
        let c = w.counts();
        assert_eq!((c.unchecked, c.decrease_checked), (3, 1));
        // a switch without a re-plan is not a pair of the decrease either
        w.observe(6, 0, &[node(0.2, 0.1, 0.0)]);
        assert_eq!(w.counts().decrease_checked, 1);
        assert_eq!(w.counts().unchecked, 4);
    }
}
