//! The closed loop: the plant ([`crate::plant`]) as the bus's time master, one
//! kernel [`Node`] per subsystem fed and read only through frames on the bus
//! (DSwMPC and DeSwMPC), or the centralized CSwMPC reading the whole state.
//!
//! One tick: the plant sends Sync and every Measurement; the bus delivers in
//! rounds until no station has anything left to send; nodes that still have
//! not stepped step on the deadline; the plant applies the inputs of the
//! Actuation frames (an input that did not arrive is zero, and counted) and
//! advances by Eqs. 9-11.
#![allow(clippy::needless_range_loop)] // per-subsystem vectors indexed together

use crate::baselines::Centralized;
use crate::bus::{Bus, CanFrame};
use crate::plant::Plant;
use crate::record::{Row, RowQp, RowStatus, Run};
use crate::signal::Signal;
use crate::stability::{NodeTick, Witness};
use dswmpc_host::capacity::HOST_CAPACITY;
use dswmpc_host::startup::StartPlan;
use dswmpc_kernel::controller::{Settings, SetupError, StepOutput};
use dswmpc_kernel::coordinator::{CoordinatorError, NodeReport};
use dswmpc_kernel::real::Real;
use dswmpc_kernel::tables::PlantTable;
use nalgebra::DVector;
use std::time::Instant;

mod tick;

pub use tick::{begin_tick, foreign_tables, plant_inputs, restart_plan};

/// The simulator's nodes: the kernel node at the host capacities
/// (`dswmpc_host::capacity::HOST_CAPACITY`; any plant a host tool designs fits;
/// the firmware uses the exact sizes of its tables).
pub type SimNode<'t, T> = dswmpc_host::capacity::HostNode<'t, T>;

/// The plant side of the simulator's bus: the kernel's coordinator at the host
/// capacities, for every node id of the frame format.
pub type SimCoordinator<'t, T> = dswmpc_host::capacity::HostCoordinator<'t, T>;

/// Rounds of delivery per tick before the deadline beyond N (a re-plan at a
/// switch, the start plan, steps, actuations, and slack).
const EXTRA_ROUNDS: usize = 6;

/// Why a closed loop of nodes cannot run.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A node refused its tables (capacities, inconsistent tables, the QP factor).
    #[error("subsystem {subsystem}: the node cannot be set up: {source}")]
    NodeSetup {
        /// 1-based.
        subsystem: usize,
        source: SetupError,
    },
    /// The plant side refused the tables (more subsystems or larger ones than
    /// its capacities).
    #[error("the plant side cannot be set up: {0}")]
    Coordinator(#[from] CoordinatorError),
    /// Frames of the plant side could not be encoded (a dimension beyond the
    /// frame format): the run would go on without them.
    #[error("tick {tick}: {count} frame(s) of the plant side could not be encoded")]
    Unencodable { tick: usize, count: u32 },
    /// A node announced tables other than the plant's (its Heartbeat's
    /// digest): it runs another design, and the plant refuses it.
    #[error("tick {tick}: node {node} runs tables {theirs}, the plant runs {ours}: refused (every node must run the tables of the plant's design)")]
    ForeignTables {
        tick: usize,
        /// 1-based.
        node: usize,
        theirs: String,
        ours: String,
    },
}

impl From<SimError> for String {
    fn from(e: SimError) -> String {
        e.to_string()
    }
}

/// The step output of a [`SimNode`].
pub type SimStep<T> = StepOutput<T, { HOST_CAPACITY.nx }, { HOST_CAPACITY.nu }>;

/// A view into the nodes of a [`NodeLoop`] tick: every frame handed to a node
/// and every poll with the frames it sent and its step. The firmware replay's
/// recorder (`crate::trace`) is one; `()` sees nothing.
pub trait Tap<T: Real> {
    /// Tick `t` opens in `topology` (before the plant's Sync).
    fn tick(&mut self, _t: usize, _topology: usize) {}
    /// Node `node` (0-based) was handed a frame its acceptance filter takes.
    fn received(&mut self, _node: usize, _id: u32, _data: &[u8]) {}
    /// Node `node` was polled: the frames it sent, in order, and its step's
    /// output if a step ran.
    fn polled(
        &mut self,
        _node: usize,
        _deadline: bool,
        _sent: &[CanFrame],
        _out: Option<&SimStep<T>>,
    ) {
    }
}

