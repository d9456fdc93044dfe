//! report.md: a short human report of a design (sizes, Chebyshev radii, every
//! check with its margin). Deterministic: no timings in it.

use crate::design::{Design, ScaleChoice, SubsystemDesign};
use crate::lower::Lowered;
use crate::poly::Polytope;
use crate::verify::dwell::DwellCertificate;
use crate::verify::Check;
use std::fmt::Write;

fn radius(p: &Polytope) -> String {
    match p.chebyshev() {
        Some((_, r)) => format!("{r:.4}"),
        None => "-".into(),
    }
}

fn mat(m: &nalgebra::DMatrix<f64>) -> String {
    let rows: Vec<String> = (0..m.nrows())
        .map(|r| {
            (0..m.ncols())
                .map(|c| format!("{:.4}", m[(r, c)]))
                .collect::<Vec<_>>()
                .join(", ")
        })
        .collect();
    format!("[{}]", rows.join("; "))
}

/// Theorem 2's certificate in words, with its constants.
fn dwell_paragraph(dwell: &Result<DwellCertificate, String>) -> String {
    let c = match dwell {
        Err(e) => return format!("Dwell-time certificate (Theorem 2): not computed: {e}.\n"),
        Ok(c) => c,
    };
    let covered = match c.certified_dwell {
        Some(ds) => {
            format!("every admissible signal whose dwell time is at least d* = {ds:.4e} ticks")
        }
        None => "no signal (the rate gamma is 0)".to_string(),
    };
    format!(
        "Dwell-time certificate (Theorem 2, for signals that switch forever): J = S + alpha E falls by (1 - gamma) per tick between switches and rises by at most mu_J (1 - gamma) at a switch, with Lyapunov slack eps = {:.3e}, alpha = {:.3e}, growth bound c_S = {:.4e} (V_i <= c_i |theta_i|^2), kappa = {:.4}, gamma = {:.3e} and mu_J = {:.3}. It covers {covered}. At the spec's dwell time d = {} the condition mu_J (1 - gamma)^d < 1 {} (margin {:.3e}). With these gains no certificate of this form goes below {:.1} ticks: every P that meets the Lyapunov inequality has mu >= {:.3}.\n",
        c.lyapunov_slack,
        c.window_weight,
        c.growth,
        c.coupling_gain,
        c.rate,
        c.jump,
        c.dwell_time,
        if c.holds() { "holds" } else { "fails" },
        c.margin,
        c.dwell_floor,
        c.jump_floor,
    )
}

/// report.md of a design, its lowered tables (the iteration bounds) and its
/// checks.
pub fn report_md(
    d: &Design,
    lowered: &Lowered,
    checks: &[Check],
    dwell: &Result<DwellCertificate, String>,
) -> String {
    let mut s = String::new();
    write_overview(&mut s, d, dwell);
    write_deviation_sets(&mut s, &d.deviation_scale);
    write_verification(&mut s, checks);
    let _ = writeln!(s, "## Subsystems\n");
    for i in 0..d.subsystems.len() {
        write_subsystem(&mut s, d, lowered, i);
    }
    write_baselines(&mut s, d);
    write_checks(&mut s, checks);
    s
}

/// The title, the plant's sizes and the stability figures.
fn write_overview(w: &mut String, d: &Design, dwell: &Result<DwellCertificate, String>) {
    let spec = &d.spec;
    let _ = writeln!(w, "# Design report: {}\n", spec.name);
    let _ = writeln!(
        w,
        "{} subsystems, {} topologies ({}), N = {}, d = {}. Largest spectral radius of a collective closed loop: {:.4}. Lyapunov inequality margin (largest eigenvalue of F'PF - P + Q + K'RK): {:.3e}.\n",
        spec.subsystems.len(),
        spec.topologies.len(),
        if spec.next_known { "next topology known" } else { "next topology unknown" },
        spec.horizon,
        spec.dwell_time,
        d.collective_radius.iter().copied().fold(0.0, f64::max),
        d.lyapunov_margin
    );
    let st = crate::verify::stability::figures(d);
    let _ = writeln!(
        w,
        "Stability (docs/notes.md, \"Stability: what is proved\"): between switches the summed plan cost falls by at least the summed first stages; a switch multiplies it by at most mu = {:.3} (max_i lambda_max(P_i relative to Q_i)); every collective terminal-law loop contracts in the P-norm by lambda_F = {:.4}. Convergence to the origin is proved for signals that switch finitely often (Theorem 1).\n",
        st.jump_factor, st.contraction
    );
    let _ = writeln!(w, "{}", dwell_paragraph(dwell));
}

