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

/// The run a plant station drives: `tables` for `signal.len()` ticks from
/// `x0`, with the host's start-up plan if given.
pub struct PlantJob<'a, T: Real> {
    /// The controller's name in the run's record.
    pub controller: &'a str,
    pub tables: &'a PlantTable<'a, T>,
    pub plant: &'a Plant,
    pub signal: &'a Signal,
    pub x0: &'a [DVector<f64>],
    pub start: Option<&'a StartPlan>,
}

/// Run the plant of `job` on `bus`; the run's rows as the plant saw them (the
/// nodes' own records complete them, [`super::run`]).
pub fn run_plant<T: Real>(
    job: &PlantJob<'_, T>,
    bus: &mut dyn Transport,
    timing: PlantTiming,
    progress: &mut dyn FnMut(usize),
) -> Result<(Run, PlantStats), PlantError> {
    let mut st = Station::new(job)?;
    let began = Instant::now();
    let mut tick_ns = Vec::with_capacity(job.signal.len());
    for t in 0..job.signal.len() {
        let tick_start = if timing.period.is_zero() {
            Instant::now()
        } else {
            let at = began + timing.period * t as u32;
            std::thread::sleep(at.saturating_duration_since(Instant::now()));
            at
        };
        let topology = job.signal.at(t);
        st.open(t, topology, job.start)?;
        st.send_all(bus)?;
        st.collect(bus, tick_start + timing.deadline)?;
        st.close(t, topology, job, bus)?;
        tick_ns.push(tick_start.elapsed().as_nanos() as u64);
        progress(t);
    }
    end_run(&mut st.coord, &mut st.outbox);
    st.send_all(bus)?;
    st.stats.coordinator = st.coord.stats();
    st.stats.transport = bus.stats();
    let tables = job.tables;
    let run = Run {
        controller: job.controller.to_string(),
        startup: if job.start.is_some() {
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
        dims: st.dims,
        rows: st.rows,
        final_x: st.x.iter().map(|v| v.iter().copied().collect()).collect(),
        tick_ns,
        bus: None,
        stability: None,
    };
    Ok((run, st.stats))
}

/// The plant station's state over a run.
struct Station<'a, T: Real> {
    coord: SimCoordinator<'a, T>,
    dims: Vec<(usize, usize)>,
    x: Vec<DVector<f64>>,
    rows: Vec<Row>,
    stats: PlantStats,
    /// Frames to send, in order.
    outbox: Vec<CanFrame>,
    /// The plan sent at the tick before, if any.
    plan_before: Option<StartPlan>,
}

impl<'a, T: Real> Station<'a, T> {
    fn new(job: &PlantJob<'a, T>) -> Result<Self, PlantError> {
        let tables = job.tables;
        Ok(Self {
            coord: SimCoordinator::<T>::new(tables).map_err(SimError::from)?,
            dims: tables.subsystems.iter().map(|s| (s.nx, s.nu)).collect(),
            x: job.x0.to_vec(),
            rows: Vec::with_capacity(job.signal.len() * tables.subsystems.len()),
            stats: PlantStats::default(),
            outbox: Vec::new(),
            plan_before: None,
        })
    }

    fn send_all(&mut self, bus: &mut dyn Transport) -> io::Result<()> {
        for f in self.outbox.drain(..) {
            bus.send(&f)?;
        }
        Ok(())
    }

    /// Sync and Measurements of tick `t`, with a plan: at t = 0 the host's
    /// start plan; later, after a node stepped without a plan (it rejoined),
    /// a plan of the state now restarts every node.
    fn open(
        &mut self,
        t: usize,
        topology: usize,
        start: Option<&StartPlan>,
    ) -> Result<(), PlantError> {
        let restart = restart_plan(&self.coord, t, topology, &self.x);
        if let Some(plan) = &restart {
            self.stats.restarts += 1;
            self.stats.restarts_failed += u32::from(plan.is_none());
        }
        let plan_now = match (t, start) {
            (0, Some(p)) => Some(p),
            _ => restart.as_ref().and_then(|r| r.as_ref()),
        };
        let outbox = &mut self.outbox;
        let mut push = |id: u16, data: &[u8]| {
            outbox.push(CanFrame {
                id: u32::from(id),
                data: data.to_vec(),
            })
        };
        begin_tick(
            &mut self.coord,
            t,
            topology,
            &self.x,
            plan_now,
            self.plan_before.as_ref(),
            &mut push,
        )?;
        self.plan_before = plan_now.cloned();
        Ok(())
    }

    /// The nodes' frames until every Actuation and Heartbeat of the tick is
    /// in, or the deadline.
    fn collect(&mut self, bus: &mut dyn Transport, deadline: Instant) -> io::Result<()> {
        while !self.coord.complete() {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                self.stats.deadline_ticks += 1;
                break;
            }
            if let Some(Received::Frame(f)) = bus.recv(left)? {
                self.coord.receive(f.id, &f.data);
            }
        }
        Ok(())
    }

    /// The deadline: the nodes' reports (a node of another design ends the
    /// run), the inputs applied, the rows recorded, the plant stepped.
    fn close(
        &mut self,
        t: usize,
        topology: usize,
        job: &PlantJob<'_, T>,
        bus: &mut dyn Transport,
    ) -> Result<(), PlantError> {
        let reports = self.coord.deadline();
        if let Err(e) = crate::sim::foreign_tables(t, job.tables.digest, &reports[..]) {
            // a node of another design: refused, and every node told to stop
            end_run(&mut self.coord, &mut self.outbox);
            self.send_all(bus)?;
            return Err(e.into());
        }
        let (u, _) = crate::sim::plant_inputs(&mut self.coord, &self.x, &self.dims);
        for (i, r) in reports.iter().enumerate().take(self.dims.len()) {
            self.rows.push(Row {
                t,
                subsystem: i,
                topology,
                x: self.x[i].iter().copied().collect(),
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
        self.x = job.plant.step(topology, &self.x, &u);
        Ok(())
    }
}
