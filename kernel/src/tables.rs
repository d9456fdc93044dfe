//! Layout of the static tables emitted by `dswmpc-codegen` (file `tables.rs`).
//!
//! Every matrix is a row-major slice; every set is a polytope {x : H x <= h}.
//! The same layout exists in f32 (the default on the target) and f64, as
//! `PlantTable<f32>` and `PlantTable<f64>`.

/// A polytope {x : H x <= h} with `rows` half-spaces in dimension `cols`.
#[derive(Debug, Clone, Copy)]
pub struct SetTable<'t, T> {
    pub rows: usize,
    pub cols: usize,
    /// H, row-major, rows x cols.
    pub h_mat: &'t [T],
    /// h, rows.
    pub h: &'t [T],
    /// Rows 2j and 2j + 1, j < `pairs`, are opposite: H_{2j+1} = -H_{2j}
    /// exactly (a symmetric set's, or a box's, facets; h may differ). A scan
    /// then takes one product per pair: the second row's is exactly its
    /// negative. Checked when a controller is built ([`SetTable::pairs_hold`]).
    pub pairs: usize,
}

/// A neighbour coupled in a mode: A_ij (nx_i x nx_j) and B_ij (nx_i x nu_j).
#[derive(Debug, Clone, Copy)]
pub struct NeighborTable<'t, T> {
    /// 0-based subsystem index j.
    pub index: usize,
    pub nx: usize,
    pub nu: usize,
    pub a: &'t [T],
    pub b: &'t [T],
}

/// One local mode of a subsystem (a neighbour set N_i^m) and its sets of Eq. 35.
#[derive(Debug, Clone, Copy)]
pub struct ModeTable<'t, T> {
    /// The neighbour set, 1-based, as `{2,3}`.
    pub name: &'t str,
    /// The neighbours of the nominal model (Eq. 32).
    pub neighbors: &'t [NeighborTable<'t, T>],
    /// Tube Z (Eq. 35c).
    pub z: SetTable<'t, T>,
    /// Consistency sets dE, dU (Eqs. 35d, 35e).
    pub de: SetTable<'t, T>,
    pub du: SetTable<'t, T>,
    /// Tightened constraints X^, U^ (Eq. 35f).
    pub xhat: SetTable<'t, T>,
    pub uhat: SetTable<'t, T>,
    /// Switch-RCI terminal set T (Eq. 35g).
    pub t: SetTable<'t, T>,
    /// |a_r|_M, the norm of every row of Eq. 35c-g in the decision variable z
    /// in the metric of the QP's Hessian (`qp::RowMetric`: |L^-1 a_r|, L the
    /// factor `hessian_chol`), precomputed offline (a scan then judges a row
    /// from one short dot product, without building it): Z's rows (k = 0), then dE's, dU's,
    /// X^'s and U^'s at k = 0..N-1, then T's at k = 0..N (a remaining dwell
    /// time delta uses k = delta..N); each block step by step, row by row.
    /// Empty: the controller builds each candidate row to take its norm.
    pub row_norms: &'t [T],
    /// For each set of the mode in block order (Z, dE, dU, X^, U^, T): the
    /// squared radius of a ball about the origin inside the set (the largest,
    /// min_r h_r / |H_r|, shrunk by 0.1 %), negative if the origin is not
    /// inside. A scan skips the rows of a set whose argument lies in its ball:
    /// none of them can be violated, so the verdict is unchanged.
    pub origin_ball: [T; 6],
}

