//! The local robust switched MPC of one subsystem (the paper's Eq. 35) as a
//! sans-IO state machine: references and measurements in, an input and the new
//! reference entry out. Time (the tick) and the topology come from the caller;
//! the controller owns no clock and no socket.
//!
//! Reference bookkeeping (Farina and Scattolini, with the terminal law): after the
//! solve at time t the node publishes x~_i(t+N) := x^_i(N|t) and
//! u~_i(t+N) := K_i x^_i(N|t); earlier entries are never changed. Each node keeps
//! windows x~_j(t..t+N-1), u~_j(t..t+N-1) for every potential neighbour j and
//! x~_i(t..t+N), u~_i(t..t+N) for itself.

#![allow(clippy::needless_range_loop)] // index loops over small fixed arrays, clamped to the capacities

use crate::qp::{Constraints, Judge, QpResult, QpSetupError, QpSolver, QpStatus, Scan};
use crate::real::Real;
use crate::tables::{ModeTable, PlantTable, SetTable, SubsystemTable};
use core::mem::MaybeUninit;

/// Settings of a controller (plain data, with defaults).
#[derive(Debug, Clone, Copy)]
pub struct Settings {
    /// Cap on the QP's active-set changes; `None`: the bound stored in the tables.
    pub max_iterations: Option<u16>,
    /// Remaining dwell time assumed at start-up (Eq. 24); d means "the mode has
    /// just begun".
    pub initial_dwell: Option<usize>,
    /// Warm-start each QP with the previous step's active set, shifted by one
    /// step of the horizon (same local mode only). Default on.
    pub warm_start: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            max_iterations: None,
            initial_dwell: None,
            warm_start: true,
        }
    }
}

/// Where a row of Eq. 35 comes from: its block (0 Z, 1 dE, 2 dU, 3 X^, 4 U^,
/// 5 T), its prediction step k and its row r in the set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct RowKey {
    block: u8,
    k: u8,
    r: u16,
}

/// Setup errors (a small `Copy` enum; the step itself never fails).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SetupError {
    /// Subsystem index not in the tables.
    NoSuchSubsystem,
    /// The tables exceed the const-generic capacities (NX, NU, NB, NZ, NK).
    Capacity,
    /// The tables are inconsistent (lengths that do not match the dimensions).
    Tables,
    Qp(QpSetupError),
}

impl core::fmt::Display for SetupError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SetupError::NoSuchSubsystem => f.write_str("no such subsystem in the tables"),
            SetupError::Capacity => f.write_str(
                "the tables exceed the node's capacities (NX, NU, NB, NZ, NK or the node index)",
            ),
            SetupError::Tables => {
                f.write_str("inconsistent tables (lengths that do not match the dimensions)")
            }
            SetupError::Qp(e) => write!(f, "QP setup: {e}"),
        }
    }
}

/// What a step did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum StepStatus {
    /// The QP of Eq. 35 was solved.
    Optimal = 0,
    /// The QP hit its iteration cap or was infeasible: the shifted previous plan
    /// with the terminal law was applied instead.
    FallbackQp = 1,
    /// A neighbour's reference (or the own) was missing: shifted plan applied.
    FallbackReference = 2,
    /// No plan to fall back on (the first step's QP failed): the input is the
    /// terminal law u = K x, scaled back into U if it leaves it; alarm.
    NoPlan = 3,
    /// Unknown topology index or non-finite measurement: u = 0.
    BadInput = 4,
}

/// How a re-plan began ([`Controller::replan_begin`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReplanOrigin {
    /// y(0) is the last plan's x^(1|tau-1) (else the measured state).
    pub from_plan: bool,
    /// The remaining dwell time at tau - 1 was at most 1 (Eq. 24): the lemma's
    /// premise x^(1|tau-1) in T holds.
    pub admissible: bool,
}

/// Outputs of one step.
#[derive(Debug, Clone, Copy)]
pub struct StepOutput<T: Real, const NX: usize, const NU: usize> {
    pub status: StepStatus,
    /// The input to apply, u_i(t) = u^(0) + K (x - x^(0)) (Eq. 16).
    pub u: [T; NU],
    /// The new reference entry x~_i(t+N) and u~_i(t+N), to send to the neighbours.
    pub x_ref: [T; NX],
    pub u_ref: [T; NU],
    /// Its time index t + N.
    pub ref_tick: u32,
    /// The nominal initial state x^(0|t).
    pub x_nominal: [T; NX],
    pub qp: QpResult,
    /// Local mode in force and remaining dwell time after this step's update.
    pub mode: u8,
    pub dwell: u8,
}

/// A window of reference entries indexed by absolute time (ring of NK slots).
#[derive(Debug, Clone, Copy)]
struct Window<T: Real, const NX: usize, const NU: usize, const NK: usize> {
    tick: [u32; NK],
    valid: [bool; NK],
    x: [[T; NX]; NK],
    u: [[T; NU]; NK],
}

impl<T: Real, const NX: usize, const NU: usize, const NK: usize> Window<T, NX, NU, NK> {
    fn new() -> Self {
        Window {
            tick: [0; NK],
            valid: [false; NK],
            x: [[T::ZERO; NX]; NK],
            u: [[T::ZERO; NU]; NK],
        }
    }
    fn set(&mut self, tick: u32, x: &[T], u: &[T]) {
        if NK == 0 {
            return;
        }
        let s = (tick as usize) % NK;
        if let (Some(t), Some(v), Some(xs), Some(us)) = (
            self.tick.get_mut(s),
            self.valid.get_mut(s),
            self.x.get_mut(s),
            self.u.get_mut(s),
        ) {
            *t = tick;
            *v = true;
            *xs = [T::ZERO; NX];
            *us = [T::ZERO; NU];
            for (d, v) in xs.iter_mut().zip(x) {
                *d = *v;
            }
            for (d, v) in us.iter_mut().zip(u) {
                *d = *v;
            }
        }
    }
    /// Forget every entry for `tick` and later (wrapping ticks, within half the range).
    fn forget_from(&mut self, tick: u32) {
        for (t, v) in self.tick.iter().zip(self.valid.iter_mut()) {
            if (t.wrapping_sub(tick) as i32) >= 0 {
                *v = false;
            }
        }
    }
    fn get(&self, tick: u32) -> Option<(&[T; NX], &[T; NU])> {
        if NK == 0 {
            return None;
        }
        let s = (tick as usize) % NK;
        match (
            self.tick.get(s),
            self.valid.get(s),
            self.x.get(s),
            self.u.get(s),
        ) {
            (Some(&t), Some(true), Some(x), Some(u)) if t == tick => Some((x, u)),
            _ => None,
        }
    }
}

