//! The terminal sets of every subsystem for one candidate reference bound:
//! Xf_i^m by the invariant-set recursion, then T_i^m by the paper's Fig. 1
//! started from Xf. The operators are those of [`super::terminal`].

use super::gains::Gains;
use super::modes::{mode_name, LocalModes};
use super::terminal::{coupled_gain, law_pre};
use super::tube::{check_interior, Tube};
use super::{mt_a, ModeDesign, Progress, SubsystemDesign, Support, SET_MARGIN};
use crate::error::DesignError;
use crate::poly::{template_invariant_inner, Polytope};
use crate::spec::Spec;
use nalgebra::DMatrix;
use std::time::Instant;

/// Tolerance of the switch-RCI fixed point: Omega^(k+1) (inside Omega^k by
/// construction) is taken as equal to Omega^k when Omega^k sticks out of it by
/// at most this (per unit row). The LPs' own error is about 1e-9, so a tighter
/// value can leave a converged iteration running forever on a margin just
/// below zero; `verify` checks the result's invariance independently.
const RCI_TOL: f64 = 1e-8;

/// What the terminal sets are designed from, whatever the reference bound.
pub(super) struct TerminalInputs<'a> {
    pub spec: &'a Spec,
    pub g: &'a Gains,
    pub local: &'a LocalModes,
    /// E_i of every subsystem.
    pub e: &'a [Polytope],
    /// E_i^u of every subsystem.
    pub eu: &'a [Polytope],
    /// The tubes of every subsystem.
    pub tubes: &'a [Vec<Tube>],
}

/// One candidate reference bound, as every worker reads it.
struct Candidate<'a> {
    inp: &'a TerminalInputs<'a>,
    /// The scalings rho_i of R_i.
    rho: &'a [f64],
    /// R_i of each tube of each subsystem.
    r_sets: &'a [Vec<Polytope>],
    /// The supports of `r_sets`.
    sr: &'a [Vec<Support>],
    /// A worker sees the budget only as this deadline.
    deadline: Option<Instant>,
}

impl Candidate<'_> {
    fn over(&self) -> bool {
        self.deadline.is_some_and(|dl| Instant::now() > dl)
    }
}

/// The tube index of each local mode of subsystem i.
fn tube_of_mode(spec: &Spec, local: &LocalModes, tubes: &[Tube], i: usize) -> Vec<usize> {
    local.sets[i]
        .iter()
        .map(|_| {
            let cover = super::modes::tube_cover(spec, i);
            tubes.iter().position(|t| t.cover == cover).unwrap_or(0)
        })
        .collect()
}

/// The subsystem-local data of the terminal-law operators of subsystem i.
struct LawOps<'a> {
    f: DMatrix<f64>,
    /// The reference bound R, as emitted.
    r: Polytope,
    /// R shrunk by [`SET_MARGIN`]: where Xf and T are kept ("Xf inside R",
    /// and every intermediate state of "T reaches T within d steps", with
    /// that margin).
    r_in: Polytope,
    /// Per local mode: (A_ij + B_ij K_j) of each active neighbour j.
    gains_to: Vec<Vec<(usize, DMatrix<f64>)>>,
    /// Supports of every subsystem's R_j (one per tube).
    sr: &'a [Vec<Support>],
}

impl LawOps<'_> {
    fn hd(&self, mode: usize, a: &[f64]) -> f64 {
        self.gains_to[mode]
            .iter()
            .map(|(j, mj)| {
                let aj = mt_a(mj, a);
                self.sr[*j]
                    .iter()
                    .map(|sp| sp.eval(&aj))
                    .fold(f64::NEG_INFINITY, f64::max)
            })
            .sum()
    }
    /// Pre aiming at `s` shrunk by [`SET_MARGIN`]: a fixed point of the
    /// iterations is then invariant with that margin, whatever the
    /// iteration's own stopping tolerance (RCI_TOL, a hundredth of it).
    fn pre(&self, mode: usize, s: &Polytope) -> Polytope {
        law_pre(
            &self.f,
            s,
            &|a: &[f64]| self.hd(mode, a) + SET_MARGIN,
            &self.r_in,
        )
    }
    /// Pre_mode^steps(s).
    fn pre_n(&self, mode: usize, s: &Polytope, steps: usize) -> Polytope {
        let mut r = s.clone();
        for _ in 0..steps {
            r = self.pre(mode, &r);
        }
        r
    }
}

