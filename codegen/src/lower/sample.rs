//! Deterministic draws of the kernel QP's parameters (states, dwell times,
//! reference windows), the distribution the iteration bound is sampled on
//! ([`super::bound`]); the QP parity test and the benchmark draw from it too.

use crate::design::Design;
use dswmpc_kernel::controller::{Controller, Settings, SetupError};
use dswmpc_kernel::real::Real;
use dswmpc_kernel::tables::PlantTable;

/// Deterministic generator of QP parameters (also used by the tests and the
/// benchmark, so they all draw from the same distribution).
pub struct Sampler {
    state: u64,
    /// Extreme points ([`crate::poly::Polytope::extreme_points`]) of the sets
    /// the draws are convex combinations of.
    xf: Vec<Vec<Vec<Vec<f64>>>>,
    z: Vec<Vec<Vec<Vec<f64>>>>,
    de: Vec<Vec<Vec<Vec<f64>>>>,
    e: Vec<Vec<Vec<f64>>>,
}

/// One drawn parameter set for subsystem `subsystem`.
#[derive(Debug, Clone)]
pub struct Draw {
    pub subsystem: usize,
    pub topology: usize,
    pub dwell: usize,
    /// (owner, time k, x~, u~) for the own and every potential neighbour's window.
    pub references: Vec<(usize, u32, Vec<f64>, Vec<f64>)>,
    pub x: Vec<f64>,
}

impl Sampler {
    pub fn new(d: &Design, seed: u64) -> Self {
        Sampler {
            state: seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(1),
            xf: d
                .subsystems
                .iter()
                .map(|s| s.modes.iter().map(|m| m.xf.extreme_points()).collect())
                .collect(),
            z: d.subsystems
                .iter()
                .map(|s| s.modes.iter().map(|m| m.z.extreme_points()).collect())
                .collect(),
            de: d
                .subsystems
                .iter()
                .map(|s| s.modes.iter().map(|m| m.de.extreme_points()).collect())
                .collect(),
            e: d.subsystems.iter().map(|s| s.e.extreme_points()).collect(),
        }
    }

    pub fn uniform(&mut self) -> f64 {
        self.state = self
            .state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.state >> 11) as f64) / ((1u64 << 53) as f64)
    }

    pub fn below(&mut self, n: usize) -> usize {
        ((self.uniform() * n as f64) as usize).min(n.saturating_sub(1))
    }

    fn point(&mut self, verts: &[Vec<f64>], scale: f64) -> Vec<f64> {
        let dim = verts.first().map_or(0, |v| v.len());
        let w: Vec<f64> = verts.iter().map(|_| self.uniform().powi(3)).collect();
        let s: f64 = w.iter().sum::<f64>().max(1e-12);
        let mut p = vec![0.0; dim];
        for (v, wi) in verts.iter().zip(&w) {
            for (pk, vk) in p.iter_mut().zip(v) {
                *pk += vk * wi / s * scale;
            }
        }
        p
    }

    /// Draw a parameter set for `subsystem`; `inst` picks near (5 in 6) or far.
    pub fn draw<T: Real>(&mut self, plant: &PlantTable<T>, subsystem: usize, inst: usize) -> Draw {
        let sub = &plant.subsystems[subsystem];
        let topology = self.below(plant.topology_count);
        let mode = sub.mode_of_topology[topology] as usize;
        let dwell = self.below(plant.dwell_time + 1);
        let scale = 0.3 + 1.1 * self.uniform();
        // the windows as the closed loop makes them: each a nominal trajectory
        // (a reference is a former plan), from a point of a terminal set,
        // with steps perturbed inside the owner's dE. The neighbours' follow
        // their terminal law; the subsystem's own follows its prediction model
        // with the mode's neighbours' references, as the QP predicts.
        let mut owners: Vec<usize> = sub
            .potential_neighbors
            .iter()
            .map(|&j| j as usize)
            .collect();
        owners.push(subsystem);
        let mut windows: Vec<Window> = Vec::new();
        for &j in &owners {
            let sj = &plant.subsystems[j];
            let mj = if j == subsystem {
                mode
            } else {
                self.below(sj.modes.len())
            };
            let mut x = self.point(&self.xf[j][mj].clone(), scale);
            let (mut xs, mut us) = (Vec::new(), Vec::new());
            for k in 0..plant.horizon {
                let u: Vec<f64> = mul(sj.k, sj.nu, sj.nx, &x)
                    .into_iter()
                    .map(|v| v + 0.05 * (self.uniform() - 0.5))
                    .collect();
                xs.push(x.clone());
                us.push(u.clone());
                if k + 1 == plant.horizon {
                    break;
                }
                let mut next = mul(sj.a, sj.nx, sj.nx, &x);
                for (n, v) in next.iter_mut().zip(mul(sj.b, sj.nx, sj.nu, &u)) {
                    *n += v;
                }
                if j == subsystem {
                    for nb in sub.modes[mode].neighbors {
                        if let Some((_, xn, un)) = windows.iter().find(|w| w.0 == nb.index) {
                            let c = mul(nb.a, sj.nx, nb.nx, &xn[k]);
                            let d = mul(nb.b, sj.nx, nb.nu, &un[k]);
                            for (n, (p, q)) in next.iter_mut().zip(c.iter().zip(&d)) {
                                *n += p + q;
                            }
                        }
                    }
                }
                let w = 0.3 * self.uniform();
                let dev = self.point(&self.de[j][mj].clone(), w);
                for (n, v) in next.iter_mut().zip(dev) {
                    *n += v;
                }
                x = next;
            }
            windows.push((j, xs, us));
        }
        let mut references = Vec::new();
        let mut x0 = Vec::new();
        for (j, xs, us) in windows {
            if j == subsystem {
                x0 = xs[0].clone();
            }
            for (k, (x, u)) in xs.into_iter().zip(us).enumerate() {
                references.push((j, k as u32, x, u));
            }
        }
        let e = if inst % 6 == 5 {
            let n = self.e[subsystem].len();
            let pick = self.below(n);
            let v = self.e[subsystem][pick].clone();
            let s = 0.8 + 0.4 * self.uniform();
            v.iter().map(|c| c * s).collect()
        } else {
            let ez = 1.2 * self.uniform();
            let zv = self.z[subsystem][mode].clone();
            self.point(&zv, ez)
        };
        let x = x0.iter().zip(&e).map(|(a, b)| a + b).collect();
        Draw {
            subsystem,
            topology,
            dwell,
            references,
            x,
        }
    }
}