/// One subsystem: model, gains, weights, modes and the condensed QP data.
///
/// In a node's tables (`NODES_F32[i]` of the generated tables) only subsystem
/// i is full. Its re-plan's sources ([`SubsystemTable::replan_hood`]) carry
/// their model (A, B, K, the modes' neighbours, the mode of every topology,
/// the potential neighbours; no sets, no QP): what node i runs the re-plan
/// by. Every other subsystem is its index and dimensions alone (empty
/// slices): what node i needs of it to decode its frames and check the
/// capacities. [`SubsystemTable::is_full`] and [`SubsystemTable::has_model`]
/// tell them apart, and the coordinator, which simulates every subsystem,
/// refuses tables that are not full.
#[derive(Debug, Clone, Copy)]
pub struct SubsystemTable<'t, T> {
    /// 0-based index i.
    pub index: usize,
    pub nx: usize,
    pub nu: usize,
    pub a: &'t [T],
    pub b: &'t [T],
    /// Feedback gain K_i (nu x nx): u = u^ + K (x - x^) (Eq. 16).
    pub k: &'t [T],
    pub q: &'t [T],
    pub r: &'t [T],
    /// Terminal weight P_i.
    pub p: &'t [T],
    /// The state constraint X_i itself (Eq. 11): what the plant side checks.
    pub x_set: SetTable<'t, T>,
    /// The input constraint U_i itself: a node without a plan (NoPlan) keeps
    /// its terminal-law input inside it.
    pub u_set: SetTable<'t, T>,
    pub modes: &'t [ModeTable<'t, T>],
    /// Local mode of each topology.
    pub mode_of_topology: &'t [u8],
    /// Allowed local mode transitions (from, to).
    pub transitions: &'t [(u8, u8)],
    /// Every subsystem this one may be coupled to (union over modes): the windows
    /// of references the node must keep.
    pub potential_neighbors: &'t [u8],
    /// The re-plan's sources: every subsystem within N hops of this one in
    /// the graph of potential neighbours, this one included, ascending. At
    /// a switch each node sends y(0) alone (one Replan frame), and node i
    /// runs the coupled terminal-law system of the new topology over these
    /// subsystems for itself (`controller::replan`): y_j(l), l < N, of i and
    /// its neighbours depends on the y_k(0) of k within N hops of i only.
    /// In a node's tables each of them carries its model
    /// ([`SubsystemTable::has_model`]).
    pub replan_hood: &'t [u8],
    /// Size of the decision vector z = (x^(0), u^(0), ..., u^(N-1)): nx + N nu.
    pub nz: usize,
    /// Prediction matrices Phi_k, k = 0..N, stacked: x^(k) = Phi_k z + (known
    /// reference terms). (N+1) blocks of nx x nz, row-major.
    pub prediction: &'t [T],
    /// Hessian of the condensed cost 0.5 z' H z + f' z (nz x nz, row-major).
    pub hessian: &'t [T],
    /// Lower Cholesky factor L of the Hessian, H = L L' (nz x nz, row-major).
    pub hessian_chol: &'t [T],
    /// The linear term of the cost as a map of the couplings (nz x N nx,
    /// row-major): f = G (c_0; ...; c_{N-1}) with c_k = sum_j A_ij x~_j(t+k) +
    /// B_ij u~_j(t+k) (Eq. 32), i.e. f = 2 sum_k Phi_k' W_k psi_k with
    /// psi_{k+1} = A psi_k + c_k (`dswmpc-codegen`'s `design::qp::linear_map`).
    pub f_map: &'t [T],
    /// Bound on the QP's active-set changes from the offline design of
    /// `dswmpc-codegen` (its `lower::bound`): the exact worst case over the
    /// design's parameter set where its partition was within reach
    /// (`lower::certify`), else sampled; the controller's default cap.
    /// Beyond it the
    /// controller falls back to its previous plan (`StepStatus::FallbackQp`).
    pub max_iterations: u16,
}

/// The identity of a design's tables: the first three bytes of the SHA-256
/// of the tables file's body (`dswmpc_codegen::lower::file`), the same in
/// every node's image of one design. Every Heartbeat announces it, so the
/// plant side can refuse a node that runs another design.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
pub struct TablesDigest(pub [u8; 3]);

