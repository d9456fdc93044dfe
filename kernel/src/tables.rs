//! Layout of the static tables emitted by `dswmpc-codegen` (file `tables.rs`).
//!
//! Every matrix is a row-major slice; every set is a polytope {x : H x <= h}.
//! The same layout exists in f32 (the default on the target) and f64, as
//! `PlantTable<f32>` and `PlantTable<f64>`.

/// A polytope {x : H x <= h} with `rows` half-spaces in dimension `cols`.
#[derive(Debug, Clone, Copy)]
pub struct SetTable<T: 'static> {
    pub rows: usize,
    pub cols: usize,
    /// H, row-major, rows x cols.
    pub h_mat: &'static [T],
    /// h, rows.
    pub h: &'static [T],
}

/// A neighbour coupled in a mode: A_ij (nx_i x nx_j) and B_ij (nx_i x nu_j).
#[derive(Debug, Clone, Copy)]
pub struct NeighborTable<T: 'static> {
    /// 0-based subsystem index j.
    pub index: usize,
    pub nx: usize,
    pub nu: usize,
    pub a: &'static [T],
    pub b: &'static [T],
}

/// One local mode of a subsystem (a neighbour set N_i^m) and its sets of Eq. 35.
#[derive(Debug, Clone, Copy)]
pub struct ModeTable<T: 'static> {
    /// The neighbour set, 1-based, as `{2,3}`.
    pub name: &'static str,
    /// Topology indices (into `PlantTable::topologies`) in which the mode is in force.
    pub topologies: &'static [u16],
    /// The neighbours of the nominal model (Eq. 32).
    pub neighbors: &'static [NeighborTable<T>],
    /// Tube Z (Eq. 35c).
    pub z: SetTable<T>,
    /// Consistency sets dE, dU (Eqs. 35d, 35e).
    pub de: SetTable<T>,
    pub du: SetTable<T>,
    /// Tightened constraints X^, U^ (Eq. 35f).
    pub xhat: SetTable<T>,
    pub uhat: SetTable<T>,
    /// Switch-RCI terminal set T (Eq. 35g).
    pub t: SetTable<T>,
}

/// One subsystem: model, gains, weights, modes and the condensed QP data.
#[derive(Debug, Clone, Copy)]
pub struct SubsystemTable<T: 'static> {
    /// 0-based index i.
    pub index: usize,
    pub nx: usize,
    pub nu: usize,
    pub a: &'static [T],
    pub b: &'static [T],
    /// Feedback gain K_i (nu x nx): u = u^ + K (x - x^) (Eq. 16).
    pub k: &'static [T],
    pub q: &'static [T],
    pub r: &'static [T],
    /// Terminal weight P_i.
    pub p: &'static [T],
    /// The input constraint U_i itself: a node without a plan (NoPlan) keeps
    /// its terminal-law input inside it.
    pub u_set: SetTable<T>,
    pub modes: &'static [ModeTable<T>],
    /// Local mode of each topology.
    pub mode_of_topology: &'static [u8],
    /// Allowed local mode transitions (from, to).
    pub transitions: &'static [(u8, u8)],
    /// Every subsystem this one may be coupled to (union over modes): the windows
    /// of references the node must keep.
    pub potential_neighbors: &'static [u8],
    /// Size of the decision vector z = (x^(0), u^(0), ..., u^(N-1)): nx + N nu.
    pub nz: usize,
    /// Prediction matrices Phi_k, k = 0..N, stacked: x^(k) = Phi_k z + (known
    /// reference terms). (N+1) blocks of nx x nz, row-major.
    pub prediction: &'static [T],
    /// Hessian of the condensed cost 0.5 z' H z + f' z (nz x nz, row-major).
    pub hessian: &'static [T],
    /// Lower Cholesky factor L of the Hessian, H = L L' (nz x nz, row-major).
    pub hessian_chol: &'static [T],
    /// Bound on the QP's active-set changes, from the offline sampling of
    /// `dswmpc-codegen` (see its `design::certify`); the controller's default cap.
    pub max_iterations: u16,
}

/// The whole plant as the kernel sees it.
#[derive(Debug, Clone, Copy)]
pub struct PlantTable<T: 'static> {
    pub name: &'static str,
    pub horizon: usize,
    pub dwell_time: usize,
    /// True when the next topology is known in advance.
    pub next_known: bool,
    pub topologies: &'static [&'static str],
    pub subsystems: &'static [SubsystemTable<T>],
}

/// One node's start-up references: x~_i(t0 .. t0+N-1) and u~_i(same).
#[derive(Debug, Clone, Copy)]
pub struct StartWindow<T: 'static> {
    /// N rows of nx, row-major.
    pub x: &'static [T],
    /// N rows of nu, row-major.
    pub u: &'static [T],
}

/// The coordinator's start-up plan for one initial state (the spec's x0):
/// every node's first reference window, collectively feasible for every
/// node's first QP (`dswmpc_codegen::startup`). A coordinator on the bus sends
/// window i as node i's Reference frames after a Sync with
/// `frames::SYNC_FLAG_START_PLAN` (docs/frames.md); the firmware self-test
/// does exactly that.
#[derive(Debug, Clone, Copy)]
pub struct StartTable<T: 'static> {
    /// Index into `PlantTable::topologies` of the topology in force at t0.
    pub topology: usize,
    /// One window per subsystem.
    pub windows: &'static [StartWindow<T>],
}
