//! design.json: every matrix and set of the design (schema: docs/design-json.md).

use crate::design::qp::condensed;
use crate::design::{Design, ModeDesign};
use crate::error::DesignError;
use crate::lower::{IterationBound, Lowered};
use crate::poly::Polytope;
use crate::spec::{Spec, Transitions};
use crate::verify::dwell::DwellCertificate;
use crate::verify::Check;
use nalgebra::DMatrix;
use serde_json::{json, Map, Value};

pub fn matrix(m: &DMatrix<f64>) -> Value {
    Value::Array(
        (0..m.nrows())
            .map(|r| json!((0..m.ncols()).map(|c| clean(m[(r, c)])).collect::<Vec<_>>()))
            .collect(),
    )
}

/// -0.0 and tiny round-off noise printed as 0 keeps the file stable and readable.
fn clean(v: f64) -> f64 {
    if v.abs() < 1e-15 {
        0.0
    } else {
        v
    }
}

pub fn set(p: &Polytope) -> Value {
    json!({"H": matrix(&p.hm), "h": p.h.iter().map(|v| clean(*v)).collect::<Vec<_>>()})
}

fn names(d: &Design, idx: &[usize]) -> Vec<String> {
    idx.iter()
        .map(|&t| d.spec.topologies[t].name.clone())
        .collect()
}

fn one_based(v: &[usize]) -> Vec<usize> {
    v.iter().map(|j| j + 1).collect()
}

/// design.json of a design, its lowered tables (the iteration bounds) and its
/// checks.
pub fn design_json(
    d: &Design,
    lowered: &Lowered,
    checks: &[Check],
    dwell: &Result<DwellCertificate, String>,
) -> Result<Value, DesignError> {
    let st = crate::verify::stability::figures(d);
    let spec = &d.spec;
    let topologies = topologies_json(spec);
    let transitions = transitions_json(spec);
    let couplings: Vec<Value> = spec
        .couplings
        .iter()
        .map(|c| json!({"to": c.to + 1, "from": c.from + 1, "A": matrix(&c.a), "B": matrix(&c.b)}))
        .collect();
    let mut subsystems = Vec::new();
    for i in 0..d.subsystems.len() {
        subsystems.push(subsystem_json(d, lowered, i)?);
    }
    Ok(json!({
        "schema": "dswmpc-design/1",
        "name": spec.name,
        "horizon": spec.horizon,
        "dwell_time": spec.dwell_time,
        "next_topology": if spec.next_known { "known" } else { "unknown" },
        "topologies": topologies,
        "transitions": transitions,
        "couplings": couplings,
        "subsystems": subsystems,
        "design_parameters": design_parameters_json(d),
        "collective_spectral_radius": d.collective_radius.iter().copied().fold(0.0, f64::max),
        "lyapunov_margin": d.lyapunov_margin,
        "tables_digest": crate::lower::file::hex(&crate::lower::file::digest(&lowered.plant)),
        "stability": {
            "p_contraction": st.contraction,
            "jump_factor": st.jump_factor,
            "dwell_certificate": dwell_json(dwell),
        },
        "baselines": {"cswmpc": centralized_json(d), "deswmpc": decentralized_json(d)},
        "checks": checks_json(checks),
    }))
}

/// Each topology's neighbour sets, by 1-based subsystem.
fn topologies_json(spec: &Spec) -> Vec<Value> {
    spec.topologies
        .iter()
        .map(|t| {
            let mut nb = Map::new();
            for (i, n) in t.neighbors.iter().enumerate() {
                nb.insert((i + 1).to_string(), json!(one_based(n)));
            }
            json!({"name": t.name, "neighbors": nb})
        })
        .collect()
}

/// "any", or the allowed topology switches by name.
fn transitions_json(spec: &Spec) -> Value {
    match &spec.transitions {
        Transitions::Any => json!("any"),
        Transitions::Edges(e) => json!(e
            .iter()
            .map(|(a, b)| vec![
                spec.topologies[*a].name.clone(),
                spec.topologies[*b].name.clone()
            ])
            .collect::<Vec<_>>()),
    }
}

