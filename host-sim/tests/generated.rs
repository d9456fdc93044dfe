//! Generated plants beyond the paper's 2-state subsystems
//! (`dswmpc_codegen::spec::generate::random_spec`): 3 to 4 states, 1 to 2
//! inputs, state and input couplings, known and unknown next topologies.
//! Each is designed and verified (every check passes), its tubes are
//! template sets within the row cap, and its closed loop keeps every
//! constraint under random admissible switching and under the falsifier's
//! adversarial switching from the boundary of the start set.

use dswmpc_codegen::design::tube::TubeForm;
use dswmpc_codegen::spec::generate::{random_spec, RandomPlant};
use dswmpc_codegen::spec::parse_spec;
use dswmpc_host::capacity::HOST_CAPACITY;
use dswmpc_sim::falsify::{falsify_command, FalsifyOptions};
use dswmpc_sim::plant::Plant;
use dswmpc_sim::signal::Signal;
use nalgebra::DVector;

fn plant(seed: u64, nx: (usize, usize), nu: (usize, usize), known: bool) -> RandomPlant {
    RandomPlant {
        seed,
        subsystems: 3,
        nx,
        nu,
        next_known: known,
        ..Default::default()
    }
}

fn check_plant(shape: &RandomPlant) {
    let text = random_spec(shape);
    let name = format!("random seed {}", shape.seed);
    let spec = parse_spec(&text, &name).unwrap();
    let v = dswmpc_codegen::design_and_verify(&spec, &dswmpc_codegen::design::NoProgress)
        .unwrap_or_else(|e| panic!("{name}: {e}\n{text}"));
    assert!(v.checks.iter().all(|c| c.passed()));
    for (i, sd) in v.design.subsystems.iter().enumerate() {
        let s = &spec.subsystems[i];
        for m in &sd.modes {
            if s.nx() >= 3 {
                assert!(
                    matches!(m.z_form, TubeForm::Template { .. }),
                    "{name}: subsystem {} mode {}: {:?}",
                    i + 1,
                    m.name,
                    m.z_form
                );
                assert!(m.z.len() <= spec.design.max_tube_rows, "{} rows", m.z.len());
            }
            // the QP's rows are what the sets' rows make them
            let rows = m.z.len()
                + spec.horizon * (m.de.len() + m.du.len() + m.xhat.len() + m.uhat.len())
                + (spec.horizon + 1) * m.t.len();
            assert_eq!(m.qp_rows(spec.horizon), rows);
        }
    }
    // random admissible switching from the spec's x0, the kernel nodes in f32
    let data = &v.lowered.plant;
    let arena = bumpalo::Bump::new();
    let tables = data.tables_in::<f32>(&arena);
    let plant = Plant::new(&spec);
    let x0: Vec<DVector<f64>> = spec
        .subsystems
        .iter()
        .map(|s| s.x0.clone().unwrap())
        .collect();
    let start = dswmpc_host::startup::plan(tables, 0, &x0, tables.dwell_time)
        .unwrap_or_else(|e| panic!("{name}: no start plan from x0: {e:?}"));
    for seed in [1, 2] {
        let signal = Signal::random_with(&spec, 40, seed, Some(0), 0.5);
        let r = dswmpc_sim::scale::run::<
            f32,
            { HOST_CAPACITY.nx },
            { HOST_CAPACITY.nu },
            { HOST_CAPACITY.nb },
            { HOST_CAPACITY.nz },
            { HOST_CAPACITY.nk },
        >(tables, &plant, &signal, &x0, &start, 1)
        .unwrap();
        assert_eq!(r.violations, 0, "{name}, signal {seed}: {r:?}");
        assert_eq!(r.fallbacks, 0, "{name}, signal {seed}: {r:?}");
        assert!(
            r.max_iterations
                <= data
                    .subsystems
                    .iter()
                    .map(|s| s.max_iterations)
                    .max()
                    .unwrap()
        );
    }
    // adversarial switching from the start set's boundary
    let dir = std::env::temp_dir().join(format!(
        "dswmpc-generated-{}-{}",
        shape.seed,
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("plant.toml");
    std::fs::write(&path, &text).unwrap();
    let r = falsify_command(&FalsifyOptions {
        spec: path,
        starts: 2,
        seed: 3,
        steps: 16,
        lookahead: 2,
        max_choices: 3,
        threads: 2,
        out: None,
        progress: false,
        max_iterations: None,
    })
    .unwrap_or_else(|e| panic!("{name}: {}", e.message()));
    assert!(r.guarantees_hold(), "{name}:\n{}", r.lines());
    // the stability witness ran (guarantees_hold includes it)
    assert!(r.stability.decrease_checked > 0, "{name}:\n{}", r.lines());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn three_state_subsystems_with_input_couplings() {
    check_plant(&plant(1, (3, 3), (1, 2), true));
}

#[test]
fn four_state_subsystems_with_two_inputs() {
    check_plant(&plant(2, (4, 4), (2, 2), true));
}

#[test]
fn mixed_sizes_with_an_unknown_next_topology() {
    check_plant(&plant(3, (2, 4), (1, 2), false));
}
