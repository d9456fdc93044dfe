//! The stability witness (`dswmpc_sim::stability`, docs/notes.md "Stability:
//! what is proved") on closed loops of Example 1: every checked tick keeps
//! the decrease between switches and the jump bound at a switch, the checks
//! run at every tick of a fault-free run, and each check fails when the
//! witness weighs the plans with weights that break its lemma (R x 100 for
//! the decrease, P / 20 for the jump bound).

use dswmpc_codegen::spec::read_spec;
use dswmpc_host::data::PlantData;
use dswmpc_sim::bus::InProcessBus;
use dswmpc_sim::plant::Plant;
use dswmpc_sim::signal::Signal;
use dswmpc_sim::stability::Stability;
use nalgebra::DVector;
use std::path::PathBuf;

struct Example {
    spec: dswmpc_codegen::spec::Spec,
    data: PlantData,
    x0: Vec<DVector<f64>>,
    dwell: dswmpc_codegen::verify::dwell::DwellCertificate,
}

fn example1() -> Example {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../examples/paper/example1.toml");
    let spec = read_spec(&path).unwrap();
    let v = dswmpc_codegen::design_and_verify(&spec, &dswmpc_codegen::design::NoProgress).unwrap();
    let x0 = spec
        .subsystems
        .iter()
        .map(|s| s.x0.clone().unwrap())
        .collect();
    Example {
        dwell: v.dwell.expect("the certificate of Example 1"),
        data: v.lowered.plant,
        spec,
        x0,
    }
}

/// The witness of a closed loop of `data` under `signal` (f32 nodes, the
/// start plan from the spec's x0).
fn witness(e: &Example, data: &PlantData, signal: &Signal) -> Stability {
    witness_on(e, data, signal, &mut InProcessBus::new())
}

fn witness_on(
    e: &Example,
    data: &PlantData,
    signal: &Signal,
    bus: &mut dyn dswmpc_sim::bus::Bus,
) -> Stability {
    let arena = bumpalo::Bump::new();
    let tables = data.tables_in::<f32>(&arena);
    let plan = dswmpc_host::startup::plan(tables, signal.at(0), &e.x0, tables.dwell_time)
        .expect("the example's x0 has a start plan");
    let run = dswmpc_sim::sim::run_nodes(
        "dswmpc",
        dswmpc_sim::sim::LoopSetup {
            tables,
            plant: &Plant::new(&e.spec),
            signal,
            x0: &e.x0,
            start: Some(&plan),
        },
        bus,
        None,
    )
    .unwrap();
    run.stability.expect("an in-process run has the witness")
}

#[test]
fn the_witness_holds_and_fails_on_a_broken_lyapunov_inequality() {
    let e = example1();
    // the spec's signal, and random admissible ones (the first switches as
    // often as the dwell time allows)
    let mut signals = vec![Signal::from_spec(&e.spec, 30).unwrap().unwrap()];
    for (seed, p) in [(1, 1.0), (2, 0.5), (3, 0.5), (4, 0.2)] {
        signals.push(Signal::random_with(&e.spec, 30, seed, None, p));
    }
    for (k, signal) in signals.iter().enumerate() {
        let w = witness(&e, &e.data, signal);
        println!("signal {k}: {}", w.line());
        assert!(w.holds(), "signal {k}: {w:?}");
        let switches = signal.switches().len() - 1;
        // every tick after the first is checked, as a decrease or a jump
        assert_eq!(w.unchecked, 0, "signal {k}: {w:?}");
        assert_eq!(w.jumps_checked, switches, "signal {k}: {w:?}");
        assert_eq!(w.decrease_checked + w.jumps_checked, 29, "signal {k}");
        assert!(w.worst_decrease <= 0.0 && w.worst_jump <= 0.0, "{w:?}");
    }
    // the witness evaluates the costs with the tables' weights, the kernel
    // plans with the right ones: a wrong weight breaks the inequality a
    // lemma rests on, and that lemma's check must fail
    let scaled = |field: fn(&mut dswmpc_codegen::lower::SubsystemData) -> &mut Vec<f64>,
                  factor: f64| {
        let mut d = e.data.clone();
        for s in &mut d.subsystems {
            for v in field(s).iter_mut() {
                *v *= factor;
            }
        }
        d
    };
    let failures = |data: &PlantData| {
        signals.iter().fold((0, 0), |(d, j), s| {
            let w = witness(&e, data, s);
            (d + w.decrease_failed, j + w.jumps_failed)
        })
    };
    // R x 100: F'PF - P + Q + K'RK is no longer <= 0, and the kernel's plans
    // (optimal for the right R) no longer fall in that cost (Lemma 1)
    let (decreases, _) = failures(&scaled(|s| &mut s.r, 100.0));
    // P / 20: the re-planned trajectory's cost no longer telescopes below
    // |p|^2_P (Lemma 2)
    let (_, jumps) = failures(&scaled(|s| &mut s.p, 0.05));
    println!("R x 100: {decreases} decrease checks failed; P / 20: {jumps} jump checks failed");
    assert!(
        decreases > 0,
        "no decrease check failed with R x 100: it cannot fail"
    );
    assert!(
        jumps > 0,
        "no jump check failed with P / 20: it cannot fail"
    );
}