/// Row-major matrix-vector product y = M v (M rows x cols) into the first rows of y.
fn matvec<T: Real>(m: &[T], rows: usize, cols: usize, v: &[T], y: &mut [T]) {
    for (r, yr) in y.iter_mut().enumerate().take(rows) {
        let mut s = T::ZERO;
        for (c, vc) in v.iter().enumerate().take(cols) {
            s += m.get(r * cols + c).copied().unwrap_or(T::ZERO) * *vc;
        }
        *yr = s;
    }
}

/// The constraint rows of Eq. 35c-g, generated from the set tables on the fly.
struct Eq35<'a, T: Real, const NX: usize, const NU: usize, const NK: usize> {
    sub: &'a SubsystemTable<'a, T>,
    mode: &'a ModeTable<'a, T>,
    horizon: usize,
    delta: usize,
    x: &'a [T; NX],
    /// psi_k: the reference part of the predicted state, k = 0..N.
    psi: &'a [[T; NX]; NK],
    /// x~_i(t+k), u~_i(t+k), k = 0..N-1.
    xref: &'a [[T; NX]; NK],
    uref: &'a [[T; NU]; NK],
}

impl<T: Real, const NX: usize, const NU: usize, const NK: usize> Eq35<'_, T, NX, NU, NK> {
    /// The sets of the six blocks of rows, in QP order: Z (35c), dE (35d),
    /// dU (35e), X^ and U^ (35f), T (35g).
    fn sets(&self) -> [&SetTable<'_, T>; 6] {
        let m = self.mode;
        [&m.z, &m.de, &m.du, &m.xhat, &m.uhat, &m.t]
    }

    /// The prediction steps a block's rows apply to: (first, count). Z only at
    /// k = 0, T from k = delta to N, the others k = 0..N-1.
    fn steps(&self, block: usize) -> (usize, usize) {
        let n = self.horizon;
        match block {
            0 => (0, 1),
            5 => (self.delta, (n + 1).saturating_sub(self.delta)),
            _ => (0, n),
        }
    }

    /// Number of rows of each block.
    fn blocks(&self) -> [usize; 6] {
        let sets = self.sets();
        core::array::from_fn(|b| sets.get(b).map_or(0, |s| s.rows) * self.steps(b).1)
    }

    /// The block, step and set row of QP row `i`.
    fn locate(&self, i: usize) -> Option<RowKey> {
        let mut i = i;
        for ((block, len), set) in self.blocks().into_iter().enumerate().zip(self.sets()) {
            if i < len {
                let per = set.rows.max(1);
                let k = self.steps(block).0 + i / per;
                return Some(RowKey {
                    block: block as u8,
                    k: k.min(255) as u8,
                    r: (i % per).min(u16::MAX as usize) as u16,
                });
            }
            i -= len;
        }
        None
    }

    /// The QP row of `key`, if this QP has it (the inverse of [`Self::locate`]).
    fn index(&self, key: RowKey) -> Option<usize> {
        let block = key.block as usize;
        let (k, r) = (key.k as usize, key.r as usize);
        let per = self.sets().get(block)?.rows;
        let (first, count) = self.steps(block);
        if r >= per || k < first || k >= first + count {
            return None;
        }
        let b = self.blocks();
        Some(b.iter().take(block).sum::<usize>() + (k - first) * per + r)
    }

    /// Row `r` of set S applied to the predicted state at step k: returns
    /// (H_r Phi_k as a row, H_r psi_k), and writes h_r through `h`.
    fn state_row<const NZ: usize>(
        &self,
        s: &SetTable<'_, T>,
        r: usize,
        k: usize,
        row: &mut [T; NZ],
    ) -> (T, T) {
        let nx = self.sub.nx;
        let nz = self.sub.nz;
        let mut hpsi = T::ZERO;
        *row = [T::ZERO; NZ];
        let base = k * nx * nz;
        for i in 0..nx.min(NX) {
            let hri = s.h_mat.get(r * s.cols + i).copied().unwrap_or(T::ZERO);
            if hri == T::ZERO {
                continue;
            }
            hpsi += hri
                * self
                    .psi
                    .get(k)
                    .and_then(|p| p.get(i))
                    .copied()
                    .unwrap_or(T::ZERO);
            for (c, out) in row.iter_mut().enumerate().take(nz) {
                *out += hri
                    * self
                        .sub
                        .prediction
                        .get(base + i * nz + c)
                        .copied()
                        .unwrap_or(T::ZERO);
            }
        }
        (s.h.get(r).copied().unwrap_or(T::ZERO), hpsi)
    }

    fn input_row<const NZ: usize>(
        &self,
        s: &SetTable<'_, T>,
        r: usize,
        k: usize,
        row: &mut [T; NZ],
    ) -> T {
        *row = [T::ZERO; NZ];
        let (nx, nu) = (self.sub.nx, self.sub.nu);
        for i in 0..nu {
            if let Some(slot) = row.get_mut(nx + k * nu + i) {
                *slot = s.h_mat.get(r * s.cols + i).copied().unwrap_or(T::ZERO);
            }
        }
        s.h.get(r).copied().unwrap_or(T::ZERO)
    }

    /// Judge the rows `first..first + s.rows` (set `s` applied to `v`): a row
    /// holds when H_r v <= h_r, which costs one short dot product; only rows
    /// that may be violated are built in full (through [`Constraints::row`]) and
    /// passed to the judge, so the verdict is the default scan's.
    #[allow(clippy::too_many_arguments)]
    fn judge_set<const NZ: usize>(
        &self,
        s: &SetTable<'_, T>,
        v: &[T],
        first: usize,
        judge: &mut Judge<T>,
        z: &[T; NZ],
        n: usize,
        row: &mut [T; NZ],
    ) -> Option<Scan> {
        for r in 0..s.rows {
            let raw = Self::dot(s, r, v) - s.h.get(r).copied().unwrap_or(T::ZERO);
            if !raw.is_finite() {
                return Some(Scan::BadInput);
            }
            // rounding margin: the full row is judged wherever the cheap test is close
            if raw > -T::TOL {
                let b = <Self as Constraints<T, NZ>>::row(self, first + r, row);
                if let Some(scan) = judge.offer(first + r, b, row, z, n) {
                    return Some(scan);
                }
            }
        }
        None
    }

    fn dot(s: &SetTable<'_, T>, r: usize, v: &[T]) -> T {
        let mut acc = T::ZERO;
        for (i, vi) in v.iter().enumerate().take(s.cols) {
            acc += s.h_mat.get(r * s.cols + i).copied().unwrap_or(T::ZERO) * *vi;
        }
        acc
    }
}

