//! The worst-case probes of the replay image (docs/wcet.md): after the
//! replay, every node's QP pieces run on their longest paths in this same
//! binary, one line announcing each, so that `scripts/wcet.py` can time them
//! in QEMU's instruction trace (each probe's `run` is out of line) and
//! compose the bound of the node step:
//!
//! ```text
//! wcet node=<i> cap=<K> nz=<n> horizon=<N> dwell=<d> modes=<M>
//! wcet probe kind=scan node=<i> mode=<m> delta=<delta> rows=<R> judged=<J> ok=<0|1>
//! wcet probe kind=row node=<i> mode=<m> delta=<delta> rows=<R> ok=<0|1>
//! wcet probe kind=solve node=<i> ok=<0|1>
//! wcet probe kind=change node=<i> q=<q> path=<name> ok=<0|1>
//! wcet probes=<count> missed=<count>
//! ```
//!
//! A scan probe runs the scan once; a row probe (at delta = 0 only) builds
//! every row of its QP in order (R calls); a solve probe runs the step's
//! solve capped at 0 (its exit after a row build); a change probe runs one
//! inner step. `ok=0` marks a probe that did not take the path it was built
//! for (counted as missed: the image then fails).

use dswmpc_kernel::controller::wcet::{RowProbe, ScanProbe};
use dswmpc_kernel::qp::wcet::{ChangePath, ChangeProbe};
use dswmpc_kernel::qp::{QpSolver, QpStatus};
use dswmpc_kernel::tables::{ModeTable, SubsystemTable};
use dswmpc_tables::{CAPACITY, NODES_F32, SUBSYSTEMS};

use crate::line::Line;
use crate::support::Console;

const NX: usize = CAPACITY.nx;
const NU: usize = CAPACITY.nu;
const NZ: usize = CAPACITY.nz;
const NK: usize = CAPACITY.nk;

/// Scratch for a scan probe's data (the largest mode's sets and norms; the
/// paper's examples need a few hundred entries).
pub const SCRATCH: usize = 4096;

/// What the probes counted.
#[derive(Default)]
pub struct Probes {
    pub run: u32,
    pub missed: u32,
}

impl Probes {
    fn report(&mut self, con: &mut Console, line: &mut Line, ok: bool) {
        self.run += 1;
        if !ok {
            self.missed += 1;
        }
        line.str(" ok=").u32(u32::from(ok));
        con.write(line);
    }
}

/// Run every node's probes; the tally of probes run and missed. Out of
/// line: its frame is not on the stack while the replay runs.
#[inline(never)]
pub fn run(con: &mut Console, line: &mut Line, scratch: &mut [f32; SCRATCH]) -> Probes {
    let mut probes = Probes::default();
    for (i, plant) in NODES_F32.iter().enumerate().take(SUBSYSTEMS) {
        let Some(sub) = plant.subsystems.get(i) else {
            continue;
        };
        let horizon = plant.horizon;
        let deltas = plant.dwell_time.min(horizon);
        line.clear();
        line.str("wcet node=")
            .u32(i as u32 + 1)
            .str(" cap=")
            .u32(u32::from(
                crate::settings()
                    .max_iterations
                    .unwrap_or(sub.max_iterations),
            ))
            .str(" nz=")
            .u32(sub.nz as u32)
            .str(" horizon=")
            .u32(horizon as u32)
            .str(" dwell=")
            .u32(plant.dwell_time as u32)
            .str(" modes=")
            .u32(sub.modes.len() as u32);
        con.write(line);
        for (m, mode) in sub.modes.iter().enumerate() {
            for delta in 0..=deltas {
                let head = |line: &mut Line, kind: &str| {
                    line.clear();
                    line.str("wcet probe kind=")
                        .str(kind)
                        .str(" node=")
                        .u32(i as u32 + 1)
                        .str(" mode=")
                        .u32(m as u32)
                        .str(" delta=")
                        .u32(delta as u32);
                };
                // the scan on its longest path
                head(line, "scan");
                let (ok, rows, judged) = scan_probe(sub, mode, horizon, delta, &mut scratch[..]);
                line.str(" rows=")
                    .u32(rows as u32)
                    .str(" judged=")
                    .u32(judged as u32);
                probes.report(con, line, ok);
                // every row of the QP, built from the real tables: at
                // delta = 0, which has every (block, k, row) of the others
                // (T's rows from k = delta are a part of them; the build's
                // cost depends on the row, not on the count)
                if delta > 0 {
                    continue;
                }
                head(line, "row");
                let (ok, rows) = row_probe(sub, mode, horizon);
                line.str(" rows=").u32(rows as u32);
                probes.report(con, line, ok);
            }
        }
        // a solve that exits on its cap after a row build (the step's own
        // solve, on the first mode's probe rows)
        if let Some(mode) = sub.modes.first() {
            line.clear();
            line.str("wcet probe kind=solve node=").u32(i as u32 + 1);
            let ok = solve_probe(sub, mode, horizon, &mut scratch[..]);
            probes.report(con, line, ok);
        }
        // the inner step at every size of the active set, on each path
        for q in 0..=sub.nz {
            for path in ChangePath::ALL {
                if !path.exists(q, sub.nz) {
                    continue;
                }
                line.clear();
                line.str("wcet probe kind=change node=")
                    .u32(i as u32 + 1)
                    .str(" q=")
                    .u32(q as u32)
                    .str(" path=")
                    .str(path.name());
                let ok = change_probe(sub, q, path);
                probes.report(con, line, ok);
            }
        }
    }
    line.clear();
    line.str("wcet probes=")
        .u32(probes.run)
        .str(" missed=")
        .u32(probes.missed);
    con.write(line);
    probes
}

