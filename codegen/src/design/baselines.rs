//! The two baselines of the paper's Section 6.2.
//!
//! - CSwMPC: one switched MPC for the whole plant (all subsystems stacked), with
//!   the same K, P, Q, R. Its terminal set is the maximal positively invariant set
//!   of the collective closed loop x+ = F^m x common to every topology (inside X and
//!   K x in U): invariant in every mode, it is switch-RCI for any dwell time. It
//!   needs the next topology known, so only Example 1 has one (as in the paper).
//! - DeSwMPC: each subsystem alone; the coupling is a disturbance ranging over the
//!   neighbours' whole constraint sets, W_i = sum_j (A_ij X_j + B_ij U_j). The
//!   tightened sets X_i - Z_i, U_i - K_i Z_i must keep the origin inside, which
//!   fails on Example 3 (the paper: "this method can not find any feasible control
//!   actions on Example 3").

use super::gains::{collective, Gains};
use super::modes::{local_modes, mode_name};
use super::terminal::pre;
use super::tube::{
    check_interior, disturbance, disturbance_polytope, tightened, tube_directions, tube_set,
};
use super::{mt_a, Progress, Support, SET_MARGIN};
use crate::error::DesignError;
use crate::linalg::block_diag;
use crate::poly::Polytope;
use crate::spec::Spec;
use nalgebra::DMatrix;

#[derive(Debug, Clone)]
pub struct Centralized {
    /// Collective A^m, B^m per topology.
    pub a: Vec<DMatrix<f64>>,
    pub b: Vec<DMatrix<f64>>,
    pub k: DMatrix<f64>,
    pub p: DMatrix<f64>,
    pub q: DMatrix<f64>,
    pub r: DMatrix<f64>,
    pub x: Polytope,
    pub u: Polytope,
    pub terminal: Polytope,
    pub iterations: usize,
}

#[derive(Debug, Clone)]
pub struct DecentralizedMode {
    pub name: String,
    pub cover: Vec<usize>,
    pub w: Polytope,
    pub z: Polytope,
    pub xhat: Polytope,
    pub uhat: Polytope,
    pub xf: Polytope,
    pub t: Polytope,
}

#[derive(Debug, Clone)]
pub struct Decentralized {
    pub modes: Vec<Vec<DecentralizedMode>>,
    pub mode_of_topology: Vec<Vec<usize>>,
    pub transitions: Vec<Vec<(usize, usize)>>,
}

fn product(sets: &[&Polytope]) -> Polytope {
    let hm = block_diag(&sets.iter().map(|p| p.hm.clone()).collect::<Vec<_>>());
    let h =
        nalgebra::DVector::from_iterator(hm.nrows(), sets.iter().flat_map(|p| p.h.iter().copied()));
    Polytope::new(hm, h)
}

/// Maximal set inside `start` invariant under x+ = F x for every F in `fs`,
/// with [`SET_MARGIN`]: each step aims at the set shrunk by it.
/// Err once the design's budget is spent (checked at every iteration).
fn max_invariant(
    start: &Polytope,
    fs: &[DMatrix<f64>],
    max_iter: usize,
    progress: &dyn Progress,
) -> Result<Option<(Polytope, usize)>, DesignError> {
    let mut o = start.minimal();
    for it in 1..=max_iter {
        progress.budget()?;
        let mut next = o.clone();
        let aim = o.shrunk(SET_MARGIN);
        for f in fs {
            next = next.intersect(&aim.preimage(f));
        }
        let next = next.minimal();
        if next.containment_margin(&o) >= -1e-9 {
            return Ok(Some((next, it)));
        }
        o = next;
    }
    Ok(None)
}