/// How the deviation scale was chosen.
fn write_deviation_sets(w: &mut String, sc: &ScaleChoice) {
    if let Some(why) = &sc.unestimated {
        let _ = writeln!(
            w,
            "Deviation sets: the design LP's scalings times {}, the first of {:?} that designs; the start shares were not estimated ({why}).\n",
            sc.chosen,
            crate::pipeline::DEVIATION_SCALES
        );
    } else if sc.candidates.is_empty() {
        let _ = writeln!(
            w,
            "Deviation sets: the design LP's scalings times {} (design.deviation_scale).\n",
            sc.chosen
        );
    } else {
        let tried: Vec<String> = sc
            .candidates
            .iter()
            .map(|(c, r)| match r {
                Ok(s) => format!("{c}: {:.1}%", 100.0 * s),
                Err(_) => format!("{c}: design failed"),
            })
            .collect();
        let _ = writeln!(
            w,
            "Deviation sets: the design LP's scalings times {} (start set as a share of X, estimated on {} points per topology, by scale: {}; a smaller scale is kept only if it adds at least {:.0}% of X). On the same points, any controller of horizon N (a centralized MPC) keeps the constraints for N steps from {:.1}% of X (the N-step admissible set).\n",
            sc.chosen,
            crate::pipeline::SHARE_POINTS,
            tried.join(", "),
            100.0 * crate::pipeline::SCALE_MIN_GAIN,
            100.0 * sc.admissible.unwrap_or(f64::NAN)
        );
    }
}

/// How many checks passed, and the smallest margin.
fn write_verification(w: &mut String, checks: &[Check]) {
    let passed = checks.iter().filter(|c| c.passed()).count();
    let worst = checks
        .iter()
        .map(|c| c.margin)
        .fold(f64::INFINITY, f64::min);
    let _ = writeln!(
        w,
        "Verification: {passed} of {} checks passed; smallest margin {worst:.3e}.\n",
        checks.len()
    );
}

/// Subsystem i: its gains and deviation sets, the table of its modes' sets,
/// its QP's size and iteration bound.
fn write_subsystem(w: &mut String, d: &Design, lowered: &Lowered, i: usize) {
    let (sub, sd) = (&d.spec.subsystems[i], &d.subsystems[i]);
    let _ = writeln!(w, "### Subsystem {} ({})\n", i + 1, sub.name);
    let _ = writeln!(w, "K = {}, P = {}.\n", mat(&sd.k), mat(&sd.p));
    let _ = writeln!(
        w,
        "E: {} facets, Chebyshev radius {}; Eu: {} facets, radius {}. Reference bound R = {:.3} (X^ intersected with {{x : K x in U^}}). Switch-RCI iterations (Fig. 1): {}.\n",
        sd.e.len(),
        radius(&sd.e),
        sd.eu.len(),
        radius(&sd.eu),
        sd.reference_scale,
        sd.rci_iterations
    );
    write_mode_table(w, sd);
    let _ = writeln!(
        w,
        "QP rows (Eq. 35c-g, largest over the modes, remaining dwell 0): {} ({} variables).\n",
        sd.qp_rows(d.spec.horizon),
        d.spec.subsystems[i].nx() + d.spec.horizon * d.spec.subsystems[i].nu()
    );
    if let Some(b) = lowered.iteration_bounds.get(i) {
        let rule = if b.certificate.certified().is_some() {
            "bound = the larger of the certified worst case and the largest seen"
        } else {
            "bound = 2 x largest + 5"
        };
        let _ = writeln!(
            w,
            "QP iteration bound: {} ({}; largest of {} closed-loop-like solves in f64 and f32: {}; of {} solves at uniform draws of the parameter set Theta: {}; {rule}).\n",
            b.bound,
            b.certificate.describe(),
            2 * b.samples,
            b.max_seen,
            2 * b.theta_samples,
            b.theta_max_seen
        );
    }
}

