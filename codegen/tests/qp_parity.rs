//! QP parity: the kernel's QPs of Eq. 35, built by the controller from random
//! feasible-looking states and references on the paper's three examples (every
//! mode and every remaining dwell time), re-solved by Clarabel. f64 must match to
//! 1e-6 and agree on infeasibility; f32 is held to 2e-3 (its rounding of the
//! tables and of the iterates).

use clarabel::solver::{DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use dswmpc_codegen::design::{Design, NoProgress};
use dswmpc_codegen::emit::plant::plant_data;
use dswmpc_codegen::poly::Polytope;
use dswmpc_codegen::qpdump::dense;
use dswmpc_kernel::controller::{Controller, Settings};
use dswmpc_kernel::qp::QpStatus;
use dswmpc_kernel::tables::PlantTable;
use nalgebra::DMatrix;

type C64 = Controller<f64, 2, 1, 3, 7, 8>;
type C32 = Controller<f32, 2, 1, 3, 7, 8>;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64)
    }
    fn below(&mut self, n: usize) -> usize {
        ((self.next() * n as f64) as usize).min(n - 1)
    }
    /// A random point of a polytope: a random convex combination of its vertices.
    fn point(&mut self, verts: &[Vec<f64>], scale: f64) -> [f64; 2] {
        let w: Vec<f64> = verts.iter().map(|_| self.next().powi(3)).collect();
        let s: f64 = w.iter().sum::<f64>().max(1e-12);
        let mut p = [0.0; 2];
        for (v, wi) in verts.iter().zip(&w) {
            p[0] += v[0] * wi / s * scale;
            p[1] += v[1] * wi / s * scale;
        }
        p
    }
}

fn clarabel(h: &[f64], f: &[f64], a: &[f64], b: &[f64], n: usize) -> Option<Vec<f64>> {
    let m = b.len();
    let hu = DMatrix::from_fn(n, n, |r, c| if r <= c { h[r * n + c] } else { 0.0 });
    let am = DMatrix::from_fn(m, n, |r, c| a[r * n + c]);
    let mut settings = dswmpc_codegen::lp::quiet_settings();
    settings.tol_gap_abs = 1e-11;
    settings.tol_gap_rel = 1e-11;
    settings.tol_feas = 1e-11;
    let cones = vec![NonnegativeConeT(m)];
    let p = dswmpc_codegen::lp::csc(&hu);
    let mut s =
        DefaultSolver::new(&p, f, &dswmpc_codegen::lp::csc(&am), b, &cones, settings).ok()?;
    s.solve();
    match s.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Some(s.solution.x.clone()),
        _ => None,
    }
}

fn design(name: &str) -> Design {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../examples/paper")
        .join(name);
    let spec = dswmpc_codegen::spec::read_spec(&path).unwrap();
    dswmpc_codegen::design_and_verify(&spec, &NoProgress)
        .unwrap()
        .0
}

#[derive(Default, Debug)]
struct Tally {
    optimal: usize,
    infeasible: usize,
    worst64: f64,
    worst32: f64,
    status32_differs: usize,
    max_iter: u16,
}

