//! Lowering: a design turned into the kernel's view of it (the content of
//! `dswmpc_kernel::tables`) as owned data. A stage of its own between
//! [`crate::design`] and [`crate::emit`]: written out as `tables.rs` by
//! [`crate::emit::tables`], or laid out in an arena at run time by
//! [`PlantData::tables_in`] (host tools and tests that run the kernel on any
//! spec without a build step).

use crate::design::qp::condensed;
use crate::design::Design;
use crate::error::DesignError;
use crate::poly::Polytope;
use bumpalo::Bump;
use dswmpc_kernel::real::Real;
use dswmpc_kernel::tables::{ModeTable, NeighborTable, PlantTable, SetTable, SubsystemTable};
use nalgebra::DMatrix;

#[derive(Debug, Clone, PartialEq)]
pub struct SetData {
    pub rows: usize,
    pub cols: usize,
    pub h_mat: Vec<f64>,
    pub h: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct NeighborData {
    pub index: usize,
    pub nx: usize,
    pub nu: usize,
    pub a: Vec<f64>,
    pub b: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ModeData {
    pub name: String,
    pub topologies: Vec<u16>,
    pub neighbors: Vec<NeighborData>,
    pub z: SetData,
    pub de: SetData,
    pub du: SetData,
    pub xhat: SetData,
    pub uhat: SetData,
    pub t: SetData,
}

#[derive(Debug, Clone, PartialEq)]
pub struct SubsystemData {
    pub index: usize,
    pub nx: usize,
    pub nu: usize,
    pub a: Vec<f64>,
    pub b: Vec<f64>,
    pub k: Vec<f64>,
    pub q: Vec<f64>,
    pub r: Vec<f64>,
    pub p: Vec<f64>,
    pub x_set: SetData,
    pub u_set: SetData,
    pub modes: Vec<ModeData>,
    pub mode_of_topology: Vec<u8>,
    pub transitions: Vec<(u8, u8)>,
    pub potential_neighbors: Vec<u8>,
    pub nz: usize,
    pub prediction: Vec<f64>,
    pub hessian: Vec<f64>,
    pub hessian_chol: Vec<f64>,
    pub max_iterations: u16,
}

#[derive(Debug, Clone, PartialEq)]
pub struct PlantData {
    pub name: String,
    pub horizon: usize,
    pub dwell_time: usize,
    pub next_known: bool,
    pub topologies: Vec<String>,
    pub subsystems: Vec<SubsystemData>,
    /// The spec's switching signal: (t, topology index), empty if it has none.
    pub switching: Vec<(u32, u16)>,
}

/// Row-major entries of a matrix.
pub fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    (0..m.nrows())
        .flat_map(|r| (0..m.ncols()).map(move |c| m[(r, c)]))
        .collect()
}

fn set(p: &Polytope) -> SetData {
    SetData {
        rows: p.len(),
        cols: p.dim(),
        h_mat: row_major(&p.hm),
        h: p.h.iter().copied().collect(),
    }
}

fn small(v: usize, what: &str) -> Result<u8, DesignError> {
    u8::try_from(v).map_err(|_| {
        DesignError::at(
            None,
            None,
            "tables",
            format!("{what} = {v} does not fit the tables' u8"),
        )
    })
}

pub fn plant_data(d: &Design) -> Result<PlantData, DesignError> {
    let spec = &d.spec;
    if spec.topologies.len() > u16::MAX as usize {
        return Err(DesignError::at(
            None,
            None,
            "tables",
            "more than 65535 topologies",
        ));
    }
    let mut subsystems = Vec::new();
    for (i, (sub, sd)) in spec.subsystems.iter().zip(&d.subsystems).enumerate() {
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
            max_iterations: d
                .iteration_bounds
                .get(i)
                .map(|b| b.bound)
                .unwrap_or(crate::design::certify::FALLBACK_BOUND),
        });
    }
    Ok(PlantData {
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
    })
}

/// The least node capacity that holds every subsystem of `p` (what
/// `PlantTable::capacity` computes on the laid-out tables).
pub fn capacity(p: &PlantData) -> dswmpc_kernel::tables::Capacity {
    dswmpc_kernel::tables::Capacity {
        nx: p.subsystems.iter().map(|s| s.nx).max().unwrap_or(0),
        nu: p.subsystems.iter().map(|s| s.nu).max().unwrap_or(0),
        nb: p
            .subsystems
            .iter()
            .map(|s| s.potential_neighbors.len())
            .max()
            .unwrap_or(0),
        nz: p.subsystems.iter().map(|s| s.nz).max().unwrap_or(0),
        nk: p.horizon + 1,
    }
}

/// The arena's copy of `v` in the float type T.
fn slice_in<'a, T: Real>(arena: &'a Bump, v: &[f64]) -> &'a [T] {
    arena.alloc_slice_fill_iter(v.iter().map(|x| T::from_f64(*x)))
}

fn set_in<'a, T: Real>(arena: &'a Bump, s: &SetData) -> SetTable<'a, T> {
    SetTable {
        rows: s.rows,
        cols: s.cols,
        h_mat: slice_in(arena, &s.h_mat),
        h: slice_in(arena, &s.h),
    }
}