impl<T: Real> Tap<T> for () {}

/// A closed loop to run: the tables, the plant, the switching signal, the
/// initial states and the start-up plan ([`dswmpc_host::startup`]; without
/// one every node starts alone).
#[derive(Clone, Copy)]
pub struct LoopSetup<'a, 't, T> {
    pub tables: &'a PlantTable<'t, T>,
    pub plant: &'a Plant,
    pub signal: &'a Signal,
    pub x0: &'a [DVector<f64>],
    pub start: Option<&'a StartPlan>,
}

/// Each QP a node solved, for `--dump-qp` (JSON lines in the kernel issue's format).
pub type QpSink<'a> = Option<&'a mut dyn FnMut(serde_json::Value)>;

/// Run the nodes of `tables` on `bus` for `signal.len()` steps from `x0`.
/// With a start-up plan ([`dswmpc_host::startup`]) the first Sync announces it and
/// the host sends it as each node's Reference frames; without, every node
/// starts alone.
pub fn run_nodes<T: Real>(
    controller: &str,
    setup: LoopSetup<'_, '_, T>,
    bus: &mut dyn Bus,
    dump: QpSink<'_>,
) -> Result<Run, SimError> {
    run_nodes_with(controller, setup, bus, dump, Settings::default())
}

/// [`run_nodes`] with the nodes' settings (a forced iteration cap).
pub fn run_nodes_with<T: Real>(
    controller: &str,
    setup: LoopSetup<'_, '_, T>,
    bus: &mut dyn Bus,
    mut dump: QpSink<'_>,
    settings: Settings,
) -> Result<Run, SimError> {
    let mut lp = NodeLoop::of(controller, setup, settings)?;
    for t in 0..setup.signal.len() {
        lp.step(setup.signal.at(t), bus, &mut dump)?;
    }
    Ok(lp.finish())
}

/// The closed loop of nodes, one tick at a time: the plant's state, the
/// nodes, the plant's frame counters and the rows so far. Cloneable, so that a
/// search (the falsifier) can try several topologies from the same instant.
#[derive(Clone)]
pub struct NodeLoop<'p, T: Real> {
    controller: String,
    tables: &'p PlantTable<'p, T>,
    plant: &'p Plant,
    nodes: Vec<SimNode<'p, T>>,
    /// The nodes' settings (a restarted node gets them too).
    settings: Settings,
    dims: Vec<(usize, usize)>,
    x: Vec<DVector<f64>>,
    t: usize,
    start: Option<StartPlan>,
    /// The plan sent at the tick before, if any (a node that missed a frame
    /// of it gets its window again).
    plan_before: Option<StartPlan>,
    coord: SimCoordinator<'p, T>,
    rows: Vec<Row>,
    tick_ns: Vec<u64>,
    /// Restarts of every node from a plan of the state then (a node stepped
    /// without a plan).
    restarts: u32,
    /// The decrease and jump checks of the stability argument.
    witness: Witness,
}

impl<'p, T: Real> NodeLoop<'p, T> {
    /// [`NodeLoop::new`] of a [`LoopSetup`]'s tables, plant, x0 and start
    /// plan (its signal is the caller's to step through).
    pub fn of(
        controller: &str,
        setup: LoopSetup<'p, 'p, T>,
        settings: Settings,
    ) -> Result<Self, SimError> {
        let LoopSetup {
            tables,
            plant,
            x0,
            start,
            ..
        } = setup;
        Self::new(controller, tables, plant, x0, start, settings)
    }

