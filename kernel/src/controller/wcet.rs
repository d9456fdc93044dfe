//! The scan of Eq. 35's rows and the build of one row on their longest
//! paths, for the worst-case bound of the node step (docs/wcet.md).
//!
//! The scan ([`Constraints::most_violated`] of the rows of Eq. 35, out of
//! line) costs, for a mode and a remaining dwell time, a fixed number of
//! instructions per set applied at a step (a group) and per row, plus what
//! its branches add: a group whose argument lies in the set's ball about the
//! origin is skipped, a row that holds or is no more violated than the worst
//! so far is not judged, and a judged row's right-hand side is computed only
//! if it beats the worst. A [`ScanProbe`] runs the very same function on a
//! copy of the mode with the same sets' shapes (rows, columns, opposite
//! pairs, the norms' layout) but data chosen so that every branch takes its
//! longer side: every ball has radius 0 and the argument is never 0, every
//! row of H is zero and h_r is -1 (so the row is in excess by 1, at any
//! point), and the norms fall along the scan (1 / (i + 1) for the i-th row
//! of the layout) so that every row in excess is more violated than every
//! row before it. The scan then judges every row in excess and takes its
//! right-hand side; its verdict is the last of them
//! ([`ScanProbe::took_the_longest_path`]).
//!
//! One exception keeps the probe to what an input can do: of a pair of
//! opposite rows (H_{2j+1} = -H_{2j}) whose real h_{2j} + h_{2j+1} >= 0 (a set
//! with points between the two), at most one is in excess at any point. The
//! scan computes their excesses as p - h_{2j} and -(p + h_{2j+1}) from one
//! product p, and both are positive only if h_{2j} < p < -h_{2j+1}; the signs
//! of IEEE sums and differences are exact, so this holds in floating point
//! too. The probe's second row of such a pair holds (h = +1).
//!
//! The instruction count of a path does not depend on the values it
//! computes with (no loop runs a data-dependent number of times; the
//! products are of fixed lengths), so this is the scan's longest path for
//! every input of that mode and dwell time.
//!
//! A [`RowProbe`] builds row i of the QP from the real tables (the row the
//! solver moves toward after a scan): its cost depends on the row's block and
//! on the zeros of H (skipped), which are the tables', not the input's.

use super::rows::{norm_bases, row_norms_len, scan_groups, Eq35, RowKey};
use crate::qp::{Constraints, QpResult, QpSolver, RowMetric, Scan};
use crate::real::Real;
use crate::tables::{ModeTable, SetTable, SubsystemTable};

/// Why a probe could not be set up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProbeError {
    /// The scratch space is shorter than the mode's sets and norms need.
    Scratch,
    /// The tables exceed the probe's capacities, or the mode does not exist.
    Capacity,
    /// The probe's point lies at the origin of a group (its ball test would
    /// pass): a different point is needed.
    Origin,
}

/// The inputs of one step's QP that the scan reads, as the probe sets them.
struct Point<T, const NX: usize, const NU: usize, const NK: usize, const NZ: usize> {
    x: [T; NX],
    psi: [[T; NX]; NK],
    xref: [[T; NX]; NK],
    uref: [[T; NU]; NK],
    z: [T; NZ],
}

impl<T: Real, const NX: usize, const NU: usize, const NK: usize, const NZ: usize>
    Point<T, NX, NU, NK, NZ>
{
    /// x = 3, psi = 1, x~ = u~ = -2, z = 1: the arguments of the groups
    /// (x - x^(0), x^(k) - x~, u^(k) - u~, x^(k), u^(k)) are then away from
    /// the origin unless a prediction row happens to cancel (checked).
    fn new() -> Self {
        let two = T::ONE + T::ONE;
        Point {
            x: [two + T::ONE; NX],
            psi: [[T::ONE; NX]; NK],
            xref: [[-two; NX]; NK],
            uref: [[-two; NU]; NK],
            z: [T::ONE; NZ],
        }
    }
}

/// The longest path of the scan of one mode at one remaining dwell time.
pub struct ScanProbe<
    'a,
    T: Real,
    const NX: usize,
    const NU: usize,
    const NK: usize,
    const NZ: usize,
> {
    sub: &'a SubsystemTable<'a, T>,
    mode: ModeTable<'a, T>,
    horizon: usize,
    delta: usize,
    point: Point<T, NX, NU, NK, NZ>,
}

