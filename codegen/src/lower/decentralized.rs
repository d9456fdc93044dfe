//! The DeSwMPC baseline lowered into the kernel's table layout.

use super::{bound, set, small, unbounded, ModeData, PlantData, SetData};
use crate::design::Design;
use crate::error::DesignError;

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
/// ([`super::bound`]: the same draws of states and dwell times, on these
/// tables, f64 and f32, cold and warm, bound = twice the largest count seen
/// plus 5); tables that exceed the sampling controller's capacities
/// ([`super::HOST_CAPACITY`]) are an error.
///
/// Returns the design's error if the DeSwMPC is infeasible (Example 3).
pub fn plant_data_decentralized(d: &Design) -> Result<PlantData, DesignError> {
    let dec = d.decentralized.as_ref().map_err(Clone::clone)?;
    let mut data = unbounded(&d.spec, &d.subsystems)?;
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
                row_norms: Vec::new(),
                origin_ball: [0.0; 6],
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
    super::fill_row_norms(&mut data, Some("DeSwMPC"))?;
    let bounds = bound::sample_bounds(d, &data, 2, Some("DeSwMPC"), &crate::design::NoProgress)?;
    for (sub, b) in data.subsystems.iter_mut().zip(bounds) {
        sub.max_iterations = b.bound;
    }
    Ok(data)
}