/// Subsystem i: its model, gains, sets per mode, QP and iteration bound.
fn subsystem_json(d: &Design, lowered: &Lowered, i: usize) -> Result<Value, DesignError> {
    let spec = &d.spec;
    let (s, sd) = (&spec.subsystems[i], &d.subsystems[i]);
    let qp = condensed(&s.a, &s.b, &s.q, &s.r, &sd.p, spec.horizon, i)?;
    let modes: Vec<Value> = sd.modes.iter().map(|m| mode_json(d, m)).collect();
    let trans: Vec<Value> = sd
        .transitions
        .iter()
        .map(|(a, b)| json!([sd.modes[*a].name, sd.modes[*b].name]))
        .collect();
    Ok(json!({
        "index": i + 1,
        "name": s.name,
        "A": matrix(&s.a), "B": matrix(&s.b), "K": matrix(&sd.k), "P": matrix(&sd.p),
        "Q": matrix(&s.q), "R": matrix(&s.r), "X": set(&s.x), "U": set(&s.u),
        "E": set(&sd.e), "Eu": set(&sd.eu),
        "x0": s.x0.as_ref().map(|x| x.iter().copied().collect::<Vec<_>>()),
        "potential_neighbors": one_based(&spec.possible_neighbors[i]),
        "modes": modes,
        "mode_transitions": trans,
        "mode_of_topology": sd.mode_of_topology.iter().map(|&k| sd.modes[k].name.clone()).collect::<Vec<_>>(),
        "switch_rci_iterations": sd.rci_iterations,
        "reference_scale": sd.reference_scale,
        "qp_rows": sd.qp_rows(d.spec.horizon),
        "qp_iteration_bound": lowered.iteration_bounds.get(i).map(iteration_bound_json),
        "qp": {
            "nz": qp.nz,
            "variables": "z = (xhat(0), uhat(0), ..., uhat(N-1)); cost 0.5 z' H z + f' z",
            "prediction": qp.prediction.iter().map(matrix).collect::<Vec<_>>(),
            "hessian": matrix(&qp.hessian),
            "hessian_chol": matrix(&qp.chol),
            "f_map": matrix(&qp.f_map),
        },
    }))
}

/// The sets of one local mode.
fn mode_json(d: &Design, m: &ModeDesign) -> Value {
    json!({
        "name": m.name,
        "topologies": names(d, &m.topologies),
        "neighbors": one_based(&m.cover),
        "active_neighbors": one_based(&m.active),
        "W": set(&m.w), "Z": set(&m.z), "dE": set(&m.de), "dU": set(&m.du),
        "Xhat": set(&m.xhat), "Uhat": set(&m.uhat), "Xf": set(&m.xf), "T": set(&m.t),
        "R": set(&m.law), "xf_iterations": m.xf_iterations, "xf_capped": m.xf_capped,
        "t_last_shrink": m.t_shrunk_until,
        "tube": tube_form(&m.z_form),
    })
}

/// A subsystem's QP iteration bound and how it was found.
fn iteration_bound_json(b: &IterationBound) -> Value {
    json!({
        "bound": b.bound, "max_seen": b.max_seen, "samples": b.samples,
        "theta_max_seen": b.theta_max_seen, "theta_samples": b.theta_samples,
        "certified": b.certificate.certified(),
        "certificate": b.certificate.describe(),
        "method": if b.certificate.certified().is_some() {
            "certified: the exact worst case of the kernel's cold-start method over the parameter set Theta of every mode and dwell time (lower::certify, exact arithmetic); bound = max(certified, max_seen, theta_max_seen), max_seen and theta_max_seen from the kernel's solves in f64 and f32 on random states and references (samples) and on uniform draws of Theta (theta_samples)"
        } else {
            "sampled, not certified: kernel QP on random states and references over every mode and dwell time (samples), and on uniform draws of the certificate's parameter set Theta per mode and dwell time (theta_samples), f64 and f32; bound = 2 max(max_seen, theta_max_seen) + 5"
        },
    })
}