impl<'a, T: Real, const NX: usize, const NU: usize, const NK: usize, const NZ: usize>
    ScanProbe<'a, T, NX, NU, NK, NZ>
{
    /// The probe of `mode` (of subsystem `sub`) at horizon `horizon` and
    /// remaining dwell time `delta`; `scratch` holds its data: at least
    /// [`Self::scratch_len`] entries, and it is overwritten.
    pub fn new(
        sub: &'a SubsystemTable<'a, T>,
        mode: &ModeTable<'a, T>,
        horizon: usize,
        delta: usize,
        scratch: &'a mut [T],
    ) -> Result<Self, ProbeError> {
        let (nx, nu, nz) = (sub.nx, sub.nu, sub.nz);
        if nx > NX || nu > NU || nz > NZ || horizon >= NK || delta > horizon {
            return Err(ProbeError::Capacity);
        }
        let need = Self::scratch_len(mode, horizon);
        let norms_len = row_norms_len(mode, horizon);
        let sets = [mode.z, mode.de, mode.du, mode.xhat, mode.uhat, mode.t];
        let widest = sets.iter().map(|s| s.rows * s.cols).max().unwrap_or(0);
        let scratch = scratch.get_mut(..need).ok_or(ProbeError::Scratch)?;
        let (zeros, rest) = scratch
            .split_at_mut_checked(widest)
            .ok_or(ProbeError::Scratch)?;
        zeros.fill(T::ZERO);
        let zeros: &'a [T] = zeros;
        // each set's h: -1 (in excess), +1 for the second row of a pair
        // that cannot be in excess together with the first
        let mut rest = rest;
        let mut hs: [&'a [T]; 6] = [&[]; 6];
        for (slot, s) in hs.iter_mut().zip(&sets) {
            let (h, tail) = core::mem::take(&mut rest)
                .split_at_mut_checked(s.rows)
                .ok_or(ProbeError::Scratch)?;
            for (r, v) in h.iter_mut().enumerate() {
                *v = if Self::can_exceed(s, r) {
                    -T::ONE
                } else {
                    T::ONE
                };
            }
            *slot = h;
            rest = tail;
        }
        let norms = rest.get_mut(..norms_len).ok_or(ProbeError::Scratch)?;
        // 1 / (i + 1) for the i-th row the scan judges: falling along the
        // scan's order (the entries it does not read stay 1)
        norms.fill(T::ONE);
        let bases = norm_bases(mode, horizon);
        let mut count = T::ZERO;
        for (block, k) in scan_groups(horizon, delta) {
            let b = block as usize;
            let rows = sets.get(b).map_or(0, |s| s.rows);
            let at = bases.get(b).copied().unwrap_or(0) + k * rows;
            for v in norms.iter_mut().skip(at).take(rows) {
                count += T::ONE;
                *v = T::ONE / count;
            }
        }
        let norms: &'a [T] = norms;
        let like = |s: &SetTable<'a, T>, h: &'a [T]| SetTable {
            rows: s.rows,
            cols: s.cols,
            h_mat: zeros.get(..s.rows * s.cols).unwrap_or(&[]),
            h,
            pairs: s.pairs,
        };
        let probe = ScanProbe {
            sub,
            mode: ModeTable {
                z: like(&mode.z, hs[0]),
                de: like(&mode.de, hs[1]),
                du: like(&mode.du, hs[2]),
                xhat: like(&mode.xhat, hs[3]),
                uhat: like(&mode.uhat, hs[4]),
                t: like(&mode.t, hs[5]),
                row_norms: norms,
                origin_ball: [T::ZERO; 6],
                ..*mode
            },
            horizon,
            delta,
            point: Point::new(),
        };
        if !probe.off_the_origin() {
            return Err(ProbeError::Origin);
        }
        Ok(probe)
    }

    /// The scratch entries a probe of `mode` needs: H's zeros for the
    /// largest set, every set's h, and the norms.
    pub fn scratch_len(mode: &ModeTable<'_, T>, horizon: usize) -> usize {
        let sets = [mode.z, mode.de, mode.du, mode.xhat, mode.uhat, mode.t];
        let widest = sets.iter().map(|s| s.rows * s.cols).max().unwrap_or(0);
        let rows: usize = sets.iter().map(|s| s.rows).sum();
        widest + rows + row_norms_len(mode, horizon)
    }

    /// Whether row r of the real set s can be in excess at some point
    /// together with the rows before it: false only for the second row of an
    /// opposite pair whose h_{2j} + h_{2j+1} >= 0 (see the module's docs).
    fn can_exceed(s: &SetTable<'_, T>, r: usize) -> bool {
        if r.is_multiple_of(2) || r >= 2 * s.pairs {
            return true;
        }
        let h = |i: usize| s.h.get(i).copied().unwrap_or(T::ZERO);
        h(r - 1) + h(r) < T::ZERO
    }

    fn rows(&self) -> Eq35<'_, T, NX, NU, NK> {
        Eq35 {
            sub: self.sub,
            mode: &self.mode,
            horizon: self.horizon,
            delta: self.delta,
            x: &self.point.x,
            psi: &self.point.psi,
            xref: &self.point.xref,
            uref: &self.point.uref,
        }
    }

    /// Number of rows the scan reads.
    pub fn row_count(&self) -> usize {
        Constraints::<T, NZ>::count(&self.rows())
    }

    /// Whether every group's argument is away from the origin (the scan's
    /// own formulas: x^(k) = Phi_k z + psi_k, u^(k) = z[nx + k nu..]).
    fn off_the_origin(&self) -> bool {
        let sub = self.sub;
        let (nx, nu, nz) = (sub.nx, sub.nu, sub.nz);
        let p = &self.point;
        let nonzero = |v: &[T]| v.iter().any(|e| *e != T::ZERO);
        let steps = p.psi.iter().zip(&p.xref).zip(&p.uref).enumerate();
        for (k, ((psi, xref), uref)) in steps.take(self.horizon + 1) {
            let mut xk = [T::ZERO; NX];
            for (i, (x, ps)) in xk.iter_mut().zip(psi).enumerate().take(nx) {
                let row = sub
                    .prediction
                    .get((k * nx + i) * nz..(k * nx + i + 1) * nz)
                    .unwrap_or(&[]);
                *x = crate::linalg::dot_from(*ps, row, &p.z);
            }
            let mut de = xk;
            for (d, r) in de.iter_mut().zip(xref) {
                *d -= *r;
            }
            let mut z0 = p.x;
            for (d, r) in z0.iter_mut().zip(&xk) {
                *d -= *r;
            }
            let uk = p.z.get(nx + k * nu..nx + (k + 1) * nu).unwrap_or(&[]);
            let mut du = [T::ZERO; NU];
            for ((d, u), r) in du.iter_mut().zip(uk).zip(uref) {
                *d = *u - *r;
            }
            let (xk, de, z0, du) = (
                xk.get(..nx).unwrap_or(&[]),
                de.get(..nx).unwrap_or(&[]),
                z0.get(..nx).unwrap_or(&[]),
                du.get(..nu).unwrap_or(&[]),
            );
            let state = nonzero(xk) && nonzero(de);
            let input = k == self.horizon || (nonzero(uk) && nonzero(du));
            if !state || !input || (k == 0 && !nonzero(z0)) {
                return false;
            }
        }
        true
    }

    /// The scan (the part to time).
    #[inline(never)]
    pub fn run(&self) -> Scan {
        let rows = self.rows();
        let mut row = [T::ZERO; NZ];
        // the norms are the tables' (the probe's): the metric is not read
        let linv = [[T::ZERO; NZ]; NZ];
        let metric = RowMetric::new(&linv, self.sub.nz.min(NZ));
        rows.most_violated(&self.point.z, self.sub.nz.min(NZ), &mut row, &metric)
    }

    /// A solve of these rows capped at `cap` by `solver` (the solver of the
    /// subsystem's Hessian: `QpSolver::new(nz, hessian_chol)`): the step's
    /// own `solve_warm` (the same rows' type), from z = 0 (f = 0). Every
    /// scan finds the last row in excess and its row of H is zero, so at cap
    /// 0 the solve exits on its cap right after the first row build: the
    /// path of a capped solve's exit, which no run at the tables' cap takes.
    pub fn solve_capped(&self, solver: &mut QpSolver<T, NZ>, cap: u16) -> QpResult {
        let f = [T::ZERO; NZ];
        let mut z = [T::ZERO; NZ];
        solver.solve_warm(&f, &self.rows(), cap, &mut z, &[])
    }

    /// Rows the scan judges (in excess, more violated than those before).
    pub fn judged(&self) -> usize {
        let rows = self.rows();
        (0..self.row_count())
            .filter(|&i| self.in_excess(&rows, i))
            .count()
    }

    fn in_excess(&self, rows: &Eq35<'_, T, NX, NU, NK>, i: usize) -> bool {
        rows.locate(i).is_some_and(|key| {
            let s = rows.set(key.block);
            s.h.get(usize::from(key.r)).is_some_and(|h| *h < T::ZERO)
        })
    }

    /// Whether `scan` is the verdict of the longest path: the last row in
    /// excess, in the scan's order, is the most violated.
    pub fn took_the_longest_path(&self, scan: Scan) -> bool {
        let rows = self.rows();
        let mut last = None;
        for (block, k) in scan_groups(self.horizon, self.delta) {
            let set_rows = rows.set(block).rows.min(usize::from(u16::MAX));
            for r in 0..set_rows {
                let key = RowKey {
                    block,
                    k: k.min(255) as u8,
                    r: r as u16,
                };
                if let Some(i) = rows.index(key).filter(|&i| self.in_excess(&rows, i)) {
                    last = Some(i);
                }
            }
        }
        last.is_some_and(|i| scan == Scan::Violated(i))
    }
}

