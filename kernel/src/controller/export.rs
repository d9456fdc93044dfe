//! The last QP a controller solved, for export (`--dump-qp`) and for the
//! parity checks against a reference solver.

use super::rows::Eq35;
use super::Controller;
use crate::qp::{Constraints, QpResult, Scan};
use crate::real::Real;

/// Where [`Controller::with_qp_at`] builds a QP: the local mode, the
/// remaining dwell time, the measured state x, the couplings
/// c_k = sum_j A_ij x~_j(t+k) + B_ij u~_j(t+k) and the own references
/// x~_i(t+k), u~_i(t+k), k < N.
#[derive(Debug, Clone, Copy)]
pub struct QpAt<'a, T, const NX: usize, const NU: usize, const NK: usize> {
    pub mode: usize,
    pub delta: usize,
    pub x: &'a [T; NX],
    pub coupling: &'a [[T; NX]; NK],
    pub xref: &'a [[T; NX]; NK],
    pub uref: &'a [[T; NU]; NK],
}

#[derive(Debug, Clone, Copy)]
pub(super) struct LastQpData<
    T: Real,
    const NX: usize,
    const NU: usize,
    const NZ: usize,
    const NK: usize,
> {
    pub(super) valid: bool,
    pub(super) mode: usize,
    pub(super) delta: usize,
    pub(super) x: [T; NX],
    pub(super) psi: [[T; NX]; NK],
    pub(super) xref: [[T; NX]; NK],
    pub(super) uref: [[T; NU]; NK],
    pub(super) f: [T; NZ],
    pub(super) z: [T; NZ],
    pub(super) result: QpResult,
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

impl<T: Real, const NX: usize, const NU: usize, const NZ: usize, const NK: usize>
    LastQp<'_, T, NX, NU, NZ, NK>
{
    /// |theta|^2 of the dwell-time certificate's growth bound (docs/notes.md,
    /// Theorem 2): |x^(0)|^2 of the answer z plus, for k < N, the squared
    /// couplings c_k = psi_(k+1) - A_ii psi_k and own references x~(t+k),
    /// u~(t+k) the QP was built from.
    pub fn parameter_energy(&self) -> T {
        let q = &self.rows;
        let (nx, nu) = (q.sub.nx.min(NX), q.sub.nu.min(NU));
        let n = q.horizon.min(NK.saturating_sub(1));
        let sq = |v: &[T]| v.iter().fold(T::ZERO, |acc, x| acc + *x * *x);
        let mut e = sq(self.z.get(..nx).unwrap_or(&[]));
        for k in 0..n {
            let (Some(now), Some(next)) = (q.psi.get(k), q.psi.get(k + 1)) else {
                break;
            };
            for (r, a_row) in q.sub.a.chunks_exact(q.sub.nx.max(1)).take(nx).enumerate() {
                let ax = a_row
                    .iter()
                    .zip(now.iter())
                    .fold(T::ZERO, |acc, (a, x)| acc + *a * *x);
                let c = next.get(r).copied().unwrap_or(T::ZERO) - ax;
                e += c * c;
            }
            e += sq(q.xref.get(k).and_then(|v| v.get(..nx)).unwrap_or(&[]));
            e += sq(q.uref.get(k).and_then(|v| v.get(..nu)).unwrap_or(&[]));
        }
        e
    }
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
    fn most_violated(
        &self,
        z: &[T; NZ],
        n: usize,
        row: &mut [T; NZ],
        metric: &crate::qp::RowMetric<'_, T, NZ>,
    ) -> Scan {
        self.rows.most_violated(z, n, row, metric)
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
        if !self.last.valid {
            return None;
        }
        self.view(&self.last)
    }

    /// The QP of `l` (its mode, dwell and parameters) read through the
    /// controller's tables.
    fn view<'a>(
        &'a self,
        l: &'a LastQpData<T, NX, NU, NZ, NK>,
    ) -> Option<LastQp<'a, T, NX, NU, NZ, NK>> {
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

    /// Hand `visit` the QP this controller builds in local mode `mode` with
    /// remaining dwell time `delta` for the measured state `x`, the couplings
    /// `coupling[k]` = sum_j A_ij x~_j(t+k) + B_ij u~_j(t+k) and its own
    /// references x~_i(t+k), u~_i(t+k), k < N: the same rows and linear term
    /// as [`Controller::step`] (the offline iteration-count certificate reads
    /// the QP's data as affine functions of these parameters). `None` if the
    /// mode is not in the tables.
    pub fn with_qp_at<R>(
        &self,
        at: QpAt<'_, T, NX, NU, NK>,
        visit: impl FnOnce(&LastQp<'_, T, NX, NU, NZ, NK>) -> R,
    ) -> Option<R> {
        let QpAt {
            mode,
            delta,
            x,
            coupling,
            xref,
            uref,
        } = at;
        let psi = self.reference_part(coupling);
        let l = LastQpData {
            valid: true,
            mode,
            delta,
            x: *x,
            psi,
            xref: *xref,
            uref: *uref,
            f: self.linear_term(coupling),
            z: [T::ZERO; NZ],
            result: QpResult {
                status: crate::qp::QpStatus::BadInput,
                iterations: 0,
                active: 0,
            },
        };
        self.view(&l).map(|qp| visit(&qp))
    }
}