/// One row per mode: the size and Chebyshev radius of each of its sets.
fn write_mode_table(w: &mut String, sd: &SubsystemDesign) {
    let _ = writeln!(
        w,
        "| mode | topologies | W | Z (s, alpha; or template blocks, excess) | dE | dU | X^ | U^ | R | Xf (iterations) | T (last Fig. 1 shrink) |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|---|---|---|");
    for m in &sd.modes {
        let cell = |p: &Polytope| format!("{} / {}", p.len(), radius(p));
        let _ = writeln!(
            w,
            "| {} | {} | {} | {} ({}) | {} | {} | {} | {} | {} | {} ({}) | {} ({}) |",
            m.name,
            m.topologies.len(),
            cell(&m.w),
            cell(&m.z),
            tube_cell(&m.z_form),
            cell(&m.de),
            cell(&m.du),
            cell(&m.xhat),
            cell(&m.uhat),
            cell(&m.law),
            cell(&m.xf),
            if m.xf_capped {
                format!("{}, row cap: template", m.xf_iterations)
            } else {
                m.xf_iterations.to_string()
            },
            cell(&m.t),
            m.t_shrunk_until
        );
    }
    let _ = writeln!(w, "\n(cells: facets / Chebyshev radius)\n");
}

/// Whether each baseline could be designed.
fn write_baselines(w: &mut String, d: &Design) {
    let _ = writeln!(w, "## Baselines\n");
    match &d.centralized {
        Ok(c) => {
            let _ = writeln!(
                w,
                "- CSwMPC: designed; terminal set {} facets in dimension {} ({} iterations).",
                c.terminal.len(),
                c.terminal.dim(),
                c.iterations
            );
        }
        Err(e) => {
            let _ = writeln!(w, "- CSwMPC: not designable: {e}");
        }
    }
    match &d.decentralized {
        Ok(_) => {
            let _ = writeln!(w, "- DeSwMPC: designed (coupling as disturbance over the neighbours' whole constraint sets).");
        }
        Err(e) => {
            let _ = writeln!(w, "- DeSwMPC: infeasible: {e}");
        }
    }
}

/// Every check with its margin.
fn write_checks(w: &mut String, checks: &[Check]) {
    let _ = writeln!(w, "\n## Checks\n");
    let _ = writeln!(w, "| subsystem | mode | check | margin | result |");
    let _ = writeln!(w, "|---|---|---|---|---|");
    for c in checks {
        let _ = writeln!(
            w,
            "| {} | {} | {} | {:.3e} | {} |",
            c.subsystem
                .map(|i| (i + 1).to_string())
                .unwrap_or_else(|| "-".into()),
            c.mode.clone().unwrap_or_else(|| "-".into()),
            c.name,
            c.margin,
            if c.passed() { "pass" } else { "FAIL" }
        );
    }
}

/// "s, alpha" of an exact tube, "template L, +excess" of a template one.
fn tube_cell(f: &crate::design::tube::TubeForm) -> String {
    use crate::design::tube::TubeForm;
    match *f {
        TubeForm::Exact { terms, alpha } => format!("{terms}, {alpha:.1e}"),
        TubeForm::Template {
            blocks,
            excess,
            capped,
        } => format!(
            "template {blocks}, +{:.2}% of the constraint{}",
            100.0 * excess,
            if capped { ", row cap" } else { "" }
        ),
    }
}
