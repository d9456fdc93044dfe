//! The lowered tables laid out in an arena ([`PlantData::tables_in`]): the
//! kernel's borrowed `PlantTable` for host tools and tests, freed with the
//! arena (no leaks).

use super::{PlantData, SetData};
use bumpalo::Bump;
use dswmpc_kernel::real::Real;
use dswmpc_kernel::tables::{ModeTable, NeighborTable, PlantTable, SetTable, SubsystemTable};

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
        pairs: s.pairs(),
    }
}

impl PlantData {
    /// The kernel tables of this design in the float type T, borrowed from
    /// `arena` (freed with it): what the generated `tables.rs` holds, for host
    /// tools and tests that run the kernel on any spec without a build step.
    pub fn tables_in<'a, T: Real>(&self, arena: &'a Bump) -> &'a PlantTable<'a, T> {
        let subsystems = arena.alloc_slice_fill_iter(self.subsystems.iter().map(|s| {
            let replan_hood = arena.alloc_slice_copy(&self.replan_hood(s.index));
            let modes = arena.alloc_slice_fill_iter(s.modes.iter().map(|m| ModeTable {
                name: arena.alloc_str(&m.name),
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
                row_norms: slice_in(arena, &m.row_norms),
                origin_ball: m.origin_ball.map(T::from_f64),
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
                replan_hood,
                nz: s.nz,
                prediction: slice_in(arena, &s.prediction),
                hessian: slice_in(arena, &s.hessian),
                hessian_chol: slice_in(arena, &s.hessian_chol),
                f_map: slice_in(arena, &s.f_map),
                max_iterations: s.max_iterations,
            }
        }));
        let topology_names: &'a [&'a str] =
            arena.alloc_slice_fill_iter(self.topologies.iter().map(|t| &*arena.alloc_str(t)));
        arena.alloc(PlantTable {
            name: arena.alloc_str(&self.name),
            digest: crate::file::short_digest(self),
            horizon: self.horizon,
            dwell_time: self.dwell_time,
            next_known: self.next_known,
            topology_count: self.topologies.len(),
            topology_names,
            subsystems,
            switching: arena.alloc_slice_copy(&self.switching),
        })
    }
}
