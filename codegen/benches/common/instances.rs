//! QP instances of the kernel (Eq. 35) on the paper's examples, drawn as
//! `codegen/tests/qp_parity.rs` draws them: a random subsystem, topology and
//! remaining dwell time, own and neighbours' references spread over the terminal
//! sets, and a measured state inside (scaled) Z around the first reference, or in
//! one case of six in a corner of E (mostly infeasible).
//!
//! Each instance keeps the f64 and f32 controllers just before their step (to
//! replay `Controller::step`) and just after it (for `Controller::last_qp`).

use dswmpc_codegen::design::{Design, NoProgress};
use dswmpc_codegen::emit::plant::plant_data;
use dswmpc_kernel::controller::{Controller, Settings};
use dswmpc_kernel::tables::PlantTable;

/// Capacities of the paper's examples: nx = 2, nu = 1, three potential
/// neighbours, nz = nx + N nu = 7 (N = 5), reference windows of 8.
pub const NZ: usize = 7;
pub type C64 = Controller<f64, 2, 1, 3, NZ, 8>;
pub type C32 = Controller<f32, 2, 1, 3, NZ, 8>;

/// The tables of one example in both precisions, and its design.
pub struct Example {
    pub name: &'static str,
    pub p64: &'static PlantTable<f64>,
    pub p32: &'static PlantTable<f32>,
    pub design: Design,
}

impl Example {
    /// Design (and verify) `examples/paper/<name>` and leak its run-time tables.
    pub fn load(name: &'static str) -> Example {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../examples/paper")
            .join(name);
        let spec = dswmpc_codegen::spec::read_spec(&path)
            .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        let design = dswmpc_codegen::design_and_verify(&spec, &NoProgress)
            .unwrap_or_else(|e| panic!("{name}: design failed: {e}"))
            .0;
        let data = plant_data(&design).unwrap_or_else(|e| panic!("{name}: tables: {e}"));
        Example {
            name,
            p64: data.leak::<f64>(),
            p32: data.leak::<f32>(),
            design,
        }
    }
}

/// One drawn instance: the controllers before the step and after it.
pub struct Instance {
    /// Index of the example in the list given to [`generate`].
    pub example: usize,
    pub subsystem: usize,
    pub topology: usize,
    /// The measured state.
    pub x: [f64; 2],
    pub before64: C64,
    pub before32: C32,
    pub after64: C64,
    pub after32: C32,
}

impl Instance {
    /// Replay the f64 step on a fresh copy of `before64`.
    pub fn step64(&self, c: &mut C64) {
        let _ = std::hint::black_box(c.step(0, self.topology, &self.x));
    }
    /// Replay the f32 step on a fresh copy of `before32`.
    pub fn step32(&self, c: &mut C32) {
        let x = [self.x[0] as f32, self.x[1] as f32];
        let _ = std::hint::black_box(c.step(0, self.topology, &x));
    }
}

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

/// Draw `count` instances of example number `example` with the given seed (the
/// same draws as the parity test for the same seed). Instances whose step solved
/// no QP (a missing reference cannot happen here) are skipped.
pub fn generate(ex: &Example, example: usize, count: usize, seed: u64) -> Vec<Instance> {
    let (p64, p32, d) = (ex.p64, ex.p32, &ex.design);
    let mut rng = Rng(seed);
    let n = p64.horizon;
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
    let mut out = Vec::with_capacity(count);
    for inst in 0..count {
        let i = rng.below(p64.subsystems.len());
        let sub = &p64.subsystems[i];
        let top = rng.below(p64.topologies.len());
        let mode = sub.mode_of_topology[top] as usize;
        let delta = rng.below(p64.dwell_time + 1);
        let settings = Settings {
            initial_dwell: Some(delta),
            ..Settings::default()
        };
        let mut c64 = C64::new(p64, i, settings).expect("f64 controller");
        let mut c32 = C32::new(p32, i, settings).expect("f32 controller");
        let scale = 0.3 + 1.1 * rng.next();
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
        let e = if inst % 6 == 5 {
            let v = &evert[i][rng.below(evert[i].len())];
            let s = 0.8 + 0.4 * rng.next();
            [v[0] * s, v[1] * s]
        } else {
            let ez = 1.2 * rng.next();
            rng.point(&z[i][mode], ez)
        };
        let x = [x0[0] + e[0], x0[1] + e[1]];
        let (before64, before32) = (c64.clone(), c32.clone());
        let _ = c64.step(0, top, &x);
        let _ = c32.step(0, top, &[x[0] as f32, x[1] as f32]);
        if c64.last_qp().is_none() || c32.last_qp().is_none() {
            continue;
        }
        out.push(Instance {
            example,
            subsystem: i,
            topology: top,
            x,
            before64,
            before32,
            after64: c64,
            after32: c32,
        });
    }
    out
}