impl PlantData {
    /// The kernel tables of this design in the float type T, borrowed from
    /// `arena` (freed with it): what the generated `tables.rs` holds, for host
    /// tools and tests that run the kernel on any spec without a build step.
    pub fn tables_in<'a, T: Real>(&self, arena: &'a Bump) -> &'a PlantTable<'a, T> {
        let subsystems = arena.alloc_slice_fill_iter(self.subsystems.iter().map(|s| {
            let modes = arena.alloc_slice_fill_iter(s.modes.iter().map(|m| ModeTable {
                name: arena.alloc_str(&m.name),
                topologies: arena.alloc_slice_copy(&m.topologies),
                neighbors: arena.alloc_slice_fill_iter(m.neighbors.iter().map(|n| NeighborTable {
                    index: n.index,
                    nx: n.nx,
                    nu: n.nu,
                    a: slice_in(arena, &n.a),
                    b: slice_in(arena, &n.b),
                })),
                z: set_in(arena, &m.z),
                de: set_in(arena, &m.de),
                du: set_in(arena, &m.du),
                xhat: set_in(arena, &m.xhat),
                uhat: set_in(arena, &m.uhat),
                t: set_in(arena, &m.t),
            }));
            SubsystemTable {
                index: s.index,
                nx: s.nx,
                nu: s.nu,
                a: slice_in(arena, &s.a),
                b: slice_in(arena, &s.b),
                k: slice_in(arena, &s.k),
                q: slice_in(arena, &s.q),
                r: slice_in(arena, &s.r),
                p: slice_in(arena, &s.p),
                x_set: set_in(arena, &s.x_set),
                u_set: set_in(arena, &s.u_set),
                modes,
                mode_of_topology: arena.alloc_slice_copy(&s.mode_of_topology),
                transitions: arena.alloc_slice_copy(&s.transitions),
                potential_neighbors: arena.alloc_slice_copy(&s.potential_neighbors),
                nz: s.nz,
                prediction: slice_in(arena, &s.prediction),
                hessian: slice_in(arena, &s.hessian),
                hessian_chol: slice_in(arena, &s.hessian_chol),
                max_iterations: s.max_iterations,
            }
        }));
        let topologies: &'a [&'a str] =
            arena.alloc_slice_fill_iter(self.topologies.iter().map(|t| &*arena.alloc_str(t)));
        arena.alloc(PlantTable {
            name: arena.alloc_str(&self.name),
            horizon: self.horizon,
            dwell_time: self.dwell_time,
            next_known: self.next_known,
            topologies,
            subsystems,
            switching: arena.alloc_slice_copy(&self.switching),
        })
    }
}

/// Zero-row set of dimension `cols`: no constraint (the DeSwMPC exchanges
/// nothing, so it has no consistency sets dE, dU).
fn no_rows(cols: usize) -> SetData {
    SetData {
        rows: 0,
        cols,
        h_mat: Vec::new(),
        h: Vec::new(),
    }
}

/// The DeSwMPC baseline (paper Section 6.2, [`crate::design::baselines::decentralized`])
/// in the kernel's table layout, so that the same kernel `Controller` runs it:
/// per subsystem and local mode, a nominal model without neighbours, the
/// DeSwMPC's Z, X^, U^ and T, and consistency sets dE, dU with zero rows. K, P,
/// Q, R, the prediction matrices, the Hessian and its factor are those of the
/// DSwMPC (the same condensed QP of the uncoupled nominal model); no potential
/// neighbours. The reference windows are kept by the kernel as for the DSwMPC
/// (it needs the own window filled), but no constraint reads them.
///
/// `max_iterations` is sampled with the kernel as for the DSwMPC
/// ([`crate::design::certify`]: the same draws of states and dwell times, on
/// these tables, f64 and f32, cold and warm, bound = twice the largest count
/// seen plus 5), or [`crate::design::certify::FALLBACK_BOUND`] if the host
/// capacities of the sampling controller are exceeded.
///
/// Returns the design's error if the DeSwMPC is infeasible (Example 3).
pub fn plant_data_decentralized(d: &Design) -> Result<PlantData, DesignError> {
    let dec = d.decentralized.as_ref().map_err(Clone::clone)?;
    let mut data = plant_data(d)?;
    data.name = format!("{} (DeSwMPC)", data.name);
    for (i, sub) in data.subsystems.iter_mut().enumerate() {
        let (modes, of_topology, transitions) = match (
            dec.modes.get(i),
            dec.mode_of_topology.get(i),
            dec.transitions.get(i),
        ) {
            (Some(m), Some(o), Some(t)) => (m, o, t),
            _ => {
                return Err(DesignError::at(
                    Some(i),
                    Some("DeSwMPC"),
                    "tables",
                    "the decentralized design has no data for this subsystem",
                ))
            }
        };
        sub.modes = modes
            .iter()
            .enumerate()
            .map(|(k, m)| ModeData {
                name: m.name.clone(),
                topologies: of_topology
                    .iter()
                    .enumerate()
                    .filter(|&(_, &mk)| mk == k)
                    .map(|(t, _)| t as u16)
                    .collect(),
                neighbors: Vec::new(),
                z: set(&m.z),
                de: no_rows(sub.nx),
                du: no_rows(sub.nu),
                xhat: set(&m.xhat),
                uhat: set(&m.uhat),
                t: set(&m.t),
            })
            .collect();
        sub.mode_of_topology = of_topology
            .iter()
            .map(|&k| small(k, "local mode index"))
            .collect::<Result<_, _>>()?;
        sub.transitions = transitions
            .iter()
            .map(|&(a, b)| Ok((small(a, "local mode index")?, small(b, "local mode index")?)))
            .collect::<Result<_, DesignError>>()?;
        sub.potential_neighbors = Vec::new();
    }
    let bounds = crate::design::certify::sample_bounds(d, &data, 2, Some("DeSwMPC"))?;
    for (sub, b) in data.subsystems.iter_mut().zip(bounds) {
        sub.max_iterations = b.bound;
    }
    Ok(data)
}