/// The CSwMPC baseline, or why it could not be designed.
fn centralized_json(d: &Design) -> Value {
    match &d.centralized {
        Ok(c) => json!({
            "feasible": true,
            "K": matrix(&c.k), "P": matrix(&c.p), "Q": matrix(&c.q), "R": matrix(&c.r),
            "A": c.a.iter().map(matrix).collect::<Vec<_>>(),
            "B": c.b.iter().map(matrix).collect::<Vec<_>>(),
            "X": set(&c.x), "U": set(&c.u), "T": set(&c.terminal),
            "iterations": c.iterations,
        }),
        Err(e) => json!({"feasible": false, "error": e.to_string()}),
    }
}

/// The DeSwMPC baseline, or why it is infeasible.
fn decentralized_json(d: &Design) -> Value {
    match &d.decentralized {
        Ok(dec) => json!({
            "feasible": true,
            "subsystems": dec.modes.iter().enumerate().map(|(i, ms)| json!({
                "index": i + 1,
                "modes": ms.iter().map(|m| json!({
                    "name": m.name, "neighbors": one_based(&m.cover),
                    "W": set(&m.w), "Z": set(&m.z), "Xhat": set(&m.xhat), "Uhat": set(&m.uhat),
                    "Xf": set(&m.xf), "T": set(&m.t),
                })).collect::<Vec<_>>(),
                "mode_transitions": dec.transitions[i].iter().map(|(a, b)| json!([ms[*a].name, ms[*b].name])).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
        }),
        Err(e) => json!({"feasible": false, "error": e.to_string()}),
    }
}

/// Every check with its margin.
fn checks_json(checks: &[Check]) -> Vec<Value> {
    checks
        .iter()
        .map(|c| {
            json!({
                "subsystem": c.subsystem.map(|i| i + 1),
                "mode": c.mode,
                "check": c.name,
                "margin": c.margin,
                "passed": c.passed(),
            })
        })
        .collect()
}

/// The spec's design parameters and the chosen deviation scale.
fn design_parameters_json(d: &Design) -> Value {
    let p = &d.spec.design;
    json!({
        "deviation_margin": p.deviation_margin,
        "deviation_scale": d.deviation_scale.chosen,
        "admissible_share": d.deviation_scale.admissible,
        "start_share_unestimated": d.deviation_scale.unestimated,
        "deviation_scale_candidates": d.deviation_scale.candidates.iter().map(|(c, r)| json!({
            "scale": c,
            "start_share": r.as_ref().ok(),
            "error": r.as_ref().err(),
        })).collect::<Vec<_>>(),
        "max_state_tightening": p.max_state_tightening,
        "max_input_tightening": p.max_input_tightening,
        "rpi_epsilon": p.rpi_epsilon,
        "lyapunov_slack": p.lyapunov_slack,
        "certify_dwell": p.certify_dwell,
    })
}

/// The dwell-time certificate's constants (docs/design-json.md).
fn dwell_json(dwell: &Result<DwellCertificate, String>) -> Value {
    match dwell {
        Err(e) => json!({ "error": e }),
        Ok(c) => json!({
            "lyapunov_slack": c.lyapunov_slack,
            "window_weight": c.window_weight,
            "growth": c.growth,
            "growth_per_subsystem": c.per_subsystem.iter().map(|g| json!({
                "constant": g.constant,
                "quadratic": g.quadratic,
                "largest_cost": g.largest_cost,
                "radius": g.radius,
                "mode": g.mode,
                "remaining_dwell": g.delta,
            })).collect::<Vec<_>>(),
            "coupling_gain": c.coupling_gain,
            "rate": c.rate,
            "jump": c.jump,
            "dwell_time": c.dwell_time,
            "margin": c.margin,
            "certified_dwell": c.certified_dwell,
            "jump_floor": c.jump_floor,
            "dwell_floor": c.dwell_floor,
        }),
    }
}

/// How Z was computed: the exact epsilon-approximation's (terms, alpha), or
/// the template's blocks and excess over the minimal RPI set.
fn tube_form(f: &crate::design::tube::TubeForm) -> Value {
    use crate::design::tube::TubeForm;
    match *f {
        TubeForm::Exact { terms, alpha } => {
            json!({"form": "exact", "rpi_terms": terms, "rpi_alpha": alpha})
        }
        TubeForm::Template {
            blocks,
            excess,
            capped,
        } => json!({
            "form": "template", "blocks": blocks, "excess": excess, "capped": capped
        }),
    }
}
