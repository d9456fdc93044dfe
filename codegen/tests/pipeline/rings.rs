use super::*;

// ---------------------------------------------------------------------------
// 6. Generated ring plants
// ---------------------------------------------------------------------------

pub(crate) fn ring(m: usize) -> Spec {
    parse_spec(&ring_spec(m), &format!("ring-{m}.toml")).expect("ring spec parses")
}

#[test]
fn ring4_designs_and_verifies() {
    let spec = ring(4);
    let Verified {
        design: d, checks, ..
    } = design_ok(&spec);
    assert_all_passed("ring 4", &checks);
    assert!(d.subsystems.iter().all(|s| s.modes.len() == 2));
    let fails = independent_checks(&d);
    assert!(fails.is_empty(), "ring 4:\n{}", fails.join("\n"));
    assert!(d.centralized.is_ok(), "{:?}", d.centralized.as_ref().err());
}

#[test]
fn ring8_designs_and_verifies_with_cswmpc() {
    let spec = ring(8);
    assert_eq!(spec.subsystems.iter().map(|s| s.nx()).sum::<usize>(), 16);
    let Verified {
        design: d, checks, ..
    } = design_ok(&spec);
    assert_all_passed("ring 8", &checks);
    assert_eq!(d.subsystems.len(), 8);
    let c = d.centralized.as_ref().expect("CSwMPC for 16 states");
    assert_eq!(c.terminal.dim(), 16);
    // verify() checked the CSwMPC terminal set too
    assert!(checks.iter().any(|c| c.mode.as_deref() == Some("CSwMPC")));
}

#[test]
fn ring16_has_no_cswmpc() {
    let spec = ring(16);
    assert_eq!(spec.subsystems.iter().map(|s| s.nx()).sum::<usize>(), 32);
    // the size limit comes before any set is computed: the gains suffice
    let g = design::gains::design_gains(&spec, &NoProgress).expect("ring 16 gains");
    let e = design::baselines::centralized(&spec, &g, &NoProgress)
        .expect_err("CSwMPC above the size limit");
    assert!(
        e.to_string()
            .contains("above design.centralized_max_states"),
        "{e}"
    );
}

#[test]
fn verify_catches_a_tube_that_does_not_survive_a_switch() {
    let d = &example(1).design;
    let sd = &d.subsystems[0];
    let &(from, to) = sd.transitions.first().expect("a local transition");
    let (from_name, to_name) = (sd.modes[from].name.clone(), sd.modes[to].name.clone());
    assert_caught(
        "Z of the next mode * 0.9",
        Some(0),
        Some(&from_name),
        &["survives the switch to", &to_name],
        |d| {
            let m = &mut d.subsystems[0].modes[to];
            m.z = m.z.scale(0.9);
        },
    );
}

/// The deviation scale is chosen for the start set: the scales tried give
/// growing start sets, the one kept is within the tolerance of the best, the
/// start set lies inside the N-step admissible set of the same points (it
/// must: a start plan is an admissible input sequence), and on the paper's
/// examples it covers at least 90% of it. A fixed `design.deviation_scale`
/// is taken as given.
#[test]
fn the_deviation_scale_is_chosen_for_the_start_set() {
    use dswmpc_codegen::pipeline::{DEVIATION_SCALES, SCALE_MIN_GAIN};
    for n in 1..=3 {
        let d = &example(n).design;
        let sc = &d.deviation_scale;
        assert_eq!(sc.candidates.len(), DEVIATION_SCALES.len(), "example {n}");
        let shares: Vec<f64> = sc
            .candidates
            .iter()
            .map(|(_, r)| *r.as_ref().expect("every scale designs"))
            .collect();
        let best = shares.iter().copied().fold(0.0, f64::max);
        let kept = sc
            .candidates
            .iter()
            .find(|(c, _)| *c == sc.chosen)
            .and_then(|(_, r)| r.as_ref().ok().copied())
            .unwrap();
        assert!(
            kept + SCALE_MIN_GAIN + 1e-12 >= best,
            "example {n}: {shares:?}"
        );
        assert!(
            shares[0] < kept,
            "example {n}: the LP's scale is best? {shares:?}"
        );
        let adm = sc.admissible.unwrap();
        assert!(
            best <= adm + 1e-12,
            "example {n}: start {best} outside admissible {adm}"
        );
        assert!(
            kept >= 0.9 * adm,
            "example {n}: start {kept} < 90% of {adm}"
        );
    }
    let mut spec = example_spec(1);
    spec.design.deviation_scale = Some(1.0);
    let d = design_ok(&spec).design;
    assert_eq!(d.deviation_scale.chosen, 1.0);
    assert!(d.deviation_scale.candidates.is_empty());
}

/// The tables' map of the couplings to the linear term is checked by
/// simulation (`verify::verify_tables`): it passes on the design, and an
/// entry moved by 1e-4 fails it, on the subsystem moved.
#[test]
fn verify_tables_checks_the_linear_term_map() {
    let v = example(2);
    let checks = dswmpc_codegen::verify::verify_tables(&v.design, &v.lowered.plant);
    assert_eq!(checks.len(), v.design.subsystems.len());
    assert_all_passed("example 2 tables", &checks);
    let mut plant = v.lowered.plant.clone();
    plant.subsystems[1].f_map[5] += 1e-4;
    let failed: Vec<_> = dswmpc_codegen::verify::verify_tables(&v.design, &plant)
        .into_iter()
        .filter(|c| !c.passed())
        .collect();
    assert_eq!(failed.len(), 1, "{failed:#?}");
    assert_eq!(failed[0].subsystem, Some(1));
    assert!(failed[0].name.contains("f_map"));
}
