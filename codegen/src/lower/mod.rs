//! Lowering: a design turned into the kernel's view of it (the content of
//! `dswmpc_kernel::tables`) as owned data, `dswmpc_host`'s [`PlantData`]. A
//! stage of its own between [`crate::design`] and [`crate::emit`]: written out
//! as `tables.rs` by [`crate::emit::tables`], as a tables file by
//! `dswmpc_host::file`, or laid out in an arena at run time by
//! [`PlantData::tables_in`] (host tools and tests that run the kernel on any
//! spec without a build step).

//!
//! The pipeline ([`crate::pipeline`]) lowers a design with [`lower`]: the
//! tables, then the kernel QP's iteration cap (certified, or sampled) on them
//! ([`bound`]), written into them. [`plant_data_decentralized`] lowers the
//! DeSwMPC baseline the same way.

pub mod bound;
pub mod certify;
mod decentralized;
pub mod sample;

pub use bound::IterationBound;
pub use decentralized::plant_data_decentralized;

pub use dswmpc_host::capacity::{
    HostController, HostCoordinator, HostNode, HOST_CAPACITY, HOST_SUBSYSTEMS,
};
pub use dswmpc_host::data::{ModeData, NeighborData, PlantData, SetData, SubsystemData};
pub use dswmpc_host::file;

use dswmpc_kernel::controller::Controller;
use dswmpc_kernel::controller::QpAt;

use crate::design::qp::condensed;
use crate::design::{Design, SubsystemDesign};
use crate::error::DesignError;
use crate::poly::Polytope;
use crate::spec::Spec;
use nalgebra::DMatrix;

/// Row-major entries of a matrix.
pub fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    (0..m.nrows())
        .flat_map(|r| (0..m.ncols()).map(move |c| m[(r, c)]))
        .collect()
}

pub(crate) fn set(p: &Polytope) -> SetData {
    SetData {
        rows: p.len(),
        cols: p.dim(),
        h_mat: row_major(&p.hm),
        h: p.h.iter().copied().collect(),
    }
}

pub(crate) fn small(v: usize, what: &str) -> Result<u8, DesignError> {
    u8::try_from(v).map_err(|_| {
        DesignError::at(
            None,
            None,
            "tables",
            format!("{what} = {v} does not fit the tables' u8"),
        )
    })
}

/// A design lowered into the kernel's tables, with the kernel QP's
/// iteration bound sampled on them: what every target is built from.
#[derive(Debug, Clone, PartialEq)]
pub struct Lowered {
    /// The DSwMPC's tables; each subsystem's `max_iterations` is its sampled
    /// bound.
    pub plant: PlantData,
    /// Per subsystem, how the bound was sampled (report.md, design.json).
    pub iteration_bounds: Vec<IterationBound>,
}

/// Lower a design: its tables, then the iteration bound sampled on them
/// ([`bound`], seed 1) and written into them.
pub fn lower(d: &Design, progress: &dyn crate::design::Progress) -> Result<Lowered, DesignError> {
    let mut plant = unbounded(&d.spec, &d.subsystems)?;
    let iteration_bounds = bound::sample_bounds(d, &plant, 1, None, progress)?;
    for (sub, b) in plant.subsystems.iter_mut().zip(&iteration_bounds) {
        sub.max_iterations = b.bound;
    }
    Ok(Lowered {
        plant,
        iteration_bounds,
    })
}