    /// The nodes of `tables` at t = 0 in state `x0`, with the host's start-up
    /// plan if given, every node with `settings`.
    pub fn new(
        controller: &str,
        tables: &'p PlantTable<'p, T>,
        plant: &'p Plant,
        x0: &[DVector<f64>],
        start: Option<&StartPlan>,
        settings: Settings,
    ) -> Result<Self, SimError> {
        let m = tables.subsystems.len();
        let nodes: Vec<SimNode<'p, T>> = (0..m)
            .map(|i| {
                SimNode::<'p, T>::new(tables, i, settings).map_err(|source| SimError::NodeSetup {
                    subsystem: i + 1,
                    source,
                })
            })
            .collect::<Result<_, _>>()?;
        let coord = SimCoordinator::new(tables)?;
        Ok(NodeLoop {
            controller: controller.to_string(),
            tables,
            plant,
            nodes,
            settings,
            dims: tables.subsystems.iter().map(|s| (s.nx, s.nu)).collect(),
            x: x0.to_vec(),
            t: 0,
            start: start.cloned(),
            plan_before: None,
            coord,
            rows: Vec::new(),
            tick_ns: Vec::new(),
            restarts: 0,
            witness: Witness::default(),
        })
    }

    /// Node i loses its memory: a fresh node in its place, as a node process
    /// killed and started again between two ticks would be.
    pub fn restart_node(&mut self, i: usize) -> Result<(), SimError> {
        let node = SimNode::<'p, T>::new(self.tables, i, self.settings).map_err(|source| {
            SimError::NodeSetup {
                subsystem: i + 1,
                source,
            }
        })?;
        if let Some(slot) = self.nodes.get_mut(i) {
            *slot = node;
        }
        Ok(())
    }

    /// The next tick's index.
    pub fn t(&self) -> usize {
        self.t
    }

    /// The plant's state now.
    pub fn state(&self) -> &[DVector<f64>] {
        &self.x
    }

    /// The rows recorded so far.
    pub fn rows(&self) -> &[Row] {
        &self.rows
    }

    /// The node of subsystem i.
    pub fn node(&self, i: usize) -> Option<&SimNode<'p, T>> {
        self.nodes.get(i)
    }

    /// The summed cost of the nodes' last plans (Eq. 35a), S of the
    /// stability witness; nodes without a plan count 0.
    pub fn summed_cost(&self) -> f64 {
        self.nodes
            .iter()
            .filter_map(|n| n.controller().plan_cost())
            .map(|c| c.cost.to_f64())
            .sum()
    }

    /// The run so far.
    pub fn finish(self) -> Run {
        Run {
            controller: self.controller,
            startup: if self.start.is_some() {
                "coordinated"
            } else {
                "local"
            }
            .to_string(),
            spec_name: self.tables.name.to_string(),
            topology_names: self
                .tables
                .topology_names
                .iter()
                .map(|s| s.to_string())
                .collect(),
            dims: self.dims,
            rows: self.rows,
            final_x: self.x.iter().map(|v| v.iter().copied().collect()).collect(),
            tick_ns: self.tick_ns,
            bus: None,
            stability: Some(self.witness.counts()),
        }
    }

    /// One tick in `topology`: Sync and Measurements, rounds of delivery
    /// until the bus is quiet, the deadline, the inputs applied.
    pub fn step(
        &mut self,
        topology: usize,
        bus: &mut dyn Bus,
        dump: &mut QpSink<'_>,
    ) -> Result<(), SimError> {
        self.step_tapped(topology, bus, dump, &mut ())
    }

    /// [`NodeLoop::step`], showing `tap` every frame handed to a node and
    /// every poll with what it sent (the recorder of `crate::trace`).
    pub fn step_tapped(
        &mut self,
        topology: usize,
        bus: &mut dyn Bus,
        dump: &mut QpSink<'_>,
        tap: &mut dyn Tap<T>,
    ) -> Result<(), SimError> {
        tap.tick(self.t, topology);
        let began = Instant::now();
        self.open_tick(topology, bus)?;
        let polled = self.deliver(bus, dump, tap);
        // the deadline: what each node reported; a missing input is replaced
        // from the node's packet
        let reports = self.coord.deadline();
        foreign_tables(self.t, self.tables.digest, &reports[..])?;
        let (u, actuated) = plant_inputs(&mut self.coord, &self.x, &self.dims);
        let applied = Applied {
            topology,
            reports: &reports[..],
            u: &u,
            actuated: &actuated,
        };
        self.record(&polled, &applied);
        self.x = self.plant.step(topology, &self.x, &u);
        self.t += 1;
        self.tick_ns.push(began.elapsed().as_nanos() as u64);
        Ok(())
    }

    /// The plant's Sync and Measurements, and the start-up plan (t = 0) or a
    /// restart's plan as Reference frames.
    fn open_tick(&mut self, topology: usize, bus: &mut dyn Bus) -> Result<(), SimError> {
        let t = self.t;
        let mut send = |id: u16, data: &[u8]| {
            bus.send(CanFrame {
                id: u32::from(id),
                data: data.to_vec(),
            })
        };
        let restart = restart_plan(&self.coord, t, topology, &self.x);
        self.restarts += u32::from(restart.is_some());
        let plan = match (t, self.start.as_ref()) {
            (0, Some(p)) => Some(p),
            _ => restart.as_ref().and_then(|r| r.as_ref()),
        };
        begin_tick(
            &mut self.coord,
            t,
            topology,
            &self.x,
            plan,
            self.plan_before.as_ref(),
            &mut send,
        )?;
        self.plan_before = plan.cloned();
        Ok(())
    }

    /// Rounds of delivery until the bus is quiet; then the deadline: the
    /// nodes that have not stepped step with what they have, and their
    /// frames get one more round. Each node's step output and its time.
    fn deliver(
        &mut self,
        bus: &mut dyn Bus,
        dump: &mut QpSink<'_>,
        tap: &mut dyn Tap<T>,
    ) -> Polled<T> {
        let m = self.nodes.len();
        let mut polled = Polled {
            outputs: vec![None; m],
            step_ns: vec![0u64; m],
        };
        let mut deadline = false;
        let max_rounds = self.tables.horizon + EXTRA_ROUNDS;
        for round in 0..max_rounds + 2 {
            let frames = bus.deliver();
            let quiet = frames.is_empty() && round > 0;
            if quiet && deadline {
                break;
            }
            if quiet || round >= max_rounds {
                deadline = true;
            }
            for f in &frames {
                // each node's acceptance filter, as on CAN hardware
                for (i, node) in self.nodes.iter_mut().enumerate() {
                    if node.accepts(f.id) {
                        tap.received(i, f.id, &f.data);
                        node.receive(f.id, &f.data);
                    }
                }
                self.coord.receive(f.id, &f.data);
            }
            for i in 0..m {
                self.poll_node(i, deadline, bus, dump, tap, &mut polled);
            }
        }
        polled
    }

    /// Poll node `i`: what it sends goes on the bus in its order, after the
    /// poll (the same queue as sending from inside it); a step's output, its
    /// time and its QP (to `dump`) are kept.
    fn poll_node(
        &mut self,
        i: usize,
        deadline: bool,
        bus: &mut dyn Bus,
        dump: &mut QpSink<'_>,
        tap: &mut dyn Tap<T>,
        polled: &mut Polled<T>,
    ) {
        let node = &mut self.nodes[i];
        let mut sent = Vec::new();
        let t0 = Instant::now();
        let out = node.poll(deadline, &mut |id, data| {
            sent.push(CanFrame {
                id: u32::from(id),
                data: data.to_vec(),
            })
        });
        let elapsed = t0.elapsed().as_nanos() as u64;
        tap.polled(i, deadline, &sent, out.as_ref());
        for f in sent {
            bus.send(f);
        }
        let Some(out) = out else { return };
        polled.step_ns[i] = elapsed;
        polled.outputs[i] = Some(out);
        if let (Some(sink), Some(qp)) = (dump.as_mut(), node.controller().last_qp()) {
            let mut rec = dswmpc_host::qpdump::record(
                &qp,
                serde_json::json!({ "controller": self.controller, "t": self.t, "subsystem": i + 1 }),
            );
            if let serde_json::Value::Object(o) = &mut rec {
                o.insert("solve_ns".into(), serde_json::json!(elapsed));
            }
            sink(rec);
        }
    }

    /// The tick's trajectory rows and the stability witness's observation.
    fn record(&mut self, polled: &Polled<T>, a: &Applied<'_>) {
        let (t, m) = (self.t, self.nodes.len());
        for i in 0..m {
            let (status, qp_status, iterations, x_nominal) = match &polled.outputs[i] {
                Some(o) => (
                    RowStatus::from(o.status),
                    RowQp::of_step(RowStatus::from(o.status), RowQp::from(o.qp.status)),
                    o.qp.iterations,
                    o.x_nominal[..self.dims[i].0]
                        .iter()
                        .map(|v| v.to_f64())
                        .collect(),
                ),
                None => (RowStatus::NoStep, RowQp::None, 0, Vec::new()),
            };
            let status = if !a.actuated[i] {
                RowStatus::NoActuation
            } else {
                status
            };
            self.rows.push(Row {
                t,
                subsystem: i,
                topology: a.topology,
                x: self.x[i].iter().copied().collect(),
                u: a.u[i].iter().copied().collect(),
                x_nominal,
                status,
                qp_status,
                iterations,
                solve_ns: polled.step_ns[i],
                replanned: a.reports[i].replanned,
                alarm: a.reports[i].alarm,
            });
        }
        let parts: Vec<NodeTick> = (0..m)
            .map(|i| {
                NodeTick::of(
                    polled.outputs[i].as_ref().map(|o| o.status),
                    a.actuated[i],
                    a.reports[i].replanned,
                    self.nodes[i].controller().plan_cost(),
                    t as u32,
                )
            })
            .collect();
        self.witness.observe(t, a.topology, &parts);
    }
}