/// Subsystem i's local modes and the terminal-law operators of its tubes.
struct SubsystemOps<'a> {
    i: usize,
    names: Vec<String>,
    /// The tube of each local mode.
    tube_of_mode: Vec<usize>,
    /// One per tube.
    ops: Vec<LawOps<'a>>,
}

impl<'a> SubsystemOps<'a> {
    fn new(c: &Candidate<'a>, i: usize) -> Self {
        let TerminalInputs {
            spec,
            g,
            local,
            tubes,
            ..
        } = *c.inp;
        let s = &spec.subsystems[i];
        let ops = (0..tubes[i].len())
            .map(|ti| LawOps {
                f: &s.a + &s.b * &g.k[i],
                r: c.r_sets[i][ti].clone(),
                r_in: c.r_sets[i][ti].shrunk(SET_MARGIN).minimal(),
                gains_to: local.sets[i]
                    .iter()
                    .map(|n| {
                        n.iter()
                            .map(|&j| (j, coupled_gain(spec, g, i, j)))
                            .collect()
                    })
                    .collect(),
                sr: c.sr,
            })
            .collect();
        SubsystemOps {
            i,
            names: local.sets[i].iter().map(|n| mode_name(n)).collect(),
            tube_of_mode: tube_of_mode(spec, local, &tubes[i], i),
            ops,
        }
    }

    fn nmodes(&self) -> usize {
        self.names.len()
    }

    /// The operators of mode k's tube.
    fn op(&self, k: usize) -> &LawOps<'a> {
        &self.ops[self.tube_of_mode[k]]
    }
}

/// Xf of one mode, and how the recursion got it.
struct InvariantSet {
    set: Polytope,
    iterations: usize,
    /// The template inner approximation, the exact set exceeding the row cap.
    capped: bool,
}

/// T of every mode of one subsystem, by Fig. 1.
struct SwitchRci {
    t: Vec<Polytope>,
    /// Per mode: the last iteration that shrank its set.
    last_change: Vec<usize>,
    iterations: usize,
}

/// Xf and T of every subsystem for the reference bounds R_i = `r_sets[i]`,
/// the scalings `rho` of R_i^1.
pub(super) fn terminal_with(
    inp: &TerminalInputs,
    rho: &[f64],
    r_sets: &[Vec<Polytope>],
    progress: &dyn Progress,
) -> Result<Vec<SubsystemDesign>, DesignError> {
    // the support of R_j: the largest over its tubes' sets (one tube in DSwMPC)
    let sr: Vec<Vec<Support>> = r_sets
        .iter()
        .map(|v| v.iter().map(Support::new).collect())
        .collect();
    // The subsystems' sets are independent given the reference bounds: one
    // worker per core, each a contiguous run of subsystems, results in order
    // (the same sets on any number of threads). A worker sees the budget only
    // as a deadline; the full budget error is made here, after the join.
    let c = Candidate {
        inp,
        rho,
        r_sets,
        sr: &sr,
        deadline: progress.deadline(),
    };
    let indices: Vec<usize> = (0..inp.spec.subsystems.len()).collect();
    let results = crate::parallel::map_ordered(&indices, &|&i| subsystem_terminal(&c, i));
    join(results, progress)
}

/// The workers' designs in subsystem order, their notes passed on to
/// `progress`; a worker past the deadline becomes the full budget error.
fn join(
    results: Vec<Result<(SubsystemDesign, Vec<String>), DesignError>>,
    progress: &dyn Progress,
) -> Result<Vec<SubsystemDesign>, DesignError> {
    let mut out = Vec::with_capacity(results.len());
    for r in results {
        match r {
            Ok((sd, notes)) => {
                for n in notes {
                    progress.note(&n);
                }
                out.push(sd);
            }
            Err(DesignError::Budget { .. }) => {
                progress.budget()?;
                return Err(budget_marker());
            }
            Err(e) => return Err(e),
        }
    }
    Ok(out)
}

