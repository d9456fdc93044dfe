//! The two baselines of the paper's Section 6.2 as run-time controllers:
//! CSwMPC ([`dswmpc_sim::baselines::Centralized`]) and DeSwMPC (the kernel
//! controller on [`plant_data_decentralized`]'s tables), in closed loop with the
//! true coupled plant of Example 1, their QPs against Clarabel, and the examples
//! on which they do not exist.

#![allow(clippy::needless_range_loop)]

use dswmpc_codegen::design::{Design, NoProgress};
use dswmpc_codegen::lower::plant_data_decentralized;
use dswmpc_codegen::pipeline::design;
use dswmpc_codegen::spec::Spec;
use dswmpc_codegen::DesignError;
use dswmpc_host::qp::reference_qp;
use dswmpc_kernel::controller::{Controller, Settings, StepStatus};
use dswmpc_kernel::qp::QpStatus;
use dswmpc_kernel::tables::PlantTable;
use dswmpc_sim::baselines::{CentralError, Centralized};
use nalgebra::{DMatrix, DVector};
use std::sync::OnceLock;

type Ctl<'t> = Controller<'t, f64, 2, 1, 3, 7, 8>;

/// Steps of the paper's simulation.
const STEPS: usize = 15;

fn design_of(name: &str) -> Design {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../examples/paper")
        .join(name);
    let spec = dswmpc_codegen::spec::read_spec(&path).unwrap();
    design(&spec, &NoProgress).unwrap()
}

fn example(k: usize) -> &'static Design {
    static D: [OnceLock<Design>; 3] = [OnceLock::new(), OnceLock::new(), OnceLock::new()];
    D[k - 1].get_or_init(|| design_of(&format!("example{k}.toml")))
}

/// The switching of the brief: T1 for t < 4, T2 for 4 <= t < 9, T3 from t = 9.
fn brief_schedule(t: usize) -> usize {
    if t < 4 {
        0
    } else if t < 9 {
        1
    } else {
        2
    }
}

/// The spec's scripted `switching` (Example 1: T1, T2, T3 from t = 0, 5, 10).
fn spec_schedule(spec: &Spec) -> impl Fn(usize) -> usize + '_ {
    move |t| {
        let s = spec
            .switching
            .as_ref()
            .expect("the spec has a switching signal");
        s.iter()
            .rev()
            .find(|(t0, _)| *t0 <= t)
            .map_or(0, |&(_, m)| m)
    }
}

fn x0(spec: &Spec) -> Vec<Vec<f64>> {
    spec.subsystems
        .iter()
        .map(|s| s.x0.as_ref().expect("spec x0").iter().copied().collect())
        .collect()
}

/// The true coupled plant (Eqs. 10-11): x_i+ = A_ii x_i + B_ii u_i + sum over
/// the neighbours j of `topology` of A_ij x_j + B_ij u_j.
fn plant_step(spec: &Spec, topology: usize, x: &[Vec<f64>], u: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let v = |s: &[f64]| DVector::from_column_slice(s);
    spec.subsystems
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let mut next = &s.a * v(&x[i]) + &s.b * v(&u[i]);
            for &j in &spec.topologies[topology].neighbors[i] {
                if let Some(c) = spec.coupling(i, j) {
                    next += &c.a * v(&x[j]) + &c.b * v(&u[j]);
                }
            }
            next.iter().copied().collect()
        })
        .collect()
}

fn sq(x: &[Vec<f64>]) -> f64 {
    x.iter().flatten().map(|v| v * v).sum()
}

fn max_abs(x: &[Vec<f64>]) -> f64 {
    x.iter().flatten().fold(0.0, |a: f64, v| a.max(v.abs()))
}

fn zero_inputs(spec: &Spec) -> Vec<Vec<f64>> {
    spec.subsystems.iter().map(|s| vec![0.0; s.nu()]).collect()
}

/// State and input constraints of the spec, to 1e-9.
fn check_constraints(spec: &Spec, t: usize, x: &[Vec<f64>], u: &[Vec<f64>], what: &str) {
    for (i, s) in spec.subsystems.iter().enumerate() {
        assert!(
            s.u.contains_point(&u[i], 1e-9),
            "{what}, t = {t}: input {:?} of subsystem {} out of U",
            u[i],
            i + 1
        );
        assert!(
            s.x.contains_point(&x[i], 1e-9),
            "{what}, t = {t}: state {:?} of subsystem {} out of X",
            x[i],
            i + 1
        );
    }
}

