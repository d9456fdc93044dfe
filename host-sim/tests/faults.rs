//! The fault campaign's guarantees that hold: duplicated frames of every kind
//! and lost or corrupted Replan samples keep every constraint (the counters
//! reject repetitions; a re-plan finishes at the next tick), single lost
//! frames of every kind are recovered (docs/notes.md, "Single faults"), and
//! losses in a row, beyond those rules, are seen to break constraints.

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
fn one_percent_losses_are_recovered_and_thirty_percent_are_seen_to_break_constraints() {
    let o = options(
        vec![Target::Actuation, Target::Reference, Target::All],
        vec![Fault::Drop],
        vec![0.0, 0.01, 0.3],
    );
    let r = faults_command(&o).expect("campaign");
    println!("{}", r.lines());
    let cell = |t: Target, rate: f64| {
        r.cells
            .iter()
            .find(|c| c.target == t && c.rate == rate)
            .expect("cell")
    };
    for t in [Target::Actuation, Target::Reference, Target::All] {
        let c = cell(t, 0.0);
        assert_eq!(
            c.violations + c.missing_inputs,
            0,
            "rate 0 is the fault-free loop"
        );
        // at 1 % the losses are single faults (docs/notes.md, "Single faults")
        let c = cell(t, 0.01);
        assert!(c.frames_hit > 0, "{t:?}: no frame lost");
        assert_eq!(c.violations, 0, "{t:?} at 1 %");
    }
    // the plant replaced the lost inputs from the packets
    assert!(cell(Target::Actuation, 0.01).missing_inputs > 0);
    // 30 % of every frame: faults in a row, beyond the single-fault rules;
    // the campaign must be able to see what they break
    assert!(cell(Target::All, 0.3).violations > 0);
}

/// `faults --single` on Example 1 (its x0 and switching signal, 15 steps):
/// one run per frame of the clean run and fault (lost, late), each with
/// exactly that frame. The frame counts are the protocol's (docs/frames.md),
/// and no single lost or late frame of any kind breaks a constraint, leaves
/// a QP infeasible or raises an alarm (docs/notes.md, "Single faults"). A
/// lost Actuation shows as the plant's replacement in its tick, and the
/// loop is Optimal again from the next.
#[test]
fn no_single_lost_or_late_frame_breaks_a_constraint() {
    use dswmpc_sim::faults::single::{single_command, Fault, OneLossBus, KINDS};
    let spec_path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../examples/paper/example1.toml");
    let steps = 15;
    let r = single_command(&spec_path, steps, 1, false).expect("single faults");
    println!("{}", r.lines());
    let (m, n) = (4, 5);
    let spec = dswmpc_codegen::spec::read_spec(&spec_path).unwrap();
    let signal = dswmpc_sim::signal::Signal::from_spec(&spec, steps)
        .unwrap()
        .unwrap();
    let switches = signal.switches().len() - 1;
    // Sync, Measurement, Actuation, Reference (with the start plan), Replan;
    // each lost, then late
    let per_kind = [steps, m * steps, m * steps, m * steps + m * n, m * switches];
    let runs: Vec<usize> = r.rows.iter().map(|k| k.runs).collect();
    let want: Vec<usize> = per_kind.iter().flat_map(|&c| [c, c]).collect();
    assert_eq!(runs, want);
    assert_eq!(r.rows.len(), 2 * KINDS.len());
    assert!(r.rows.iter().all(|k| k.runs_alarmed == 0), "an alarm");
    assert!(r.guarantees_hold(), "a violation or an infeasible QP");
    // beside them, every node restarted before every tick but the first:
    // away from the switches each rejoins (but before the last tick, which
    // has none after it) and nothing is alarmed; by a switch (the switch
    // tick and the tick before) it is reported, not covered
    assert_eq!(r.restarts.len(), 2);
    assert_eq!(r.restarts[0].runs + r.restarts[1].runs, (steps - 1) * m);
    let by_switch = (1..steps)
        .filter(|&t| {
            let at = |t: usize| t < steps && signal.at(t) != signal.at(t - 1);
            at(t) || at(t + 1)
        })
        .count();
    assert_eq!(r.restarts[1].runs, by_switch * m);
    assert_eq!(r.restarts[0].runs_alarmed, 0, "an alarm after a restart");
    assert_eq!(r.replanned_all, 0, "a restart of every node");
    assert!(
        r.rejoin_due > 0 && r.rejoined == r.rejoin_due,
        "{} of {}",
        r.rejoined,
        r.rejoin_due
    );
    // one lost Actuation (node 2's at tick 3), run again alone
    let v = dswmpc_codegen::design_and_verify(&spec, &dswmpc_codegen::design::NoProgress).unwrap();
    let arena = bumpalo::Bump::new();
    let tables = v.lowered.plant.tables_in::<f32>(&arena);
    let x0: Vec<_> = spec
        .subsystems
        .iter()
        .map(|s| s.x0.clone().unwrap())
        .collect();
    let plan = dswmpc_host::startup::plan(tables, signal.at(0), &x0, tables.dwell_time).unwrap();
    let plant = dswmpc_sim::plant::Plant::new(&spec);
    let k = KINDS
        .iter()
        .position(|&k| k == dswmpc_sim::faults::Target::Actuation)
        .unwrap();
    let mut bus = OneLossBus::with_fault(KINDS[k], Some(3 * m as u64 + 1), Fault::Lost);
    let run = dswmpc_sim::sim::run_nodes(
        "dswmpc",
        dswmpc_sim::sim::LoopSetup {
            tables,
            plant: &plant,
            signal: &signal,
            x0: &x0,
            start: Some(&plan),
        },
        &mut bus,
        None,
    )
    .unwrap();
    assert_eq!(bus.lost, Some(0x101));
    let status = |t: usize, i: usize| {
        run.rows
            .iter()
            .find(|r| r.t == t && r.subsystem == i)
            .map(|r| r.status)
            .unwrap()
    };
    use dswmpc_sim::record::RowStatus;
    assert_eq!(status(3, 1), RowStatus::NoActuation);
    for t in 4..steps {
        for i in 0..m {
            assert_eq!(
                status(t, i),
                RowStatus::Optimal,
                "t {t} subsystem {}",
                i + 1
            );
        }
    }
    assert_eq!(
        dswmpc_sim::output::summarize(&run, &plant, 100).violations,
        0
    );
}

