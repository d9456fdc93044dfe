//! Unit tests of the controller on a 1-state, 1-input subsystem with N = 2,
//! tables written by hand (no design, no reference solver): the window ring,
//! the row numbering of Eq. 35, and a step whose QP answer satisfies every row.

use super::rows::{Block, Eq35};
use super::window::Window;
use super::*;
use crate::qp::Constraints;
use crate::tables::{ModeTable, SetTable};

/// |v| <= r as two rows.
const BOX_H: [f64; 2] = [1.0, -1.0];

fn interval(r: &[f64; 2]) -> SetTable<'_, f64> {
    SetTable {
        rows: 2,
        cols: 1,
        h_mat: &BOX_H,
        h: r,
        pairs: 1,
    }
}

/// x+ = x + u, K = -0.5, z = (x^(0), u^(0), u^(1)); x^(1) = x^(0) + u^(0),
/// x^(2) = x^(0) + u^(0) + u^(1). H = I (its own factor).
pub(super) fn with_tables<R>(f: impl FnOnce(&PlantTable<'_, f64>) -> R) -> R {
    with_edited_tables(|_| {}, f)
}

/// [`with_tables`] with its mode edited first.
fn with_edited_tables<R>(
    edit: impl FnOnce(&mut ModeTable<'_, f64>),
    f: impl FnOnce(&PlantTable<'_, f64>) -> R,
) -> R {
    let prediction = [
        1.0, 0.0, 0.0, //
        1.0, 1.0, 0.0, //
        1.0, 1.0, 1.0,
    ];
    let eye = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    let (z, de, du, xhat, uhat, t, x, u) = (
        [0.1, 0.1],
        [1.0, 1.0],
        [1.0, 1.0],
        [5.0, 5.0],
        [1.0, 1.0],
        [2.0, 2.0],
        [6.0, 6.0],
        [1.2, 1.2],
    );
    let modes = [ModeTable {
        name: "{}",
        neighbors: &[],
        z: interval(&z),
        de: interval(&de),
        du: interval(&du),
        xhat: interval(&xhat),
        uhat: interval(&uhat),
        t: interval(&t),
        row_norms: &[],
        origin_ball: [-1.0; 6],
    }];
    let mut modes = modes;
    edit(&mut modes[0]);
    let subs = [SubsystemTable {
        index: 0,
        nx: 1,
        nu: 1,
        a: &[1.0],
        b: &[1.0],
        k: &[-0.5],
        q: &[1.0],
        r: &[1.0],
        p: &[1.0],
        x_set: interval(&x),
        u_set: interval(&u),
        modes: &modes,
        mode_of_topology: &[0],
        transitions: &[],
        potential_neighbors: &[],
        replan_hood: &[0],
        nz: 3,
        prediction: &prediction,
        hessian: &eye,
        hessian_chol: &eye,
        // G_1 = 2 Phi_2' P = (2, 2, 2)', G_0 = 2 Phi_1' Q + G_1 A = (4, 4, 2)'
        f_map: &[4.0, 2.0, 4.0, 2.0, 2.0, 2.0],
        max_iterations: 20,
    }];
    f(&PlantTable {
        name: "unit",
        digest: crate::tables::TablesDigest::default(),
        horizon: 2,
        dwell_time: 1,
        next_known: true,
        topology_count: 1,
        topology_names: &["T"],
        subsystems: &subs,
        switching: &[],
    })
}

type Ctl<'t> = Controller<'t, f64, 1, 1, 1, 3, 4>;

#[test]
fn the_window_keeps_the_last_nk_ticks_and_forgets_on_request() {
    let mut w = Window::<f64, 1, 1, 4>::new();
    for t in 0..10u32 {
        w.set(t, &[f64::from(t)], &[-f64::from(t)]);
    }
    // ticks 6..9 are in the ring, older ones were overwritten
    for t in 0..10u32 {
        let got = w.get(t).map(|(x, u)| (x[0], u[0]));
        if t >= 6 {
            assert_eq!(got, Some((f64::from(t), -f64::from(t))), "tick {t}");
        } else {
            assert_eq!(got, None, "tick {t}");
        }
    }
    w.forget_from(8);
    assert!(w.get(7).is_some() && w.get(8).is_none() && w.get(9).is_none());
}

#[test]
fn every_row_of_eq35_has_one_key_and_back() {
    with_tables(|plant| {
        let sub = &plant.subsystems[0];
        let (x, psi, xref, uref) = ([0.3], [[0.0]; 4], [[0.0]; 4], [[0.0]; 4]);
        for delta in 0..=2 {
            let rows = Eq35::<f64, 1, 1, 4> {
                sub,
                mode: &sub.modes[0],
                horizon: 2,
                delta,
                x: &x,
                psi: &psi,
                xref: &xref,
                uref: &uref,
            };
            // Z once, dE, dU, X^, U^ for k = 0..N-1, T for k = delta..N; 2 rows each
            let count = Constraints::<f64, 3>::count(&rows);
            assert_eq!(count, 2 * (1 + 4 * 2 + (3 - delta)), "delta {delta}");
            let mut t_rows = 0;
            for i in 0..count {
                let key = rows.locate(i).expect("a key for every row");
                assert_eq!(rows.index(key), Some(i), "row {i}, delta {delta}");
                if key.block == Block::T {
                    assert!(usize::from(key.k) >= delta);
                    t_rows += 1;
                }
            }
            assert_eq!(t_rows, 2 * (3 - delta));
            assert_eq!(rows.locate(count), None);
        }
    });
}

#[test]
fn a_step_from_its_own_start_window_is_optimal_and_keeps_every_row() {
    with_tables(|plant| {
        let mut c = Ctl::new(plant, 0, Settings::default()).unwrap();
        let mut published = 0;
        assert!(c.start(0, &[0.8], &mut |_, _, _| published += 1));
        assert_eq!(published, 2, "x~(0), x~(1) published");
        for t in 0..6u32 {
            let x = 0.8 * 0.5f64.powi(t as i32);
            let out = c.step(t, 0, &[x]);
            assert_eq!(out.status, StepStatus::Optimal, "t = {t}");
            assert_eq!(out.ref_tick, t + 2);
            // |u| inside U^ widened by K Z (|K| 0.1 = 0.05): Eq. 16
            assert!(out.u[0].abs() <= 1.05 + 1e-9, "t = {t}: u = {}", out.u[0]);
            let qp = c.last_qp().expect("the step solved a QP");
            let mut row = [0.0; 3];
            for i in 0..Constraints::<f64, 3>::count(&qp) {
                let b = qp.row(i, &mut row);
                let az: f64 = row.iter().zip(qp.z.iter()).map(|(a, z)| a * z).sum();
                assert!(az <= b + 1e-9, "t = {t}, row {i}: {az} > {b}");
            }
        }
        // a non-finite measurement is refused, never stepped on
        assert_eq!(c.step(6, 0, &[f64::NAN]).status, StepStatus::BadInput);
    });
}

#[test]
fn a_set_whose_rows_are_not_the_pairs_it_claims_is_refused() {
    // the intervals' two rows are opposite: one pair holds, two do not
    assert!(with_tables(
        |plant| Ctl::new(plant, 0, Settings::default()).is_ok()
    ));
    for edit in [
        (|m: &mut ModeTable<'_, f64>| m.t.pairs = 2) as fn(&mut ModeTable<'_, f64>),
        |m| m.z.h_mat = &[1.0, -0.5],
        |m| m.uhat.h_mat = &[1.0, 1.0],
    ] {
        let got = with_edited_tables(edit, |plant| Ctl::new(plant, 0, Settings::default()).err());
        assert_eq!(got, Some(SetupError::Tables));
    }
}
