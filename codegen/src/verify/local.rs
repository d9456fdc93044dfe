//! The checks of each subsystem's own sets: the tube, the tightened sets, the
//! terminal sets and the switch condition, mode by mode.

use super::{coupling_terms, id, origin_margin, push, sum_inside, with, Check, Ctx};
use crate::design::tube::QP_BACKOFF;
use crate::design::{mt_a, ModeDesign, SubsystemDesign};
use crate::poly::Polytope;
use crate::spec::Subsystem;
use nalgebra::DMatrix;
use std::collections::HashMap;

/// The terms of a sum of sets, for [`sum_inside`].
type Terms<'a> = [(&'a DMatrix<f64>, &'a Polytope)];

/// R_j, the emitted reference bound: where every reference of j lies (the
/// terminal states of plans, and the re-planned terminal-law trajectory after
/// a switch, docs/notes.md); checked below to lie in X^_j with K_j R_j in U^_j.
/// Its support in a direction is an LP, cached.
struct ReferenceBounds<'a> {
    /// R_j of each mode of each subsystem j.
    sets: &'a [Vec<Polytope>],
    cache: HashMap<(usize, Vec<u64>), f64>,
}

impl<'a> ReferenceBounds<'a> {
    fn new(sets: &'a [Vec<Polytope>]) -> Self {
        ReferenceBounds {
            sets,
            cache: HashMap::new(),
        }
    }

    /// h_{R_j}(a), over every mode of j.
    fn support(&mut self, j: usize, a: &[f64]) -> f64 {
        let key = (j, a.iter().map(|v| v.to_bits()).collect());
        let sets = self.sets;
        *self.cache.entry(key).or_insert_with(|| {
            sets[j]
                .iter()
                .map(|r| r.support(a))
                .fold(f64::NEG_INFINITY, f64::max)
        })
    }
}

/// One subsystem i, as its checks read it.
struct Local<'a> {
    ctx: &'a Ctx<'a>,
    i: usize,
    s: &'a Subsystem,
    sd: &'a SubsystemDesign,
    /// F = A_ii + B_ii K_i.
    f: DMatrix<f64>,
    /// K_i.
    k: &'a DMatrix<f64>,
}

/// The checks of every subsystem, in subsystem order.
///
/// The checks of each subsystem are independent: one worker per core, each
/// a contiguous run of subsystems with its own support cache, the checks
/// in subsystem order (the same list on any number of threads).
pub(super) fn check_subsystems(ctx: &Ctx) -> Vec<Check> {
    let r_sets: Vec<Vec<Polytope>> = ctx
        .d
        .subsystems
        .iter()
        .map(|sd| sd.modes.iter().map(|md| md.law.clone()).collect())
        .collect();
    let indices: Vec<usize> = (0..ctx.spec.subsystems.len()).collect();
    crate::parallel::map_ordered(&indices, &|&i| check_subsystem(ctx, &r_sets, i))
        .into_iter()
        .flatten()
        .collect()
}

/// The checks of subsystem i: each mode's sets, then every mode switch.
fn check_subsystem(ctx: &Ctx, r_sets: &[Vec<Polytope>], i: usize) -> Vec<Check> {
    let loc = Local {
        ctx,
        i,
        s: &ctx.spec.subsystems[i],
        sd: &ctx.d.subsystems[i],
        f: ctx.closed_loop(i),
        k: &ctx.k[i],
    };
    let mut refs = ReferenceBounds::new(r_sets);
    let mut out = Vec::new();
    for (mi, md) in loc.sd.modes.iter().enumerate() {
        let parts = coupling_terms(ctx.spec, i, &md.cover, |j| {
            (&ctx.d.subsystems[j].e, &ctx.d.subsystems[j].eu)
        });
        let w_terms: Vec<(&DMatrix<f64>, &Polytope)> = parts.iter().map(|(m, p)| (m, *p)).collect();
        check_tube(&loc, mi, md, &w_terms, &mut out);
        check_tightening(&loc, md, &mut out);
        check_origin_interior(&loc, md, &mut out);
        check_terminal_nesting(&loc, md, &mut out);
        check_terminal_invariance(&loc, md, &mut refs, &mut out);
    }
    check_switches(&loc, &mut refs, &mut out);
    out
}