/// The whole plant as the kernel sees it.
#[derive(Debug, Clone, Copy)]
pub struct PlantTable<'t, T> {
    pub name: &'t str,
    /// The identity of these tables (announced in every Heartbeat).
    pub digest: TablesDigest,
    pub horizon: usize,
    pub dwell_time: usize,
    /// True when the next topology is known in advance.
    pub next_known: bool,
    /// Number of topologies: the Sync frame's topology index is below it, and
    /// every full subsystem's `mode_of_topology` has this length.
    pub topology_count: usize,
    /// The topologies' names, for display (as `1:2/2:1`); empty in a node's
    /// tables (see [`SubsystemTable::is_full`]).
    pub topology_names: &'t [&'t str],
    pub subsystems: &'t [SubsystemTable<'t, T>],
    /// The spec's switching signal: (t, topology index), the topology in force
    /// from step t on, t increasing from 0; empty when the spec has none.
    pub switching: &'t [(u32, u16)],
}

/// One node's start-up references: x~_i(t0 .. t0+N-1) and u~_i(same).
#[derive(Debug, Clone, Copy)]
pub struct StartWindow<'t, T> {
    /// The state x_i(t0) the plan starts from (the spec's x0), nx.
    pub x0: &'t [T],
    /// N rows of nx, row-major.
    pub x: &'t [T],
    /// N rows of nu, row-major.
    pub u: &'t [T],
}

/// The coordinator's start-up plan for one initial state (the spec's x0):
/// every node's first reference window, collectively feasible for every
/// node's first QP (`dswmpc_codegen::startup`). A coordinator on the bus sends
/// window i as node i's Reference frames after a Sync with
/// `frames::SYNC_FLAG_START_PLAN` (docs/frames.md); the firmware self-test
/// does exactly that.
#[derive(Debug, Clone, Copy)]
pub struct StartTable<'t, T> {
    /// Index (below `PlantTable::topology_count`) of the topology in force at t0.
    pub topology: usize,
    /// One window per subsystem.
    pub windows: &'t [StartWindow<'t, T>],
}

/// The sizes a node's storage is built for (the const generics of
/// [`crate::node::Node`] and [`crate::controller::Controller`] as one value):
/// the largest state and input dimension of any subsystem, the potential
/// neighbours, the QP variables nx + N nu, the reference window (N + 1) and
/// the re-plan's sources ([`SubsystemTable::replan_hood`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Capacity {
    pub nx: usize,
    pub nu: usize,
    pub nb: usize,
    pub nz: usize,
    pub nk: usize,
    pub nh: usize,
}

impl<T: crate::real::Real> SetTable<'_, T> {
    /// H_r v, row r of H times v (entries out of range read as 0).
    #[inline]
    pub fn row_dot(&self, r: usize, v: &[T]) -> T {
        let mut acc = T::ZERO;
        for (i, vi) in v.iter().enumerate().take(self.cols) {
            acc += self
                .h_mat
                .get(r * self.cols + i)
                .copied()
                .unwrap_or(T::ZERO)
                * *vi;
        }
        acc
    }

    /// True if the first `pairs` pairs of rows are exactly opposite (and
    /// there are that many rows), as [`SetTable::pairs`] claims.
    pub fn pairs_hold(&self) -> bool {
        self.pairs <= opposite_pairs(self.h_mat, self.rows, self.cols)
    }

    /// True if H v <= h + tol in every row (and every product is finite).
    pub fn contains(&self, v: &[T], tol: T) -> bool {
        (0..self.rows).all(|r| {
            let hv = self.row_dot(r, v);
            hv.is_finite() && hv <= self.h.get(r).copied().unwrap_or(T::ZERO) + tol
        })
    }
}

impl<T> SubsystemTable<'_, T> {
    /// False for another node's subsystem in a node's tables: given by its
    /// dimensions alone, or by its model alone (a re-plan source).
    pub fn is_full(&self) -> bool {
        self.has_model() && self.nz > 0 && !self.hessian.is_empty()
    }

    /// True when the subsystem carries what the re-plan runs it by: A_ii,
    /// B_ii, K_i, its modes' neighbours and the mode of every topology (a
    /// full subsystem, or a re-plan source in a node's tables).
    pub fn has_model(&self) -> bool {
        !self.modes.is_empty()
            && self.a.len() == self.nx * self.nx
            && self.b.len() == self.nx * self.nu
            && self.k.len() == self.nu * self.nx
    }
}