#[test]
fn a_lost_actuation_is_unchecked_not_failed() {
    // the plant applies u = 0 where an Actuation is lost: the tube, and with
    // it the lemmas, do not cover that tick, and the witness says so
    use dswmpc_sim::faults::{Fault, FaultyBus, Target};
    let e = example1();
    let signal = Signal::random_with(&e.spec, 30, 2, None, 0.5);
    let mut bus = FaultyBus::new(Target::Actuation, Fault::Drop, 0.05, 7);
    let w = witness_on(&e, &e.data, &signal, &mut bus);
    println!("{} Actuations lost: {}", bus.hit, w.line());
    assert!(bus.hit > 0, "no Actuation was lost");
    assert!(w.unchecked > 0, "{w:?}");
    assert!(w.holds(), "{w:?}");
}

/// Theorem 2's growth bound, V_i <= c_i |theta_i|^2 (`verify::dwell`), at
/// every tick where a node solved its QP, on closed loops of Example 1 under
/// the spec's signal and random ones (f64 nodes: the bound is for exact
/// arithmetic). The bound is computed from the sets, not from runs; the
/// largest ratio seen shows how far from tight it is.
#[test]
fn the_growth_bound_of_the_dwell_certificate_holds_on_closed_loops() {
    use dswmpc_kernel::qp::QpStatus;
    use dswmpc_kernel::real::Real;
    let e = example1();
    let arena = bumpalo::Bump::new();
    let tables = e.data.tables_in::<f64>(&arena);
    let plant = Plant::new(&e.spec);
    let mut signals = vec![Signal::from_spec(&e.spec, 30).unwrap().unwrap()];
    for seed in 1..=3 {
        signals.push(Signal::random_with(&e.spec, 30, seed, None, 0.5));
    }
    let m = tables.subsystems.len();
    let mut worst = vec![0.0f64; m];
    let mut checked = 0;
    // the same check with a bound below what the runs show: it must fail
    let mut below = 0;
    for signal in &signals {
        let plan = dswmpc_host::startup::plan(tables, signal.at(0), &e.x0, tables.dwell_time)
            .expect("the example's x0 has a start plan");
        let mut nodes = dswmpc_sim::sim::NodeLoop::new(
            "dswmpc",
            tables,
            &plant,
            &e.x0,
            Some(&plan),
            dswmpc_kernel::controller::Settings::default(),
        )
        .unwrap();
        let mut bus = InProcessBus::new();
        for t in 0..30 {
            nodes.step(signal.at(t), &mut bus, &mut None).unwrap();
            for (i, w) in worst.iter_mut().enumerate() {
                let ctl = nodes.node(i).unwrap().controller();
                let (Some(qp), Some(cost)) = (ctl.last_qp(), ctl.plan_cost()) else {
                    continue;
                };
                if qp.result.status != QpStatus::Optimal {
                    continue;
                }
                let (v, energy) = (cost.cost.to_f64(), qp.parameter_energy().to_f64());
                let bound = e.dwell.per_subsystem[i].constant * energy;
                assert!(
                    v <= bound * (1.0 + 1e-9) + 1e-12,
                    "tick {t}, subsystem {}: V = {v:.6e} > c |theta|^2 = {bound:.6e}",
                    i + 1
                );
                if energy > 1e-12 {
                    *w = w.max(v / energy);
                }
                if v > 0.1 * e.dwell.per_subsystem[i].quadratic * energy * (1.0 + 1e-9) + 1e-12 {
                    below += 1;
                }
                checked += 1;
            }
        }
    }
    for (i, w) in worst.iter().enumerate() {
        println!(
            "subsystem {}: largest V / |theta|^2 seen {w:.3}, bound c = {:.4e} (quadratic part {:.3})",
            i + 1,
            e.dwell.per_subsystem[i].constant,
            e.dwell.per_subsystem[i].quadratic
        );
    }
    assert!(checked >= 4 * 30 * m / 2, "only {checked} solves checked");
    println!("{checked} solves checked; {below} above a tenth of the quadratic part");
    assert!(
        below > 0,
        "the check cannot fail: no solve exceeds 0.1 lambda_max(M) |theta|^2"
    );
}
