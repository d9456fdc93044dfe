//! The tables as owned data: what the design lowers a plant into (the content
//! of `dswmpc_kernel::tables`), written out as a tables file ([`crate::file`])
//! or laid out for the kernel in an arena ([`PlantData::tables_in`]).

mod arena;

/// A polytope {x : H x <= h} as the tables hold it (H row-major).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SetData {
    pub rows: usize,
    pub cols: usize,
    pub h_mat: Vec<f64>,
    pub h: Vec<f64>,
}

impl SetData {
    /// The number of leading pairs of exactly opposite rows (H_{2j+1} =
    /// -H_{2j}), the kernel's `SetTable::pairs`: the sets' constructions put a
    /// symmetric set's facets, and a box's, in such pairs. Exact in f32 too
    /// (rounding is symmetric).
    pub fn pairs(&self) -> usize {
        dswmpc_kernel::tables::opposite_pairs(&self.h_mat, self.rows, self.cols)
    }
}

/// A neighbour's coupling into a subsystem in one local mode (A_ij, B_ij).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NeighborData {
    pub index: usize,
    pub nx: usize,
    pub nu: usize,
    pub a: Vec<f64>,
    pub b: Vec<f64>,
}

/// One local mode of a subsystem: its topologies, coupled neighbours and sets.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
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
    /// |a_r| of every row of Eq. 35c-g at every step, in the layout of
    /// `dswmpc_kernel::tables::ModeTable::row_norms` (the design's
    /// `lower::fill_row_norms`).
    pub row_norms: Vec<f64>,
    /// `ModeTable::origin_ball`: per set (Z, dE, dU, X^, U^, T) the squared
    /// radius of a ball about the origin inside it (`lower::origin_ball`).
    pub origin_ball: [f64; 6],
}

/// One subsystem's tables: model, weights, gain, sets, modes and condensed QP.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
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
    pub f_map: Vec<f64>,
    pub max_iterations: u16,
}

/// The whole plant's tables as owned data (`dswmpc_kernel::tables::PlantTable`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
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

impl PlantData {
    /// The re-plan's sources of subsystem i (`SubsystemTable::replan_hood`):
    /// every subsystem within N hops of i in the graph of potential
    /// neighbours, i included, ascending. Derived, not stored: the tables
    /// file and its digest do not hold it.
    pub fn replan_hood(&self, i: usize) -> Vec<u8> {
        within_hops(self.subsystems.len(), self.horizon, i, |j| {
            self.subsystems.get(j).map_or(Vec::new(), |s| {
                s.potential_neighbors
                    .iter()
                    .map(|&k| usize::from(k))
                    .collect()
            })
        })
        .into_iter()
        .map(|k| k as u8)
        .collect()
    }
}

/// The vertices within `hops` hops of `i` in a graph of `m` vertices given by
/// each vertex's `neighbors`, `i` included, ascending (a breadth-first
/// search): a re-plan's sources with `hops` = N.
pub fn within_hops(
    m: usize,
    hops: usize,
    i: usize,
    neighbors: impl Fn(usize) -> Vec<usize>,
) -> Vec<usize> {
    let mut seen = vec![false; m];
    let Some(s) = seen.get_mut(i) else {
        return Vec::new();
    };
    *s = true;
    let mut frontier = vec![i];
    for _ in 0..hops {
        let mut next = Vec::new();
        for &j in &frontier {
            for k in neighbors(j) {
                if let Some(s) = seen.get_mut(k).filter(|s| !**s) {
                    *s = true;
                    next.push(k);
                }
            }
        }
        frontier = next;
    }
    (0..m).filter(|&k| seen[k]).collect()
}