/// W covers the coupling of the deviation sets, and Z is a tube for W, in
/// this mode and across a switch to any mode that may follow.
fn check_tube(loc: &Local, mi: usize, md: &ModeDesign, w_terms: &Terms, out: &mut Vec<Check>) {
    let (i, sd, f) = (Some(loc.i), loc.sd, &loc.f);
    let mode = Some(md.name.as_str());
    // with no coupling the sum is {0}: the margin is W's (relaxed
    // by SET_MARGIN around the origin)
    let w_margin = sum_inside(&md.w, w_terms);
    push(
        out,
        i,
        mode,
        "W covers the coupling: sum_j A_ij E_j + B_ij Eu_j inside W",
        w_margin,
    );
    push(
        out,
        i,
        mode,
        "Z is RPI: F Z + W inside Z",
        sum_inside(&md.z, &with(&[(f, &md.z)], w_terms)),
    );
    // (35c) across a switch: the error of mode mi, in F Z + W, must
    // lie in the tube of every mode that may follow
    for &(_, to) in sd.transitions.iter().filter(|(from, _)| *from == mi) {
        push(
            out,
            i,
            mode,
            &format!(
                "the tube survives the switch to {}: F Z + W inside its Z",
                sd.modes[to].name
            ),
            sum_inside(&sd.modes[to].z, &with(&[(f, &md.z)], w_terms)),
        );
    }
}

/// The tightened and consistency sets plus the tube stay inside the sets
/// they tighten, with the QP's back-off.
fn check_tightening(loc: &Local, md: &ModeDesign, out: &mut Vec<Check>) {
    let (i, s, sd, k) = (Some(loc.i), loc.s, loc.sd, loc.k);
    let mode = Some(md.name.as_str());
    let (n, mu) = (s.nx(), s.nu());
    push(
        out,
        i,
        mode,
        "dE + Z inside E, with the QP back-off",
        sum_inside(&sd.e, &[(&id(n), &md.de), (&id(n), &md.z)]) - QP_BACKOFF,
    );
    push(
        out,
        i,
        mode,
        "dU + K Z inside Eu, with the QP back-off",
        sum_inside(&sd.eu, &[(&id(mu), &md.du), (k, &md.z)]) - QP_BACKOFF,
    );
    push(
        out,
        i,
        mode,
        "X^ + Z inside X, with the QP back-off",
        sum_inside(&s.x, &[(&id(n), &md.xhat), (&id(n), &md.z)]) - QP_BACKOFF,
    );
    push(
        out,
        i,
        mode,
        "U^ + K Z inside U, with the QP back-off",
        sum_inside(&s.u, &[(&id(mu), &md.uhat), (k, &md.z)]) - QP_BACKOFF,
    );
}

/// Every set the QP constrains keeps the origin in its interior.
fn check_origin_interior(loc: &Local, md: &ModeDesign, out: &mut Vec<Check>) {
    let mode = Some(md.name.as_str());
    for (set, name) in [
        (&md.de, "dE"),
        (&md.du, "dU"),
        (&md.xhat, "X^"),
        (&md.uhat, "U^"),
        (&md.xf, "Xf"),
        (&md.t, "T"),
    ] {
        push(
            out,
            Some(loc.i),
            mode,
            &format!("{name} keeps the origin in its interior"),
            origin_margin(set),
        );
    }
}

/// T inside Xf inside R inside X^, and K Xf, K R inside U^.
fn check_terminal_nesting(loc: &Local, md: &ModeDesign, out: &mut Vec<Check>) {
    let (i, k) = (Some(loc.i), loc.k);
    let mode = Some(md.name.as_str());
    let n = loc.s.nx();
    push(
        out,
        i,
        mode,
        "Xf inside X^",
        sum_inside(&md.xhat, &[(&id(n), &md.xf)]),
    );
    push(
        out,
        i,
        mode,
        "K Xf inside U^",
        sum_inside(&md.uhat, &[(k, &md.xf)]),
    );
    push(
        out,
        i,
        mode,
        "T inside Xf",
        sum_inside(&md.xf, &[(&id(n), &md.t)]),
    );
    push(
        out,
        i,
        mode,
        "R (reference bound) inside X^",
        sum_inside(&md.xhat, &[(&id(n), &md.law)]),
    );
    push(
        out,
        i,
        mode,
        "K R inside U^",
        sum_inside(&md.uhat, &[(k, &md.law)]),
    );
    push(
        out,
        i,
        mode,
        "Xf inside R",
        sum_inside(&md.law, &[(&id(n), &md.xf)]),
    );
}