pub fn centralized(
    spec: &Spec,
    g: &Gains,
    progress: &dyn Progress,
) -> Result<Centralized, DesignError> {
    let name = "CSwMPC";
    if !spec.next_known {
        return Err(DesignError::at(
            None,
            None,
            name,
            "the centralized switched MPC needs the next topology known in advance (paper Section 6.2); this spec has next_topology = \"unknown\"",
        ));
    }
    let nx: usize = spec.subsystems.iter().map(|s| s.nx()).sum();
    if nx > spec.design.centralized_max_states {
        return Err(DesignError::at(
            None,
            None,
            name,
            format!(
                "not designed: the plant has {nx} states, above design.centralized_max_states = {}",
                spec.design.centralized_max_states
            ),
        ));
    }
    progress.step("CSwMPC terminal set", 1);
    let k = block_diag(&g.k);
    let (a, b): (Vec<_>, Vec<_>) = (0..spec.topologies.len())
        .map(|t| collective(spec, t))
        .unzip();
    let fs: Vec<DMatrix<f64>> = a.iter().zip(&b).map(|(a, b)| a + b * &k).collect();
    let x = product(&spec.subsystems.iter().map(|s| &s.x).collect::<Vec<_>>());
    let u = product(&spec.subsystems.iter().map(|s| &s.u).collect::<Vec<_>>());
    let start = x
        .shrunk(SET_MARGIN)
        .intersect(&u.shrunk(SET_MARGIN).preimage(&k));
    let (terminal, iterations) = max_invariant(&start, &fs, spec.design.centralized_max_iterations, progress)?.ok_or_else(|| {
        DesignError::at(None, None, name, format!("the invariant terminal set did not converge in {} iterations (design.centralized_max_iterations)", spec.design.centralized_max_iterations))
    })?;
    progress.tick();
    progress.done();
    Ok(Centralized {
        a,
        b,
        k,
        p: block_diag(&g.p),
        q: block_diag(
            &spec
                .subsystems
                .iter()
                .map(|s| s.q.clone())
                .collect::<Vec<_>>(),
        ),
        r: block_diag(
            &spec
                .subsystems
                .iter()
                .map(|s| s.r.clone())
                .collect::<Vec<_>>(),
        ),
        x,
        u,
        terminal,
        iterations,
    })
}

/// The DeSwMPC baseline: every subsystem designed alone, its neighbours' whole
/// X and U as the disturbance, in the local modes of DSwMPC.
pub fn decentralized(
    spec: &Spec,
    g: &Gains,
    local: &super::modes::LocalModes,
    progress: &dyn Progress,
) -> Result<Decentralized, DesignError> {
    let _ = local_modes; // the same local modes as DSwMPC
    let mset = spec.subsystems.len();
    progress.step("DeSwMPC sets", mset as u64);
    let mut modes = Vec::new();
    for i in 0..mset {
        let mut list = decentralized_modes(spec, g, local, i, progress)?;
        decentralized_terminal_sets(spec, g, local, i, &mut list, progress)?;
        modes.push(list);
        progress.tick();
    }
    progress.done();
    Ok(Decentralized {
        modes,
        mode_of_topology: local.of_topology.clone(),
        transitions: local.transitions.clone(),
    })
}

