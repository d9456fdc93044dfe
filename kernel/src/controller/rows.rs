//! The constraint rows of Eq. 35c-g, generated from the set tables on the fly,
//! behind the QP's [`Constraints`] seam.

use crate::linalg::{dot_from, dot_short};
use crate::qp::{Constraints, Judge, RowMetric, Scan};
use crate::real::Real;
use crate::tables::{ModeTable, SetTable, SubsystemTable};

mod constraints;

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

    /// The prediction steps the block's rows apply to at horizon `n` and
    /// remaining dwell time `delta`: (first, count). Z only at k = 0, T
    /// from k = delta to N, the others k = 0..N-1 (Eq. 35c-g).
    pub(super) const fn steps(self, n: usize, delta: usize) -> (usize, usize) {
        match self {
            Block::Z => (0, 1),
            Block::T => (delta, (n + 1).saturating_sub(delta)),
            _ => (0, n),
        }
    }

    /// Whether the block's rows apply at step k <= n: k in [`Block::steps`]
    /// (written out for the scan's loop; `applies_at_its_steps` checks that
    /// the two agree).
    #[inline(always)]
    pub(super) const fn applies(self, k: usize, n: usize, delta: usize) -> bool {
        match self {
            Block::Z => k == 0,
            Block::T => k >= delta && k <= n,
            _ => k < n,
        }
    }
}

/// Where a row of Eq. 35 comes from: its block, its prediction step k and its
/// row r in the block's set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct RowKey {
    pub(super) block: Block,
    pub(super) k: u8,
    pub(super) r: u16,
}

/// Where one block's rows lie, for a scan: QP row `first + k rows + r` and
/// norm `norm_base + k rows + r` are row r of its set (of `rows` rows) at
/// step k.
#[derive(Debug, Clone, Copy)]
pub(super) struct Place {
    /// The QP row of row 0 at step 0 (wrapping: the blocks that start at a
    /// later step k0 subtract k0 rows).
    first: usize,
    norm_base: usize,
}

/// One block's set applied at prediction step k.
#[derive(Debug, Clone, Copy)]
struct Step {
    block: Block,
    k: usize,
}

/// What a scan carries from row to row: the judge of the rows so far, a
/// buffer for a row built whole, and the metric its norm is taken in.
struct ScanState<'s, 'm, T: Real, const NZ: usize> {
    judge: Judge<T>,
    row: &'s mut [T; NZ],
    metric: &'s RowMetric<'m, T, NZ>,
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
    pub(super) fn set(&self, block: Block) -> &SetTable<'_, T> {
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

