//! Protocol tools: the bus of a spec described for others ([`dbc`], a DBC file
//! for cantools, SavvyCAN, Wireshark), measured ([`busload`], frames, bits
//! and bus time per control period, and the worst-case response time), and
//! split over several buses joined by gateways ([`busplan`]).
//!
//! Both read only the spec (the subsystems' dimensions, the neighbour sets,
//! the horizon), never a design, and take every frame's layout from the
//! kernel's codec (`FrameKind::layout`, `FrameKind::wire_fields`).

pub mod busload;
pub mod busplan;
pub mod dbc;

use crate::app::AppError;
use dswmpc_codegen::spec::Spec;
use dswmpc_kernel::frames::wire::WirePlant;
use dswmpc_kernel::frames::{Dims, FrameKind, MAX_NODE};
use std::path::Path;

/// What the bus of a plant is made of: one node per subsystem.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BusPlant {
    /// The spec's name.
    pub name: String,
    /// The horizon N (Replan rounds per switch, start-up References per node).
    pub horizon: usize,
    /// Node i's dimensions (subsystem i + 1 of the spec).
    pub dims: Vec<Dims>,
    /// Who receives node i's Reference frames: the nodes that have i as a
    /// potential neighbour in some topology (sorted).
    pub subscribers: Vec<Vec<usize>>,
    /// Who receives node i's Replan frame: the other nodes that have i among
    /// their re-plan's sources (within N hops in the graph of potential
    /// neighbours; `SubsystemTable::replan_hood`), sorted.
    pub replan_listeners: Vec<Vec<usize>>,
}

impl BusPlant {
    /// The bus of `spec`: refused (naming the spec's file and the subsystem)
    /// if it has more nodes than the 7-bit node index holds or a frame that
    /// does not fit 64 bytes.
    pub fn from_spec(spec: &Spec) -> Result<BusPlant, String> {
        let m = spec.subsystems.len();
        let max = usize::from(MAX_NODE) + 1;
        if m == 0 || m > max {
            return Err(format!(
                "{}: {m} subsystems: the bus's ids hold 1 to {max} nodes (docs/frames.md, Ids)",
                spec.file
            ));
        }
        let dims: Vec<Dims> = spec
            .subsystems
            .iter()
            .map(|s| Dims {
                nx: s.nx(),
                nu: s.nu(),
            })
            .collect();
        for (i, d) in dims.iter().enumerate() {
            for kind in FrameKind::ALL {
                if kind.layout(*d).is_err() {
                    return Err(format!(
                        "{}: subsystem {} (NX = {}, NU = {}): its {kind:?} frame does not fit a 64-byte CAN FD payload",
                        spec.file,
                        i + 1,
                        d.nx,
                        d.nu
                    ));
                }
            }
        }
        let mut subscribers = vec![Vec::new(); m];
        for (j, neighbours) in spec.possible_neighbors.iter().enumerate() {
            for &i in neighbours {
                if let Some(s) = subscribers.get_mut(i) {
                    s.push(j);
                }
            }
        }
        for s in &mut subscribers {
            s.sort_unstable();
            s.dedup();
        }
        let mut replan_listeners = vec![Vec::new(); m];
        for i in 0..m {
            let hood = dswmpc_host::data::within_hops(m, spec.horizon, i, |j| {
                spec.possible_neighbors.get(j).cloned().unwrap_or_default()
            });
            for j in hood.into_iter().filter(|&j| j != i) {
                replan_listeners[j].push(i);
            }
        }
        Ok(BusPlant {
            name: spec.name.clone(),
            horizon: spec.horizon,
            dims,
            subscribers,
            replan_listeners,
        })
    }

    /// [`BusPlant::from_spec`] of the spec in `path` (exit code 2 on any error).
    pub fn read(path: &Path) -> Result<BusPlant, AppError> {
        let spec =
            dswmpc_codegen::spec::read_spec(path).map_err(|e| AppError::input(e.to_string()))?;
        BusPlant::from_spec(&spec).map_err(AppError::input)
    }
}

impl WirePlant for BusPlant {
    fn nodes(&self) -> usize {
        self.dims.len()
    }
    fn dims(&self, i: usize) -> Dims {
        self.dims.get(i).copied().unwrap_or(Dims { nx: 0, nu: 0 })
    }
    fn horizon(&self) -> usize {
        self.horizon
    }
    fn listens(&self, i: usize, j: usize) -> bool {
        self.subscribers.get(j).is_some_and(|s| s.contains(&i))
    }
}
