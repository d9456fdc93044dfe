//! The fault campaign's guarantees that hold: duplicated frames of every kind
//! and lost or corrupted Replan samples keep every constraint (the counters
//! reject repetitions; an incomplete re-plan falls back on the shifted plan),
//! while a lost input (u = 0) is outside the fault model and does break
//! constraints on this plant (the campaign must be able to see that).

use dswmpc_sim::faults::{faults_command, Fault, FaultOptions, Target};
use std::path::PathBuf;

fn options(targets: Vec<Target>, faults: Vec<Fault>, rates: Vec<f64>) -> FaultOptions {
    FaultOptions {
        spec: PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../examples/paper/example1.toml"),
        runs: 12,
        seed: 2026,
        steps: 30,
        rates,
        targets,
        faults,
        threads: 2,
        progress: false,
    }
}

#[test]
fn duplicates_and_replan_losses_keep_every_constraint() {
    let o = options(
        vec![Target::All, Target::Replan],
        vec![Fault::Duplicate, Fault::Drop, Fault::Corrupt],
        vec![0.2],
    );
    let r = faults_command(&o).expect("campaign");
    println!("{}", r.lines());
    for c in &r.cells {
        assert!(
            c.frames_hit > 0,
            "{:?} {:?}: no frame hit",
            c.target,
            c.fault
        );
        let covered = c.fault == Fault::Duplicate || c.target == Target::Replan;
        if covered {
            assert_eq!(
                c.violations, 0,
                "{:?} {:?} at {}",
                c.target, c.fault, c.rate
            );
        }
    }
    // duplicates change nothing at all: no fallback, no lost input
    let dup = r
        .cells
        .iter()
        .find(|c| c.target == Target::All && c.fault == Fault::Duplicate);
    let dup = dup.expect("cell");
    assert_eq!((dup.fallback_steps, dup.missing_inputs), (0, 0));
}

#[test]
fn lost_inputs_are_seen_to_break_constraints() {
    let o = options(vec![Target::Actuation], vec![Fault::Drop], vec![0.0, 0.3]);
    let r = faults_command(&o).expect("campaign");
    println!("{}", r.lines());
    assert_eq!(
        r.cells[0].violations + r.cells[0].missing_inputs,
        0,
        "rate 0 is the fault-free loop"
    );
    assert!(
        r.cells[1].missing_inputs > 0 && r.cells[1].violations > 0,
        "{:?}",
        r.cells[1]
    );
}

/// `faults --single` on Example 1 (its x0 and switching signal, 15 steps):
/// one run per frame of the clean run, each losing exactly that frame. The
/// frame counts are the protocol's (docs/frames.md), every run lost one
/// frame, and the first violating loss it lists breaks a constraint when
/// run again alone: the table measures the single-fault gaps of docs/bus.md.
#[test]
fn single_losses_run_once_per_frame_and_their_violations_reproduce() {
    use dswmpc_sim::faults::single::{single_command, OneLossBus, KINDS};
    let spec_path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../examples/paper/example1.toml");
    let steps = 15;
    let r = single_command(&spec_path, steps, 1, false).expect("single losses");
    println!("{}", r.lines());
    let (m, n) = (4, 5);
    let spec = dswmpc_codegen::spec::read_spec(&spec_path).unwrap();
    let signal = dswmpc_sim::signal::Signal::from_spec(&spec, steps)
        .unwrap()
        .unwrap();
    let switches = signal.switches().len() - 1;
    let runs: Vec<usize> = r.rows.iter().map(|k| k.runs).collect();
    // Sync, Measurement, Actuation, Reference (with the start plan), Replan
    assert_eq!(
        runs,
        vec![
            steps,
            m * steps,
            m * steps,
            m * steps + m * n,
            m * n * switches
        ]
    );
    assert_eq!(r.rows.len(), KINDS.len());
    // a listed violation reproduces
    let Some((k, row)) = r
        .rows
        .iter()
        .enumerate()
        .find(|(_, row)| !row.violating.is_empty())
    else {
        assert!(r.guarantees_hold());
        return;
    };
    let (index, id) = row.violating[0];
    let v = dswmpc_codegen::design_and_verify(&spec, &dswmpc_codegen::design::NoProgress).unwrap();
    let arena = bumpalo::Bump::new();
    let tables = v.lowered.plant.tables_in::<f32>(&arena);
    let x0: Vec<_> = spec
        .subsystems
        .iter()
        .map(|s| s.x0.clone().unwrap())
        .collect();
    let plan = dswmpc_codegen::startup::plan(tables, signal.at(0), &x0, tables.dwell_time).unwrap();
    let plant = dswmpc_sim::plant::Plant::new(&spec);
    let mut bus = OneLossBus::new(KINDS[k], Some(index));
    let run = dswmpc_sim::sim::run_nodes(
        "dswmpc",
        tables,
        &plant,
        &signal,
        &x0,
        Some(&plan),
        &mut bus,
        None,
    )
    .unwrap();
    assert_eq!(bus.lost, Some(id));
    let s = dswmpc_sim::output::summarize(&run, &plant, 100);
    assert!(
        s.violations > 0,
        "the loss of {:?} frame {index} did not break a constraint again",
        KINDS[k]
    );
    assert!(!r.guarantees_hold());
}