    /// The prediction steps a block's rows apply to: (first, count).
    fn steps(&self, block: Block) -> (usize, usize) {
        block.steps(self.horizon, self.delta)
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

    /// Length of [`ModeTable::row_norms`] for this mode and horizon.
    pub(super) fn norms_len(&self) -> usize {
        row_norms_len(self.mode, self.horizon)
    }

    /// Where each block's rows lie, for a scan: in the QP and in the norms
    /// (in [`Block::ALL`] order).
    pub(super) fn places(&self) -> [Place; 6] {
        let bases = norm_bases(self.mode, self.horizon);
        let mut first = 0usize;
        Block::ALL.map(|block| {
            let rows = self.set(block).rows;
            let (k0, count) = self.steps(block);
            let place = Place {
                first: first.wrapping_sub(k0.wrapping_mul(rows)),
                norm_base: bases[block as usize],
            };
            first = first.wrapping_add(rows.wrapping_mul(count));
            place
        })
    }

    /// Judge the rows of one block's set at step k, applied to `v` (zero
    /// from the set's width on): the excess of row r is H_r v - h_r =
    /// a_r'z - b_r, one dot product of length nx or nu. A step whose argument lies
    /// in the set's ball about the origin costs its squared norm and one
    /// comparison: on a far state most sets of a scan are still skipped this
    /// way (all of X^'s, on the paper's first steps), so this test is the
    /// scan's most frequent path.
    #[inline(always)]
    fn scan_group<const C: usize, const NZ: usize>(
        &self,
        at: Step,
        place: &Place,
        norms: Option<&[T]>,
        st: &mut ScanState<'_, '_, T, NZ>,
        v: [T; C],
    ) -> Option<Scan> {
        // inside the set's ball about the origin no row can be violated
        let ball = self.mode.origin_ball[at.block as usize];
        if ball >= T::ZERO {
            let mut r2 = T::ZERO;
            for x in v.iter() {
                r2 += *x * *x;
            }
            if r2 <= ball {
                return None;
            }
        }
        let offset = at.k.wrapping_mul(self.set(at.block).rows);
        let norms = norms.and_then(|n| n.get(place.norm_base.wrapping_add(offset)..));
        self.scan_rows(at, &v, place.first.wrapping_add(offset), norms, st)
    }

    /// Judge the rows of the set of `at.block` at step `at.k` applied to
    /// `v` (QP rows `first..first + s.rows`), C = the set's width when it is
    /// the capacity's (NX or NU, as on a node built for its own tables: the
    /// row loop is then a few loads, multiplies and one comparison), else
    /// any width.
    #[inline(always)]
    fn scan_rows<const C: usize, const NZ: usize>(
        &self,
        at: Step,
        v: &[T; C],
        first: usize,
        norms: Option<&[T]>,
        st: &mut ScanState<'_, '_, T, NZ>,
    ) -> Option<Scan> {
        if self.set(at.block).cols == C {
            let product = |hr: &[T]| match <&[T; C]>::try_from(hr) {
                Ok(hr) => dot_fixed(hr, v),
                Err(_) => T::ZERO,
            };
            self.rows_with(at, first, norms, st, product)
        } else {
            // a copy of v made here, on this rare path only: v itself then
            // stays in registers on the common one
            let w = *v;
            self.scan_rows_any(at, &w, first, norms, st)
        }
    }

    /// [`Self::scan_rows`] for a set of any width (a node built with larger
    /// capacities than its tables need): out of line, one copy for every
    /// block.
    #[inline(never)]
    fn scan_rows_any<const NZ: usize>(
        &self,
        at: Step,
        v: &[T],
        first: usize,
        norms: Option<&[T]>,
        st: &mut ScanState<'_, '_, T, NZ>,
    ) -> Option<Scan> {
        let product = |hr: &[T]| {
            let mut acc = T::ZERO;
            for (a, b) in hr.iter().zip(v) {
                acc += *a * *b;
            }
            acc
        };
        self.rows_with(at, first, norms, st, product)
    }

    /// [`rows_at`] on the set of `at.block` at step `at.k`, H_r v by
    /// `product`, a row that may beat the bar judged by [`Self::judge_row`].
    #[inline(always)]
    fn rows_with<const NZ: usize>(
        &self,
        at: Step,
        first: usize,
        norms: Option<&[T]>,
        st: &mut ScanState<'_, '_, T, NZ>,
        product: impl Fn(&[T]) -> T,
    ) -> Option<Scan> {
        let s = self.set(at.block);
        let bar = st.judge.worst();
        let mut hit = |r: usize, excess: T| -> Result<T, Scan> {
            self.judge_row(at, (first + r, r), excess, norms, st)
        };
        rows_at(s, norms.unwrap_or(&[]), bar, &mut hit, product)
    }

    /// A row in excess (and, with its norm known, more violated than the
    /// worst so far): judged with its norm, and with its right-hand side only
    /// if it is the most violated so far; answers the judge's new worst.
    /// Without precomputed norms the row is built to take its norm. Out of
    /// line: the rare path of a scan, one copy for every block. `i` is the
    /// row's index in the QP, `r` in its set.
    #[inline(never)]
    fn judge_row<const NZ: usize>(
        &self,
        at: Step,
        (i, r): (usize, usize),
        excess: T,
        norms: Option<&[T]>,
        st: &mut ScanState<'_, '_, T, NZ>,
    ) -> Result<T, Scan> {
        let s = self.set(at.block);
        let verdict = match norms.and_then(|n| n.get(r)) {
            Some(norm) => st.judge.judge_with(i, excess, *norm, || {
                let h = s.h.get(r).copied().unwrap_or(T::ZERO);
                excess_rhs(self, at.block, at.k, r, h)
            }),
            None => {
                let b = <Self as Constraints<T, NZ>>::row(self, i, st.row);
                st.judge.judge(i, excess, b, st.metric.norm(st.row))
            }
        };
        match verdict {
            Some(scan) => Err(scan),
            None => Ok(st.judge.worst()),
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
/// quotient) is less than `bar`, the worst so far (a tie goes to the judge,
/// which breaks it by the rows' indices). NaN falls through to the judge, as
/// does a row whose norm is not known.
#[inline(always)]
// `!(a < b)` on purpose: true for NaN, which the judge must see
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn may_beat<T: Real>(excess: T, norm: Option<&T>, bar: T) -> bool {
    // most rows hold by a margin: one comparison
    if excess <= T::ZERO {
        return false;
    }
    match norm {
        Some(norm) => !(excess / *norm < bar),
        None => true,
    }
}

/// The rows of {w : H w <= h} at a point, H_r w given by `product`:
/// `hit(r, excess)` for each row with H_r w - h_r > 0 (or NaN) that may beat
/// the worst so far (`bar`, then each answer of `hit`; see [`may_beat`]), in
/// order, until it answers with a scan. The set's leading pairs of opposite
/// rows ([`SetTable::pairs`]) take one product each: the second row's product
/// is exactly the first's negative (a product's rounding is symmetric), so
/// its excess -s - h_{r+1} is computed as -(s + h_{r+1}), the same value but
/// for the sign of a zero (and a zero excess is no violation either way).
#[inline(always)]
fn rows_at<T: Real>(
    s: &SetTable<'_, T>,
    norms: &[T],
    bar: T,
    hit: &mut impl FnMut(usize, T) -> Result<T, Scan>,
    product: impl Fn(&[T]) -> T,
) -> Option<Scan> {
    let cols = s.cols.max(1);
    let rows = s.rows.min(s.h.len()).min(s.h_mat.len() / cols);
    let paired = s.pairs.saturating_mul(2).min(rows & !1);
    let (Some((m_pairs, m_rest)), Some((h_pairs, h_rest))) = (
        paired
            .checked_mul(cols)
            .and_then(|len| s.h_mat.split_at_checked(len)),
        s.h.get(..rows).and_then(|h| h.split_at_checked(paired)),
    ) else {
        return None;
    };
    let mut bar = bar;
    // the judge's answer for a row that may beat the bar: its new worst
    macro_rules! offer {
        ($r:expr, $excess:expr) => {
            let excess = $excess;
            if may_beat(excess, norms.get($r), bar) {
                match hit($r, excess) {
                    Ok(worst) => bar = worst,
                    Err(scan) => return Some(scan),
                }
            }
        };
    }
    // (a pair's length is at least 2: chunks of it cannot panic)
    for (j, (pair, hh)) in m_pairs
        .chunks_exact(cols.wrapping_mul(2).max(2))
        .zip(h_pairs.chunks_exact(2))
        .enumerate()
    {
        let (Some(hr), [h0, h1]) = (pair.get(..cols), hh) else {
            continue;
        };
        let p = product(hr);
        offer!(2 * j, p - *h0);
        offer!(2 * j + 1, -(p + *h1));
    }
    for (j, (hr, hh)) in m_rest.chunks_exact(cols).zip(h_rest).enumerate() {
        offer!(paired + j, product(hr) - *hh);
    }
    None
}

/// The offset in [`ModeTable::row_norms`] of each block's rows at k = 0, in
/// [`Block::ALL`] order: the norms hold every block from k = 0 (T's too, so
/// that one layout serves every remaining dwell time), block after block.
pub(super) fn norm_bases<T>(mode: &ModeTable<'_, T>, n: usize) -> [usize; 6] {
    let mut base = 0usize;
    Block::ALL.map(|block| {
        let here = base;
        let (rows, steps) = match block {
            Block::Z => (mode.z.rows, 1),
            Block::De => (mode.de.rows, n),
            Block::Du => (mode.du.rows, n),
            Block::Xhat => (mode.xhat.rows, n),
            Block::Uhat => (mode.uhat.rows, n),
            Block::T => (mode.t.rows, n + 1),
        };
        base = base.wrapping_add(rows.wrapping_mul(steps));
        here
    })
}

/// The groups (a block's set at a step k) in the order a scan judges them:
/// for k = 0..N, the blocks that apply at k ([`Block::applies`]) in
/// [`Block::ALL`] order, as [`Constraints::most_violated`]'s loop takes
/// them (written out there, one block at a time, for their arguments'
/// types); the worst-case probes follow this order, and the firmware's
/// check that the probe's scan judges every row it announces fails if the
/// two differ.
pub(super) fn scan_groups(horizon: usize, delta: usize) -> impl Iterator<Item = (Block, usize)> {
    (0..=horizon).flat_map(move |k| {
        Block::ALL
            .into_iter()
            .filter(move |b| b.applies(k, horizon, delta))
            .map(move |b| (b, k))
    })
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

#[cfg(test)]
mod tests;
