//! Scale runs: many subsystems in one process on several cores.
//!
//! A CAN bus holds at most 128 nodes in the id scheme of docs/frames.md (7-bit
//! node index), and a real bus far fewer, so a plant of hundreds of
//! subsystems is not one bus. Here the kernel controllers of all subsystems run
//! in one process, split over `threads` worker threads, and their references
//! go straight to the subscribers' windows (`Controller::set_reference`), as
//! the Reference frames would take them (without the frames' f32 rounding).
//! Every step of every controller is the same kernel code as on a node; what
//! this measures is the cost of the controllers as M grows, with the plant and
//! the exchange on top.

use crate::plant::Plant;
use crate::signal::Signal;
use dswmpc_host::startup::StartPlan;
use dswmpc_kernel::controller::{Controller, Settings, StepOutput, StepStatus};
use dswmpc_kernel::real::Real;
use dswmpc_kernel::tables::PlantTable;
use nalgebra::DVector;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Barrier, Mutex, RwLock};
use std::time::Instant;

/// One worker's step outputs of a tick, with each step's time in ns.
type Slot<T, const NX: usize, const NU: usize> = Mutex<Vec<(StepOutput<T, NX, NU>, u64)>>;

/// What a scale run measured.
#[derive(Debug, Clone, PartialEq)]
pub struct ScaleRun {
    pub subsystems: usize,
    pub steps: usize,
    pub threads: usize,
    /// Wall time of the closed loop (controllers, exchange, plant), seconds.
    pub seconds: f64,
    /// Closed-loop steps of the whole plant per second.
    pub steps_per_second: f64,
    /// Wall time per subsystem-step, nanoseconds (seconds / (steps M)).
    pub ns_per_subsystem_step: f64,
    /// The controllers' own step time summed over all, per subsystem-step
    /// (CPU time in the kernel, whatever the thread count).
    pub kernel_ns_per_subsystem_step: f64,
    /// Subsystem-steps whose state or input left its constraint set.
    pub violations: usize,
    /// Steps not solved to optimality (fallbacks, no plan).
    pub fallbacks: usize,
    pub max_iterations: u16,
    /// Infinity norm of the whole state at the end.
    pub final_norm: f64,
}

/// Run `tables` in closed loop from `x0` along `signal`, the controllers
/// started on `start` and stepped on `threads` threads. The controllers'
/// capacities are the const parameters (states, inputs, neighbours, QP
/// variables, window), as on a node: exact sizes keep each controller small
/// (the simulator's `SimNode` capacities fit any plant but make each
/// controller several times larger, and M of them no longer fit the caches).
pub fn run<
    't,
    T: Real + Send + Sync,
    const NX: usize,
    const NU: usize,
    const NB: usize,
    const NZ: usize,
    const NK: usize,
>(
    tables: &'t PlantTable<'t, T>,
    plant: &Plant,
    signal: &Signal,
    x0: &[DVector<f64>],
    start: &StartPlan,
    threads: usize,
) -> Result<ScaleRun, String> {
    let m = tables.subsystems.len();
    let threads = threads.clamp(1, m.max(1));
    let mut ctrls = controllers::<T, NX, NU, NB, NZ, NK>(tables, start)?;
    let publishers = publishers(tables);
    // one chunk of controllers per thread: the main thread's own chunk and
    // `threads - 1` persistent workers, in four phases per tick separated by
    // barriers: (1) every thread steps its chunk on x(t); (2) the main thread
    // gathers the outputs; (3) every thread hands the new references to its
    // chunk, and the main thread then advances the plant; (4) the tick ends
    let chunk = m.div_ceil(threads);
    let chunks = m.div_ceil(chunk);
    let barrier = Barrier::new(chunks);
    let topology = AtomicUsize::new(0);
    let xs: RwLock<Vec<DVector<f64>>> = RwLock::new(x0.to_vec());
    let slots: Vec<Slot<T, NX, NU>> = (0..chunks).map(|_| Mutex::new(Vec::new())).collect();
    let all: RwLock<Vec<StepOutput<T, NX, NU>>> = RwLock::new(Vec::new());
    let steps = signal.len();
    let mut tally = Tally::default();
    // phase (1) of one chunk
    let step_part = |c: usize, part: &mut [Controller<'t, T, NX, NU, NB, NZ, NK>], t: usize| {
        let tp = topology.load(Ordering::Acquire);
        let mut mine = Vec::with_capacity(part.len());
        {
            let x = xs.read().unwrap_or_else(|e| e.into_inner());
            for (k, ctrl) in part.iter_mut().enumerate() {
                let xi: Vec<T> = x[c * chunk + k].iter().map(|v| T::from_f64(*v)).collect();
                let s = Instant::now();
                let out = ctrl.step(t as u32, tp, &xi);
                mine.push((out, s.elapsed().as_nanos() as u64));
            }
        }
        *slots[c].lock().unwrap_or_else(|e| e.into_inner()) = mine;
    };
    // phase (3) of one chunk
    let exchange_part = |c: usize, part: &mut [Controller<'t, T, NX, NU, NB, NZ, NK>]| {
        let all = all.read().unwrap_or_else(|e| e.into_inner());
        for (k, ctrl) in part.iter_mut().enumerate() {
            for &i in &publishers[c * chunk + k] {
                let Some(out) = all.get(i) else { continue };
                if matches!(out.status, StepStatus::NoPlan | StepStatus::BadInput) {
                    continue;
                }
                let s = &tables.subsystems[i];
                ctrl.set_reference(i, out.ref_tick, &out.x_ref[..s.nx], &out.u_ref[..s.nu]);
            }
        }
    };
    let t0 = Instant::now();
    std::thread::scope(|scope| {
        let mut parts = ctrls.chunks_mut(chunk);
        let own = parts.next().unwrap_or_default();
        for (c, part) in parts.enumerate() {
            let (barrier, step_part, exchange_part) = (&barrier, &step_part, &exchange_part);
            scope.spawn(move || {
                for t in 0..steps {
                    barrier.wait();
                    step_part(c + 1, part, t);
                    barrier.wait();
                    barrier.wait();
                    exchange_part(c + 1, part);
                    barrier.wait();
                }
            });
        }
        for t in 0..steps {
            let tp = signal.at(t);
            topology.store(tp, Ordering::Release);
            barrier.wait();
            step_part(0, own, t);
            barrier.wait();
            let mut outs = Vec::with_capacity(m);
            for slot in &slots {
                outs.append(&mut slot.lock().unwrap_or_else(|e| e.into_inner()));
            }
            let x = xs.read().unwrap_or_else(|e| e.into_inner()).clone();
            let u = tally.inputs(&outs, tables, plant, &x);
            *all.write().unwrap_or_else(|e| e.into_inner()) =
                outs.into_iter().map(|(o, _)| o).collect();
            barrier.wait();
            exchange_part(0, own);
            let next = plant.step(tp, &x, &u);
            *xs.write().unwrap_or_else(|e| e.into_inner()) = next;
            barrier.wait();
        }
    });
    let x = xs.into_inner().unwrap_or_else(|e| e.into_inner());
    Ok(tally.report(&x, steps, threads, t0.elapsed().as_secs_f64()))
}