/// The CSwMPC closed loop over `STEPS` steps; returns (SSE over t = 0..14, the
/// final state).
fn run_central(d: &Design, schedule: &dyn Fn(usize) -> usize) -> (f64, Vec<Vec<f64>>) {
    let spec = &d.spec;
    let mut c = Centralized::new(d).expect("Example 1 has a CSwMPC");
    let mut x = x0(spec);
    let mut sse = 0.0;
    let mut iters = Vec::new();
    for t in 0..STEPS {
        sse += sq(&x);
        let top = schedule(t);
        let out = c.step(top, &x);
        assert_eq!(out.status, StepStatus::Optimal, "t = {t}: {out:?}");
        assert_eq!(out.qp, QpStatus::Optimal, "t = {t}: {out:?}");
        iters.push(out.iterations);
        check_constraints(spec, t, &x, &out.u, "CSwMPC");
        x = plant_step(spec, top, &x, &out.u);
    }
    check_constraints(spec, STEPS, &x, &zero_inputs(spec), "CSwMPC");
    println!("CSwMPC iterations per step: {iters:?}");
    (sse, x)
}

#[test]
fn cswmpc_example1_closed_loop_is_optimal_feasible_and_converges() {
    let d = example(1);
    let c = Centralized::new(d).unwrap();
    println!(
        "CSwMPC: {} decision variables, terminal set {} half-spaces",
        c.nz(),
        c.terminal_rows()
    );
    let x0n = max_abs(&x0(&d.spec));
    let (sse, x) = run_central(d, &brief_schedule);
    println!("CSwMPC Example 1, switching at t = 4, 9: SSE = {sse:.4} (paper Table 3: 8.1124); |x(15)|_inf = {:.2e}", max_abs(&x));
    assert!(max_abs(&x) < 0.05 * x0n, "did not converge: {x:?}");
    let (sse2, x2) = run_central(d, &spec_schedule(&d.spec));
    println!(
        "CSwMPC Example 1, the spec's switching (t = 5, 10): SSE = {sse2:.4}; |x(15)|_inf = {:.2e}",
        max_abs(&x2)
    );
    assert!(max_abs(&x2) < 0.05 * x0n, "did not converge: {x2:?}");
}

/// A state at the upper corner of X (outside the CSwMPC's feasible set): the
/// QP fails, the shifted plan is applied if there is one, else u = K x; an
/// unknown topology or a bad measurement gives u = 0.
#[test]
fn cswmpc_falls_back_to_the_shifted_plan_then_to_the_terminal_law() {
    let d = example(1);
    let spec = &d.spec;
    let corner: Vec<Vec<f64>> = spec
        .subsystems
        .iter()
        .map(|s| s.x.bounding_box().1)
        .collect();
    let mut c = Centralized::new(d).unwrap();
    assert_eq!(c.step(0, &x0(spec)).status, StepStatus::Optimal);
    let out = c.step(0, &corner);
    assert_ne!(out.qp, QpStatus::Optimal, "{out:?}");
    assert_eq!(out.status, StepStatus::FallbackQp, "{out:?}");
    assert_eq!(out.delta, spec.dwell_time - 1);
    assert!(out.u.iter().flatten().all(|v| v.is_finite()));
    // the shifted plan again, one step further
    assert_eq!(c.step(0, &corner).status, StepStatus::FallbackQp);

    let mut fresh = Centralized::new(d).unwrap();
    let out = fresh.step(0, &corner);
    assert_eq!(out.status, StepStatus::NoPlan, "{out:?}");
    // u = K x
    let g = &d.subsystems;
    for (i, ui) in out.u.iter().enumerate() {
        let ku = &g[i].k * DVector::from_column_slice(&corner[i]);
        assert!((ku[0] - ui[0]).abs() < 1e-12, "{ku} {ui:?}");
    }
    let bad = fresh.step(spec.topologies.len(), &x0(spec));
    assert_eq!(bad.status, StepStatus::BadInput);
    assert!(bad.u.iter().flatten().all(|v| *v == 0.0));
    let mut nan = x0(spec);
    nan[2][1] = f64::NAN;
    assert_eq!(fresh.step(0, &nan).status, StepStatus::BadInput);
    // after a bad step there is no plan: a failed QP gives the terminal law
    assert_eq!(fresh.step(0, &corner).status, StepStatus::NoPlan);
}