/// Subsystem `i`'s DeSwMPC modes, one per local mode of DSwMPC: the tube
/// for every neighbour's whole X and U as disturbance, the tightened sets
/// and the invariant set Xf of the uncoupled closed loop (T still Xf shrunk).
fn decentralized_modes(
    spec: &Spec,
    g: &Gains,
    local: &super::modes::LocalModes,
    i: usize,
    progress: &dyn Progress,
) -> Result<Vec<DecentralizedMode>, DesignError> {
    let s = &spec.subsystems[i];
    let f = &s.a + &s.b * &g.k[i];
    let mut list: Vec<DecentralizedMode> = Vec::new();
    for set in &local.sets[i] {
        let cover = super::modes::baseline_cover(spec, i, set);
        let label = format!("{} (DeSwMPC)", mode_name(set));
        let e: Vec<Polytope> = spec.subsystems.iter().map(|s| s.x.clone()).collect();
        let eu: Vec<Polytope> = spec.subsystems.iter().map(|s| s.u.clone()).collect();
        let (dirs, scales) = tube_directions(&s.x, &s.x, &s.u, &s.u, &g.k[i]);
        let w_sum = disturbance(spec, i, &cover, &e, &eu);
        let w = disturbance_polytope(spec, i, &cover, &e, &eu, &w_sum, &dirs);
        let (z, _) = tube_set(&f, &w_sum, &w, (&dirs, &scales), &spec.design)
            .map_err(|m| DesignError::at(Some(i), Some(&label), "Z", m))?;
        let sz = Support::new(&z);
        let xhat = tightened(&s.x, |a| sz.eval(a));
        let uhat = tightened(&s.u, |c| sz.eval(&mt_a(&g.k[i], c)));
        check_interior(&xhat, i, &label, "Xhat")?;
        check_interior(&uhat, i, &label, "Uhat")?;
        let start = xhat.intersect(&uhat.preimage(&g.k[i]));
        let (xf, _) = max_invariant(
            &start,
            std::slice::from_ref(&f),
            spec.design.centralized_max_iterations,
            progress,
        )?
        .ok_or_else(|| {
            DesignError::at(
                Some(i),
                Some(&label),
                "Xf",
                "the invariant set did not converge",
            )
        })?;
        list.push(DecentralizedMode {
            name: mode_name(set),
            cover,
            w,
            z,
            xhat,
            uhat,
            // Fig. 1 below starts from Xf shrunk by SET_MARGIN ("T inside Xf")
            t: xf.shrunk(SET_MARGIN).minimal(),
            xf,
        });
    }
    Ok(list)
}

/// Fig. 1 for the uncoupled nominal model (no reference terms) on subsystem
/// `i`'s modes: each T shrunk until it is invariant and reaches the T of
/// every mode it may switch to within the dwell time.
fn decentralized_terminal_sets(
    spec: &Spec,
    g: &Gains,
    local: &super::modes::LocalModes,
    i: usize,
    list: &mut [DecentralizedMode],
    progress: &dyn Progress,
) -> Result<(), DesignError> {
    let s = &spec.subsystems[i];
    // In the plane Pre is exact ("some input in U^", a projection); from
    // dimension 3 it is the terminal law's Pre (u = K x in U^, a preimage),
    // a subset of the exact one, so the sets stay sound and the
    // projection, exponential in the dimension, is avoided.
    let zero = |_: &[f64]| 0.0;
    let law = s.nx() > 2;
    let pre = |a: &DMatrix<f64>,
               b: &DMatrix<f64>,
               t: &Polytope,
               hd: &dyn Fn(&[f64]) -> f64,
               xhat: &Polytope,
               uhat: &Polytope| {
        if law {
            let r = xhat.intersect(&uhat.preimage(&g.k[i]));
            super::terminal::law_pre(&(a + b * &g.k[i]), t, hd, &r)
        } else {
            pre(a, b, t, hd, xhat, uhat)
        }
    };
    for _ in 0..spec.design.rci_max_iterations {
        progress.budget()?;
        let reach: Vec<Polytope> = list
            .iter()
            .map(|md| {
                let mut r = md.t.clone();
                for _ in 0..spec.dwell_time {
                    r = pre(&s.a, &s.b, &r, &zero, &md.xhat, &md.uhat);
                }
                r
            })
            .collect();
        let mut changed = false;
        let mut next = Vec::new();
        for (k, md) in list.iter().enumerate() {
            let mut set =
                md.t.intersect(&pre(&s.a, &s.b, &md.t, &zero, &md.xhat, &md.uhat));
            for &(from, to) in &local.transitions[i] {
                if from == k {
                    set = set.intersect(&reach[to]);
                }
            }
            let set = set.minimal();
            check_interior(&set, i, &format!("{} (DeSwMPC)", md.name), "T")?;
            if set.containment_margin(&md.t) < -1e-9 {
                changed = true;
            }
            next.push(set);
        }
        for (md, t) in list.iter_mut().zip(next) {
            md.t = t;
        }
        if !changed {
            return Ok(());
        }
    }
    Err(DesignError::at(
        Some(i),
        Some("DeSwMPC"),
        "T",
        "the switch-RCI algorithm did not converge (design.rci_max_iterations)",
    ))
}
