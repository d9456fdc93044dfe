//! Regression test: with large capacities, `Controller::new` was miscompiled in
//! optimized x86-64 builds (LLVM shrink-wrapping with the inline stack probe;
//! see docs/notes.md) and returned `Capacity` for tables that fit. The test
//! command runs it in release, where the miscompilation showed.

use dswmpc_kernel::controller::{Controller, Settings};
use dswmpc_kernel::node::Node;
use dswmpc_kernel::tables::*;

const N: usize = 5;
const NZ: usize = 7;

/// Small valid tables (4 subsystems of 2 states and 1 input, each with 3
/// potential neighbours), built on the stack of the caller.
fn with_tables<R>(f: impl FnOnce(&PlantTable<'_, f64>) -> R) -> R {
    let ones = [1.0; 64];
    let zeros = [0.0; (N + 1) * 2 * NZ];
    let mut chol = [0.0; NZ * NZ];
    for k in 0..NZ {
        chol[k * NZ + k] = 1.0;
    }
    let set = |rows: usize, cols: usize| SetTable::<f64> {
        rows,
        cols,
        h_mat: &ones[..rows * cols],
        h: &ones[..rows],
        pairs: 0,
    };
    let modes = [ModeTable {
        name: "m",
        neighbors: &[],
        z: set(4, 2),
        de: set(4, 2),
        du: set(2, 1),
        xhat: set(4, 2),
        uhat: set(2, 1),
        t: set(4, 2),
        row_norms: &[],
        origin_ball: [-1.0; 6],
    }];
    let sub = |i: usize| SubsystemTable {
        index: i,
        nx: 2,
        nu: 1,
        a: &ones[..4],
        b: &ones[..2],
        k: &ones[..2],
        q: &ones[..4],
        r: &ones[..1],
        p: &ones[..4],
        x_set: set(4, 2),
        u_set: set(2, 1),
        modes: &modes,
        mode_of_topology: &[0u8],
        transitions: &[],
        potential_neighbors: &[1u8, 2, 3],
        replan_hood: &[0u8, 1, 2, 3],
        nz: NZ,
        prediction: &zeros,
        hessian: &zeros[..NZ * NZ],
        hessian_chol: &chol,
        f_map: &zeros[..NZ * N * 2],
        max_iterations: 10,
    };
    let subs = [sub(0), sub(1), sub(2), sub(3)];
    let plant = PlantTable {
        name: "p",
        digest: dswmpc_kernel::tables::TablesDigest::default(),
        horizon: N,
        dwell_time: 3,
        next_known: true,
        topology_count: 1,
        topology_names: &["T"],
        subsystems: &subs,
        switching: &[],
    };
    f(&plant)
}

#[test]
fn large_capacity_controllers_accept_small_tables() {
    with_tables(|plant| {
        assert_eq!(
            plant.capacity(),
            Capacity {
                nx: 2,
                nu: 1,
                nb: 3,
                nz: 7,
                nk: 6,
                nh: 4
            }
        );
        for i in 0..4 {
            let exact = Controller::<'_, f64, 2, 1, 3, 7, 8>::new(plant, i, Settings::default());
            assert!(
                exact.is_ok(),
                "exact capacities, subsystem {i}: {:?}",
                exact.err()
            );
            let big = Controller::<'_, f64, 2, 1, 12, 48, 8>::new(plant, i, Settings::default());
            assert!(
                big.is_ok(),
                "large capacities, subsystem {i}: {:?}",
                big.err()
            );
            let host = Node::<'_, f64, 6, 3, 12, 48, 24, 128>::new(plant, i, Settings::default());
            assert!(
                host.is_ok(),
                "host node capacities, subsystem {i}: {:?}",
                host.err()
            );
        }
        // and the check still refuses what does not fit
        let small = Controller::<'_, f64, 2, 1, 2, 7, 8>::new(plant, 0, Settings::default());
        assert!(matches!(
            small.err(),
            Some(dswmpc_kernel::controller::SetupError::Capacity)
        ));
        assert!(!plant.fits(Capacity {
            nx: 2,
            nu: 1,
            nb: 2,
            nz: 7,
            nk: 8,
            nh: 4
        }));
    });
}
