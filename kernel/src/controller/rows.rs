//! The constraint rows of Eq. 35c-g, generated from the set tables on the fly,
//! behind the QP's [`Constraints`] seam.

use crate::linalg::{dot_from, dot_short};
use crate::qp::{Constraints, Judge, Scan};
use crate::real::Real;
use crate::tables::{ModeTable, SetTable, SubsystemTable};

/// The six blocks of rows of Eq. 35, in QP order (the order of
/// [`ModeTable::origin_ball`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub(super) enum Block {
    /// (35c) x - x^(0) in Z, at k = 0 only.
    Z,
    /// (35d) x^(k) - x~(t+k) in dE, k = 0..N-1.
    De,
    /// (35e) u^(k) - u~(t+k) in dU, k = 0..N-1.
    Du,
    /// (35f) x^(k) in X^, k = 0..N-1.
    Xhat,
    /// (35f) u^(k) in U^, k = 0..N-1.
    Uhat,
    /// (35g) x^(k) in T, k = delta..N.
    T,
}

impl Block {
    pub(super) const ALL: [Block; 6] = [
        Block::Z,
        Block::De,
        Block::Du,
        Block::Xhat,
        Block::Uhat,
        Block::T,
    ];
}

/// Where a row of Eq. 35 comes from: its block, its prediction step k and its
/// row r in the block's set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct RowKey {
    pub(super) block: Block,
    pub(super) k: u8,
    pub(super) r: u16,
}

/// The constraint rows of Eq. 35c-g, generated from the set tables on the fly.
pub(super) struct Eq35<'a, T: Real, const NX: usize, const NU: usize, const NK: usize> {
    pub(super) sub: &'a SubsystemTable<'a, T>,
    pub(super) mode: &'a ModeTable<'a, T>,
    pub(super) horizon: usize,
    pub(super) delta: usize,
    pub(super) x: &'a [T; NX],
    /// psi_k: the reference part of the predicted state, k = 0..N.
    pub(super) psi: &'a [[T; NX]; NK],
    /// x~_i(t+k), u~_i(t+k), k = 0..N-1.
    pub(super) xref: &'a [[T; NX]; NK],
    pub(super) uref: &'a [[T; NU]; NK],
}

