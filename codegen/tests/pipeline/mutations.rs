use super::*;

// ---------------------------------------------------------------------------
// 3. Mutations: verify() must catch each corruption
// ---------------------------------------------------------------------------

/// Corrupt a clone of the verified Example 1 design and require a failed check of
/// `verify` on the given subsystem (0-based; `None`: a plant-wide check) and mode
/// whose name contains every word.
pub(crate) fn assert_caught(
    what: &str,
    sub: Option<usize>,
    mode: Option<&str>,
    words: &[&str],
    corrupt: impl FnOnce(&mut Design),
) {
    let d = &example(1).design;
    let mut bad = d.clone();
    corrupt(&mut bad);
    let checks = verify(&bad);
    let failed: Vec<&Check> = checks.iter().filter(|c| !c.passed()).collect();
    let hits: Vec<&&Check> = failed
        .iter()
        .filter(|c| {
            c.subsystem == sub
                && (mode.is_none() || c.mode.as_deref() == mode)
                && words.iter().all(|w| c.name.contains(w))
        })
        .collect();
    eprintln!(
        "{what}: caught by {:?}",
        hits.iter().map(|c| (&c.name, c.margin)).collect::<Vec<_>>()
    );
    let hit = !hits.is_empty();
    assert!(
        hit,
        "{what}: expected a failed check on subsystem {sub:?}, mode {mode:?} naming {words:?}; failed checks: {failed:#?}"
    );
}

#[test]
fn verify_catches_a_shrunk_tube() {
    assert_caught("Z * 0.8", Some(0), Some("{2}"), &["Z is RPI"], |d| {
        let m = &mut d.subsystems[0].modes[0];
        m.z = m.z.scale(0.8);
    });
}

#[test]
fn verify_catches_a_grown_tightened_state_set() {
    assert_caught(
        "X^ * 1.2",
        Some(1),
        Some("{3,4}"),
        &["X^ + Z inside X"],
        |d| {
            let m = &mut d.subsystems[1].modes[1];
            m.xhat = m.xhat.scale(1.2);
        },
    );
}

#[test]
fn verify_catches_a_grown_switch_rci_set() {
    let d = &example(1).design;
    assert_eq!(d.subsystems[2].modes[1].name, "{2,4}");
    // "T inside Xf", "T control invariant ..." or "T reaches ..."
    assert_caught("T * 1.5", Some(2), Some("{2,4}"), &["T "], |d| {
        let m = &mut d.subsystems[2].modes[1];
        m.t = m.t.scale(1.5);
    });
}

#[test]
fn verify_catches_a_grown_terminal_set() {
    assert_caught("Xf * 1.5", Some(3), Some("{3}"), &["Xf"], |d| {
        let m = &mut d.subsystems[3].modes[0];
        m.xf = m.xf.scale(1.5);
    });
    // and not only because T inside Xf: growing Xf keeps T inside it
    let d = &example(1).design;
    let mut bad = d.clone();
    let m = &mut bad.subsystems[3].modes[0];
    m.xf = m.xf.scale(1.5);
    let failed: Vec<Check> = verify(&bad).into_iter().filter(|c| !c.passed()).collect();
    assert!(
        failed
            .iter()
            .any(|c| c.name.contains("Xf") && !c.name.starts_with("T inside")),
        "{failed:#?}"
    );
}

#[test]
fn verify_catches_a_shrunk_terminal_weight() {
    assert_caught(
        "P_1 * 0.3",
        None,
        None,
        &["F'PF - P + Q + K'RK <= 0"],
        |d| {
            d.subsystems[0].p *= 0.3;
        },
    );
}

#[test]
fn verify_catches_a_cost_weight_that_is_not_positive_definite() {
    // the convergence theorem needs Q_i > 0 and R_i > 0 (docs/notes.md)
    assert_caught(
        "Q_2 = diag(1, 0)",
        Some(1),
        None,
        &["Q_i is positive definite"],
        |d| {
            d.spec.subsystems[1].q[(1, 1)] = 0.0;
        },
    );
    assert_caught(
        "R_3 = 0",
        Some(2),
        None,
        &["R_i is positive definite"],
        |d| {
            d.spec.subsystems[2].r *= 0.0;
        },
    );
}

#[test]
fn verify_catches_a_terminal_law_that_does_not_contract() {
    // |F^m x|_P <= lambda_F |x|_P with lambda_F < 1 in every topology: what
    // makes the true state converge once the plans' first stages vanish
    assert_caught("P_1 * 50", None, None, &["contracts in the P-norm"], |d| {
        d.subsystems[0].p *= 50.0;
    });
}

