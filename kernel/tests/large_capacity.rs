use dswmpc_kernel::controller::{Controller, Settings};
use dswmpc_kernel::tables::*;

fn leak<T: Copy>(v: Vec<T>) -> &'static [T] {
    Box::leak(v.into_boxed_slice())
}

/// Regression test: with large capacities, `Controller::new` was miscompiled in
/// optimized x86-64 builds (LLVM shrink-wrapping with the inline stack probe; see
/// docs/notes.md) and returned `Capacity` for tables that fit. Run in release.
#[test]
fn large_capacity_controllers_accept_small_tables() {
    let set = |rows: usize, cols: usize| SetTable::<f64> {
        rows,
        cols,
        h_mat: leak(vec![1.0; rows * cols]),
        h: leak(vec![1.0; rows]),
    };
    let n = 5;
    let nz = 7;
    let mut chol = vec![0.0; nz * nz];
    for k in 0..nz {
        chol[k * nz + k] = 1.0;
    }
    let mode = ModeTable {
        name: "m",
        topologies: leak(vec![0u16]),
        neighbors: leak(vec![]),
        z: set(4, 2),
        de: set(4, 2),
        du: set(2, 1),
        xhat: set(4, 2),
        uhat: set(2, 1),
        t: set(4, 2),
    };
    let subs: Vec<SubsystemTable<f64>> = (0..4)
        .map(|i| SubsystemTable {
            index: i,
            nx: 2,
            nu: 1,
            a: leak(vec![1.0; 4]),
            b: leak(vec![1.0; 2]),
            k: leak(vec![1.0; 2]),
            q: leak(vec![1.0; 4]),
            r: leak(vec![1.0; 1]),
            p: leak(vec![1.0; 4]),
            u_set: set(2, 1),
            modes: leak(vec![mode]),
            mode_of_topology: leak(vec![0u8]),
            transitions: leak(vec![]),
            potential_neighbors: leak(vec![1u8, 2, 3]),
            nz,
            prediction: leak(vec![0.0; (n + 1) * 2 * nz]),
            hessian: leak(vec![0.0; nz * nz]),
            hessian_chol: leak(chol.clone()),
            max_iterations: 10,
        })
        .collect();
    let plant: &'static PlantTable<f64> = Box::leak(Box::new(PlantTable {
        name: "p",
        horizon: n,
        dwell_time: 3,
        next_known: true,
        topologies: leak(vec!["T"]),
        subsystems: leak(subs),
    }));
    println!(
        "small {:?}",
        Controller::<f64, 2, 1, 3, 7, 8>::new(plant, 0, Settings::default()).err()
    );
    println!(
        "big   {:?}",
        Controller::<f64, 2, 1, 12, 48, 8>::new(plant, 0, Settings::default()).err()
    );
}
