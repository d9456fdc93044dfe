//! The generated tables are consistent: sizes match, every set holds the origin
//! in its interior, Hessian factor reproduces the Hessian, f32 matches f64.

use dswmpc_kernel::tables::{PlantTable, SetTable};
use dswmpc_tables::{NODES_F32, PLANT_F32, PLANT_F64};

fn check_set(s: &SetTable<f64>, what: &str) {
    assert_eq!(s.h_mat.len(), s.rows * s.cols, "{what}: H size");
    assert_eq!(s.h.len(), s.rows, "{what}: h size");
    assert!(
        s.rows > s.cols,
        "{what}: a bounded set needs more rows than dimensions"
    );
    assert!(s.h.iter().all(|&v| v > 0.0), "{what}: origin not interior");
}

#[test]
fn layout_is_consistent() {
    let p: &PlantTable<f64> = &PLANT_F64;
    assert!(p.horizon >= p.dwell_time);
    assert!(!p.subsystems.is_empty());
    for s in p.subsystems {
        assert_eq!(s.a.len(), s.nx * s.nx);
        assert_eq!(s.b.len(), s.nx * s.nu);
        assert_eq!(s.k.len(), s.nu * s.nx);
        assert_eq!(s.nz, s.nx + p.horizon * s.nu);
        assert_eq!(s.prediction.len(), (p.horizon + 1) * s.nx * s.nz);
        assert_eq!(s.mode_of_topology.len(), p.topology_count);
        // L L' = H
        let n = s.nz;
        for r in 0..n {
            for c in 0..n {
                let v: f64 = (0..n)
                    .map(|k| s.hessian_chol[r * n + k] * s.hessian_chol[c * n + k])
                    .sum();
                assert!(
                    (v - s.hessian[r * n + c]).abs() < 1e-9 * (1.0 + s.hessian[r * n + c].abs())
                );
            }
        }
        for m in s.modes {
            for (set, name) in [
                (&m.z, "Z"),
                (&m.de, "dE"),
                (&m.du, "dU"),
                (&m.xhat, "Xhat"),
                (&m.uhat, "Uhat"),
                (&m.t, "T"),
            ] {
                check_set(
                    set,
                    &format!("subsystem {} mode {} {name}", s.index + 1, m.name),
                );
            }
            for nb in m.neighbors {
                assert!(s.potential_neighbors.contains(&(nb.index as u8)));
                assert_eq!(nb.a.len(), s.nx * nb.nx);
            }
        }
    }
}

#[test]
fn f32_tables_round_f64_tables() {
    for (a, b) in PLANT_F64.subsystems.iter().zip(PLANT_F32.subsystems) {
        for (x, y) in a.hessian.iter().zip(b.hessian) {
            assert_eq!(*x as f32, *y);
        }
        for (ma, mb) in a.modes.iter().zip(b.modes) {
            assert_eq!(ma.t.rows, mb.t.rows);
            for (x, y) in ma.t.h.iter().zip(mb.t.h) {
                assert_eq!(*x as f32, *y);
            }
        }
    }
}

/// Node i's tables hold subsystem i as the whole plant's do, and the others by
/// their dimensions alone.
#[test]
fn node_tables_hold_their_own_subsystem_and_the_others_dimensions() {
    let p: &PlantTable<f32> = &PLANT_F32;
    assert!(p.is_whole());
    assert_eq!(NODES_F32.len(), p.subsystems.len());
    for (i, n) in NODES_F32.iter().enumerate() {
        assert!(!n.is_whole() || p.subsystems.len() == 1, "node {i}");
        assert_eq!(
            (n.horizon, n.dwell_time, n.next_known, n.topology_count),
            (p.horizon, p.dwell_time, p.next_known, p.topology_count)
        );
        assert!(n.topology_names.is_empty());
        assert_eq!(n.switching, p.switching);
        for (j, (a, b)) in n.subsystems.iter().zip(p.subsystems).enumerate() {
            assert_eq!(
                (a.index, a.nx, a.nu),
                (b.index, b.nx, b.nu),
                "node {i}, subsystem {j}"
            );
            if i != j {
                assert!(!a.is_full(), "node {i} holds subsystem {j}");
                assert!(a.modes.is_empty() && a.mode_of_topology.is_empty());
                continue;
            }
            assert!(a.is_full());
            // the same numbers: compare the debug forms, which print every field
            assert_eq!(
                format!("{a:?}"),
                format!("{b:?}"),
                "node {i}'s own subsystem"
            );
        }
    }
}