/// Subsystem i's Xf and T, then its design, with the notes for the progress
/// lines.
fn subsystem_terminal(
    c: &Candidate,
    i: usize,
) -> Result<(SubsystemDesign, Vec<String>), DesignError> {
    let mut notes: Vec<String> = Vec::new();
    let started = Instant::now();
    let sub = SubsystemOps::new(c, i);
    let mut xf = Vec::new();
    for k in 0..sub.nmodes() {
        xf.push(invariant_set(c, &sub, k, &mut notes)?);
    }
    let rci = switch_rci(c, &sub, &xf)?;
    let sd = subsystem_design(c, &sub, &xf, &rci);
    notes.push(format!(
        "subsystem {}: Xf in {:?} iterations, T in {} (Fig. 1), {:.2} s",
        i + 1,
        xf.iter().map(|x| x.iterations).collect::<Vec<_>>(),
        rci.iterations,
        started.elapsed().as_secs_f64()
    ));
    Ok((sd, notes))
}

/// Xf^m: the maximal robust positively invariant set of mode k inside R_i
/// (Omega <- Omega intersected with Pre_m(Omega) until it stops changing), or a
/// template inner set once the exact one needs more than design.max_set_rows.
fn invariant_set(
    c: &Candidate,
    sub: &SubsystemOps,
    k: usize,
    notes: &mut Vec<String>,
) -> Result<InvariantSet, DesignError> {
    let (i, name, op) = (sub.i, &sub.names[k], sub.op(k));
    let cap = c.inp.spec.design.rci_max_iterations;
    let row_cap = c.inp.spec.design.max_set_rows;
    let mut omega = op.r_in.clone();
    let mut it = 0;
    loop {
        it += 1;
        if c.over() {
            return Err(budget_marker());
        }
        if it > cap {
            return Err(DesignError::at(
                Some(i),
                Some(name),
                "Xf",
                format!("the invariant-set iteration did not converge in {cap} iterations (design.rci_max_iterations)"),
            ));
        }
        let next = omega.intersect(&op.pre(k, &omega)).minimal();
        check_interior(&next, i, name, "Xf").map_err(|e| with_iteration(e, "invariant-set", it))?;
        if next.len() > row_cap {
            // the exact set needs more rows than the cap: a sound inner
            // approximation, invariant by its multiplier certificate
            let hd = |a: &[f64]| op.hd(k, a) + SET_MARGIN;
            let inner = template_invariant_inner(&op.f, &hd, &omega).ok_or_else(|| {
                DesignError::at(
                    Some(i),
                    Some(name),
                    "Xf",
                    format!("the invariant set needs more than {row_cap} rows at iteration {it}, and no set with the rows of iteration {} is certified invariant (raise design.max_set_rows)", it - 1),
                )
            })?;
            check_interior(&inner, i, name, "Xf")?;
            notes.push(format!(
                "subsystem {} mode {}: Xf would exceed {row_cap} rows at iteration {it}: template inner set of {} rows",
                i + 1,
                name,
                inner.len()
            ));
            return Ok(InvariantSet {
                set: inner,
                iterations: it,
                capped: true,
            });
        }
        let same = next.containment_margin(&omega) >= -RCI_TOL;
        omega = next;
        if same {
            return Ok(InvariantSet {
                set: omega,
                iterations: it,
                capped: false,
            });
        }
    }
}

/// T^m by Fig. 1, started from Omega^0 = Xf^m shrunk by SET_MARGIN
/// (so "T inside Xf" has that margin where the iteration keeps Omega^0).
fn switch_rci(
    c: &Candidate,
    sub: &SubsystemOps,
    xf: &[InvariantSet],
) -> Result<SwitchRci, DesignError> {
    let cap = c.inp.spec.design.rci_max_iterations;
    let mut omega: Vec<Polytope> = xf
        .iter()
        .map(|x| x.set.shrunk(SET_MARGIN).minimal())
        .collect();
    let mut last_change = vec![0usize; sub.nmodes()];
    let mut iterations = 0;
    loop {
        iterations += 1;
        if c.over() {
            return Err(budget_marker());
        }
        if iterations > cap {
            return Err(DesignError::at(
                Some(sub.i),
                None,
                "T",
                format!("the switch-RCI algorithm did not converge in {cap} iterations (design.rci_max_iterations)"),
            ));
        }
        let next = rci_step(c, sub, &omega, iterations)?;
        let mut same = true;
        for (k, set) in next.iter().enumerate() {
            if set.containment_margin(&omega[k]) < -RCI_TOL {
                same = false;
                last_change[k] = iterations;
            }
        }
        omega = next;
        if same {
            return Ok(SwitchRci {
                t: omega,
                last_change,
                iterations,
            });
        }
    }
}