struct Lcg(u64);
impl Lcg {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64)
    }
    fn below(&mut self, n: usize) -> usize {
        ((self.uniform() * n as f64) as usize).min(n - 1)
    }
}

#[test]
fn cswmpc_qp_matches_clarabel_on_random_states() {
    let d = example(1);
    let spec = &d.spec;
    let mut c = Centralized::new(d).unwrap();
    let boxes: Vec<(Vec<f64>, Vec<f64>)> =
        spec.subsystems.iter().map(|s| s.x.bounding_box()).collect();
    let mut rng = Lcg(7);
    let (mut feasible, mut infeasible, mut worst, mut max_iter) = (0, 0, 0.0f64, 0u16);
    for inst in 0..4000 {
        if feasible >= 400 {
            break;
        }
        // a point of X scaled by 0.05-1 (most of X is outside the feasible set)
        let s = 0.05 + 0.95 * rng.uniform().powi(2);
        let x: Vec<f64> = boxes
            .iter()
            .flat_map(|(lo, hi)| {
                lo.iter()
                    .zip(hi)
                    .map(|(l, h)| s * (l + (h - l) * rng.uniform()))
                    .collect::<Vec<_>>()
            })
            .collect();
        let top = rng.below(spec.topologies.len());
        let delta = rng.below(spec.dwell_time + 1);
        let qp = c.qp(top, delta, &x).unwrap();
        let (res, z) = c.solve(&qp);
        max_iter = max_iter.max(res.iterations);
        match (res.status, reference_qp(&qp.hessian, &qp.f, &qp.a, &qp.b, qp.n)) {
            (QpStatus::Optimal, Some(r)) => {
                feasible += 1;
                let err = r.iter().zip(&z).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
                worst = worst.max(err);
                assert!(err < 1e-6, "instance {inst}: kernel differs from Clarabel by {err:.3e}");
            }
            (QpStatus::Infeasible, None) => infeasible += 1,
            (s, r) => panic!(
                "instance {inst} (topology {top}, delta {delta}, x = {x:?}): kernel {s:?} but Clarabel {}",
                if r.is_some() { "solved" } else { "found no solution" }
            ),
        }
    }
    println!(
        "CSwMPC parity: {feasible} feasible (worst |z - z_clarabel| = {worst:.2e}), {infeasible} infeasible, at most {max_iter} iterations"
    );
    assert!(feasible >= 300, "too few feasible instances: {feasible}");
    assert!(
        infeasible > 0,
        "no infeasible instance: the draw is too tame"
    );
}

#[test]
fn cswmpc_is_unavailable_on_examples_2_and_3() {
    for k in [2, 3] {
        let err = Centralized::new(example(k)).expect_err("no CSwMPC");
        let msg = err.to_string();
        println!("Example {k}: {msg}");
        assert!(matches!(err, CentralError::Unavailable { .. }), "{err:?}");
        assert!(msg.contains("CSwMPC unavailable"), "{msg}");
        assert!(msg.contains("next topology known in advance"), "{msg}");
    }
}

#[test]
fn deswmpc_tables_are_accepted_by_the_kernel_controller() {
    for k in [1, 2] {
        let d = example(k);
        let data = plant_data_decentralized(d).unwrap();
        let arena = bumpalo::Bump::new();
        let plant: &PlantTable<f64> = data.tables_in(&arena);
        let p32: &PlantTable<f32> = data.tables_in(&arena);
        for (i, s) in plant.subsystems.iter().enumerate() {
            assert!(s.potential_neighbors.is_empty());
            for m in s.modes {
                assert!(m.neighbors.is_empty());
                assert_eq!((m.de.rows, m.du.rows), (0, 0));
                assert!(m.z.rows > 0 && m.xhat.rows > 0 && m.uhat.rows > 0 && m.t.rows > 0);
            }
            Ctl::new(plant, i, Settings::default())
                .unwrap_or_else(|e| panic!("Example {k}, subsystem {}: {e:?}", i + 1));
            Controller::<'_, f32, 2, 1, 3, 7, 8>::new(p32, i, Settings::default())
                .unwrap_or_else(|e| panic!("Example {k}, subsystem {} (f32): {e:?}", i + 1));
        }
        println!(
            "Example {k}: DeSwMPC tables, iteration bounds {:?}",
            plant
                .subsystems
                .iter()
                .map(|s| s.max_iterations)
                .collect::<Vec<_>>()
        );
    }
}