fn run(name: &str, instances: usize, seed: u64) -> Tally {
    let d = design(name);
    let data = plant_data(&d).unwrap();
    let p64: &'static PlantTable<f64> = data.leak();
    let p32: &'static PlantTable<f32> = data.leak();
    let mut rng = Rng(seed);
    let mut tally = Tally::default();
    let n = p64.horizon;
    // vertices of each subsystem's terminal sets (references live there) and tubes
    let xf: Vec<Vec<Vec<Vec<f64>>>> = d
        .subsystems
        .iter()
        .map(|s| s.modes.iter().map(|m| m.xf.vertices()).collect())
        .collect();
    let z: Vec<Vec<Vec<Vec<f64>>>> = d
        .subsystems
        .iter()
        .map(|s| s.modes.iter().map(|m| m.z.vertices()).collect())
        .collect();
    let evert: Vec<Vec<Vec<f64>>> = d.subsystems.iter().map(|s| s.e.vertices()).collect();
    let _ = Polytope::origin(1);
    for inst in 0..instances {
        let i = rng.below(p64.subsystems.len());
        let sub = &p64.subsystems[i];
        let top = rng.below(p64.topologies.len());
        let mode = sub.mode_of_topology[top] as usize;
        let delta = rng.below(p64.dwell_time + 1);
        let settings = Settings {
            initial_dwell: Some(delta),
            ..Settings::default()
        };
        let mut c64 = C64::new(p64, i, settings).unwrap();
        let mut c32 = C32::new(p32, i, settings).unwrap();
        let scale = 0.3 + 1.1 * rng.next();
        // own references and the neighbours' references
        let mut owners = vec![i];
        owners.extend(sub.potential_neighbors.iter().map(|&j| j as usize));
        let mut x0 = [0.0; 2];
        for &j in &owners {
            let sj = &p64.subsystems[j];
            let mj = if j == i {
                mode
            } else {
                rng.below(sj.modes.len())
            };
            for k in 0..n {
                let x = rng.point(&xf[j][mj], scale);
                let u = [sj.k[0] * x[0] + sj.k[1] * x[1] + 0.05 * (rng.next() - 0.5)];
                if j == i && k == 0 {
                    x0 = x;
                }
                c64.set_reference(j, k as u32, &x, &u);
                c32.set_reference(j, k as u32, &[x[0] as f32, x[1] as f32], &[u[0] as f32]);
            }
        }
        // one instance in six starts far from its nominal state: mostly infeasible
        let e = if inst % 6 == 5 {
            // a corner region of E: x - x~(0) beyond Z + dE, mostly infeasible
            let v = &evert[i][rng.below(evert[i].len())];
            let s = 0.8 + 0.4 * rng.next();
            [v[0] * s, v[1] * s]
        } else {
            let ez = 1.2 * rng.next();
            rng.point(&z[i][mode], ez)
        };
        let x = [x0[0] + e[0], x0[1] + e[1]];
        let o64 = c64.step(0, top, &x);
        let o32 = c32.step(0, top, &[x[0] as f32, x[1] as f32]);
        let Some(qp) = c64.last_qp() else {
            panic!(
                "{name} instance {inst}: no QP: {:?} refs owners {owners:?} sub {i} top {top}",
                o64.status
            )
        };
        let (h, f, a, b) = dense(&qp);
        let reference = clarabel(&h, &f, &a, &b, qp.nz);
        tally.max_iter = tally.max_iter.max(o64.qp.iterations);
        // no solve may exceed the bound stored in the tables (design::certify)
        assert!(
            o64.qp.iterations <= sub.max_iterations && o32.qp.iterations <= sub.max_iterations,
            "{name} instance {inst}: {} / {} iterations exceed the table bound {}",
            o64.qp.iterations,
            o32.qp.iterations,
            sub.max_iterations
        );
        match (o64.qp.status, &reference) {
            (QpStatus::Optimal, Some(r)) => {
                tally.optimal += 1;
                let err = r
                    .iter()
                    .zip(qp.z.iter())
                    .map(|(p, q)| (p - q).abs())
                    .fold(0.0, f64::max);
                tally.worst64 = tally.worst64.max(err);
                assert!(
                    err < 1e-6,
                    "{name} instance {inst}: f64 kernel differs from Clarabel by {err:.3e}"
                );
                let q32 = c32.last_qp().expect("f32 QP");
                if o32.qp.status == QpStatus::Optimal {
                    let err32 = r
                        .iter()
                        .zip(q32.z.iter())
                        .map(|(p, q)| (p - *q as f64).abs())
                        .fold(0.0, f64::max);
                    tally.worst32 = tally.worst32.max(err32);
                    assert!(
                        err32 < 2e-3,
                        "{name} instance {inst}: f32 kernel differs by {err32:.3e}"
                    );
                } else {
                    tally.status32_differs += 1;
                }
            }
            (QpStatus::Infeasible, None) => {
                tally.infeasible += 1;
                if o32.qp.status != QpStatus::Infeasible {
                    tally.status32_differs += 1;
                }
            }
            (s, r) => panic!(
                "{name} instance {inst}: kernel {s:?} but Clarabel {}",
                if r.is_some() {
                    "solved"
                } else {
                    "found no solution"
                }
            ),
        }
    }
    println!("{name}: {tally:?}");
    tally
}

#[test]
fn kernel_qp_matches_clarabel_on_the_paper_examples() {
    let mut total = 0;
    for (k, name) in ["example1.toml", "example2.toml", "example3.toml"]
        .iter()
        .enumerate()
    {
        let t = run(name, 3400, 11 + k as u64);
        total += t.optimal + t.infeasible;
        assert!(
            t.optimal > 1000,
            "{name}: too few feasible instances ({})",
            t.optimal
        );
        assert!(
            t.infeasible > 50,
            "{name}: too few infeasible instances ({})",
            t.infeasible
        );
        // f32 may disagree with f64 only on instances at the edge of feasibility
        assert!(
            t.status32_differs * 100 <= t.optimal + t.infeasible,
            "{name}: f32 status differs too often: {}",
            t.status32_differs
        );
    }
    assert!(total >= 10_000);
}