impl<T: Real, const NX: usize, const NU: usize, const NK: usize, const NZ: usize> Constraints<T, NZ>
    for Eq35<'_, T, NX, NU, NK>
{
    fn count(&self) -> usize {
        self.blocks().iter().sum()
    }

    /// The scan of the QP, on whole predicted states: x^(k) = Phi_k z + psi_k
    /// once per scan, then each row of Eq. 35c-g is one dot product of length nx
    /// or nu (instead of building H_r Phi_k, nx nz products, for every row).
    fn most_violated(&self, z: &[T; NZ], n: usize, row: &mut [T; NZ]) -> Scan {
        let sub = self.sub;
        let (nx, nu, nz) = (sub.nx.min(NX), sub.nu.min(NU), sub.nz.min(NZ));
        let horizon = self.horizon.min(NK.saturating_sub(1));
        let mut xk = [[T::ZERO; NX]; NK];
        for k in 0..horizon + 1 {
            let base = k * sub.nx * sub.nz;
            for r in 0..nx {
                let mut acc = self
                    .psi
                    .get(k)
                    .and_then(|p| p.get(r))
                    .copied()
                    .unwrap_or(T::ZERO);
                for c in 0..nz {
                    acc += sub
                        .prediction
                        .get(base + r * sub.nz + c)
                        .copied()
                        .unwrap_or(T::ZERO)
                        * z[c];
                }
                xk[k][r] = acc;
            }
        }
        let input = |k: usize| -> [T; NU] {
            let mut u = [T::ZERO; NU];
            for (j, uj) in u.iter_mut().enumerate().take(nu) {
                *uj = z.get(nx + k * nu + j).copied().unwrap_or(T::ZERO);
            }
            u
        };
        let m = self.mode;
        let mut judge = Judge::new();
        let mut first = 0;
        macro_rules! judge {
            ($set:expr, $v:expr) => {
                if let Some(scan) = self.judge_set($set, $v, first, &mut judge, z, n, row) {
                    return scan;
                }
                first += $set.rows;
            };
        }
        // (35c) x - x^(0) in Z
        let mut e = [T::ZERO; NX];
        for i in 0..nx {
            e[i] = self.x[i] - xk[0][i];
        }
        judge!(&m.z, &e);
        // (35d) x^(k) - x~(t+k) in dE
        for k in 0..horizon {
            let mut v = xk[k];
            for i in 0..nx {
                v[i] -= self.xref[k][i];
            }
            judge!(&m.de, &v);
        }
        // (35e) u^(k) - u~(t+k) in dU
        for k in 0..horizon {
            let mut v = input(k);
            for i in 0..nu {
                v[i] -= self.uref[k][i];
            }
            judge!(&m.du, &v);
        }
        // (35f) x^(k) in X^, u^(k) in U^
        for k in 0..horizon {
            judge!(&m.xhat, &xk[k]);
        }
        for k in 0..horizon {
            judge!(&m.uhat, &input(k));
        }
        // (35g) x^(k) in T for k >= delta
        for k in self.delta..horizon + 1 {
            judge!(&m.t, &xk[k]);
        }
        let _ = first;
        judge.verdict()
    }

    fn row(&self, i: usize, row: &mut [T; NZ]) -> T {
        let b = self.blocks();
        let m = self.mode;
        let mut i = i;
        // (35c) x - x^(0) in Z:  -H_Z Phi_0 z <= h_Z - H_Z x
        if i < b[0] {
            let (h, _) = self.state_row(&m.z, i, 0, row);
            for v in row.iter_mut() {
                *v = -*v;
            }
            return h - Self::dot(&m.z, i, self.x);
        }
        i -= b[0];
        // (35d) x^(k) - x~(t+k) in dE
        if i < b[1] {
            let (k, r) = (i / m.de.rows.max(1), i % m.de.rows.max(1));
            let (h, hpsi) = self.state_row(&m.de, r, k, row);
            let xr = self
                .xref
                .get(k)
                .map(|v| Self::dot(&m.de, r, v))
                .unwrap_or(T::ZERO);
            return h + xr - hpsi;
        }
        i -= b[1];
        // (35e) u^(k) - u~(t+k) in dU
        if i < b[2] {
            let (k, r) = (i / m.du.rows.max(1), i % m.du.rows.max(1));
            let h = self.input_row(&m.du, r, k, row);
            let ur = self
                .uref
                .get(k)
                .map(|v| Self::dot(&m.du, r, v))
                .unwrap_or(T::ZERO);
            return h + ur;
        }
        i -= b[2];
        // (35f) x^(k) in X^
        if i < b[3] {
            let (k, r) = (i / m.xhat.rows.max(1), i % m.xhat.rows.max(1));
            let (h, hpsi) = self.state_row(&m.xhat, r, k, row);
            return h - hpsi;
        }
        i -= b[3];
        // (35f) u^(k) in U^
        if i < b[4] {
            let (k, r) = (i / m.uhat.rows.max(1), i % m.uhat.rows.max(1));
            return self.input_row(&m.uhat, r, k, row);
        }
        i -= b[4];
        // (35g) x^(k) in T for k >= delta
        if i < b[5] {
            let (k, r) = (self.delta + i / m.t.rows.max(1), i % m.t.rows.max(1));
            let (h, hpsi) = self.state_row(&m.t, r, k, row);
            return h - hpsi;
        }
        *row = [T::ZERO; NZ];
        T::ZERO
    }
}

