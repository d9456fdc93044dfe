//! The generated tables are consistent: sizes match, every set holds the origin
//! in its interior, Hessian factor reproduces the Hessian, f32 matches f64.

use dswmpc_kernel::controller::QpAt;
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
    assert!(
        s.pairs_hold(),
        "{what}: rows not the opposite pairs claimed"
    );
}

/// The share of the modes' rows that the scans take in opposite pairs (one
/// product for two rows), as `SetTable::pairs` claims and checks.
#[test]
fn the_symmetric_sets_rows_come_in_opposite_pairs() {
    let (mut paired, mut all) = (0, 0);
    for s in PLANT_F64.subsystems {
        for m in s.modes {
            for set in [&m.z, &m.de, &m.du, &m.xhat, &m.uhat, &m.t] {
                assert!(set.pairs_hold(), "{}: pairs", m.name);
                paired += 2 * set.pairs;
                all += set.rows;
            }
            // the paper's examples (the default spec): Z the tube of a
            // symmetric W, U^ an interval, so every row is paired (a spec of
            // its own, DSWMPC_SPEC, may have neither)
            if PLANT_F64.name.starts_with("paper-example") {
                assert_eq!(2 * m.z.pairs, m.z.rows, "{}: Z", m.name);
                assert_eq!(2 * m.uhat.pairs, m.uhat.rows, "{}: U^", m.name);
            }
        }
    }
    eprintln!("rows in opposite pairs: {paired} of {all}");
    if PLANT_F64.name.starts_with("paper-example") {
        assert!(2 * paired > all, "{paired} of {all} rows paired");
    }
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
                let source = p.subsystems[i].replan_hood.contains(&(j as u8));
                if source {
                    // a re-plan source: its model, the same numbers, no sets
                    assert!(a.has_model(), "node {i}, source {j}");
                    assert_eq!((a.a, a.b, a.k), (b.a, b.b, b.k));
                    assert_eq!(a.mode_of_topology, b.mode_of_topology);
                    assert_eq!(a.potential_neighbors, b.potential_neighbors);
                    for (ma, mb) in a.modes.iter().zip(b.modes) {
                        assert_eq!(format!("{:?}", ma.neighbors), format!("{:?}", mb.neighbors));
                        assert_eq!(ma.z.rows, 0);
                    }
                    assert_eq!((a.nz, a.hessian.len(), a.x_set.rows), (0, 0, 0));
                } else {
                    assert!(a.modes.is_empty() && a.mode_of_topology.is_empty());
                }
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

/// The linear term the controller builds from the couplings (its map made at
/// setup) equals the condensed cost's gradient at z = 0 computed here the
/// direct way: psi_0 = 0, psi_{k+1} = A psi_k + c_k, f = 2 sum_k Phi_k' W_k psi_k
/// (W_k = Q, and P at k = N), for pseudo-random couplings, every subsystem
/// and mode, in f64 and in f32.
#[test]
#[allow(clippy::needless_range_loop)] // index loops mirror the formulas
fn linear_term_is_the_cost_gradient_of_the_couplings() {
    use dswmpc_kernel::controller::{Controller, Settings};
    const NK: usize = 8; // more than N + 1: the padding must add nothing
    fn check<T: dswmpc_kernel::real::Real>(p: &PlantTable<T>, tol: f64) {
        let n = p.horizon;
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for (i, s) in p.subsystems.iter().enumerate() {
            let ctl = Controller::<T, 2, 1, 3, 7, NK>::new(p, i, Settings::default()).unwrap();
            let (nx, nz) = (s.nx, s.nz);
            let g = |m: &[T], i: usize| m[i].to_f64();
            for mode in 0..s.modes.len() {
                for _ in 0..20 {
                    let mut c = [[T::ZERO; 2]; NK];
                    for ck in c.iter_mut().take(n) {
                        for v in ck.iter_mut().take(nx) {
                            *v = T::from_f64(rnd());
                        }
                    }
                    let mut psi = vec![vec![0.0; nx]; n + 1];
                    for k in 0..n {
                        for r in 0..nx {
                            psi[k + 1][r] =
                                (0..nx).map(|l| g(s.a, r * nx + l) * psi[k][l]).sum::<f64>()
                                    + c[k][r].to_f64();
                        }
                    }
                    let mut want = vec![0.0; nz];
                    for k in 1..=n {
                        let w = if k < n { s.q } else { s.p };
                        let phi = &s.prediction[k * nx * nz..];
                        for r in 0..nz {
                            for l in 0..nx {
                                let wpsi: f64 = (0..nx).map(|m| g(w, l * nx + m) * psi[k][m]).sum();
                                want[r] += 2.0 * g(phi, l * nz + r) * wpsi;
                            }
                        }
                    }
                    let zero = [[T::ZERO; 2]; NK];
                    let x = [T::ZERO; 2];
                    let u = [[T::ZERO; 1]; NK];
                    let got = ctl
                        .with_qp_at(
                            QpAt {
                                mode,
                                delta: 0,
                                x: &x,
                                coupling: &c,
                                xref: &zero,
                                uref: &u,
                            },
                            |qp| qp.f.iter().map(|v| v.to_f64()).collect::<Vec<_>>(),
                        )
                        .unwrap();
                    let scale = want.iter().fold(1.0f64, |a, v| a.max(v.abs()));
                    for r in 0..nz {
                        assert!(
                            (got[r] - want[r]).abs() <= tol * scale,
                            "subsystem {} mode {mode}: f[{r}] = {} against {}",
                            i + 1,
                            got[r],
                            want[r]
                        );
                    }
                }
            }
        }
    }
    check::<f64>(&PLANT_F64, 1e-12);
    check::<f32>(&PLANT_F32, 1e-5);
}
