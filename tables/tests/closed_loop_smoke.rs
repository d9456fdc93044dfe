//! A first closed loop of the kernel controllers on the Example 1 tables: from
//! the paper's x0 started on the tables' start-up plan, and near the origin,
//! where the terminal-law references are a feasible start.

#![allow(clippy::needless_range_loop)]

use dswmpc_kernel::controller::{Controller, Settings, StepStatus};
use dswmpc_tables::{PLANT_F64, START_F64};

type Ctl<'t> = Controller<'t, f64, 2, 1, 3, 7, 8>;

/// The paper's bounds (Eqs. 36-39): (x_lo, x_hi, u_max).
const BOUNDS: [([f64; 2], [f64; 2], f64); 4] = [
    ([-1.2, -1.2], [1.0, 1.0], 0.5),
    ([-1.0, -1.0], [1.0, 1.0], 0.6),
    ([-1.3, -1.3], [1.3, 1.3], 1.1),
    ([-1.4, -1.4], [1.4, 1.4], 1.0),
];

#[test]
fn example1_near_origin_converges_with_optimal_steps() {
    let st = run(0.1, None);
    assert!(
        st.iter().flatten().all(|s| *s == StepStatus::Optimal),
        "{st:?}"
    );
}

#[test]
fn example1_from_the_paper_initial_state_converges_within_constraints() {
    let st = run(1.0, None);
    assert!(
        st.iter().flatten().all(|s| *s == StepStatus::Optimal),
        "{st:?}"
    );
}

/// A lost reference frame: subsystem 1 never receives subsystem 2's reference
/// of tick 7 (the entry x~_2(12)). Subsystem 1 falls back to its shifted plan
/// while that entry is in its horizon, then solves again; constraints hold
/// throughout and the loop still converges (asserted in `run`).
#[test]
fn a_lost_reference_frame_gives_fallback_steps_and_keeps_constraints() {
    let st = run(1.0, Some((1, 0, 7)));
    let s1: Vec<StepStatus> = st.iter().map(|row| row[0]).collect();
    assert!(s1.contains(&StepStatus::FallbackReference), "{s1:?}");
    assert!(
        st.iter()
            .flatten()
            .all(|s| matches!(s, StepStatus::Optimal | StepStatus::FallbackReference)),
        "{st:?}"
    );
    assert_eq!(*s1.last().unwrap(), StepStatus::Optimal);
    // the others never miss anything
    assert!(
        st.iter()
            .all(|row| row[1..].iter().all(|s| *s == StepStatus::Optimal)),
        "{st:?}"
    );
}

/// From t = 1 on, the QP of subsystem 1 is capped at 0 active-set changes
/// (`Settings::max_iterations`, changed at run time): every step whose QP
/// needs any hits the cap (from the paper's x0 the steps t = 1, 2 need 5 and 1),
/// and the controller applies its shifted plan (FallbackQp); constraints hold
/// throughout and the loop converges (asserted in `run`).
#[test]
fn an_iteration_cap_gives_shifted_plan_steps_and_keeps_constraints() {
    let st = run_with(1.0, None, Some((1, 0)));
    let s1: Vec<StepStatus> = st.iter().map(|row| row[0]).collect();
    assert_eq!(s1[0], StepStatus::Optimal, "{s1:?}");
    assert_eq!(s1[1], StepStatus::FallbackQp, "{s1:?}");
    assert!(
        s1.iter()
            .all(|s| matches!(s, StepStatus::Optimal | StepStatus::FallbackQp)),
        "{s1:?}"
    );
    assert_eq!(*s1.last().unwrap(), StepStatus::Optimal, "{s1:?}");
}

/// Runs 30 steps; `drop` = (sender, receiver, tick) of one reference frame that
/// is lost. Returns the statuses per step and subsystem.
fn run(scale: f64, drop: Option<(usize, usize, u32)>) -> Vec<Vec<StepStatus>> {
    run_with(scale, drop, None)
}