impl<T: Real, const NX: usize, const NU: usize, const NK: usize> Eq35<'_, T, NX, NU, NK> {
    /// The set of a block of rows.
    fn set(&self, block: Block) -> &SetTable<'_, T> {
        let m = self.mode;
        match block {
            Block::Z => &m.z,
            Block::De => &m.de,
            Block::Du => &m.du,
            Block::Xhat => &m.xhat,
            Block::Uhat => &m.uhat,
            Block::T => &m.t,
        }
    }

    /// The prediction steps a block's rows apply to: (first, count). Z only at
    /// k = 0, T from k = delta to N, the others k = 0..N-1.
    fn steps(&self, block: Block) -> (usize, usize) {
        let n = self.horizon;
        match block {
            Block::Z => (0, 1),
            Block::T => (self.delta, (n + 1).saturating_sub(self.delta)),
            _ => (0, n),
        }
    }

    /// Number of rows of a block.
    fn block_rows(&self, block: Block) -> usize {
        self.set(block).rows * self.steps(block).1
    }

    /// The block, step and set row of QP row `i`.
    pub(super) fn locate(&self, i: usize) -> Option<RowKey> {
        let mut i = i;
        for block in Block::ALL {
            let len = self.block_rows(block);
            if i < len {
                let per = self.set(block).rows.max(1);
                let k = self.steps(block).0 + i / per;
                return Some(RowKey {
                    block,
                    k: k.min(255) as u8,
                    r: (i % per).min(u16::MAX as usize) as u16,
                });
            }
            i -= len;
        }
        None
    }

    /// The QP row of `key`, if this QP has it (the inverse of [`Self::locate`]).
    pub(super) fn index(&self, key: RowKey) -> Option<usize> {
        let (k, r) = (key.k as usize, key.r as usize);
        let per = self.set(key.block).rows;
        let (first, count) = self.steps(key.block);
        if r >= per || k < first || k >= first + count {
            return None;
        }
        let before: usize = Block::ALL
            .iter()
            .take_while(|b| **b != key.block)
            .map(|b| self.block_rows(*b))
            .sum();
        Some(before + (k - first) * per + r)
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
        let (nx, nz) = (self.sub.nx, self.sub.nz);
        let mut hpsi = T::ZERO;
        *row = [T::ZERO; NZ];
        // Phi_k: nx consecutive rows of nz entries from k nx nz on
        let phi = self
            .sub
            .prediction
            .get(k * nx * nz..(k + 1) * nx * nz)
            .unwrap_or(&[]);
        let hr = s.h_mat.get(r * s.cols..(r + 1) * s.cols).unwrap_or(&[]);
        let psi = self.psi.get(k);
        for (i, (hri, phi_i)) in hr
            .iter()
            .zip(phi.chunks_exact(nz.max(1)))
            .enumerate()
            .take(NX)
        {
            let hri = *hri;
            if hri == T::ZERO {
                continue;
            }
            hpsi += hri * psi.and_then(|p| p.get(i)).copied().unwrap_or(T::ZERO);
            for (out, p) in row.iter_mut().zip(phi_i) {
                *out += hri * *p;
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

    /// Offset of (block, k) in [`ModeTable::row_norms`] (steps from k = 0 for
    /// every block, so one layout serves every remaining dwell time).
    fn norm_offset(&self, block: Block, k: usize) -> usize {
        let n = self.horizon;
        let mut off = 0;
        for b in Block::ALL {
            let rows = self.set(b).rows;
            if b == block {
                return off + k * rows;
            }
            off += rows
                * match b {
                    Block::Z => 1,
                    Block::T => n + 1,
                    _ => n,
                };
        }
        off
    }

    /// Length of [`ModeTable::row_norms`] for this mode and horizon.
    pub(super) fn norms_len(&self) -> usize {
        row_norms_len(self.mode, self.horizon)
    }

    /// Judge the rows of set `s` applied to `v` (the block's rows at step k,
    /// QP rows `first..first + s.rows`): the excess of row r is
    /// H_r v - h_r = a_r'z - b_r, one dot product of length nx or nu; a row in
    /// excess goes to the judge with its precomputed norm and its right-hand
    /// side b_r (for the judge's relative tolerance). Without precomputed
    /// norms the row is built to take its norm.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn judge_set<const NZ: usize>(
        &self,
        block: Block,
        k: usize,
        v: &[T],
        at: &mut Cursor,
        norms_ok: bool,
        judge: &mut Judge<T>,
        row: &mut [T; NZ],
    ) -> Option<Scan> {
        let s = self.set(block);
        let cols = s.cols;
        let (first, norm_at) = (at.first, at.norm);
        at.first += s.rows;
        at.norm += s.rows;
        // inside the set's ball about the origin no row can be violated (most
        // sets, near the origin: tested before anything else is set up)
        let ball = self.mode.origin_ball[block as usize];
        if ball >= T::ZERO {
            let mut r2 = T::ZERO;
            for x in v.iter().take(cols) {
                r2 += *x * *x;
            }
            if r2 <= ball {
                return None;
            }
        }
        let norms = if norms_ok {
            self.mode.row_norms.get(norm_at..)
        } else {
            None
        };
        let bar = judge.worst();
        // a row in excess (and, with its norm known, more violated than the
        // worst so far): judged with its norm, and with its right-hand side
        // only if it is the most violated so far; answers the judge's new worst
        let mut hit = |r: usize, excess: T| -> Result<T, Scan> {
            let i = first + r;
            let verdict = match norms.and_then(|n| n.get(r)) {
                Some(norm) => judge.judge_with(i, excess, *norm, || {
                    let h = s.h.get(r).copied().unwrap_or(T::ZERO);
                    excess_rhs(self, block, k, r, h)
                }),
                None => {
                    let b = <Self as Constraints<T, NZ>>::row(self, i, row);
                    let mut nn = T::ZERO;
                    for a in row.iter() {
                        nn += *a * *a;
                    }
                    judge.judge(i, excess, b, nn.sqrt())
                }
            };
            match verdict {
                Some(scan) => Err(scan),
                None => Ok(judge.worst()),
            }
        };
        let norms = norms.unwrap_or(&[]);
        // the set's width fixed at compile time for the common sizes: the
        // row loop is then a few loads, multiplies and one comparison
        match cols {
            1 => excesses::<T, 1>(s.h_mat, s.h, v, norms, bar, &mut hit),
            2 => excesses::<T, 2>(s.h_mat, s.h, v, norms, bar, &mut hit),
            3 => excesses::<T, 3>(s.h_mat, s.h, v, norms, bar, &mut hit),
            4 => excesses::<T, 4>(s.h_mat, s.h, v, norms, bar, &mut hit),
            _ => {
                let mut bar = bar;
                for (r, (hr, h)) in s.h_mat.chunks_exact(cols.max(1)).zip(s.h).enumerate() {
                    let mut acc = T::ZERO;
                    for (a, b) in hr.iter().zip(v) {
                        acc += *a * *b;
                    }
                    let excess = acc - *h;
                    if !may_beat(excess, norms.get(r), bar) {
                        continue;
                    }
                    match hit(r, excess) {
                        Ok(worst) => bar = worst,
                        Err(scan) => return Some(scan),
                    }
                }
                None
            }
        }
    }
}

/// H_r w for a row of exactly C entries ([`dot_short`]: written out for the
/// common widths, the choice folded away at compile time).
#[inline(always)]
fn dot_fixed<T: Real, const C: usize>(a: &[T; C], w: &[T; C]) -> T {
    dot_short(a, w)
}

/// False if row r's excess a'z - b cannot change the judge's verdict: the row
/// holds (excess <= 0), or its violation excess / |a| (the judge's own
/// quotient) is no more than `bar`, the worst so far. NaN falls through to
/// the judge, as does a row whose norm is not known.
#[inline(always)]
// `!(a <= b)` on purpose: true for NaN, which the judge must see
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn may_beat<T: Real>(excess: T, norm: Option<&T>, bar: T) -> bool {
    // most rows hold by a margin: one comparison
    if excess <= T::ZERO {
        return false;
    }
    match norm {
        Some(norm) => !(excess / *norm <= bar),
        None => true,
    }
}

/// The rows of {w : H w <= h} (C columns, row-major) at v: `hit(r, excess)`
/// for each row with H_r v - h_r > 0 (or NaN) that may beat the worst so far
/// (`bar`, then each answer of `hit`; see [`may_beat`]), in order, until it
/// answers with a scan.
#[inline(always)]
fn excesses<T: Real, const C: usize>(
    h_mat: &[T],
    h: &[T],
    v: &[T],
    norms: &[T],
    bar: T,
    hit: &mut impl FnMut(usize, T) -> Result<T, Scan>,
) -> Option<Scan> {
    let mut bar = bar;
    let mut w = [T::ZERO; C];
    for (d, x) in w.iter_mut().zip(v) {
        *d = *x;
    }
    for (r, (hr, hh)) in h_mat.chunks_exact(C).zip(h).enumerate() {
        // a chunk of exactly C: as an array the product below is unrolled
        let Ok(hr) = <&[T; C]>::try_from(hr) else {
            continue;
        };
        let excess = dot_fixed(hr, &w) - *hh;
        if !may_beat(excess, norms.get(r), bar) {
            continue;
        }
        match hit(r, excess) {
            Ok(worst) => bar = worst,
            Err(scan) => return Some(scan),
        }
    }
    None
}

/// Where a scan is: the QP row of the next block and its offset in the
/// mode's row norms.
struct Cursor {
    first: usize,
    norm: usize,
}

/// Length of [`ModeTable::row_norms`] of `mode` at horizon `n` (its layout).
pub fn row_norms_len<T>(mode: &ModeTable<'_, T>, n: usize) -> usize {
    mode.z.rows
        + n * (mode.de.rows + mode.du.rows + mode.xhat.rows + mode.uhat.rows)
        + (n + 1) * mode.t.rows
}

/// The right-hand side b_r of the QP row of (block, k, r) whose set offset is
/// h (what [`Constraints::row`] returns, without building the row).
fn excess_rhs<T: Real, const NX: usize, const NU: usize, const NK: usize>(
    q: &Eq35<'_, T, NX, NU, NK>,
    block: Block,
    k: usize,
    r: usize,
    h: T,
) -> T {
    let s = q.set(block);
    let psi = |k: usize| q.psi.get(k).map(|p| s.row_dot(r, p)).unwrap_or(T::ZERO);
    match block {
        Block::Z => h - s.row_dot(r, q.x),
        Block::De => h + q.xref.get(k).map(|v| s.row_dot(r, v)).unwrap_or(T::ZERO) - psi(k),
        Block::Du => h + q.uref.get(k).map(|v| s.row_dot(r, v)).unwrap_or(T::ZERO),
        Block::Xhat | Block::T => h - psi(k),
        Block::Uhat => h,
    }
}

impl<T: Real, const NX: usize, const NU: usize, const NK: usize, const NZ: usize> Constraints<T, NZ>
    for Eq35<'_, T, NX, NU, NK>
{
    fn count(&self) -> usize {
        Block::ALL.iter().map(|b| self.block_rows(*b)).sum()
    }

    /// The scan of the QP, on whole predicted states: x^(k) = Phi_k z + psi_k
    /// once per scan, then each row of Eq. 35c-g is one dot product of length nx
    /// or nu (instead of building H_r Phi_k, nx nz products, for every row).
    fn most_violated(&self, z: &[T; NZ], _n: usize, row: &mut [T; NZ]) -> Scan {
        let sub = self.sub;
        let (nx, nu, nz) = (sub.nx.min(NX), sub.nu.min(NU), sub.nz.min(NZ));
        let horizon = self.horizon.min(NK.saturating_sub(1));
        let mut xk = [[T::ZERO; NX]; NK];
        // x^(k) = Phi_k z + psi_k: Phi_k's rows are consecutive chunks of nz
        for ((xr, ps), phi) in xk
            .iter_mut()
            .zip(self.psi)
            .zip(sub.prediction.chunks_exact((sub.nx * sub.nz).max(1)))
            .take(horizon + 1)
        {
            for ((x, p), phi_r) in xr
                .iter_mut()
                .zip(ps)
                .zip(phi.chunks_exact(sub.nz.max(1)))
                .take(nx)
            {
                // a row of exactly NZ entries (nz = NZ, as on a node built
                // for its own tables): a product of a length known at
                // compile time, unrolled
                *x = match <&[T; NZ]>::try_from(phi_r) {
                    Ok(phi_r) => dot_from(*p, phi_r, z),
                    Err(_) => dot_from(*p, phi_r.get(..nz).unwrap_or(phi_r), z),
                };
            }
        }
        let input = |k: usize| -> [T; NU] {
            let mut u = [T::ZERO; NU];
            for (j, uj) in u.iter_mut().enumerate().take(nu) {
                *uj = z.get(nx + k * nu + j).copied().unwrap_or(T::ZERO);
            }
            u
        };
        let mut judge = Judge::new();
        // the QP row index and the offset in the mode's row norms, advanced
        // block by block (the norms hold T from k = 0: the T blocks start at
        // k = delta)
        let norms_ok = self.mode.row_norms.len() == self.norms_len();
        let mut at = Cursor { first: 0, norm: 0 };
        macro_rules! judge {
            ($block:expr, $k:expr, $v:expr) => {
                if let Some(scan) =
                    self.judge_set($block, $k, $v, &mut at, norms_ok, &mut judge, row)
                {
                    return scan;
                }
            };
        }
        // (35c) x - x^(0) in Z
        let mut e = [T::ZERO; NX];
        for i in 0..nx {
            e[i] = self.x[i] - xk[0][i];
        }
        judge!(Block::Z, 0, &e);
        // (35d) x^(k) - x~(t+k) in dE
        for k in 0..horizon {
            let mut v = xk[k];
            for i in 0..nx {
                v[i] -= self.xref[k][i];
            }
            judge!(Block::De, k, &v);
        }
        // (35e) u^(k) - u~(t+k) in dU
        for k in 0..horizon {
            let mut v = input(k);
            for i in 0..nu {
                v[i] -= self.uref[k][i];
            }
            judge!(Block::Du, k, &v);
        }
        // (35f) x^(k) in X^, u^(k) in U^
        for k in 0..horizon {
            judge!(Block::Xhat, k, &xk[k]);
        }
        for k in 0..horizon {
            judge!(Block::Uhat, k, &input(k));
        }
        // (35g) x^(k) in T for k >= delta
        at.norm = self.norm_offset(Block::T, self.delta);
        for k in self.delta..horizon + 1 {
            judge!(Block::T, k, &xk[k]);
        }
        judge.verdict()
    }

    fn row(&self, i: usize, row: &mut [T; NZ]) -> T {
        let Some(key) = self.locate(i) else {
            *row = [T::ZERO; NZ];
            return T::ZERO;
        };
        let (k, r) = (key.k as usize, key.r as usize);
        let s = self.set(key.block);
        match key.block {
            // (35c) x - x^(0) in Z:  -H_Z Phi_0 z <= h_Z - H_Z x
            Block::Z => {
                let (h, _) = self.state_row(s, r, 0, row);
                for v in row.iter_mut() {
                    *v = -*v;
                }
                h - s.row_dot(r, self.x)
            }
            // (35d) x^(k) - x~(t+k) in dE
            Block::De => {
                let (h, hpsi) = self.state_row(s, r, k, row);
                let xr = self.xref.get(k).map(|v| s.row_dot(r, v)).unwrap_or(T::ZERO);
                h + xr - hpsi
            }
            // (35e) u^(k) - u~(t+k) in dU
            Block::Du => {
                let h = self.input_row(s, r, k, row);
                let ur = self.uref.get(k).map(|v| s.row_dot(r, v)).unwrap_or(T::ZERO);
                h + ur
            }
            // (35f) x^(k) in X^, (35g) x^(k) in T for k >= delta
            Block::Xhat | Block::T => {
                let (h, hpsi) = self.state_row(s, r, k, row);
                h - hpsi
            }
            // (35f) u^(k) in U^
            Block::Uhat => self.input_row(s, r, k, row),
        }
    }
}