/// Row i of Eq. 35 built from the real tables (the part to time:
/// [`RowProbe::run`]).
pub struct RowProbe<'a, T: Real, const NX: usize, const NU: usize, const NK: usize> {
    sub: &'a SubsystemTable<'a, T>,
    mode: &'a ModeTable<'a, T>,
    horizon: usize,
    delta: usize,
    x: [T; NX],
    psi: [[T; NX]; NK],
    xref: [[T; NX]; NK],
    uref: [[T; NU]; NK],
}

impl<'a, T: Real, const NX: usize, const NU: usize, const NK: usize> RowProbe<'a, T, NX, NU, NK> {
    pub fn new(
        sub: &'a SubsystemTable<'a, T>,
        mode: &'a ModeTable<'a, T>,
        horizon: usize,
        delta: usize,
    ) -> Result<Self, ProbeError> {
        if sub.nx > NX || sub.nu > NU || horizon >= NK || delta > horizon {
            return Err(ProbeError::Capacity);
        }
        Ok(RowProbe {
            sub,
            mode,
            horizon,
            delta,
            x: [T::ONE; NX],
            psi: [[T::ONE; NX]; NK],
            xref: [[T::ONE; NX]; NK],
            uref: [[T::ONE; NU]; NK],
        })
    }

    fn rows(&self) -> Eq35<'_, T, NX, NU, NK> {
        Eq35 {
            sub: self.sub,
            mode: self.mode,
            horizon: self.horizon,
            delta: self.delta,
            x: &self.x,
            psi: &self.psi,
            xref: &self.xref,
            uref: &self.uref,
        }
    }

    /// Number of rows of the QP.
    pub fn row_count<const NZ: usize>(&self) -> usize {
        Constraints::<T, NZ>::count(&self.rows())
    }

    /// Build row i into `row`; returns b_i.
    #[inline(never)]
    pub fn run<const NZ: usize>(&self, i: usize, row: &mut [T; NZ]) -> T {
        self.rows().row(i, row)
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;

    type Scan3<'a> = ScanProbe<'a, f64, 1, 1, 4, 3>;

    #[test]
    fn the_scan_probe_judges_every_row_and_ends_at_the_last() {
        crate::controller::tests::with_tables(|plant| {
            let sub = &plant.subsystems[0];
            for mode in sub.modes {
                for delta in 0..=2 {
                    let mut scratch = std::vec![0.0; Scan3::scratch_len(mode, 2)];
                    let p = Scan3::new(sub, mode, 2, delta, &mut scratch).expect("probe");
                    // Z 2 + (dE, dU, X^, U^) 2 x 2 each + T 2 x (3 - delta)
                    assert_eq!(p.row_count(), 2 + 16 + 2 * (3 - delta));
                    let scan = p.run();
                    assert!(p.took_the_longest_path(scan), "{scan:?}");
                }
            }
        });
    }

    #[test]
    fn the_capped_solve_exits_on_its_cap_after_one_row() {
        crate::controller::tests::with_tables(|plant| {
            let sub = &plant.subsystems[0];
            let mode = &sub.modes[0];
            let mut scratch = std::vec![0.0; Scan3::scratch_len(mode, 2)];
            let p = Scan3::new(sub, mode, 2, 0, &mut scratch).expect("probe");
            let mut solver = QpSolver::<f64, 3>::new(3, sub.hessian_chol).expect("solver");
            let r = p.solve_capped(&mut solver, 0);
            assert_eq!(r.status, crate::qp::QpStatus::IterationCap);
            assert_eq!(r.iterations, 0);
        });
    }

    #[test]
    fn a_short_scratch_is_refused() {
        crate::controller::tests::with_tables(|plant| {
            let sub = &plant.subsystems[0];
            let mode = &sub.modes[0];
            let mut scratch = std::vec![0.0; Scan3::scratch_len(mode, 2) - 1];
            assert_eq!(
                Scan3::new(sub, mode, 2, 0, &mut scratch).err(),
                Some(ProbeError::Scratch)
            );
        });
    }

    #[test]
    fn the_row_probe_builds_the_rows_of_eq35() {
        crate::controller::tests::with_tables(|plant| {
            let sub = &plant.subsystems[0];
            let p = RowProbe::<f64, 1, 1, 4>::new(sub, &sub.modes[0], 2, 0).expect("probe");
            assert_eq!(p.row_count::<3>(), 24);
            let mut row = [0.0; 3];
            // row 0: Z's first, -H_Z Phi_0 z <= h_Z - H_Z x: -(1, 0, 0), 0.1 - 1
            let b = p.run(0, &mut row);
            assert_eq!(row, [-1.0, 0.0, 0.0]);
            assert!((b - (0.1 - 1.0)).abs() < 1e-12);
        });
    }
}