/// The controller of one subsystem. Capacities: NX, NU (largest state and input
/// dimension of any subsystem), NB (potential neighbours), NZ (decision
/// variables nx + N nu), NK (window length, at least N + 1).
#[derive(Debug, Clone)]
pub struct Controller<
    't,
    T: Real,
    const NX: usize,
    const NU: usize,
    const NB: usize,
    const NZ: usize,
    const NK: usize,
> {
    plant: &'t PlantTable<'t, T>,
    sub: &'t SubsystemTable<'t, T>,
    settings: Settings,
    qp: QpSolver<T, NZ>,
    own: Window<T, NX, NU, NK>,
    nbr: [Window<T, NX, NU, NK>; NB],
    nbr_index: [usize; NB],
    nbr_count: usize,
    mode: usize,
    dwell: usize,
    started: bool,
    /// The last plan: x^(k|t'), k = 0..N, and u^(k|t'), k = 0..N-1, made at `plan_tick`.
    plan_x: [[T; NX]; NK],
    plan_u: [[T; NU]; NK],
    plan_tick: Option<u32>,
    /// The active rows of the last optimal QP, for the warm start, and its mode.
    warm: [RowKey; NZ],
    warm_len: usize,
    warm_mode: usize,
    /// The data of the last QP (for export and checks; see [`Controller::last_qp`]).
    last: LastQpData<T, NX, NU, NZ, NK>,
}

#[derive(Debug, Clone, Copy)]
struct LastQpData<T: Real, const NX: usize, const NU: usize, const NZ: usize, const NK: usize> {
    valid: bool,
    mode: usize,
    delta: usize,
    x: [T; NX],
    psi: [[T; NX]; NK],
    xref: [[T; NX]; NK],
    uref: [[T; NU]; NK],
    f: [T; NZ],
    z: [T; NZ],
    result: QpResult,
}

/// The QP the controller solved last: minimize 0.5 z'Hz + f'z subject to the
/// rows of Eq. 35 (read through [`Constraints`]), with the kernel's answer.
pub struct LastQp<'a, T: Real, const NX: usize, const NU: usize, const NZ: usize, const NK: usize> {
    rows: Eq35<'a, T, NX, NU, NK>,
    /// H, row-major nz x nz.
    pub hessian: &'a [T],
    pub nz: usize,
    pub f: &'a [T; NZ],
    pub z: &'a [T; NZ],
    pub result: QpResult,
    pub mode: usize,
    pub delta: usize,
}

impl<T: Real, const NX: usize, const NU: usize, const NZ: usize, const NK: usize> Constraints<T, NZ>
    for LastQp<'_, T, NX, NU, NZ, NK>
{
    fn count(&self) -> usize {
        Constraints::<T, NZ>::count(&self.rows)
    }
    fn row(&self, i: usize, row: &mut [T; NZ]) -> T {
        self.rows.row(i, row)
    }
    fn most_violated(&self, z: &[T; NZ], n: usize, row: &mut [T; NZ]) -> Scan {
        self.rows.most_violated(z, n, row)
    }
}

