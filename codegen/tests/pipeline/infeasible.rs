use super::*;

// ---------------------------------------------------------------------------
// 5. Infeasible designs name the set at fault
// ---------------------------------------------------------------------------

/// Example 1 with every coupling `A = a` replaced by `A = value`.
pub(crate) fn example1_with_couplings(value: &str) -> String {
    let mut count = 0;
    let text: String = EXAMPLES[0]
        .lines()
        .map(|l| {
            if l.starts_with("A = 0.") {
                count += 1;
                format!("A = {value}\n")
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    assert_eq!(count, 12, "the twelve couplings of Example 1");
    text
}

pub(crate) fn design_err(text: &str, file: &str) -> DesignError {
    let spec = parse_spec(text, file).unwrap_or_else(|e| panic!("{file}: {e}"));
    match design_and_verify(&spec, &NoProgress) {
        Ok(_) => panic!("{file}: the design must fail"),
        Err(e) => e,
    }
}

pub(crate) fn assert_names_set(e: &DesignError) -> (Option<usize>, String) {
    let (sub, set) = infeasible_parts(e);
    assert!(!set.is_empty(), "{e:?}");
    let text = e.to_string();
    assert!(
        text.starts_with("design infeasible:") && text.contains(&format!("set {set}: ")),
        "{text}"
    );
    if let Some(s) = sub {
        assert!(text.contains(&format!("subsystem {s},")), "{text}");
    }
    (sub, set)
}

#[test]
fn strong_couplings_break_assumption_1() {
    let text = example1_with_couplings("0.6");
    let spec = parse_spec(&text, "strong.toml").unwrap();
    // our own collective matrices say Assumption 1 (ii) fails for some topology
    let kbig = block_diag(
        &example(1)
            .design
            .subsystems
            .iter()
            .map(|s| s.k.clone())
            .collect::<Vec<_>>(),
    );
    let worst = (0..spec.topologies.len())
        .map(|t| {
            let (a, b) = collective(&spec, t);
            spectral_radius(&(&a + &b * &kbig))
        })
        .fold(0.0, f64::max);
    assert!(worst > 1.0, "{worst}");
    let e = design_err(&text, "strong.toml");
    let (_, set) = assert_names_set(&e);
    assert_eq!(set, "F", "{e}");
    assert!(e.to_string().contains("Schur"), "{e}");
}

#[test]
fn moderate_couplings_fail_a_later_design_step() {
    // still Schur, but no common P (0.3) or no deviation sets (0.2)
    for (value, want) in [("0.3", "P"), ("0.2", "E")] {
        let e = design_err(
            &example1_with_couplings(value),
            &format!("couplings-{value}.toml"),
        );
        let (_, set) = assert_names_set(&e);
        assert_eq!(set, want, "couplings {value}: {e}");
    }
}

#[test]
fn one_rpi_term_is_not_enough() {
    let text = format!("{}\n[design]\nrpi_max_terms = 1\n", EXAMPLES[0]);
    let spec = parse_spec(&text, "rpi1.toml").unwrap();
    assert_eq!(spec.design.rpi_max_terms, 1);
    let e = design_err(&text, "rpi1.toml");
    let (sub, set) = assert_names_set(&e);
    assert_eq!(set, "Z", "{e}");
    assert!(sub.is_some(), "{e}");
    assert!(e.to_string().contains("rpi_max_terms"), "{e}");
}

#[test]
fn a_tube_larger_than_the_inputs_fails_the_tightening() {
    // deviation sets fixed to the whole constraint sets (so Z_1 covers the
    // neighbours' X_j), and subsystem 1's inputs far narrower than K_1 Z_1
    let fixed = EXAMPLES[0].replace(
        "Q = 1.0\nR = 1.0\n",
        "Q = 1.0\nR = 1.0\nE = { scale = 1.0 }\nEu = { scale = 1.0 }\n",
    );
    assert_eq!(fixed.matches("E = { scale = 1.0 }").count(), 4);
    let old = "U = { min = [-0.5], max = [0.5] }";
    assert_eq!(fixed.matches(old).count(), 1);
    let text = fixed.replace(old, "U = { min = [-0.02], max = [0.02] }");
    let e = design_err(&text, "narrow-u.toml");
    let (sub, set) = assert_names_set(&e);
    assert_eq!(sub, Some(1), "{e}");
    assert!(["dE", "dU", "Xhat", "Uhat"].contains(&set.as_str()), "{e}");
    assert!(e.to_string().contains("origin"), "{e}");
}
