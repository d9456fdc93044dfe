//! The coordinated start-up plan (`dswmpc_host::startup`), checked against the
//! spec's model and the design's sets, independently of the tables the
//! planner reads: the coupled nominal model of the topology in force, the
//! tube around x(0), the tightened sets and the terminal sets from the dwell
//! time on. And from far outside, no plan.

use dswmpc_host::startup::{plan, StartError};
use dswmpc_sim::app::{prepare, Kind, Prepared, RunOptions};
use nalgebra::DVector;
use std::path::PathBuf;

fn example(name: &str) -> Prepared {
    let o = RunOptions {
        spec: PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../examples/paper")
            .join(name),
        controllers: vec![Kind::Dswmpc],
        switching: None,
        x0: None,
        steps: 15,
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
fn the_plan_is_a_coupled_nominal_trajectory_inside_the_designed_sets() {
    for name in ["example1.toml", "example2.toml", "example3.toml"] {
        let p = example(name);
        let data = &p.lowered.plant;
        let arena = bumpalo::Bump::new();
        let tables = data.tables_in::<f64>(&arena);
        let topology = p.signal.at(0);
        let d = p.spec.dwell_time;
        let n = p.spec.horizon;
        let sp = plan(tables, topology, &p.x0, d).unwrap_or_else(|e| panic!("{name}: {e}"));
        for (i, s) in p.spec.subsystems.iter().enumerate() {
            let sd = &p.design.subsystems[i];
            let mode = &sd.modes[sd.mode_of_topology[topology]];
            let x = |j: usize, k: usize| DVector::from_vec(sp.x[j][k].clone());
            let u = |j: usize, k: usize| DVector::from_vec(sp.u[j][k].clone());
            let x0: Vec<f64> = (&p.x0[i] - x(i, 0)).iter().copied().collect();
            assert!(
                mode.z.contains_point(&x0, 1e-9),
                "{name} {i}: x(0) - x~(0) not in Z"
            );
            for k in 0..n {
                let mut next = &s.a * x(i, k) + &s.b * u(i, k);
                for &j in &p.spec.topologies[topology].neighbors[i] {
                    let c = p.spec.coupling(i, j).expect("coupling");
                    next += &c.a * x(j, k) + &c.b * u(j, k);
                }
                assert!((next - x(i, k + 1)).amax() < 1e-7, "{name} {i} {k}: model");
                assert!(
                    mode.xhat.contains_point(&sp.x[i][k], 1e-9),
                    "{name} {i} {k}: X^"
                );
                assert!(
                    mode.uhat.contains_point(&sp.u[i][k], 1e-9),
                    "{name} {i} {k}: U^"
                );
            }
            for k in d..=n {
                assert!(
                    mode.t.contains_point(&sp.x[i][k], 1e-9),
                    "{name} {i} {k}: T"
                );
            }
        }
    }
}

#[test]
fn no_plan_from_outside_the_start_set() {
    let p = example("example1.toml");
    let data = &p.lowered.plant;
    let arena = bumpalo::Bump::new();
    let tables = data.tables_in::<f64>(&arena);
    // every state at its upper bound: the unstable subsystems cannot be
    // brought into their terminal sets in time
    let far: Vec<DVector<f64>> = p
        .spec
        .subsystems
        .iter()
        .map(|s| DVector::from_vec(s.x.bounding_box().1))
        .collect();
    assert_eq!(
        plan(tables, 0, &far, p.spec.dwell_time),
        Err(StartError::Infeasible)
    );
    assert_eq!(plan(tables, 99, &p.x0, 3), Err(StartError::BadInput));
}
