//! Offline bound on the kernel QP's iterations, by sampling.
//!
//! Method (stated, not an exact certification): for every subsystem, draw
//! `SAMPLES` parameter sets over all its local modes, every remaining dwell time
//! 0..=d and every topology of the mode. Each reference window is a nominal
//! trajectory, as a former plan is: it starts at a point of a terminal set
//! (scaled 0.3-1.4; each neighbour in one of its modes), steps by the terminal
//! law (inputs near it) for a neighbour and by the prediction model with the
//! mode's neighbours' references for the subsystem itself, each step perturbed
//! by a point of 0.3 dE. The state is the first reference plus a point of 1.2 Z
//! (one draw in six far away, in a corner of E, which is mostly infeasible). The kernel controller itself (the same code as the firmware) then
//! builds and solves each QP in f64 and in f32, with a generous cap, cold at
//! t = 0 and, where that was optimal, warm-started at t = 1 from the advanced
//! state ([`Draw::advance`]), so the bound covers both starts. The stored
//! bound is twice the largest count seen plus 5; the tests check that no solve,
//! in sampling with other seeds and in the closed loops, exceeds it.

use super::Design;
use crate::error::DesignError;
use crate::lower::{plant_data, PlantData};
use dswmpc_kernel::controller::{Controller, Settings};
use dswmpc_kernel::qp::QpStatus;
use dswmpc_kernel::real::Real;
use dswmpc_kernel::tables::PlantTable;

/// Samples per subsystem.
pub const SAMPLES: usize = 1500;
/// Bound used when sampling is impossible (capacities exceeded).
pub const FALLBACK_BOUND: u16 = 200;
/// Cap during sampling.
const SAMPLING_CAP: u16 = 1000;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IterationBound {
    pub samples: usize,
    pub max_seen: u16,
    pub bound: u16,
}

/// Capacities of the sampling controller (host only; large).
pub type HostController<'t, T> = Controller<'t, T, 6, 3, 12, 48, 24>;

/// Deterministic generator of QP parameters (also used by the tests and the
/// benchmark, so they all draw from the same distribution).
pub struct Sampler {
    state: u64,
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
                .map(|s| s.modes.iter().map(|m| m.xf.vertices()).collect())
                .collect(),
            z: d.subsystems
                .iter()
                .map(|s| s.modes.iter().map(|m| m.z.vertices()).collect())
                .collect(),
            de: d
                .subsystems
                .iter()
                .map(|s| s.modes.iter().map(|m| m.de.vertices()).collect())
                .collect(),
            e: d.subsystems.iter().map(|s| s.e.vertices()).collect(),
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
        let topology = self.below(plant.topologies.len());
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
    /// None if the plant exceeds the capacities.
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
    ) -> Option<Controller<'t, T, NX, NU, NB, NZ, NK>> {
        let settings = Settings {
            initial_dwell: Some(self.dwell),
            max_iterations: cap,
            ..Settings::default()
        };
        let mut c = Controller::new(plant, self.subsystem, settings).ok()?;
        for (owner, k, x, u) in &self.references {
            load_reference(&mut c, *owner, *k, x, u);
        }
        Some(c)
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

/// Load a draw into a fresh controller and step twice: a cold start at t = 0
/// and, if it was optimal, a warm start at t = 1 ([`Draw::advance`]). Returns
/// each QP's status and iteration count, or None if the plant exceeds the host
/// capacities.
pub fn solve_draw<'t, T: Real>(
    sampler: &mut Sampler,
    plant: &'t PlantTable<'t, T>,
    draw: &Draw,
    cap: Option<u16>,
) -> Option<Vec<(QpStatus, u16)>> {
    let mut c: HostController<'t, T> = draw.controller(plant, cap)?;
    let out = c.step(0, draw.topology, &draw.state::<T>());
    let mut solves = vec![(out.qp.status, out.qp.iterations)];
    if out.qp.status == QpStatus::Optimal {
        let x1 = draw.advance(sampler, plant, &mut c, &out.u);
        let out1 = c.step(1, draw.topology, &x1);
        if c.last_qp().is_some() {
            solves.push((out1.qp.status, out1.qp.iterations));
        }
    }
    Some(solves)
}

/// The iteration bound of every subsystem of a design.
pub fn iteration_bounds(d: &Design, seed: u64) -> Result<Vec<IterationBound>, DesignError> {
    sample_bounds(d, &plant_data(d)?, seed, None)
}

/// The iteration bound of every subsystem of `data`, tables made from the
/// design `d` (the DSwMPC's, or the DeSwMPC's of
/// [`crate::lower::plant_data_decentralized`]), by the method of this
/// module; `label` names the tables in errors (e.g. `DeSwMPC`).
pub fn sample_bounds(
    d: &Design,
    data: &PlantData,
    seed: u64,
    label: Option<&str>,
) -> Result<Vec<IterationBound>, DesignError> {
    let arena = bumpalo::Bump::new();
    let p64: &PlantTable<f64> = data.tables_in(&arena);
    let p32: &PlantTable<f32> = data.tables_in(&arena);
    let mut sampler = Sampler::new(d, seed);
    let mut out = Vec::new();
    for i in 0..p64.subsystems.len() {
        let mut max_seen = 0u16;
        let mut ok = true;
        for inst in 0..SAMPLES {
            let draw = sampler.draw(p64, i, inst);
            for r in [
                solve_draw(&mut sampler, p64, &draw, Some(SAMPLING_CAP)),
                solve_draw(&mut sampler, p32, &draw, Some(SAMPLING_CAP)),
            ] {
                let Some(solves) = r else {
                    ok = false;
                    continue;
                };
                for (status, it) in solves {
                    if status == QpStatus::IterationCap {
                        return Err(DesignError::at(
                            Some(i),
                            label,
                            "QP",
                            format!("a sampled QP needed more than {SAMPLING_CAP} iterations"),
                        ));
                    }
                    max_seen = max_seen.max(it);
                }
            }
            if !ok {
                break;
            }
        }
        let bound = if ok {
            max_seen.saturating_mul(2).saturating_add(5)
        } else {
            FALLBACK_BOUND
        };
        out.push(IterationBound {
            samples: if ok { SAMPLES } else { 0 },
            max_seen,
            bound,
        });
    }
    Ok(out)
}
