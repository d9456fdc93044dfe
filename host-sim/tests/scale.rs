//! The scale runner (`dswmpc_sim::scale`) on a generated ring of 4: the same
//! closed loop on 1 and on 2 threads (bit for bit), every constraint held, no
//! fallback, convergence; and close to the same loop over the bus (which
//! rounds the references to f32 in the frames).

use dswmpc_codegen::spec::generate::ring_spec;
use dswmpc_codegen::spec::parse_spec;
use dswmpc_sim::bus::InProcessBus;
use dswmpc_sim::plant::Plant;
use dswmpc_sim::signal::Signal;
use nalgebra::DVector;

#[test]
fn a_ring_runs_the_same_on_one_and_two_threads() {
    let spec = parse_spec(&ring_spec(4), "ring-4").unwrap();
    let v = dswmpc_codegen::design_and_verify(&spec, &dswmpc_codegen::design::NoProgress).unwrap();
    let data = &v.lowered.plant;
    let arena = bumpalo::Bump::new();
    let tables = data.tables_in::<f32>(&arena);
    let plant = Plant::new(&spec);
    let x0: Vec<DVector<f64>> = spec
        .subsystems
        .iter()
        .map(|s| s.x0.clone().unwrap())
        .collect();
    let signal = Signal::random_with(&spec, 30, 5, Some(0), 1.0);
    assert!(!signal.switches().is_empty());
    let start = dswmpc_host::startup::plan(tables, 0, &x0, tables.dwell_time).unwrap();
    let one = dswmpc_sim::scale::run::<f32, 2, 1, 2, 7, 8>(tables, &plant, &signal, &x0, &start, 1)
        .unwrap();
    let two = dswmpc_sim::scale::run::<f32, 2, 1, 2, 7, 8>(tables, &plant, &signal, &x0, &start, 2)
        .unwrap();
    assert_eq!(one.final_norm.to_bits(), two.final_norm.to_bits());
    for r in [&one, &two] {
        assert_eq!((r.violations, r.fallbacks), (0, 0), "{r:?}");
        assert!(r.final_norm < 1e-3, "{r:?}");
    }
    let mut bus = InProcessBus::new();
    let run = dswmpc_sim::sim::run_nodes(
        "dswmpc",
        dswmpc_sim::sim::LoopSetup {
            tables,
            plant: &plant,
            signal: &signal,
            x0: &x0,
            start: Some(&start),
        },
        &mut bus,
        None,
    )
    .unwrap();
    let bus_final = run
        .final_x
        .iter()
        .flatten()
        .fold(0.0f64, |a, v| a.max(v.abs()));
    assert!(
        (bus_final - one.final_norm).abs() < 1e-4,
        "{bus_final} vs {}",
        one.final_norm
    );
}
