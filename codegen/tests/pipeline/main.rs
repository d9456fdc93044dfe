//! The whole offline pipeline on the paper's examples and on generated plants:
//!
//! 1. Examples 1-3 design and verify, with the local-mode structure and the
//!    baseline outcomes of the paper (Section 6).
//! 2. Independent re-checks of every designed set, computed here from the spec
//!    (own collective matrices, nalgebra eigenvalues, `Polytope::support` and
//!    vertices, an exact per-vertex input search) without calling `verify`.
//! 3. Mutation tests: `verify` catches one corrupted set, weight or gain at a time.
//! 4. Determinism of the emitted tables and design.json.
//! 5. Infeasible plants fail with a `DesignError` naming the set at fault.
//! 6. Generated ring plants (4, 8 and 16 subsystems) and the CSwMPC size limit.

use dswmpc_codegen::design::{self, Design, NoProgress};
use dswmpc_codegen::emit;
use dswmpc_codegen::poly::Polytope;
use dswmpc_codegen::spec::generate::ring_spec;
use dswmpc_codegen::spec::{parse_spec, Spec};
use dswmpc_codegen::verify::{verify, Check};
use dswmpc_codegen::{design_and_verify, DesignError, Verified};
use nalgebra::{DMatrix, DVector};
use std::sync::OnceLock;

mod determinism;
mod dwell;
mod examples;
mod infeasible;
mod mutations;
mod rechecks;
mod rings;

use mutations::*;
use rechecks::*;

const EXAMPLES: [&str; 3] = [
    include_str!("../../../examples/paper/example1.toml"),
    include_str!("../../../examples/paper/example2.toml"),
    include_str!("../../../examples/paper/example3.toml"),
];

/// Tolerance of the independent checks (on unit-norm facet rows), as in `verify`.
const TOL: f64 = 1e-7;

fn example_spec(n: usize) -> Spec {
    parse_spec(EXAMPLES[n - 1], &format!("example{n}.toml")).expect("paper spec parses")
}

/// Design and verify a spec, panicking with the error if it fails.
fn design_ok(spec: &Spec) -> Verified {
    match design_and_verify(spec, &NoProgress) {
        Ok(r) => r,
        Err(e) => panic!("{}: design failed: {e}", spec.name),
    }
}

/// Examples 1-3, designed once per test run and shared by the tests below.
fn example(n: usize) -> &'static Verified {
    static CACHE: [OnceLock<Verified>; 3] = [const { OnceLock::new() }; 3];
    CACHE[n - 1].get_or_init(|| design_ok(&example_spec(n)))
}

fn assert_all_passed(name: &str, checks: &[Check]) {
    assert!(!checks.is_empty(), "{name}: no checks were run");
    let failed: Vec<&Check> = checks.iter().filter(|c| !c.passed()).collect();
    assert!(failed.is_empty(), "{name}: failed checks: {failed:#?}");
}

fn mode_name(set: &[usize]) -> String {
    let v: Vec<String> = set.iter().map(|j| (j + 1).to_string()).collect();
    format!("{{{}}}", v.join(","))
}

/// Non-empty subsets of `of` (sorted lists), in no particular order.
fn nonempty_subsets(of: &[usize]) -> Vec<Vec<usize>> {
    (1..1u32 << of.len())
        .map(|mask| {
            of.iter()
                .enumerate()
                .filter(|(k, _)| mask & (1 << k) != 0)
                .map(|(_, &j)| j)
                .collect()
        })
        .collect()
}

/// The local modes are exactly the neighbour sets in `expected` (0-based, any
/// order), each in force in exactly the topologies that give that set, with the
/// given cover, and `mode_of_topology` agrees.
fn assert_modes(
    d: &Design,
    i: usize,
    expected: &[Vec<usize>],
    cover: impl Fn(&[usize]) -> Vec<usize>,
) {
    let sd = &d.subsystems[i];
    let mut got: Vec<Vec<usize>> = sd.modes.iter().map(|m| m.active.clone()).collect();
    let mut want = expected.to_vec();
    got.sort();
    want.sort();
    assert_eq!(got, want, "subsystem {}: local modes", i + 1);
    for (k, m) in sd.modes.iter().enumerate() {
        assert_eq!(
            m.name,
            mode_name(&m.active),
            "subsystem {}: mode name",
            i + 1
        );
        assert_eq!(
            m.cover,
            cover(&m.active),
            "subsystem {}, mode {}: cover",
            i + 1,
            m.name
        );
        let tops: Vec<usize> = (0..d.spec.topologies.len())
            .filter(|&t| d.spec.topologies[t].neighbors[i] == m.active)
            .collect();
        assert!(
            !tops.is_empty(),
            "subsystem {}, mode {}: in no topology",
            i + 1,
            m.name
        );
        assert_eq!(
            m.topologies,
            tops,
            "subsystem {}, mode {}: topologies",
            i + 1,
            m.name
        );
        for &t in &tops {
            assert_eq!(
                sd.mode_of_topology[t],
                k,
                "subsystem {}: mode of topology {t}",
                i + 1
            );
        }
    }
    assert_eq!(sd.mode_of_topology.len(), d.spec.topologies.len());
}

fn infeasible_parts(e: &DesignError) -> (Option<usize>, String) {
    match e {
        DesignError::Infeasible { subsystem, set, .. } => (*subsystem, set.to_string()),
        other => panic!("expected DesignError::Infeasible, got {other:?}"),
    }
}
