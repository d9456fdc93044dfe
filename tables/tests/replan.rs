//! The re-plan from one frame per node (`dswmpc_kernel::replan`): every
//! station that runs it holds the same y bit for bit. Node i runs it over its
//! own tables (`NODES_F32[i]`: its sources by their model), the coordinator
//! over the whole plant's; for every topology of Example 1 and y(0) drawn
//! at random, each node's y_j(l) of itself and of every potential neighbour
//! is the coordinator's, to the bit, and a source whose frame is missing
//! leaves exactly the samples it determines unknown.

use dswmpc_kernel::linalg::matvec;
use dswmpc_kernel::replan::Sources;
use dswmpc_kernel::tables::PlantTable;
use dswmpc_tables::{NODES_F32, PLANT_F32};
use std::collections::BTreeMap;

type Samples = BTreeMap<(usize, usize), ([u32; 2], [u32; 1])>;

/// The run's samples as bits, by (subsystem, step).
fn run(plant: &PlantTable<f32>, sources: &Sources<f32, 2, 1, 4>, topology: usize) -> Samples {
    let mut out = Samples::new();
    sources.run(plant, topology, |j, l, y, u| {
        out.insert((j, l), (y.map(f32::to_bits), u.map(f32::to_bits)));
    });
    out
}

/// A small deterministic generator (xorshift), y(0) in [-0.5, 0.5).
fn draws(seed: u64, n: usize) -> Vec<f32> {
    let mut s = seed | 1;
    (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 40) as f32 / (1u64 << 24) as f32 - 0.5
        })
        .collect()
}

fn fill(sources: &mut Sources<f32, 2, 1, 4>, y0: &[[f32; 2]], skip: Option<usize>) {
    sources.begin(7);
    for (j, y) in y0.iter().enumerate() {
        if Some(j) == skip || !sources.contains(j) {
            continue;
        }
        let s = &PLANT_F32.subsystems[j];
        let mut u = [0.0f32; 1];
        matvec(s.k, s.nu, s.nx, y, &mut u);
        assert!(sources.set(j, y, &u));
    }
}

#[test]
fn every_station_holds_the_same_replan_to_the_bit() {
    let m = PLANT_F32.subsystems.len();
    let n = PLANT_F32.horizon;
    for seed in 1..=20u64 {
        let d = draws(seed, 2 * m);
        let y0: Vec<[f32; 2]> = d.chunks(2).map(|c| [c[0], c[1]]).collect();
        for topology in 0..PLANT_F32.topology_count {
            let mut whole = Sources::<f32, 2, 1, 4>::all(m).unwrap();
            fill(&mut whole, &y0, None);
            let want = run(&PLANT_F32, &whole, topology);
            // with every y(0) in, the whole plant's y(0..N-1) is determined
            assert_eq!(want.len(), m * n, "topology {topology}");
            for (i, tables) in NODES_F32.iter().enumerate() {
                let own = &tables.subsystems[i];
                let mut mine = Sources::<f32, 2, 1, 4>::new(own.replan_hood).unwrap();
                fill(&mut mine, &y0, None);
                let got = run(tables, &mine, topology);
                for j in std::iter::once(i).chain(own.potential_neighbors.iter().map(|&j| j.into()))
                {
                    for l in 0..n {
                        assert_eq!(
                            got.get(&(j, l)),
                            want.get(&(j, l)),
                            "seed {seed}, topology {topology}: node {i}'s y_{j}({l})"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn a_missing_source_leaves_what_it_determines_unknown() {
    let m = PLANT_F32.subsystems.len();
    let n = PLANT_F32.horizon;
    let d = draws(3, 2 * m);
    let y0: Vec<[f32; 2]> = d.chunks(2).map(|c| [c[0], c[1]]).collect();
    for topology in 0..PLANT_F32.topology_count {
        let neighbours = |j: usize| -> Vec<usize> {
            let s = &PLANT_F32.subsystems[j];
            let mode = &s.modes[usize::from(s.mode_of_topology[topology])];
            mode.neighbors.iter().map(|nb| nb.index).collect()
        };
        for missing in 0..m {
            let mut sources = Sources::<f32, 2, 1, 4>::all(m).unwrap();
            fill(&mut sources, &y0, Some(missing));
            let got = run(&PLANT_F32, &sources, topology);
            // y_j(l) is known iff `missing` is not within l hops of j along
            // the topology's couplings
            for j in 0..m {
                let mut reach = vec![j];
                for l in 0..n {
                    assert_eq!(
                        got.contains_key(&(j, l)),
                        !reach.contains(&missing),
                        "topology {topology}, missing {missing}: y_{j}({l})"
                    );
                    let mut next = reach.clone();
                    for &r in &reach {
                        next.extend(neighbours(r));
                    }
                    next.sort_unstable();
                    next.dedup();
                    reach = next;
                }
            }
        }
    }
}