/// Lemma 5 (docs/notes.md, "A restarted node"): node 2 of Example 1
/// restarted before tick 3 (away from a switch) rejoins from the plant's
/// windows at tick 4 and solves the QP it would have solved after a lost
/// Actuation at tick 3, so the closed loop is the one of that lost
/// Actuation: every state agrees to rounding (the warm starts differ, the
/// optimum does not). Restarted before the switch tick 5, it finishes that
/// re-plan at tick 6 from the nearest point of T, and every node is
/// Optimal from tick 7 on with no alarm and no restart of the others.
#[test]
fn a_restarted_node_rejoins_as_after_a_lost_actuation() {
    use dswmpc_sim::bus::InProcessBus;
    use dswmpc_sim::faults::single::{Fault, OneLossBus, KINDS};
    use dswmpc_sim::record::RowStatus;
    let spec_path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../examples/paper/example1.toml");
    let (steps, m) = (15, 4);
    let spec = dswmpc_codegen::spec::read_spec(&spec_path).unwrap();
    let signal = dswmpc_sim::signal::Signal::from_spec(&spec, steps)
        .unwrap()
        .unwrap();
    assert_eq!((signal.at(4), signal.at(5)), (0, 1), "the switch at tick 5");
    let v = dswmpc_codegen::design_and_verify(&spec, &dswmpc_codegen::design::NoProgress).unwrap();
    let arena = bumpalo::Bump::new();
    let tables = v.lowered.plant.tables_in::<f32>(&arena);
    let x0: Vec<_> = spec
        .subsystems
        .iter()
        .map(|s| s.x0.clone().unwrap())
        .collect();
    let plan = dswmpc_host::startup::plan(tables, signal.at(0), &x0, tables.dwell_time).unwrap();
    let plant = dswmpc_sim::plant::Plant::new(&spec);
    let restarted = |tick: usize| {
        let mut lp = dswmpc_sim::sim::NodeLoop::new(
            "dswmpc",
            tables,
            &plant,
            &x0,
            Some(&plan),
            dswmpc_kernel::controller::Settings::default(),
        )
        .unwrap();
        let mut bus = InProcessBus::new();
        for t in 0..steps {
            if t == tick {
                lp.restart_node(1).unwrap();
            }
            lp.step(signal.at(t), &mut bus, &mut None).unwrap();
        }
        let stats: Vec<_> = (0..m).map(|i| lp.node(i).unwrap().stats()).collect();
        (lp.finish(), stats)
    };
    let status = |run: &dswmpc_sim::record::Run, t: usize, i: usize| {
        run.rows
            .iter()
            .find(|r| r.t == t && r.subsystem == i)
            .map(|r| r.status)
            .unwrap()
    };
    // away from a switch: as after a lost Actuation of node 2 at tick 3
    let (run, stats) = restarted(3);
    assert_eq!(stats[1].rejoins, 1);
    assert!(
        stats.iter().all(|s| s.restarts == 0),
        "a restart of every node"
    );
    let k = KINDS
        .iter()
        .position(|&k| k == dswmpc_sim::faults::Target::Actuation)
        .unwrap();
    let mut bus = OneLossBus::with_fault(KINDS[k], Some(3 * m as u64 + 1), Fault::Lost);
    let lost = dswmpc_sim::sim::run_nodes(
        "dswmpc",
        dswmpc_sim::sim::LoopSetup {
            tables,
            plant: &plant,
            signal: &signal,
            x0: &x0,
            start: Some(&plan),
        },
        &mut bus,
        None,
    )
    .unwrap();
    assert_eq!(bus.lost, Some(0x101));
    assert_eq!(status(&run, 3, 1), RowStatus::NoActuation);
    let mut worst = 0f64;
    for (a, b) in run.rows.iter().zip(&lost.rows) {
        assert_eq!((a.t, a.subsystem), (b.t, b.subsystem));
        if a.t > 3 {
            assert_eq!(
                a.status,
                RowStatus::Optimal,
                "t {} subsystem {}",
                a.t,
                a.subsystem + 1
            );
        }
        for (x, y) in a.x.iter().zip(&b.x) {
            worst = worst.max((x - y).abs());
        }
    }
    assert!(
        worst < 1e-5,
        "the restarted run left the lost-Actuation run by {worst:e}"
    );
    // before the switch tick: the re-plan of tick 5 finished at tick 6
    let (run, stats) = restarted(5);
    assert_eq!(stats[1].rejoins, 1);
    assert!(stats.iter().all(|s| s.restarts == 0 && s.replans_late <= 1));
    for t in 7..steps {
        for i in 0..m {
            assert_eq!(
                status(&run, t, i),
                RowStatus::Optimal,
                "t {t} subsystem {}",
                i + 1
            );
        }
    }
    assert!(run.rows.iter().all(|r| r.alarm == 0), "an alarm");
    assert_eq!(
        dswmpc_sim::output::summarize(&run, &plant, 100).violations,
        0
    );
}