// Each probe in its own frame (out of line): the probes' solvers and rows
// would otherwise share one frame on top of the replay's main.

/// The scan probe of (mode, delta): whether it took the longest path, its
/// rows and the rows it judged.
#[inline(never)]
fn scan_probe(
    sub: &SubsystemTable<'_, f32>,
    mode: &ModeTable<'_, f32>,
    horizon: usize,
    delta: usize,
    scratch: &mut [f32],
) -> (bool, usize, usize) {
    match ScanProbe::<f32, NX, NU, NK, NZ>::new(sub, mode, horizon, delta, scratch) {
        Ok(p) => {
            let (rows, judged) = (p.row_count(), p.judged());
            let verdict = p.run();
            (p.took_the_longest_path(verdict), rows, judged)
        }
        Err(_) => (false, 0, 0),
    }
}

/// The row probe of a mode: every row built (all finite), and their count.
#[inline(never)]
fn row_probe(
    sub: &SubsystemTable<'_, f32>,
    mode: &ModeTable<'_, f32>,
    horizon: usize,
) -> (bool, usize) {
    match RowProbe::<f32, NX, NU, NK>::new(sub, mode, horizon, 0) {
        Ok(p) => {
            let rows = p.row_count::<NZ>();
            let mut row = [0f32; NZ];
            let mut finite = true;
            for r in 0..rows {
                finite &= p.run::<NZ>(r, &mut row).is_finite();
            }
            (finite, rows)
        }
        Err(_) => (false, 0),
    }
}

/// The solve probe: the step's solve capped at 0 exits after a row build.
#[inline(never)]
fn solve_probe(
    sub: &SubsystemTable<'_, f32>,
    mode: &ModeTable<'_, f32>,
    horizon: usize,
    scratch: &mut [f32],
) -> bool {
    match (
        ScanProbe::<f32, NX, NU, NK, NZ>::new(sub, mode, horizon, 0, scratch),
        QpSolver::<f32, NZ>::new(sub.nz, sub.hessian_chol),
    ) {
        (Ok(p), Ok(mut solver)) => p.solve_capped(&mut solver, 0).status == QpStatus::IterationCap,
        _ => false,
    }
}

/// One inner step on `path` with q active rows.
#[inline(never)]
fn change_probe(sub: &SubsystemTable<'_, f32>, q: usize, path: ChangePath) -> bool {
    match ChangeProbe::<f32, NZ>::new(sub.nz, sub.hessian_chol, q, path) {
        Ok(mut p) => {
            let outcome = p.run();
            p.took_its_path(outcome)
        }
        Err(_) => false,
    }
}
