//! The plant side of one tick, shared by the in-process loop
//! ([`super::NodeLoop`]) and the plant process (`crate::stations::plant`):
//! its opening frames, a restart's plan, the inputs applied at the deadline,
//! and the refusal of a node of another design.

use super::{SimCoordinator, SimError};
use dswmpc_host::startup::StartPlan;
use dswmpc_kernel::real::Real;
use nalgebra::DVector;

/// [`SimError::ForeignTables`] for the first node of `reports` that announced
/// a digest other than `ours`, at `tick`.
pub fn foreign_tables<const NU: usize>(
    tick: usize,
    ours: dswmpc_kernel::tables::TablesDigest,
    reports: &[dswmpc_kernel::coordinator::NodeReport<NU>],
) -> Result<(), SimError> {
    match reports.iter().position(|r| r.foreign.is_some()) {
        None => Ok(()),
        Some(i) => Err(SimError::ForeignTables {
            tick,
            node: i + 1,
            theirs: dswmpc_host::file::hex(&reports[i].foreign.unwrap_or_default().0),
            ours: dswmpc_host::file::hex(&ours.0),
        }),
    }
}

/// The inputs the plant applies at the deadline of a tick, after
/// [`SimCoordinator::deadline`]: each node's Actuation, or the coordinator's
/// replacement from the node's packet (docs/notes.md, "Single faults"),
/// computed from the measured state as the Measurement carried it (f32).
/// Also whether each input came from an Actuation.
pub fn plant_inputs<T: Real>(
    coord: &mut SimCoordinator<'_, T>,
    x: &[DVector<f64>],
    dims: &[(usize, usize)],
) -> (Vec<DVector<f64>>, Vec<bool>) {
    (0..x.len())
        .map(|i| {
            let xs: Vec<f32> = x[i].iter().map(|v| *v as f32).collect();
            let input = coord.input(i, &xs);
            let u = DVector::from_iterator(
                dims[i].1,
                input.u.iter().take(dims[i].1).map(|v| f64::from(*v)),
            );
            (
                u,
                input.source == dswmpc_kernel::coordinator::InputSource::Actuation,
            )
        })
        .unzip()
}

/// Open tick `t` in `topology`: Sync and every Measurement of the state `x`,
/// and, if `plan` is given (at t0, or a restart), every node's window of it
/// as Reference frames on the node's own id. Shared by the in-process loop
/// and the plant process.
pub fn begin_tick<T: Real>(
    coord: &mut SimCoordinator<'_, T>,
    t: usize,
    topology: usize,
    x: &[DVector<f64>],
    plan: Option<&StartPlan>,
    before: Option<&StartPlan>,
    tx: &mut impl FnMut(u16, &[u8]),
) -> Result<(), SimError> {
    let horizon = coord.plant().horizon;
    coord.begin(
        t as u16,
        topology,
        plan.is_some(),
        |i, buf| {
            for (d, v) in buf.iter_mut().zip(x[i].iter()) {
                *d = *v as f32;
            }
        },
        tx,
    );
    if let Some(plan) = plan {
        for i in 0..x.len() {
            for k in 0..horizon {
                let xs = plan.x[i][k].iter().map(|v| *v as f32);
                let us = plan.u[i][k].iter().map(|v| *v as f32);
                coord.send_plan_entry(i, k, xs, us, tx);
            }
        }
    }
    // a node that missed a frame of the plan of the tick before did not
    // start on it: its window for this tick (the plan one step on; the last
    // entry x~(N) with u~ = K x~(N)) once more
    if let Some(before) = before {
        let due: Vec<usize> = (0..x.len()).filter(|&i| coord.plan_resend_due(i)).collect();
        for i in due {
            for k in 0..horizon {
                let xs = before.x[i][k + 1].iter().map(|v| *v as f32);
                let us: Option<Vec<f32>> = before.u[i]
                    .get(k + 1)
                    .map(|u| u.iter().map(|v| *v as f32).collect());
                coord.resend_plan_entry(i, k, xs, us.as_deref(), tx);
            }
        }
    }
    match coord.stats().encode_errors {
        0 => Ok(()),
        count => Err(SimError::Unencodable { tick: t, count }),
    }
}

/// After t0, when a node stepped without a plan at the last deadline (it
/// rejoined, or lost its plan), the coordinated plan of the state `x` that
/// restarts every node (docs/frames.md, "Start-up"): `Some(None)` if no plan
/// exists from `x` (the nodes go on alone), `None` if no restart is due.
#[allow(clippy::option_option)]
pub fn restart_plan<T: Real>(
    coord: &SimCoordinator<'_, T>,
    t: usize,
    topology: usize,
    x: &[DVector<f64>],
) -> Option<Option<StartPlan>> {
    if t == 0 || !coord.restart_requested() {
        return None;
    }
    let tables = coord.plant();
    Some(dswmpc_host::startup::plan(tables, topology, x, tables.dwell_time).ok())
}