/// Whose references each subsystem's controller keeps windows of: its
/// potential neighbours.
fn publishers<T: Real>(tables: &PlantTable<'_, T>) -> Vec<Vec<usize>> {
    tables
        .subsystems
        .iter()
        .map(|s| {
            s.potential_neighbors
                .iter()
                .map(|&i| usize::from(i))
                .collect()
        })
        .collect()
}

/// Every subsystem's controller, its windows holding the start-up plan of
/// itself and of the subsystems it listens to.
fn controllers<
    't,
    T: Real,
    const NX: usize,
    const NU: usize,
    const NB: usize,
    const NZ: usize,
    const NK: usize,
>(
    tables: &'t PlantTable<'t, T>,
    start: &StartPlan,
) -> Result<Vec<Controller<'t, T, NX, NU, NB, NZ, NK>>, String> {
    let m = tables.subsystems.len();
    let mut ctrls: Vec<Controller<'t, T, NX, NU, NB, NZ, NK>> = (0..m)
        .map(|i| {
            Controller::<'t, T, NX, NU, NB, NZ, NK>::new(tables, i, Settings::default())
                .map_err(|e| format!("subsystem {}: {e}", i + 1))
        })
        .collect::<Result<_, _>>()?;
    let mut subscribers: Vec<Vec<usize>> = vec![Vec::new(); m];
    for (j, p) in publishers(tables).iter().enumerate() {
        for &i in p {
            subscribers[i].push(j);
        }
    }
    let conv = |v: &[f64]| -> Vec<T> { v.iter().map(|x| T::from_f64(*x)).collect() };
    // the start-up plan: every window x~(0..N-1), u~(0..N-1)
    for i in 0..m {
        for k in 0..tables.horizon {
            let (x, u) = (conv(&start.x[i][k]), conv(&start.u[i][k]));
            ctrls[i].set_reference(i, k as u32, &x, &u);
            for &j in &subscribers[i] {
                ctrls[j].set_reference(i, k as u32, &x, &u);
            }
        }
    }
    Ok(ctrls)
}

/// What the main thread counts over the run.
#[derive(Default)]
struct Tally {
    violations: usize,
    fallbacks: usize,
    max_iterations: u16,
    kernel_ns: u128,
}

impl Tally {
    /// Phase (2) of a tick: the inputs of the gathered step outputs in the
    /// state `x`, each step counted (its time, iterations, status, and
    /// whether its state and input were admissible).
    fn inputs<T: Real, const NX: usize, const NU: usize>(
        &mut self,
        outs: &[(StepOutput<T, NX, NU>, u64)],
        tables: &PlantTable<'_, T>,
        plant: &Plant,
        x: &[DVector<f64>],
    ) -> Vec<DVector<f64>> {
        let mut u = Vec::with_capacity(outs.len());
        for (i, (out, ns)) in outs.iter().enumerate() {
            self.kernel_ns += u128::from(*ns);
            self.max_iterations = self.max_iterations.max(out.qp.iterations);
            if out.status != StepStatus::Optimal {
                self.fallbacks += 1;
            }
            let nu = tables.subsystems[i].nu;
            let ui = DVector::from_iterator(nu, out.u[..nu].iter().map(|v| v.to_f64()));
            if !plant.admissible(i, &x[i], &ui) {
                self.violations += 1;
            }
            u.push(ui);
        }
        u
    }

    /// The run's figures: `steps` ticks of the plant ending in `x`, on
    /// `threads` threads, in `seconds`.
    fn report(self, x: &[DVector<f64>], steps: usize, threads: usize, seconds: f64) -> ScaleRun {
        let m = x.len();
        let final_norm = x
            .iter()
            .flat_map(|v| v.iter())
            .fold(0.0f64, |a, v| a.max(v.abs()));
        let sub_steps = (steps * m).max(1) as f64;
        ScaleRun {
            subsystems: m,
            steps,
            threads,
            seconds,
            steps_per_second: steps as f64 / seconds.max(1e-12),
            ns_per_subsystem_step: seconds * 1e9 / sub_steps,
            kernel_ns_per_subsystem_step: self.kernel_ns as f64 / sub_steps,
            violations: self.violations,
            fallbacks: self.fallbacks,
            max_iterations: self.max_iterations,
            final_norm,
        }
    }
}
