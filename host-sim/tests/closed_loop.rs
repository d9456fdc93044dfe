//! The closed loop of the simulator on the paper's examples: the nodes talk
//! only through frames on the in-process bus; constraints hold, every QP is
//! solved within the tables' iteration bound, and the state converges.

use dswmpc_sim::app::{prepare, run_one, Kind, Prepared, RunOptions, RunSinks};
use dswmpc_sim::output::summarize;
use dswmpc_sim::plant::Plant;
use std::path::PathBuf;

fn example(name: &str, steps: usize) -> Prepared {
    let spec = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../examples/paper")
        .join(name);
    let o = RunOptions {
        spec,
        controllers: vec![Kind::Dswmpc],
        switching: None,
        x0: None,
        steps,
        seed: 3,
        f64: false,
        dump_qp: None,
        candump: None,
        out: std::env::temp_dir().join("unused"),
        plots: false,
        progress: false,
        bus: None,
        tables: None,
    };
    prepare(&o).unwrap_or_else(|e| panic!("{name}: {}", e.message()))
}

#[test]
fn example1_all_controllers_hold_constraints_and_converge() {
    let p = example("example1.toml", 15);
    let plant = Plant::new(&p.spec);
    for kind in Kind::ALL {
        for f64_nodes in [false, true] {
            let (run, bound) = run_one(&p, kind, f64_nodes, RunSinks::default())
                .unwrap_or_else(|e| panic!("{}: {e}", kind.name()));
            let s = summarize(&run, &plant, bound);
            println!(
                "{} (f64 {f64_nodes}): SSE {:.4}, final norm {:.2e}, max iterations {}",
                kind.name(),
                s.sse.total,
                s.final_norm,
                s.max_iterations
            );
            assert_eq!(run.rows.len(), 15 * 4);
            assert_eq!(s.violations, 0, "{}: constraint violations", kind.name());
            assert_eq!(s.infeasible, 0, "{}: infeasible QPs", kind.name());
            assert_eq!(s.fallbacks, 0, "{}: fallbacks", kind.name());
            assert!(s.max_iterations <= bound);
            assert!(s.final_norm < 0.05, "{}: no convergence", kind.name());
            // the paper's order of magnitude (Tables 2 and 3: 8.1-8.3)
            assert!(s.sse.total > 6.0 && s.sse.total < 12.0);
        }
    }
}

/// Examples 2 and 3 (next topology unknown, one tube per subsystem for all
/// its possible neighbours; Example 2 under a seeded random admissible
/// signal, Example 3 under its scripted one): DSwMPC, started on the host's
/// coupled plan, holds every constraint with no fallback and converges.
#[test]
fn examples_2_and_3_dswmpc_holds_constraints_and_converges() {
    for name in ["example2.toml", "example3.toml"] {
        let p = example(name, 15);
        let plant = Plant::new(&p.spec);
        for f64_nodes in [false, true] {
            let (run, bound) = run_one(&p, Kind::Dswmpc, f64_nodes, RunSinks::default())
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            let s = summarize(&run, &plant, bound);
            println!(
                "{name} (f64 {f64_nodes}): SSE {:.4}, final norm {:.2e}",
                s.sse.total, s.final_norm
            );
            assert_eq!(s.startup, "coordinated", "{name}");
            assert_eq!(s.violations, 0, "{name}: constraint violations");
            assert_eq!(s.infeasible, 0, "{name}: infeasible QPs");
            assert_eq!(s.fallbacks, 0, "{name}: fallbacks");
            assert!(s.final_norm < 0.05, "{name}: no convergence");
        }
    }
}

/// The design-level facts of the baselines on Examples 2 and 3.
#[test]
fn deswmpc_is_infeasible_on_example_3_and_cswmpc_needs_a_known_next_topology() {
    for (name, deswmpc_ok) in [("example2.toml", true), ("example3.toml", false)] {
        let p = example(name, 15);
        let de = run_one(&p, Kind::Deswmpc, false, RunSinks::default());
        assert_eq!(de.is_ok(), deswmpc_ok, "{name}: DeSwMPC");
        match de {
            Err(e) => assert!(e.contains("subsystem") && e.contains("infeasible"), "{e}"),
            Ok((run, bound)) => {
                // DeSwMPC cannot plan a start from the paper's x0 of Example 2
                // (its tubes cover the coupling as a disturbance): its nodes
                // start alone, subsystem 1 has no plan at first and saturates
                // its terminal-law input into U; constraints still hold
                let s = summarize(&run, &Plant::new(&p.spec), bound);
                assert_eq!(s.startup, "local");
                assert_eq!(s.violations, 0, "{name}: DeSwMPC violations");
            }
        }
        let ce = run_one(&p, Kind::Cswmpc, false, RunSinks::default());
        assert!(ce.is_err(), "{name}: CSwMPC must be refused");
    }
}

#[test]
fn the_bus_carries_every_frame_and_the_run_is_deterministic() {
    let p = example("example1.toml", 8);
    let log = std::sync::Arc::new(std::sync::Mutex::new(Vec::<u8>::new()));
    struct Shared(std::sync::Arc<std::sync::Mutex<Vec<u8>>>);
    impl std::io::Write for Shared {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    let sinks = RunSinks {
        candump: Some(Box::new(Shared(log.clone()))),
        ..RunSinks::default()
    };
    let (a, _) = run_one(&p, Kind::Dswmpc, false, sinks).expect("run");
    let (b, _) = run_one(&p, Kind::Dswmpc, false, RunSinks::default()).expect("run");
    assert_eq!(
        a.rows.iter().map(|r| r.x.clone()).collect::<Vec<_>>(),
        b.rows.iter().map(|r| r.x.clone()).collect::<Vec<_>>()
    );
    let text = String::from_utf8(log.lock().unwrap().clone()).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    // per tick: sync, 4 measurements, 4 actuations, 4 references, 4 heartbeats;
    // at t = 0 also the host's start-up plan, 4 x N references, and at each
    // switch the nodes' re-plan, one Replan frame each (its y(0))
    let n = p.spec.horizon;
    let switches = p.signal.switches().len() - 1;
    assert_eq!(switches, 1, "Example 1 switches once in 8 steps");
    assert_eq!(
        lines.len(),
        8 * 17 + 4 * n + 4 * switches,
        "{}",
        lines.len()
    );
    assert_eq!(
        lines.iter().filter(|l| l.contains(" vcan0 28")).count(),
        4 * switches
    );
    assert!(lines.iter().all(|l| l.contains(" vcan0 ")));
    assert_eq!(lines.iter().filter(|l| l.contains(" 080#")).count(), 8);
}
