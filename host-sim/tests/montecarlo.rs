//! Guarantee runs in the test suite: 1,000 closed loops per paper example with
//! random admissible switching signals (switching as often as the dwell time
//! allows in a third of them) and random initial states from the start set
//! (on Examples 1 and 3 and in the f64 run, every other one pushed out to the
//! boundary of the start set, `--boundary`).
//! Every constraint must hold, every QP be feasible and solved (no fallback),
//! and every run converge. (The 10,000-run campaigns of the README are
//! `scripts/montecarlo.sh`.)

use dswmpc_sim::montecarlo::{montecarlo_command, McOptions, CONVERGED};
use std::path::PathBuf;

fn campaign(name: &str, runs: usize, f64: bool, boundary: bool) {
    let o = McOptions {
        spec: PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../examples/paper")
            .join(name),
        runs,
        seed: 20261215,
        steps: 30,
        f64,
        threads: 2,
        out: None,
        progress: false,
        boundary,
        max_iterations: None,
    };
    let r = montecarlo_command(&o).unwrap_or_else(|e| panic!("{name}: {}", e.message()));
    println!("{}", r.lines());
    assert_eq!(r.runs, runs);
    assert!(
        r.switches > runs,
        "{name}: too few switches to test anything"
    );
    assert_eq!(r.violations, 0, "{name}: {:?}", r.failures.first());
    assert_eq!(r.infeasible, 0, "{name}: {:?}", r.failures.first());
    assert_eq!(r.fallbacks, 0, "{name}: {:?}", r.failures.first());
    assert_eq!(
        r.converged, runs,
        "{name}: largest final norm {}",
        r.max_final_norm
    );
    assert!(r.max_final_norm < CONVERGED);
    assert!(r.max_iterations <= r.iteration_bound);
    assert_eq!((r.cap, r.cap_hits), (r.iteration_bound, 0), "{name}");
    // the stability witness: Lemma 1 at every tick between switches, Lemma 2
    // at every switch (docs/notes.md), and no tick left unchecked
    let w = &r.stability;
    assert!(w.holds(), "{name}: {}", w.line());
    assert_eq!(w.jumps_checked, r.switches, "{name}: {}", w.line());
    assert_eq!(
        w.decrease_checked + w.jumps_checked,
        runs * (30 - 1),
        "{name}: {}",
        w.line()
    );
    assert_eq!(w.unchecked, 0, "{name}: {}", w.line());
}

#[test]
fn example1_guarantee_runs() {
    campaign("example1.toml", 1000, false, true);
}

#[test]
fn example2_guarantee_runs() {
    campaign("example2.toml", 1000, false, false);
}

#[test]
fn example3_guarantee_runs() {
    campaign("example3.toml", 1000, false, true);
}

#[test]
fn example2_guarantee_runs_f64() {
    campaign("example2.toml", 300, true, true);
}

/// The report does not depend on the number of threads.
#[test]
fn a_campaign_is_deterministic() {
    let mk = |threads| McOptions {
        spec: PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../examples/paper/example1.toml"),
        runs: 40,
        seed: 7,
        steps: 20,
        f64: false,
        threads,
        out: None,
        progress: false,
        boundary: false,
        max_iterations: None,
    };
    let a = montecarlo_command(&mk(1)).unwrap();
    let b = montecarlo_command(&mk(2)).unwrap();
    assert_eq!(
        (a.x0_draws, a.switches, a.max_final_norm.to_bits()),
        (b.x0_draws, b.switches, b.max_final_norm.to_bits())
    );
}

/// A cap forced below the bound is hit and costs closed-loop performance,
/// never a constraint: past it the node applies its previous plan shifted
/// (the same runs as at the bound: the same seed).
#[test]
fn a_forced_cap_is_hit_and_keeps_the_constraints() {
    let mk = |max_iterations| McOptions {
        spec: PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../examples/paper/example1.toml"),
        runs: 40,
        seed: 11,
        steps: 20,
        f64: false,
        threads: 2,
        out: None,
        progress: false,
        boundary: false,
        max_iterations,
    };
    let free = montecarlo_command(&mk(None)).unwrap();
    let capped = montecarlo_command(&mk(Some(2))).unwrap();
    println!("{}\n{}", free.lines(), capped.lines());
    assert_eq!((free.cap_hits, free.fallbacks), (0, 0));
    assert_eq!(capped.cap, 2);
    assert!(capped.cap_hits > 0, "a cap of 2 was never hit");
    assert!(capped.fallbacks > 0);
    assert_eq!((capped.violations, capped.infeasible), (0, 0));
    assert!(capped.guarantees_hold());
    assert!(capped.sse > free.sse, "{} vs {}", capped.sse, free.sse);
}
