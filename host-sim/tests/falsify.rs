//! The adversarial falsifier (`dswmpc-sim falsify`), a bounded run: on the
//! paper's examples and on a generated ring plant it finds no counterexample
//! (no violation, infeasible QP, fallback or alarm), and it does report one
//! when the nodes' QPs are capped below what they need.

use dswmpc_codegen::spec::generate::ring_spec;
use dswmpc_sim::falsify::{falsify_command, FalsifyOptions, Policy};
use std::path::PathBuf;

fn options(spec: PathBuf, starts: usize, steps: usize) -> FalsifyOptions {
    FalsifyOptions {
        spec,
        starts,
        seed: 7,
        steps,
        lookahead: 2,
        max_choices: 3,
        threads: 2,
        out: None,
        progress: false,
        max_iterations: None,
    }
}

fn example(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../examples/paper")
        .join(name)
}

#[test]
fn no_counterexample_on_the_paper_examples_and_a_ring() {
    let dir = std::env::temp_dir().join(format!("dswmpc-falsify-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let ring = dir.join("ring5.toml");
    std::fs::write(&ring, ring_spec(5)).unwrap();
    for (spec, starts) in [
        (example("example1.toml"), 4),
        (example("example2.toml"), 4),
        (example("example3.toml"), 4),
        (ring, 2),
    ] {
        let r = falsify_command(&options(spec.clone(), starts, 24))
            .unwrap_or_else(|e| panic!("{}: {}", spec.display(), e.message()));
        let what = format!("{}:\n{}", spec.display(), r.lines());
        assert!(r.guarantees_hold(), "{what}");
        assert_eq!(r.runs, Policy::ALL.len() * starts, "{what}");
        // the stability witness judged every switch, the costly policy's too
        assert!(
            r.stability.holds() && r.stability.jumps_checked >= r.switches,
            "{what}"
        );
        // the earliest policy switches whenever the dwell time allows
        assert!(r.switches >= starts * 24 / 6, "{what}");
        assert!(r.branches > 0 && r.qps_judged > 0, "{what}");
        assert!(r.min_depth > 0.0 && r.min_depth.is_finite(), "{what}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_capped_qp_is_reported_as_a_counterexample_with_its_replay_files() {
    let out = std::env::temp_dir().join(format!("dswmpc-falsify-cap-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let mut o = options(example("example1.toml"), 2, 12);
    o.max_iterations = Some(0);
    o.out = Some(out.clone());
    let r = falsify_command(&o).unwrap();
    assert!(!r.guarantees_hold(), "{}", r.lines());
    assert!(r.fallbacks > 0, "{}", r.lines());
    let c = &r.counterexamples[0];
    assert_eq!((c.start, c.policy), (0, Policy::Greedy));
    let dir = out.join("counterexamples").join("start-0-greedy");
    let x0 = std::fs::read_to_string(dir.join("x0.csv")).unwrap();
    let sw = std::fs::read_to_string(dir.join("switching.csv")).unwrap();
    assert_eq!(x0, c.x0_csv);
    assert!(sw.starts_with("t,mode"), "{sw}");
    assert!(out.join("falsify.json").is_file());
    let _ = std::fs::remove_dir_all(&out);
}