/// The DeSwMPC closed loop: one kernel controller per subsystem on the DeSwMPC
/// tables, nothing exchanged; the own reference windows start with the
/// terminal-law trajectory of the uncoupled nominal model from x0.
fn run_decentralized(d: &Design, schedule: &dyn Fn(usize) -> usize) -> (f64, Vec<Vec<f64>>) {
    let spec = &d.spec;
    let data = plant_data_decentralized(d).unwrap();
    let arena = bumpalo::Bump::new();
    let plant: &PlantTable<f64> = data.tables_in(&arena);
    let n = plant.horizon;
    let mut ctl: Vec<Ctl> = (0..plant.subsystems.len())
        .map(|i| Ctl::new(plant, i, Settings::default()).unwrap())
        .collect();
    let mut x = x0(spec);
    for (i, s) in plant.subsystems.iter().enumerate() {
        let f = DMatrix::from_row_slice(2, 2, s.a)
            + DMatrix::from_row_slice(2, 1, s.b) * DMatrix::from_row_slice(1, 2, s.k);
        let k = DMatrix::from_row_slice(1, 2, s.k);
        let mut xr = DVector::from_column_slice(&x[i]);
        for t in 0..n {
            let ur = &k * &xr;
            assert!(ctl[i].set_reference(i, t as u32, xr.as_slice(), ur.as_slice()));
            xr = &f * &xr;
        }
    }
    let mut sse = 0.0;
    let mut worst_iter = 0;
    for t in 0..STEPS {
        sse += sq(&x);
        let top = schedule(t);
        let mut u = Vec::new();
        for (i, c) in ctl.iter_mut().enumerate() {
            let out = c.step(t as u32, top, &x[i]);
            assert_eq!(
                out.status,
                StepStatus::Optimal,
                "t = {t}, subsystem {}: {out:?}",
                i + 1
            );
            assert!(out.qp.iterations <= plant.subsystems[i].max_iterations);
            worst_iter = worst_iter.max(out.qp.iterations);
            u.push(out.u[..1].to_vec());
        }
        check_constraints(spec, t, &x, &u, "DeSwMPC");
        x = plant_step(spec, top, &x, &u);
    }
    check_constraints(spec, STEPS, &x, &zero_inputs(spec), "DeSwMPC");
    println!("DeSwMPC: at most {worst_iter} QP iterations");
    (sse, x)
}

#[test]
fn deswmpc_example1_closed_loop_is_feasible_and_converges() {
    let d = example(1);
    let x0n = max_abs(&x0(&d.spec));
    let (sse, x) = run_decentralized(d, &brief_schedule);
    println!("DeSwMPC Example 1, switching at t = 4, 9: SSE = {sse:.4} (paper Table 3: 8.2829); |x(15)|_inf = {:.2e}", max_abs(&x));
    assert!(max_abs(&x) < 0.05 * x0n, "did not converge: {x:?}");
    let (sse2, x2) = run_decentralized(d, &spec_schedule(&d.spec));
    println!(
        "DeSwMPC Example 1, the spec's switching (t = 5, 10): SSE = {sse2:.4}; |x(15)|_inf = {:.2e}",
        max_abs(&x2)
    );
    assert!(max_abs(&x2) < 0.05 * x0n, "did not converge: {x2:?}");
}

#[test]
fn deswmpc_is_infeasible_on_example3_with_the_design_error() {
    let err = plant_data_decentralized(example(3)).expect_err("Example 3 has no DeSwMPC");
    println!("Example 3: {err}");
    match &err {
        DesignError::Infeasible {
            subsystem,
            mode,
            set,
            ..
        } => {
            assert!(subsystem.is_some() && mode.is_some(), "{err:?}");
            assert!(["Z", "Xhat", "Uhat", "Xf", "T"].contains(set), "{err:?}");
        }
        other => panic!("not an infeasible design: {other:?}"),
    }
    assert!(plant_data_decentralized(example(3)).is_err());
}