/// The tables of a design before the iteration bound is sampled: every
/// `max_iterations` is the sampling cap. Enough for what does not run the
/// QP to its bound (the start-up plan, the sampling itself); a target takes
/// [`Lowered::plant`].
pub(crate) fn unbounded(
    spec: &Spec,
    designs: &[SubsystemDesign],
) -> Result<PlantData, DesignError> {
    if spec.topologies.len() > u16::MAX as usize {
        return Err(DesignError::at(
            None,
            None,
            "tables",
            "more than 65535 topologies",
        ));
    }
    let mut subsystems = Vec::new();
    for (i, (sub, sd)) in spec.subsystems.iter().zip(designs).enumerate() {
        let qp = condensed(&sub.a, &sub.b, &sub.q, &sub.r, &sd.p, spec.horizon, i)?;
        let modes = sd
            .modes
            .iter()
            .map(|m| ModeData {
                name: m.name.clone(),
                topologies: m.topologies.iter().map(|&t| t as u16).collect(),
                neighbors: m
                    .active
                    .iter()
                    .map(|&j| {
                        let (nxj, nuj) = (spec.subsystems[j].nx(), spec.subsystems[j].nu());
                        let c = spec.coupling(i, j);
                        NeighborData {
                            index: j,
                            nx: nxj,
                            nu: nuj,
                            a: c.map(|c| row_major(&c.a))
                                .unwrap_or_else(|| vec![0.0; sub.nx() * nxj]),
                            b: c.map(|c| row_major(&c.b))
                                .unwrap_or_else(|| vec![0.0; sub.nx() * nuj]),
                        }
                    })
                    .collect(),
                z: set(&m.z),
                de: set(&m.de),
                du: set(&m.du),
                xhat: set(&m.xhat),
                uhat: set(&m.uhat),
                t: set(&m.t),
                row_norms: Vec::new(),
                origin_ball: [0.0; 6],
            })
            .collect();
        subsystems.push(SubsystemData {
            index: i,
            nx: sub.nx(),
            nu: sub.nu(),
            a: row_major(&sub.a),
            b: row_major(&sub.b),
            k: row_major(&sd.k),
            q: row_major(&sub.q),
            r: row_major(&sub.r),
            p: row_major(&sd.p),
            x_set: set(&sub.x),
            u_set: set(&sub.u),
            modes,
            mode_of_topology: sd
                .mode_of_topology
                .iter()
                .map(|&k| small(k, "local mode index"))
                .collect::<Result<_, _>>()?,
            transitions: sd
                .transitions
                .iter()
                .map(|&(a, b)| Ok((small(a, "local mode index")?, small(b, "local mode index")?)))
                .collect::<Result<_, DesignError>>()?,
            potential_neighbors: spec.possible_neighbors[i]
                .iter()
                .map(|&j| small(j, "subsystem index"))
                .collect::<Result<_, _>>()?,
            nz: qp.nz,
            prediction: qp.prediction.iter().flat_map(row_major).collect(),
            hessian: row_major(&qp.hessian),
            hessian_chol: row_major(&qp.chol),
            f_map: row_major(&qp.f_map),
            max_iterations: bound::SAMPLING_CAP,
        });
    }
    let mut plant = PlantData {
        name: spec.name.clone(),
        horizon: spec.horizon,
        dwell_time: spec.dwell_time,
        next_known: spec.next_known,
        topologies: spec.topologies.iter().map(|t| t.name.clone()).collect(),
        subsystems,
        switching: spec
            .switching
            .iter()
            .flatten()
            .map(|&(t, k)| {
                let t = u32::try_from(t).map_err(|_| {
                    DesignError::at(
                        None,
                        None,
                        "tables",
                        format!("switching step {t} does not fit a u32"),
                    )
                })?;
                Ok((t, k as u16))
            })
            .collect::<Result<_, DesignError>>()?,
    };
    fill_row_norms(&mut plant, None)?;
    Ok(plant)
}

/// The squared radius of the largest ball about the origin inside
/// {x : H x <= h}, min_r h_r / |H_r|, shrunk by 0.1 % (the scan's skip test
/// squares its argument in the kernel's float type: the margin covers that
/// rounding); -1 if the origin is not strictly inside.
/// A set without rows is the whole space: its ball is 1e30 (finite in f32).
pub fn origin_ball(s: &SetData) -> f64 {
    let mut r = f64::INFINITY;
    for (row, h) in s.h_mat.chunks(s.cols.max(1)).zip(&s.h).take(s.rows) {
        let norm = row.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm == 0.0 {
            if *h < 0.0 {
                return -1.0;
            }
            continue;
        }
        r = r.min(h / norm);
    }
    if r == f64::INFINITY {
        1e30
    } else if r > 0.0 {
        (0.999 * r).powi(2)
    } else {
        -1.0
    }
}