#[test]
fn verify_catches_a_shrunk_disturbance_set() {
    assert_caught("W * 0.7", Some(0), Some("{2,3}"), &["W covers"], |d| {
        let m = &mut d.subsystems[0].modes[1];
        m.w = m.w.scale(0.7);
    });
}

#[test]
fn verify_catches_a_grown_consistency_set() {
    assert_caught(
        "dE * 1.5",
        Some(3),
        Some("{1,3}"),
        &["dE + Z inside E"],
        |d| {
            let m = &mut d.subsystems[3].modes[1];
            m.de = m.de.scale(1.5);
        },
    );
}

#[test]
fn verify_catches_a_reference_bound_without_inputs() {
    // U^ shrunk to 1 %: the terminal law on R leaves U^
    assert_caught("U^ * 0.01", Some(0), Some("{4}"), &["K R inside U^"], |d| {
        let m = &mut d.subsystems[0].modes[2];
        m.uhat = m.uhat.scale(0.01);
    });
}

#[test]
fn verify_catches_a_switch_set_that_cannot_reach_its_successor() {
    // T of mode {2,3} of S1 shrunk: from T of {2} (its predecessor in the mode
    // graph) the terminal law of {2,3} no longer gets there within d steps
    assert_caught(
        "T_{2,3} * 0.3",
        Some(0),
        Some("{2}"),
        &["T reaches T of mode {2,3}"],
        |d| {
            let m = &mut d.subsystems[0].modes[1];
            m.t = m.t.scale(0.3);
        },
    );
}

#[test]
fn verify_catches_a_grown_reference_bound() {
    // a neighbour's R grown: its reference terms push S1's sets out of invariance,
    // or R itself leaves X^
    let d = &example(1).design;
    let mut bad = d.clone();
    for md in &mut bad.subsystems[1].modes {
        md.law = md.law.scale(3.0);
    }
    let failed: Vec<Check> = verify(&bad).into_iter().filter(|c| !c.passed()).collect();
    assert!(
        failed
            .iter()
            .any(|c| c.subsystem == Some(1) && c.name.starts_with("R (reference bound) inside X^")),
        "{failed:#?}"
    );
    assert!(
        failed
            .iter()
            .any(|c| c.subsystem == Some(0) && c.name.contains("invariant under the terminal law")),
        "{failed:#?}"
    );
}

#[test]
fn fig1_iterates_and_depends_on_the_dwell_time() {
    // Example 1: Fig. 1 shrinks some mode's set below its Xf, and the sets differ
    // between modes; a different dwell time gives different T
    let d = &example(1).design;
    assert!(d.subsystems.iter().any(|s| s.rci_iterations > 1));
    assert!(d
        .subsystems
        .iter()
        .flat_map(|s| &s.modes)
        .any(|m| m.t_shrunk_until > 0 && !m.t.contains(&m.xf)));
    let differs = |s: &dswmpc_codegen::design::SubsystemDesign| {
        s.modes.iter().any(|a| {
            s.modes
                .iter()
                .any(|b| !a.t.contains(&b.t) || !b.t.contains(&a.t))
        })
    };
    assert!(
        d.subsystems.iter().any(differs),
        "every mode has the same T"
    );
    let mut spec = example_spec(1);
    spec.dwell_time = 1;
    let d1 = design_ok(&spec).design;
    let changed = d.subsystems.iter().zip(&d1.subsystems).any(|(a, b)| {
        a.modes
            .iter()
            .zip(&b.modes)
            .any(|(x, y)| !x.t.contains(&y.t) || !y.t.contains(&x.t))
    });
    assert!(changed, "the dwell time shaped no set");
}

#[test]
fn verify_catches_a_terminal_set_that_is_not_invariant() {
    // Xf (and T with it) shrunk far below the neighbours' terms
    assert_caught(
        "Xf, T * 0.05",
        Some(2),
        Some("{4}"),
        &["Xf invariant"],
        |d| {
            let m = &mut d.subsystems[2].modes[0];
            m.xf = m.xf.scale(0.05);
            m.t = m.t.scale(0.05);
        },
    );
}

#[test]
fn verify_catches_an_unstable_local_gain() {
    let d = &example(1).design;
    // K_2 = 0 leaves F_22 = A_22, which has the eigenvalue 1.2
    assert!(spectral_radius(&d.spec.subsystems[1].a) > 1.1);
    assert_caught("K_2 = 0", Some(1), None, &["F_ii", "Schur"], |d| {
        d.subsystems[1].k.fill(0.0);
    });
}