impl<T: crate::real::Real> SubsystemTable<'_, T> {
    /// The terminal law u = K_i x scaled back along its ray into U_i (0 is
    /// inside U, so a scaling in [0, 1] exists for any polytope): the input of
    /// a station with no plan to rely on, which keeps the actuator's limits.
    /// Entries of `x` past nx and of `u` past nu are ignored.
    pub fn terminal_law_in_u(&self, x: &[T], u: &mut [T]) {
        let nu = self.nu;
        crate::linalg::matvec(self.k, nu, self.nx, x, u);
        let uh = &self.u_set;
        let mut scale = T::ONE;
        for r in 0..uh.rows {
            let au = uh.row_dot(r, u);
            let h = uh.h.get(r).copied().unwrap_or(T::ZERO);
            if au > h && au > T::ZERO {
                let s = if h > T::ZERO { h / au } else { T::ZERO };
                if s < scale {
                    scale = s;
                }
            }
        }
        for v in u.iter_mut().take(nu) {
            *v *= scale;
        }
    }
}

impl<T> PlantTable<'_, T> {
    /// True when every subsystem is full: the whole plant's tables, not a node's.
    pub fn is_whole(&self) -> bool {
        self.subsystems
            .iter()
            .all(|s| s.is_full() && s.mode_of_topology.len() == self.topology_count)
    }

    /// The topology the spec's switching signal puts in force at step t (the
    /// first topology when the spec has no signal).
    pub fn scheduled_topology(&self, t: u32) -> usize {
        let mut top = 0;
        for &(from, k) in self.switching {
            if from <= t {
                top = k as usize;
            }
        }
        top
    }

    /// The least capacity that holds every subsystem of these tables.
    pub const fn capacity(&self) -> Capacity {
        let mut c = Capacity {
            nx: 0,
            nu: 0,
            nb: 0,
            nz: 0,
            nk: self.horizon + 1,
            nh: 0,
        };
        let mut i = 0;
        while i < self.subsystems.len() {
            let s = &self.subsystems[i];
            c.nx = max(c.nx, s.nx);
            c.nu = max(c.nu, s.nu);
            c.nb = max(c.nb, s.potential_neighbors.len());
            c.nz = max(c.nz, s.nz);
            c.nh = max(c.nh, s.replan_hood.len());
            i += 1;
        }
        c
    }

    /// True when every subsystem fits `cap` (a `const` check for generated
    /// tables: `const _: () = assert!(PLANT.fits(CAPACITY));`).
    pub const fn fits(&self, cap: Capacity) -> bool {
        let need = self.capacity();
        need.nx <= cap.nx
            && need.nu <= cap.nu
            && need.nb <= cap.nb
            && need.nz <= cap.nz
            && need.nk <= cap.nk
            && need.nh <= cap.nh
    }
}

const fn max(a: usize, b: usize) -> usize {
    if a > b {
        a
    } else {
        b
    }
}

/// The number of leading pairs of exactly opposite rows of H (rows x cols,
/// row-major): rows 2j and 2j + 1 with H_{2j+1} = -H_{2j}, j < the count.
/// What codegen emits as [`SetTable::pairs`] and a controller checks.
pub fn opposite_pairs<T: crate::real::Real>(h_mat: &[T], rows: usize, cols: usize) -> usize {
    if cols == 0 {
        return 0;
    }
    let Some(m) = rows.checked_mul(cols).and_then(|len| h_mat.get(..len)) else {
        return 0;
    };
    // (chunks of a nonzero width, two by two)
    let all = m.chunks_exact(cols.max(1));
    all.clone()
        .step_by(2)
        .zip(all.skip(1).step_by(2))
        .take_while(|(a, b)| a.iter().zip(*b).all(|(x, y)| *y == -*x))
        .count()
}