/// [`run`] with the QP of subsystem 1 capped, `cap` = (from tick, iterations).
fn run_with(
    scale: f64,
    drop: Option<(usize, usize, u32)>,
    cap: Option<(u32, u16)>,
) -> Vec<Vec<StepStatus>> {
    let plant = &PLANT_F64;
    let m = plant.subsystems.len();
    let n = plant.horizon;
    let x0s = [[-0.55, 0.9], [-0.8, -0.9], [-0.8, -0.6], [-0.7, 0.8]];
    let mut x: Vec<[f64; 2]> = x0s.iter().map(|v| [v[0] * scale, v[1] * scale]).collect();
    let topology_at = |t: u32| {
        if t < 5 {
            0
        } else if t < 10 {
            1
        } else {
            2
        }
    };
    // couplings of each topology, from the tables' mode neighbour lists
    let mut ctl: Vec<Ctl> = (0..m)
        .map(|i| Ctl::new(plant, i, Settings::default()).unwrap())
        .collect();
    // initial references: from the paper's x0 the coordinator's plan of the
    // tables (START_F64; the spec's x0 is the paper's), near the origin the
    // collective nominal system under the terminal law
    if scale == 1.0 {
        let start = START_F64
            .as_ref()
            .expect("the spec's x0 has a start-up plan");
        assert_eq!(start.topology, 0);
        for (i, w) in start.windows.iter().enumerate() {
            for k in 0..n {
                for c in ctl.iter_mut() {
                    c.set_reference(i, k as u32, &w.x[2 * k..2 * k + 2], &w.u[k..k + 1]);
                }
            }
        }
    } else {
        set_terminal_law_references(&mut ctl, &x, &topology_at);
    }
    let mut worst = 0.0f64;
    let mut statuses = Vec::new();
    for t in 0..30u32 {
        let top = topology_at(t);
        if let Some((from, c)) = cap {
            if t == from {
                ctl[0].settings_mut().max_iterations = Some(c);
            }
        }
        let mut us = vec![0.0; m];
        let mut refs = Vec::new();
        let mut row = Vec::new();
        for i in 0..m {
            let out = ctl[i].step(t, top, &x[i]);
            row.push(out.status);
            us[i] = out.u[0];
            assert!(
                out.u[0].abs() <= BOUNDS[i].2 + 1e-9,
                "t = {t}: input of subsystem {} out of U",
                i + 1
            );
            refs.push((out.ref_tick, out.x_ref, out.u_ref));
        }
        for i in 0..m {
            for j in 0..m {
                if drop == Some((i, j, t)) {
                    continue;
                }
                ctl[j].set_reference(i, refs[i].0, &refs[i].1[..2], &refs[i].2[..1]);
            }
        }
        // the true coupled plant, Eqs. 10-11
        let mut next = x.clone();
        for i in 0..m {
            let s = &plant.subsystems[i];
            let mode = &s.modes[s.mode_of_topology[top] as usize];
            for r in 0..2 {
                let mut v = s.a[r * 2] * x[i][0] + s.a[r * 2 + 1] * x[i][1] + s.b[r] * us[i];
                for nb in mode.neighbors {
                    v += nb.a[r * 2] * x[nb.index][0] + nb.a[r * 2 + 1] * x[nb.index][1];
                }
                next[i][r] = v;
            }
        }
        x = next;
        statuses.push(row);
        for i in 0..m {
            for r in 0..2 {
                assert!(
                    x[i][r] >= BOUNDS[i].0[r] - 1e-9 && x[i][r] <= BOUNDS[i].1[r] + 1e-9,
                    "t = {t}: state of subsystem {} out of X",
                    i + 1
                );
            }
        }
        worst = x
            .iter()
            .flat_map(|v| v.iter())
            .fold(0.0, |a: f64, b| a.max(b.abs()));
    }
    assert!(worst < 1e-3, "did not converge: {worst}");
    statuses
}

/// The references x~_i(0..N-1) of the collective nominal system under the
/// terminal law from x, in every window.
fn set_terminal_law_references(
    ctl: &mut [Ctl],
    x: &[[f64; 2]],
    topology_at: &dyn Fn(u32) -> usize,
) {
    let plant = &PLANT_F64;
    let m = plant.subsystems.len();
    let n = plant.horizon;
    let mut traj = vec![x.to_vec()];
    for k in 0..n {
        let cur = traj[k].clone();
        let mut next = cur.clone();
        for i in 0..m {
            let s = &plant.subsystems[i];
            let mode = &s.modes[s.mode_of_topology[topology_at(k as u32)] as usize];
            let u = s.k[0] * cur[i][0] + s.k[1] * cur[i][1];
            for r in 0..2 {
                let mut v = s.a[r * 2] * cur[i][0] + s.a[r * 2 + 1] * cur[i][1] + s.b[r] * u;
                for nb in mode.neighbors {
                    v += nb.a[r * 2] * cur[nb.index][0] + nb.a[r * 2 + 1] * cur[nb.index][1];
                }
                next[i][r] = v;
            }
        }
        traj.push(next);
    }
    for i in 0..m {
        let s = &plant.subsystems[i];
        for k in 0..n {
            let xi = traj[k][i];
            let u = [s.k[0] * xi[0] + s.k[1] * xi[1]];
            for j in 0..m {
                ctl[j].set_reference(i, k as u32, &xi, &u);
            }
        }
    }
}