/// One iteration of Fig. 1: Omega_m <- Omega_m intersected with Pre_m(Omega_m)
/// and with Pre_{m'}^d(Omega_{m'}) for every local transition (m, m').
fn rci_step(
    c: &Candidate,
    sub: &SubsystemOps,
    omega: &[Polytope],
    iterations: usize,
) -> Result<Vec<Polytope>, DesignError> {
    let i = sub.i;
    let d = c.inp.spec.dwell_time;
    let row_cap = c.inp.spec.design.max_set_rows;
    let reach: Vec<Polytope> = (0..sub.nmodes())
        .map(|j| sub.op(j).pre_n(j, &omega[j], d))
        .collect();
    let mut next = Vec::new();
    for (k, name) in sub.names.iter().enumerate() {
        let mut set = omega[k].intersect(&sub.op(k).pre(k, &omega[k]));
        for &(from, to) in &c.inp.local.transitions[i] {
            if from == k {
                set = set.intersect(&reach[to]);
            }
        }
        let set = set.minimal();
        check_interior(&set, i, name, "T")
            .map_err(|e| with_iteration(e, "switch-RCI", iterations))?;
        if set.len() > row_cap {
            return Err(DesignError::at(
                Some(i),
                Some(name),
                "T",
                format!("switch-RCI iteration {iterations}: T needs {} rows, more than design.max_set_rows = {row_cap} (raise it)", set.len()),
            ));
        }
        next.push(set);
    }
    Ok(next)
}

/// Subsystem i's design: its tubes' sets with the terminal sets of its modes.
fn subsystem_design(
    c: &Candidate,
    sub: &SubsystemOps,
    xf: &[InvariantSet],
    rci: &SwitchRci,
) -> SubsystemDesign {
    let TerminalInputs {
        spec,
        g,
        local,
        e,
        eu,
        tubes,
    } = *c.inp;
    let i = sub.i;
    let modes = (0..sub.nmodes())
        .map(|k| {
            let t = &tubes[i][sub.tube_of_mode[k]];
            ModeDesign {
                name: sub.names[k].clone(),
                topologies: (0..spec.topologies.len())
                    .filter(|&tp| local.of_topology[i][tp] == k)
                    .collect(),
                active: local.sets[i][k].clone(),
                cover: t.cover.clone(),
                w_sum: t.w_sum.clone(),
                w: t.w.clone(),
                z: t.z.clone(),
                z_form: t.form,
                de: t.de.clone(),
                du: t.du.clone(),
                xhat: t.xhat.clone(),
                uhat: t.uhat.clone(),
                law: sub.op(k).r.clone(),
                xf: xf[k].set.clone(),
                xf_iterations: xf[k].iterations,
                xf_capped: xf[k].capped,
                t: rci.t[k].clone(),
                t_shrunk_until: rci.last_change[k],
            }
        })
        .collect();
    SubsystemDesign {
        k: g.k[i].clone(),
        p: g.p[i].clone(),
        e: e[i].clone(),
        eu: eu[i].clone(),
        modes,
        mode_of_topology: local.of_topology[i].clone(),
        transitions: local.transitions[i].clone(),
        rci_iterations: rci.iterations,
        reference_scale: c.rho[i],
    }
}

fn with_iteration(e: DesignError, what: &str, k: usize) -> DesignError {
    match e {
        DesignError::Infeasible {
            subsystem,
            mode,
            set,
            message,
        } => DesignError::Infeasible {
            subsystem,
            mode,
            set,
            message: format!("{what} iteration {k}: {message}"),
        },
        other => other,
    }
}

/// What a worker returns when the deadline passed (replaced by the full
/// [`Progress::budget`] error after the join).
fn budget_marker() -> DesignError {
    DesignError::Budget {
        phase: "terminal sets".into(),
        elapsed: 0.0,
        limit: 0.0,
        hint: String::new(),
    }
}