/// One drawn reference window: (owner, x~(0..N-1), u~(0..N-1)).
type Window = (usize, Vec<Vec<f64>>, Vec<Vec<f64>>);

/// y = M v for a row-major rows x cols matrix of the tables.
fn mul<T: Real>(m: &[T], rows: usize, cols: usize, v: &[f64]) -> Vec<f64> {
    (0..rows)
        .map(|r| {
            (0..cols)
                .map(|c| {
                    m.get(r * cols + c).map_or(0.0, |a| a.to_f64())
                        * v.get(c).copied().unwrap_or(0.0)
                })
                .sum()
        })
        .collect()
}

impl Draw {
    /// A fresh controller of the drawn subsystem with the drawn dwell time and
    /// reference windows loaded, ready for `step(0, self.topology, &self.state())`;
    /// the kernel's error if the plant exceeds the capacities.
    pub fn controller<
        't,
        T: Real,
        const NX: usize,
        const NU: usize,
        const NB: usize,
        const NZ: usize,
        const NK: usize,
    >(
        &self,
        plant: &'t PlantTable<'t, T>,
        cap: Option<u16>,
    ) -> Result<Controller<'t, T, NX, NU, NB, NZ, NK>, SetupError> {
        let settings = Settings {
            initial_dwell: Some(self.dwell),
            max_iterations: cap,
            ..Settings::default()
        };
        let mut c = Controller::new(plant, self.subsystem, settings)?;
        for (owner, k, x, u) in &self.references {
            load_reference(&mut c, *owner, *k, x, u);
        }
        Ok(c)
    }

    /// Prepare a second, warm-started step after `c.step(0, ..)` applied `u`:
    /// load each neighbour's reference entry at time N (its entry at N - 1
    /// again) and return the state at t = 1, the drawn state advanced by the
    /// subsystem's model with the coupling of the mode's neighbours taken at
    /// their references, plus a deviation of up to 5% of the state.
    pub fn advance<
        T: Real,
        const NX: usize,
        const NU: usize,
        const NB: usize,
        const NZ: usize,
        const NK: usize,
    >(
        &self,
        sampler: &mut Sampler,
        plant: &PlantTable<T>,
        c: &mut Controller<'_, T, NX, NU, NB, NZ, NK>,
        u: &[T],
    ) -> Vec<T> {
        let sub = &plant.subsystems[self.subsystem];
        let n = plant.horizon as u32;
        for (owner, k, x, u) in &self.references {
            if *owner != self.subsystem && *k + 1 == n {
                load_reference(c, *owner, n, x, u);
            }
        }
        let (nx, nu) = (sub.nx, sub.nu);
        let mut next: Vec<f64> = (0..nx)
            .map(|r| {
                (0..nx)
                    .map(|c| sub.a[r * nx + c].to_f64() * self.x[c])
                    .sum::<f64>()
                    + (0..nu)
                        .map(|c| sub.b[r * nu + c].to_f64() * u[c].to_f64())
                        .sum::<f64>()
            })
            .collect();
        let mode = &sub.modes[sub.mode_of_topology[self.topology] as usize];
        for nb in mode.neighbors {
            if let Some((_, _, xj, uj)) = self
                .references
                .iter()
                .find(|(o, k, _, _)| *o == nb.index && *k == 0)
            {
                for (r, v) in next.iter_mut().enumerate() {
                    *v += (0..nb.nx)
                        .map(|c| nb.a[r * nb.nx + c].to_f64() * xj[c])
                        .sum::<f64>()
                        + (0..nb.nu)
                            .map(|c| nb.b[r * nb.nu + c].to_f64() * uj[c])
                            .sum::<f64>();
                }
            }
        }
        next.iter()
            .map(|v| T::from_f64(v * (1.0 + 0.1 * (sampler.uniform() - 0.5))))
            .collect()
    }

    /// The drawn state in the float type T.
    pub fn state<T: Real>(&self) -> Vec<T> {
        self.x.iter().map(|v| T::from_f64(*v)).collect()
    }
}

/// `c.set_reference` with f64 data converted to the controller's float type.
fn load_reference<
    T: Real,
    const NX: usize,
    const NU: usize,
    const NB: usize,
    const NZ: usize,
    const NK: usize,
>(
    c: &mut Controller<'_, T, NX, NU, NB, NZ, NK>,
    owner: usize,
    tick: u32,
    x: &[f64],
    u: &[f64],
) {
    let x: Vec<T> = x.iter().map(|v| T::from_f64(*v)).collect();
    let u: Vec<T> = u.iter().map(|v| T::from_f64(*v)).collect();
    c.set_reference(owner, tick, &x, &u);
}