/// What the nodes' polls of one tick gave: each node's step output (if it
/// stepped) and the time of that step.
struct Polled<T: Real> {
    outputs: Vec<Option<SimStep<T>>>,
    step_ns: Vec<u64>,
}

/// What the plant applied at a tick's deadline.
struct Applied<'a> {
    topology: usize,
    reports: &'a [NodeReport<{ HOST_CAPACITY.nu }>],
    u: &'a [DVector<f64>],
    actuated: &'a [bool],
}

/// Run the centralized CSwMPC (it reads the whole state; no bus).
pub fn run_central(
    central: &mut Centralized,
    spec_name: &str,
    topology_names: Vec<String>,
    dims: Vec<(usize, usize)>,
    plant: &Plant,
    signal: &Signal,
    x0: &[DVector<f64>],
) -> Run {
    let m = dims.len();
    let mut x: Vec<DVector<f64>> = x0.to_vec();
    let mut rows = Vec::new();
    for t in 0..signal.len() {
        let topology = signal.at(t);
        let xs: Vec<Vec<f64>> = x.iter().map(|v| v.iter().copied().collect()).collect();
        let step = central.step(topology, &xs);
        let u: Vec<DVector<f64>> = (0..m)
            .map(|i| DVector::from_vec(step.u[i].clone()))
            .collect();
        for i in 0..m {
            rows.push(Row {
                t,
                subsystem: i,
                topology,
                x: xs[i].clone(),
                u: step.u[i].clone(),
                x_nominal: Vec::new(),
                status: RowStatus::from(step.status),
                qp_status: RowQp::from(step.qp),
                iterations: step.iterations,
                solve_ns: step.solve_ns,
                replanned: false,
                alarm: 0,
            });
        }
        x = plant.step(topology, &x, &u);
    }
    Run {
        controller: "cswmpc".into(),
        startup: "none".into(),
        spec_name: spec_name.into(),
        topology_names,
        dims,
        rows,
        final_x: x.iter().map(|v| v.iter().copied().collect()).collect(),
        tick_ns: Vec::new(),
        bus: None,
        stability: None,
    }
}