impl<
        't,
        T: Real,
        const NX: usize,
        const NU: usize,
        const NB: usize,
        const NZ: usize,
        const NK: usize,
    > Controller<'t, T, NX, NU, NB, NZ, NK>
{
    /// The last QP solved by [`Controller::step`], if the last step solved one.
    pub fn last_qp(&self) -> Option<LastQp<'_, T, NX, NU, NZ, NK>> {
        let l = &self.last;
        if !l.valid {
            return None;
        }
        let mode = self.sub.modes.get(l.mode)?;
        Some(LastQp {
            rows: Eq35 {
                sub: self.sub,
                mode,
                horizon: self.plant.horizon,
                delta: l.delta,
                x: &l.x,
                psi: &l.psi,
                xref: &l.xref,
                uref: &l.uref,
            },
            hessian: self.sub.hessian,
            nz: self.sub.nz,
            f: &l.f,
            z: &l.z,
            result: l.result,
            mode: l.mode,
            delta: l.delta,
        })
    }

    /// Check the tables against the capacities and each other.
    ///
    /// Kept out of line: with the early returns of these checks in the same
    /// function as the large stack frame of the construction, LLVM's
    /// shrink-wrapping placed a check before the prologue and the x86-64 inline
    /// stack probe then clobbered a live register (r11), so `new` read past a
    /// slice in optimized host builds (found with valgrind; see docs/notes.md).
    #[inline(never)]
    fn validate(
        plant: &'t PlantTable<'t, T>,
        index: usize,
    ) -> Result<&'t SubsystemTable<'t, T>, SetupError> {
        let sub = plant
            .subsystems
            .get(index)
            .ok_or(SetupError::NoSuchSubsystem)?;
        let n = plant.horizon;
        if sub.nx > NX
            || sub.nu > NU
            || sub.nz > NZ
            || n + 1 > NK
            || sub.potential_neighbors.len() > NB
        {
            return Err(SetupError::Capacity);
        }
        if plant.subsystems.iter().any(|s| s.nx > NX || s.nu > NU) {
            return Err(SetupError::Capacity);
        }
        let tables_ok = sub.a.len() == sub.nx * sub.nx
            && sub.b.len() == sub.nx * sub.nu
            && sub.k.len() == sub.nu * sub.nx
            && sub.nz == sub.nx + n * sub.nu
            && sub.prediction.len() == (n + 1) * sub.nx * sub.nz
            && sub.mode_of_topology.len() == plant.topologies.len()
            && sub
                .mode_of_topology
                .iter()
                .all(|&m| (m as usize) < sub.modes.len())
            && sub.modes.iter().all(|m| {
                [&m.z, &m.de, &m.xhat, &m.t].iter().all(|s| {
                    s.cols == sub.nx && s.h_mat.len() == s.rows * s.cols && s.h.len() == s.rows
                }) && [&m.du, &m.uhat].iter().all(|s| {
                    s.cols == sub.nu && s.h_mat.len() == s.rows * s.cols && s.h.len() == s.rows
                }) && m.neighbors.iter().all(|nb| {
                    sub.potential_neighbors.contains(&(nb.index as u8))
                        && nb.a.len() == sub.nx * nb.nx
                        && nb.b.len() == sub.nx * nb.nu
                })
            });
        if !tables_ok {
            return Err(SetupError::Tables);
        }
        Ok(sub)
    }

    /// Set up the controller of subsystem `index` (0-based) from the tables.
    pub fn new(
        plant: &'t PlantTable<'t, T>,
        index: usize,
        settings: Settings,
    ) -> Result<Self, SetupError> {
        let (sub, qp) = Self::prepare(plant, index)?;
        Ok(Self::build(plant, sub, settings, qp))
    }

    /// [`Controller::new`] into `slot` (a static, say), built in place: on a
    /// target with a few KiB of stack the controller is not copied through it
    /// by value (`new` returns a `Result<Self>`, which the caller moves again).
    pub fn new_in<'s>(
        slot: &'s mut MaybeUninit<Self>,
        plant: &'t PlantTable<'t, T>,
        index: usize,
        settings: Settings,
    ) -> Result<&'s mut Self, SetupError> {
        let (sub, qp) = Self::prepare(plant, index)?;
        Ok(slot.write(Self::build(plant, sub, settings, qp)))
    }

    /// The checks and the QP set-up of a construction (all that can fail).
    pub(crate) fn prepare(
        plant: &'t PlantTable<'t, T>,
        index: usize,
    ) -> Result<(&'t SubsystemTable<'t, T>, QpSolver<T, NZ>), SetupError> {
        let sub = Self::validate(plant, index)?;
        let qp = QpSolver::new(sub.nz, sub.hessian_chol).map_err(SetupError::Qp)?;
        Ok((sub, qp))
    }

    /// The construction proper: no early exit, so nothing is live across the
    /// stack probe of its large frame.
    #[inline(never)]
    pub(crate) fn build(
        plant: &'t PlantTable<'t, T>,
        sub: &'t SubsystemTable<'t, T>,
        settings: Settings,
        qp: QpSolver<T, NZ>,
    ) -> Self {
        let mut nbr_index = [usize::MAX; NB];
        for (slot, &j) in nbr_index.iter_mut().zip(sub.potential_neighbors) {
            *slot = j as usize;
        }
        Controller {
            plant,
            sub,
            settings,
            qp,
            own: Window::new(),
            nbr: [Window::new(); NB],
            nbr_index,
            nbr_count: sub.potential_neighbors.len(),
            mode: 0,
            dwell: 0,
            started: false,
            plan_x: [[T::ZERO; NX]; NK],
            plan_u: [[T::ZERO; NU]; NK],
            plan_tick: None,
            warm: [RowKey {
                block: 0,
                k: 0,
                r: 0,
            }; NZ],
            warm_len: 0,
            warm_mode: usize::MAX,
            last: LastQpData {
                valid: false,
                mode: 0,
                delta: 0,
                x: [T::ZERO; NX],
                psi: [[T::ZERO; NX]; NK],
                xref: [[T::ZERO; NX]; NK],
                uref: [[T::ZERO; NU]; NK],
                f: [T::ZERO; NZ],
                z: [T::ZERO; NZ],
                result: QpResult {
                    status: QpStatus::BadInput,
                    iterations: 0,
                    active: 0,
                },
            },
        }
    }

    pub fn index(&self) -> usize {
        self.sub.index
    }

    /// The settings, to change at run time (e.g. a lower iteration cap when
    /// the step's time budget shrinks).
    pub fn settings_mut(&mut self) -> &mut Settings {
        &mut self.settings
    }

    /// The tables of this controller's subsystem.
    pub fn subsystem(&self) -> &'t SubsystemTable<'t, T> {
        self.sub
    }

    /// The plant tables.
    pub fn plant(&self) -> &'t PlantTable<'t, T> {
        self.plant
    }

    /// Start-up at time `tick` with the measured state x: the own reference
    /// window x~(tick..tick+N-1), u~(same) becomes the terminal-law trajectory
    /// of the subsystem alone from x, x~(tick) = x, x~(k+1) = (A_ii + B_ii K_i)
    /// x~(k), u~(k) = K_i x~(k), a local choice that needs no other node; each
    /// entry is handed to `publish` (time, x~, u~) for the neighbours. False
    /// (and nothing stored) for a non-finite or short x.
    pub fn start(
        &mut self,
        tick: u32,
        x: &[T],
        publish: &mut impl FnMut(u32, &[T; NX], &[T; NU]),
    ) -> bool {
        let sub = self.sub;
        let (nx, nu) = (sub.nx.min(NX), sub.nu.min(NU));
        if x.len() < nx || x.iter().take(nx).any(|v| !v.is_finite()) {
            return false;
        }
        let mut xk = [T::ZERO; NX];
        for (d, v) in xk.iter_mut().zip(x).take(nx) {
            *d = *v;
        }
        for k in 0..self.plant.horizon {
            let mut uk = [T::ZERO; NU];
            matvec(sub.k, nu, nx, &xk, &mut uk);
            let t = tick.wrapping_add(k as u32);
            self.own.set(t, &xk[..nx], &uk[..nu]);
            publish(t, &xk, &uk);
            let mut ax = [T::ZERO; NX];
            matvec(sub.a, nx, nx, &xk, &mut ax);
            let mut bu = [T::ZERO; NX];
            matvec(sub.b, nx, nu, &uk, &mut bu);
            for i in 0..nx {
                xk[i] = ax[i] + bu[i];
            }
        }
        true
    }

    /// Re-plan at a switch, part 1 (docs/notes.md, "The re-plan lemma"): forget
    /// every reference entry for `tick` and later, the own and the neighbours'.
    /// They belong to the old topology; the re-plan's samples replace them.
    pub fn replan_forget(&mut self, tick: u32) {
        self.own.forget_from(tick);
        for w in self.nbr.iter_mut() {
            w.forget_from(tick);
        }
    }

    /// Re-plan part 2, at the switch tick `tick`: y(0) = x^(1|tick-1), the
    /// nominal state the last plan predicted for now, becomes x~(tick), with
    /// u~(tick) = K y(0). Without a plan of the previous tick, y(0) is the
    /// measured state `x` if one is given (not covered by the lemma:
    /// [`ReplanOrigin::from_plan`] is false). None if there is neither, or x
    /// is not finite.
    pub fn replan_begin(&mut self, tick: u32, x: Option<&[T]>) -> Option<ReplanOrigin> {
        let sub = self.sub;
        let (nx, nu) = (sub.nx.min(NX), sub.nu.min(NU));
        let from_plan = self.plan_tick == Some(tick.wrapping_sub(1)) && NK > 1;
        let mut y = [T::ZERO; NX];
        if from_plan {
            y = self.plan_x[1];
        } else {
            let x = x?;
            if x.len() < nx || x.iter().take(nx).any(|v| !v.is_finite()) {
                return None;
            }
            for (d, v) in y.iter_mut().zip(x) {
                *d = *v;
            }
        }
        let mut u = [T::ZERO; NU];
        matvec(sub.k, nu, nx, &y, &mut u);
        self.own.set(tick, &y[..nx], &u[..nu]);
        Some(ReplanOrigin {
            from_plan,
            // (35g) at tick - 1 put x^(1|tick-1) in T only if the remaining
            // dwell time was at most 1 then (Eq. 24): the switch is admissible
            admissible: self.dwell <= 1,
        })
    }

    /// Re-plan part 3: y(l+1) = (A_ii + B_ii K_i) y(l) + sum_j A_ij y_j(l) +
    /// B_ij u_j(l) over the neighbours of `topology`'s local mode, from the own
    /// sample and the neighbours' samples at tick + l (set by
    /// [`Controller::set_reference`]); stored as x~(tick+l+1), u~ = K y. False
    /// (nothing stored) while a sample is missing.
    pub fn replan_advance(&mut self, tick: u32, topology: usize, l: usize) -> bool {
        let sub = self.sub;
        let (nx, nu) = (sub.nx.min(NX), sub.nu.min(NU));
        let Some(mode) = sub
            .mode_of_topology
            .get(topology)
            .and_then(|&m| sub.modes.get(m as usize))
        else {
            return false;
        };
        let t = tick.wrapping_add(l as u32);
        let Some((y, u)) = self.own.get(t).map(|(y, u)| (*y, *u)) else {
            return false;
        };
        let mut c = [T::ZERO; NX];
        if self.coupling(mode, t, &mut c).is_none() {
            return false;
        }
        let mut next = [T::ZERO; NX];
        matvec(sub.a, nx, nx, &y, &mut next);
        let mut bu = [T::ZERO; NX];
        matvec(sub.b, nx, nu, &u, &mut bu);
        for i in 0..nx {
            next[i] += bu[i] + c[i];
        }
        let mut un = [T::ZERO; NU];
        matvec(sub.k, nu, nx, &next, &mut un);
        self.own.set(t.wrapping_add(1), &next[..nx], &un[..nu]);
        true
    }

    /// The own window's entry x~(tick), u~(tick) (a re-plan sample to send).
    pub fn own_reference(&self, tick: u32) -> Option<(&[T; NX], &[T; NU])> {
        self.own.get(tick)
    }

    /// Re-plan part 4, once y(0..N-1) are in: the re-plan becomes the plan to
    /// fall back on, as if made at tick - 1 (the fallback shifts it by one
    /// step: x^(k|tick) = y(k), u^(k|tick) = K y(k)), the lemma's feasible
    /// candidate. False if a sample is missing.
    pub fn replan_finish(&mut self, tick: u32) -> bool {
        let n = self.plant.horizon;
        if n + 1 > NK || !self.own_ready(tick) {
            return false;
        }
        for k in 0..n {
            if let Some((y, u)) = self.own.get(tick.wrapping_add(k as u32)) {
                if let Some(p) = self.plan_x.get_mut(k + 1) {
                    *p = *y;
                }
                if k + 1 < n {
                    if let Some(p) = self.plan_u.get_mut(k + 1) {
                        *p = *u;
                    }
                }
            }
        }
        self.plan_tick = Some(tick.wrapping_sub(1));
        true
    }

    /// True if the own reference window holds x~(tick..tick+N-1): the node
    /// has its start-up plan (or has stepped before).
    pub fn own_ready(&self, tick: u32) -> bool {
        (0..self.plant.horizon as u32).all(|k| self.own.get(tick.wrapping_add(k)).is_some())
    }

    /// True if every reference the step at `tick` in `topology` reads is in
    /// the windows: the own x~(tick..tick+N-1) and those of the neighbours of
    /// the topology's local mode.
    pub fn references_ready(&self, tick: u32, topology: usize) -> bool {
        let Some(mode) = self
            .sub
            .mode_of_topology
            .get(topology)
            .and_then(|&m| self.sub.modes.get(m as usize))
        else {
            return false;
        };
        (0..self.plant.horizon as u32).all(|k| {
            let t = tick.wrapping_add(k);
            self.own.get(t).is_some()
                && mode.neighbors.iter().all(|nb| {
                    self.neighbor_window(nb.index)
                        .is_some_and(|w| w.get(t).is_some())
                })
        })
    }

    /// Store a reference entry x~_owner(tick), u~_owner(tick): the node's own
    /// (owner = its index) or a potential neighbour's. Returns false (and stores
    /// nothing) for any other owner or non-finite numbers.
    pub fn set_reference(&mut self, owner: usize, tick: u32, x: &[T], u: &[T]) -> bool {
        if x.iter().chain(u).any(|v| !v.is_finite()) {
            return false;
        }
        if owner == self.sub.index {
            self.own.set(tick, x, u);
            return true;
        }
        let count = self.nbr_count.min(NB);
        match self.nbr_index.iter().take(count).position(|&j| j == owner) {
            Some(k) => {
                if let Some(w) = self.nbr.get_mut(k) {
                    w.set(tick, x, u);
                }
                true
            }
            None => false,
        }
    }

    fn neighbor_window(&self, j: usize) -> Option<&Window<T, NX, NU, NK>> {
        let count = self.nbr_count.min(NB);
        self.nbr_index
            .iter()
            .take(count)
            .position(|&k| k == j)
            .and_then(|k| self.nbr.get(k))
    }

    /// The coupling term sum_j A_ij x~_j(tick) + B_ij u~_j(tick) of `mode`;
    /// None if a reference is missing.
    fn coupling(&self, mode: &ModeTable<'_, T>, tick: u32, out: &mut [T; NX]) -> Option<()> {
        *out = [T::ZERO; NX];
        let nx = self.sub.nx;
        let mut tmp = [T::ZERO; NX];
        for nb in mode.neighbors {
            let (xj, uj) = self.neighbor_window(nb.index)?.get(tick)?;
            matvec(nb.a, nx, nb.nx, xj, &mut tmp);
            for (o, v) in out.iter_mut().zip(&tmp) {
                *o += *v;
            }
            let mut tmpu = [T::ZERO; NX];
            matvec(nb.b, nx, nb.nu, uj, &mut tmpu);
            for (o, v) in out.iter_mut().zip(&tmpu) {
                *o += *v;
            }
        }
        Some(())
    }

    /// One control step at time `tick` with the topology in force and the
    /// measured state. Never panics; always returns an input.
    pub fn step(&mut self, tick: u32, topology: usize, x: &[T]) -> StepOutput<T, NX, NU> {
        let sub = self.sub;
        let (nx, nu, n) = (sub.nx.min(NX), sub.nu.min(NU), self.plant.horizon);
        let mut out = StepOutput {
            status: StepStatus::BadInput,
            u: [T::ZERO; NU],
            x_ref: [T::ZERO; NX],
            u_ref: [T::ZERO; NU],
            ref_tick: tick.wrapping_add(n as u32),
            x_nominal: [T::ZERO; NX],
            qp: QpResult {
                status: QpStatus::BadInput,
                iterations: 0,
                active: 0,
            },
            mode: self.mode.min(255) as u8,
            dwell: self.dwell.min(255) as u8,
        };
        let Some(&m) = sub.mode_of_topology.get(topology) else {
            return out;
        };
        let m = m as usize;
        let Some(mode) = sub.modes.get(m) else {
            return out;
        };
        if x.len() < nx || x.iter().take(nx).any(|v| !v.is_finite()) {
            return out;
        }
        let mut xs = [T::ZERO; NX];
        for (d, v) in xs.iter_mut().zip(x) {
            *d = *v;
        }
        // remaining dwell time, Eq. 24
        self.last.valid = false;
        let d = self.plant.dwell_time;
        if !self.started {
            self.dwell = self.settings.initial_dwell.unwrap_or(d).min(d);
            self.started = true;
        } else if m != self.mode {
            self.dwell = d;
        } else {
            self.dwell = self.dwell.saturating_sub(1);
        }
        self.mode = m;
        out.mode = m.min(255) as u8;
        out.dwell = self.dwell.min(255) as u8;

        // the warm-start rows are those of the last step's QP only
        let warm_len = core::mem::take(&mut self.warm_len);

        // references over the horizon and the reference part psi of the prediction
        let mut psi = [[T::ZERO; NX]; NK];
        let mut xref = [[T::ZERO; NX]; NK];
        let mut uref = [[T::ZERO; NU]; NK];
        let mut refs_ok = true;
        let mut c = [T::ZERO; NX];
        for k in 0..n.min(NK.saturating_sub(1)) {
            let t = tick.wrapping_add(k as u32);
            match self.own.get(t) {
                Some((xr, ur)) => {
                    xref[k] = *xr;
                    uref[k] = *ur;
                }
                None => refs_ok = false,
            }
            if self.coupling(mode, t, &mut c).is_none() {
                refs_ok = false;
            }
            let mut next = [T::ZERO; NX];
            matvec(sub.a, nx, nx, &psi[k], &mut next);
            for (p, (a, cc)) in psi[k + 1].iter_mut().zip(next.iter().zip(&c)) {
                *p = *a + *cc;
            }
        }
        if refs_ok {
            // linear term f = 2 sum_k Phi_k' W_k psi_k
            let nz = sub.nz.min(NZ);
            let mut f = [T::ZERO; NZ];
            let two = T::ONE + T::ONE;
            for k in 1..n.min(NK.saturating_sub(1)) + 1 {
                let w = if k < n { sub.q } else { sub.p };
                let mut wpsi = [T::ZERO; NX];
                matvec(w, nx, nx, &psi[k], &mut wpsi);
                let base = k * sub.nx * sub.nz;
                for (col, fc) in f.iter_mut().enumerate().take(nz) {
                    let mut s = T::ZERO;
                    for (i, wp) in wpsi.iter().enumerate().take(nx) {
                        s += sub
                            .prediction
                            .get(base + i * sub.nz + col)
                            .copied()
                            .unwrap_or(T::ZERO)
                            * *wp;
                    }
                    *fc += two * s;
                }
            }
            let cons = Eq35 {
                sub,
                mode,
                horizon: n,
                delta: self.dwell,
                x: &xs,
                psi: &psi,
                xref: &xref,
                uref: &uref,
            };
            // warm start: the last optimal active set, one step further on (a row
            // at step k then is the row at step k - 1 now; the tube row stays)
            let mut hint = [0usize; NZ];
            let mut hint_len = 0;
            let warm_ok = self.settings.warm_start
                && self.warm_mode == m
                && self.plan_tick == Some(tick.wrapping_sub(1));
            if warm_ok {
                for key in self.warm.iter().take(warm_len.min(NZ)) {
                    let shifted = if key.block == 0 {
                        Some(*key)
                    } else {
                        key.k.checked_sub(1).map(|k| RowKey { k, ..*key })
                    };
                    if let Some(i) = shifted.and_then(|key| cons.index(key)) {
                        if let Some(slot) = hint.get_mut(hint_len) {
                            *slot = i;
                            hint_len += 1;
                        }
                    }
                }
            }
            let mut z = [T::ZERO; NZ];
            let res = self.qp.solve_warm(
                &f,
                &cons,
                self.settings
                    .max_iterations
                    .unwrap_or(self.sub.max_iterations),
                &mut z,
                &hint[..hint_len.min(NZ)],
            );
            self.warm_mode = m;
            if res.status == QpStatus::Optimal {
                for &i in self.qp.active_set() {
                    if let (Some(key), Some(slot)) =
                        (cons.locate(i), self.warm.get_mut(self.warm_len))
                    {
                        *slot = key;
                        self.warm_len += 1;
                    }
                }
            }
            out.qp = res;
            self.last = LastQpData {
                valid: true,
                mode: m,
                delta: self.dwell,
                x: xs,
                psi,
                xref,
                uref,
                f,
                z,
                result: res,
            };
            if res.status == QpStatus::Optimal {
                // the plan: x^(k) = Phi_k z + psi_k, u^(k) = z[nx + k nu ..]
                for k in 0..n.min(NK.saturating_sub(1)) + 1 {
                    let mut xk = [T::ZERO; NX];
                    matvec(
                        sub.prediction.get(k * sub.nx * sub.nz..).unwrap_or(&[]),
                        nx,
                        sub.nz,
                        &z,
                        &mut xk,
                    );
                    for (p, (a, b)) in self.plan_x[k].iter_mut().zip(xk.iter().zip(&psi[k])) {
                        *p = *a + *b;
                    }
                    if k < n {
                        for i in 0..nu {
                            self.plan_u[k][i] = z.get(nx + k * nu + i).copied().unwrap_or(T::ZERO);
                        }
                    }
                }
                self.plan_tick = Some(tick);
                out.status = StepStatus::Optimal;
                self.finish(tick, &xs, &mut out);
                return out;
            }
        }
        // fallback: the previous plan shifted by one step, closed with the terminal law
        let status = if refs_ok {
            StepStatus::FallbackQp
        } else {
            StepStatus::FallbackReference
        };
        if self.plan_tick == Some(tick.wrapping_sub(1)) && n < NK {
            for k in 0..n {
                self.plan_x[k] = self.plan_x[k + 1];
            }
            for k in 0..n.saturating_sub(1) {
                self.plan_u[k] = self.plan_u[k + 1];
            }
            let xn = self.plan_x[n.saturating_sub(1)];
            let mut ku = [T::ZERO; NU];
            matvec(sub.k, nu, nx, &xn, &mut ku);
            if n >= 1 {
                self.plan_u[n - 1] = ku;
            }
            // x^(N|t) = A x + B K x + coupling at t + N - 1 (zero where missing)
            let mut next = [T::ZERO; NX];
            matvec(sub.a, nx, nx, &xn, &mut next);
            let mut bu = [T::ZERO; NX];
            matvec(sub.b, nx, nu, &ku, &mut bu);
            let _ = self.coupling(mode, tick.wrapping_add(n as u32).wrapping_sub(1), &mut c);
            for i in 0..nx {
                self.plan_x[n][i] = next[i] + bu[i] + c[i];
            }
            self.plan_tick = Some(tick);
            out.status = status;
            self.finish(tick, &xs, &mut out);
            return out;
        }
        // nothing to fall back on: the terminal law on the measured state,
        // scaled back along its ray into U (0 is inside U, so a scaling in
        // [0, 1] exists for any polytope): the actuator's limits still hold
        let mut ku = [T::ZERO; NU];
        matvec(sub.k, nu, nx, &xs, &mut ku);
        let mut scale = T::ONE;
        let uh = &sub.u_set;
        for r in 0..uh.rows {
            let mut au = T::ZERO;
            for (i, v) in ku.iter().enumerate().take(nu.min(uh.cols)) {
                au += uh.h_mat.get(r * uh.cols + i).copied().unwrap_or(T::ZERO) * *v;
            }
            let h = uh.h.get(r).copied().unwrap_or(T::ZERO);
            if au > h && au > T::ZERO {
                let s = if h > T::ZERO { h / au } else { T::ZERO };
                if s < scale {
                    scale = s;
                }
            }
        }
        for v in ku.iter_mut() {
            *v *= scale;
        }
        out.u = ku;
        out.status = StepStatus::NoPlan;
        self.plan_tick = None;
        out
    }

    /// Apply u = u^(0) + K (x - x^(0)) and publish x~(t+N) = x^(N), u~(t+N) = K x^(N).
    fn finish(&mut self, tick: u32, x: &[T; NX], out: &mut StepOutput<T, NX, NU>) {
        let sub = self.sub;
        let (nx, nu, n) = (
            sub.nx.min(NX),
            sub.nu.min(NU),
            self.plant.horizon.min(NK.saturating_sub(1)),
        );
        let x0 = self.plan_x[0];
        let mut e = [T::ZERO; NX];
        for i in 0..nx {
            e[i] = x[i] - x0[i];
        }
        let mut ke = [T::ZERO; NU];
        matvec(sub.k, nu, nx, &e, &mut ke);
        for i in 0..nu {
            out.u[i] = self.plan_u[0][i] + ke[i];
        }
        out.x_nominal = x0;
        out.x_ref = self.plan_x[n];
        matvec(sub.k, nu, nx, &self.plan_x[n], &mut out.u_ref);
        out.ref_tick = tick.wrapping_add(n as u32);
        let (xr, ur) = (out.x_ref, out.u_ref);
        self.own.set(out.ref_tick, &xr[..nx], &ur[..nu]);
    }
}
