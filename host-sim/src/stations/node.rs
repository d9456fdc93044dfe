//! A node process (`dswmpc-sim node`): one subsystem's kernel `Node` on a real
//! bus. The node steps as soon as the tick's Sync, its Measurement and every
//! reference its QP reads are in; `deadline` after the Sync it steps with what
//! it has (the kernel's fallback). It exits on the plant's end-of-run Sync,
//! or with an error when no Sync came for `idle_timeout`.

use super::StepRecord;
use crate::bus::{CanFrame, Received, Transport, TransportStats};
use crate::record::{RowQp, RowStatus};
use crate::sim::{SimError, SimNode};
use dswmpc_kernel::controller::Settings;
use dswmpc_kernel::node::NodeStats;
use dswmpc_kernel::real::Real;
use dswmpc_kernel::tables::PlantTable;
use std::io;
use std::time::{Duration, Instant};

/// How a node process keeps time.
#[derive(Debug, Clone, Copy)]
pub struct NodeTiming {
    /// From the Sync to the forced step.
    pub deadline: Duration,
    /// No Sync for this long: the plant is gone, the process ends (an error).
    pub idle_timeout: Duration,
}

impl Default for NodeTiming {
    fn default() -> Self {
        NodeTiming {
            deadline: Duration::from_millis(500),
            idle_timeout: Duration::from_secs(30),
        }
    }
}

/// What a node process did.
#[derive(Debug, Clone, Copy)]
pub struct NodeSummary {
    pub steps: usize,
    pub node: NodeStats,
    pub transport: TransportStats,
    /// Frames the transport refused to send (counted, the node goes on).
    pub send_errors: u64,
    /// Ticks that ended (a new Sync) before the node stepped or reached its deadline.
    pub missed_ticks: u64,
}

/// Why a node process stopped early.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error(transparent)]
    Setup(#[from] SimError),
    #[error("the bus: {0}")]
    Bus(#[from] io::Error),
    #[error("no Sync for {0:?}: the plant is gone")]
    Idle(Duration),
}

/// What a node process runs on: its bus, its deadline, and what it tells its
/// parent (`ready` once the filter is set, `record` at every step).
pub struct NodeIo<'a> {
    pub bus: &'a mut dyn Transport,
    pub timing: NodeTiming,
    pub ready: &'a mut dyn FnMut(),
    pub record: &'a mut dyn FnMut(&StepRecord),
}

/// The kernel node of subsystem `index` (0-based), its set-up error naming
/// the subsystem.
pub(crate) fn kernel_node<'t, T: Real>(
    tables: &'t PlantTable<'t, T>,
    index: usize,
    settings: Settings,
) -> Result<SimNode<'t, T>, SimError> {
    SimNode::<T>::new(tables, index, settings).map_err(|source| SimError::NodeSetup {
        subsystem: index + 1,
        source,
    })
}

/// Run node `index` of `tables` on `io.bus` until the end of the run.
pub fn run_node<T: Real>(
    tables: &PlantTable<'_, T>,
    index: usize,
    settings: Settings,
    io: NodeIo<'_>,
) -> Result<NodeSummary, NodeError> {
    let NodeIo {
        bus,
        timing,
        ready,
        record,
    } = io;
    let mut node = kernel_node::<T>(tables, index, settings)?;
    bus.set_filter(&|id| node.accepts(id))?;
    ready();
    let nx = tables.subsystems[index].nx;
    let mut tick = None;
    let mut deadline_at: Option<Instant> = None;
    let mut last_sync = Instant::now();
    let (mut steps, mut send_errors, mut missed) = (0usize, 0u64, 0u64);
    let mut outbox: Vec<CanFrame> = Vec::new();
    loop {
        let wait = deadline_at
            .map_or(Duration::from_millis(200), |d| {
                d.saturating_duration_since(Instant::now())
            })
            .max(Duration::from_micros(1));
        if let Some(Received::Frame(f)) = bus.recv(wait)? {
            node.receive(f.id, &f.data);
            if node.ended() {
                break;
            }
            if node.tick() != tick {
                if deadline_at.is_some() && tick.is_some() {
                    // the plant began a new tick before this node stepped
                    if missed == 0 {
                        eprintln!(
                            "node {}: tick {} ended before the node's deadline ({:?}): is the deadline past the plant's period?",
                            index + 1,
                            tick.unwrap_or(0),
                            timing.deadline
                        );
                    }
                    missed += 1;
                }
                tick = node.tick();
                last_sync = Instant::now();
                deadline_at = Some(last_sync + timing.deadline);
            }
        }
        let due = deadline_at.is_some_and(|d| Instant::now() >= d);
        let t0 = Instant::now();
        let out = node.poll(due, &mut |id, data| {
            outbox.push(CanFrame {
                id: u32::from(id),
                data: data.to_vec(),
            })
        });
        let poll_ns = t0.elapsed().as_nanos() as u64;
        for f in outbox.drain(..) {
            // a full queue (a flooded bus) loses this frame, not the node
            if bus.send(&f).is_err() {
                send_errors += 1;
            }
        }
        if let Some(out) = out {
            deadline_at = None;
            steps += 1;
            record(&StepRecord {
                t: node.tick().unwrap_or(0) as usize,
                status: RowStatus::from(out.status),
                qp_status: RowQp::of_step(RowStatus::from(out.status), RowQp::from(out.qp.status)),
                iterations: out.qp.iterations,
                solve_ns: poll_ns,
                x_nominal: out.x_nominal[..nx].iter().map(|v| v.to_f64()).collect(),
                forced: due,
            });
        }
        if last_sync.elapsed() > timing.idle_timeout {
            return Err(NodeError::Idle(timing.idle_timeout));
        }
    }
    Ok(NodeSummary {
        steps,
        node: node.stats(),
        transport: bus.stats(),
        send_errors,
        missed_ticks: missed,
    })
}