/// Xf and T are invariant under the terminal law, the neighbours' references
/// anywhere in their R_j.
fn check_terminal_invariance(
    loc: &Local,
    md: &ModeDesign,
    refs: &mut ReferenceBounds,
    out: &mut Vec<Check>,
) {
    let mode = Some(md.name.as_str());
    for (set, name) in [
        (
            &md.xf,
            "Xf invariant under the terminal law: F Xf + D_R inside Xf",
        ),
        (
            &md.t,
            "T invariant under the terminal law: F T + D_R inside T",
        ),
    ] {
        let margin = robust_step_margin(loc, set, &[(&loc.f, set)], &md.active, refs);
        push(out, Some(loc.i), mode, name, margin);
    }
}

/// Margin of "sum_k M_k P_k + D_R^mode inside outer", with D_R the support of
/// sum_{j active} (A_ij + B_ij K_j) R_j.
fn robust_step_margin(
    loc: &Local,
    outer: &Polytope,
    parts: &Terms,
    active: &[usize],
    refs: &mut ReferenceBounds,
) -> f64 {
    let o = outer.normalized();
    let mut margin = f64::INFINITY;
    for r in 0..o.len() {
        let a = o.row(r);
        let mut lhs: f64 = parts.iter().map(|(m, p)| p.support(&mt_a(m, &a))).sum();
        for &j in active {
            lhs += refs.support(j, &mt_a(&loc.ctx.coupled(loc.i, j), &a));
        }
        margin = margin.min(o.h[r] - lhs);
    }
    margin
}

/// The switch condition of Fig. 1 (Definition 1), as the re-plan at a
/// switch uses it, for every allowed switch of subsystem i.
fn check_switches(loc: &Local, refs: &mut ReferenceBounds, out: &mut Vec<Check>) {
    for &(from, to) in &loc.sd.transitions {
        let (mf, mt) = (&loc.sd.modes[from], &loc.sd.modes[to]);
        push(
            out,
            Some(loc.i),
            Some(&mf.name),
            &format!(
                "T reaches T of mode {} within d steps under its terminal law, inside R",
                mt.name
            ),
            switch_margin(loc, mf, mt, refs),
        );
    }
}

/// From T of the old mode, the terminal law of the new mode (neighbour terms
/// in D_R of the new mode) stays in R (so in X^ and U^) for d steps and is in
/// T of the new mode after d. Checked step by step on the closed form
/// x(l) = F^l x(0) + sum_{l' < l} F^(l-1-l') c(l'), every support an LP.
fn switch_margin(loc: &Local, mf: &ModeDesign, mt: &ModeDesign, refs: &mut ReferenceBounds) -> f64 {
    let dwell = loc.ctx.spec.dwell_time;
    let n = loc.s.nx();
    let mut margin = f64::INFINITY;
    let mut fl = id(n);
    let mut powers = vec![id(n)];
    for l in 1..=dwell {
        fl = &loc.f * &fl;
        powers.push(fl.clone());
        let target = if l < dwell { &mt.law } else { &mt.t };
        let tn = target.normalized();
        for r in 0..tn.len() {
            let a = tn.row(r);
            let mut lhs = mf.t.support(&mt_a(&powers[l], &a));
            for lp in 0..l {
                let al = mt_a(&powers[l - 1 - lp], &a);
                for &j in &mt.active {
                    lhs += refs.support(j, &mt_a(&loc.ctx.coupled(loc.i, j), &al));
                }
            }
            margin = margin.min(tn.h[r] - lhs);
        }
    }
    margin
}