pub(crate) fn origin_balls(sets: [&SetData; 6]) -> [f64; 6] {
    sets.map(origin_ball)
}

/// Fill every mode's `row_norms` (and `origin_ball`): the norms of the rows of
/// Eq. 35c-g in the metric of the kernel's solver (`RowMetric`: |L^-1 a|), as the
/// kernel's own row generator builds them (`Controller::with_qp_at` at a
/// remaining dwell time of 0, whose rows are exactly the layout: T from
/// k = 0). The rows do not depend on the parameters, so zero ones do.
/// Tables beyond [`HOST_CAPACITY`] are the capacity error of
/// [`bound::check_host_capacity`] (`label` names them).
pub fn fill_row_norms(
    plant: &mut PlantData,
    label: Option<&'static str>,
) -> Result<(), DesignError> {
    bound::check_host_capacity(plant, label)?;
    use dswmpc_kernel::controller::Settings;
    use dswmpc_kernel::qp::Constraints;
    let mut all = Vec::new();
    {
        let arena = bumpalo::Bump::new();
        for m in plant.subsystems.iter_mut().flat_map(|s| s.modes.iter_mut()) {
            m.row_norms.clear();
        }
        let tables: &dswmpc_kernel::tables::PlantTable<f64> = plant.tables_in(&arena);
        for (i, sub) in tables.subsystems.iter().enumerate() {
            let ctl: HostController<'_, f64> = Controller::new(tables, i, Settings::default())
                .map_err(|e| {
                    DesignError::at(
                        Some(i),
                        label,
                        "tables",
                        format!("the kernel refuses the tables: {e}"),
                    )
                })?;
            let zx = [0.0; HOST_CAPACITY.nx];
            let zc = [[0.0; HOST_CAPACITY.nx]; HOST_CAPACITY.nk];
            let zu = [[0.0; HOST_CAPACITY.nu]; HOST_CAPACITY.nk];
            // the norms in the metric of the kernel's own solver (the
            // factor of this subsystem's Hessian)
            let solver = dswmpc_kernel::qp::QpSolver::<f64, { HOST_CAPACITY.nz }>::new(
                sub.nz,
                sub.hessian_chol,
            )
            .map_err(|e| {
                DesignError::at(Some(i), label, "tables", format!("the QP set-up: {e}"))
            })?;
            let metric = solver.metric();
            let mut per_mode = Vec::new();
            for mode in 0..sub.modes.len() {
                let norms = ctl
                    .with_qp_at(
                        QpAt {
                            mode,
                            delta: 0,
                            x: &zx,
                            coupling: &zc,
                            xref: &zc,
                            uref: &zu,
                        },
                        |qp| {
                            let mut row = [0.0; HOST_CAPACITY.nz];
                            (0..Constraints::<f64, { HOST_CAPACITY.nz }>::count(qp))
                                .map(|r| {
                                    qp.row(r, &mut row);
                                    metric.norm(&row)
                                })
                                .collect::<Vec<f64>>()
                        },
                    )
                    .unwrap_or_default();
                per_mode.push(norms);
            }
            all.push(per_mode);
        }
    }
    for (s, per_mode) in plant.subsystems.iter_mut().zip(all) {
        for (m, norms) in s.modes.iter_mut().zip(per_mode) {
            m.row_norms = norms;
            m.origin_ball = origin_balls([&m.z, &m.de, &m.du, &m.xhat, &m.uhat, &m.t]);
        }
    }
    Ok(())
}
