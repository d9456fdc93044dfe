//! The plant process (`dswmpc-sim plant`, and the plant side of a bus run):
//! the plant of Eqs. 9-11, the switching signal and the kernel's coordinator,
//! the time master of the bus. Each tick: Sync and the Measurements (and at
//! t = 0 the start-up plan); then the frames of the nodes until every
//! Actuation and Heartbeat of the tick is in, or the deadline; an input that
//! did not arrive is zero (the plant's fallback, counted); the plant steps.
//! With a period, ticks start on a fixed schedule; without, as soon as the
//! last node answered.

use crate::bus::{CanFrame, Received, Transport, TransportStats};
use crate::plant::Plant;
use crate::record::{Row, RowQp, RowStatus, Run};
use crate::signal::Signal;
use crate::sim::{begin_tick, restart_plan, SimCoordinator, SimError};
use dswmpc_host::startup::StartPlan;
use dswmpc_kernel::coordinator::CoordinatorStats;
use dswmpc_kernel::real::Real;
use dswmpc_kernel::tables::PlantTable;
use nalgebra::DVector;
use std::io;
use std::time::{Duration, Instant};

/// How the plant keeps time.
#[derive(Debug, Clone, Copy)]
pub struct PlantTiming {
    /// The control period; zero: the next tick starts once every node answered.
    pub period: Duration,
    /// From the Sync to the tick's deadline (at most the period, if one is set).
    pub deadline: Duration,
}

impl Default for PlantTiming {
    fn default() -> Self {
        PlantTiming {
            period: Duration::ZERO,
            deadline: Duration::from_secs(1),
        }
    }
}

/// What the plant counted on the bus.
#[derive(Debug, Clone, Copy, Default)]
pub struct PlantStats {
    pub coordinator: CoordinatorStats,
    pub transport: TransportStats,
    /// Ticks that ended on the deadline (some node's Actuation or Heartbeat missing).
    pub deadline_ticks: u64,
    /// Restarts of every node from a plan of the state then, after a node
    /// stepped without a plan; those for which no plan was found (the state
    /// outside the start set: the nodes go on alone).
    pub restarts: u32,
    pub restarts_failed: u32,
}

/// Why a plant run stopped.
#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    #[error(transparent)]
    Setup(#[from] SimError),
    #[error("the bus: {0}")]
    Bus(#[from] io::Error),
}

/// The end of the run into `outbox`, said three times: a lost frame must
/// not leave a node waiting for its idle timeout.
fn end_run<T: Real>(coord: &mut SimCoordinator<'_, T>, outbox: &mut Vec<CanFrame>) {
    for _ in 0..3 {
        coord.end(&mut |id: u16, data: &[u8]| {
            outbox.push(CanFrame {
                id: u32::from(id),
                data: data.to_vec(),
            })
        });
    }
}

/// Run the plant of `tables` for `signal.len()` ticks from `x0` on `bus`,
/// with the host's start-up plan if given; the run's rows as the plant saw
/// them (the nodes' own records complete them, [`super::run`]).
#[allow(clippy::too_many_arguments)]
pub fn run_plant<T: Real>(
    controller: &str,
    tables: &PlantTable<'_, T>,
    plant: &Plant,
    signal: &Signal,
    x0: &[DVector<f64>],
    start: Option<&StartPlan>,
    bus: &mut dyn Transport,
    timing: PlantTiming,
    progress: &mut dyn FnMut(usize),
) -> Result<(Run, PlantStats), PlantError> {
    let m = tables.subsystems.len();
    let dims: Vec<(usize, usize)> = tables.subsystems.iter().map(|s| (s.nx, s.nu)).collect();
    let mut coord = SimCoordinator::<T>::new(tables).map_err(SimError::from)?;
    let mut x: Vec<DVector<f64>> = x0.to_vec();
    let mut rows = Vec::with_capacity(signal.len() * m);
    let mut stats = PlantStats::default();
    let mut outbox: Vec<CanFrame> = Vec::new();
    let mut plan_before: Option<dswmpc_host::startup::StartPlan> = None;
    let send_all = |bus: &mut dyn Transport, outbox: &mut Vec<CanFrame>| -> io::Result<()> {
        for f in outbox.drain(..) {
            bus.send(&f)?;
        }
        Ok(())
    };
    let began = Instant::now();
    let mut tick_ns = Vec::with_capacity(signal.len());
    for t in 0..signal.len() {
        let tick_start = if timing.period.is_zero() {
            Instant::now()
        } else {
            let at = began + timing.period * t as u32;
            std::thread::sleep(at.saturating_duration_since(Instant::now()));
            at
        };
        let topology = signal.at(t);
        // t = 0: the host's start plan; later, after a node stepped without a
        // plan (it rejoined), a plan of the state now restarts every node
        let restart = restart_plan(&coord, t, topology, &x);
        if let Some(plan) = &restart {
            stats.restarts += 1;
            stats.restarts_failed += u32::from(plan.is_none());
        }
        let plan_now = match (t, start) {
            (0, Some(p)) => Some(p),
            _ => restart.as_ref().and_then(|r| r.as_ref()),
        };
        let mut push = |id: u16, data: &[u8]| {
            outbox.push(CanFrame {
                id: u32::from(id),
                data: data.to_vec(),
            })
        };
        begin_tick(
            &mut coord,
            t,
            topology,
            &x,
            plan_now,
            plan_before.as_ref(),
            &mut push,
        )?;
        plan_before = plan_now.cloned();
        send_all(bus, &mut outbox)?;
        let deadline = tick_start + timing.deadline;
        while !coord.complete() {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                stats.deadline_ticks += 1;
                break;
            }
            if let Some(Received::Frame(f)) = bus.recv(left)? {
                coord.receive(f.id, &f.data);
            }
        }
        let reports = coord.deadline();
        if let Err(e) = crate::sim::foreign_tables(t, tables.digest, &reports[..]) {
            // a node of another design: refused, and every node told to stop
            end_run(&mut coord, &mut outbox);
            send_all(bus, &mut outbox)?;
            return Err(e.into());
        }
        let (u, _) = crate::sim::plant_inputs(&mut coord, &x, &dims);
        for i in 0..m {
            let r = &reports[i];
            rows.push(Row {
                t,
                subsystem: i,
                topology,
                x: x[i].iter().copied().collect(),
                u: u[i].iter().copied().collect(),
                x_nominal: Vec::new(),
                status: match r.u {
                    Some(_) => RowStatus::from_wire(r.status),
                    None => RowStatus::NoActuation,
                },
                qp_status: RowQp::None,
                iterations: u16::from(r.iterations),
                solve_ns: 0,
                replanned: r.replanned,
                alarm: r.alarm,
            });
        }
        x = plant.step(topology, &x, &u);
        tick_ns.push(tick_start.elapsed().as_nanos() as u64);
        progress(t);
    }
    end_run(&mut coord, &mut outbox);
    send_all(bus, &mut outbox)?;
    stats.coordinator = coord.stats();
    stats.transport = bus.stats();
    let run = Run {
        controller: controller.to_string(),
        startup: if start.is_some() {
            "coordinated"
        } else {
            "local"
        }
        .to_string(),
        spec_name: tables.name.to_string(),
        topology_names: tables
            .topology_names
            .iter()
            .map(|s| s.to_string())
            .collect(),
        dims,
        rows,
        final_x: x.iter().map(|v| v.iter().copied().collect()).collect(),
        tick_ns,
        bus: None,
        stability: None,
    };
    Ok((run, stats))
}
