//! The solver's inner step on its longest paths, for the worst-case bound of
//! the node step (docs/wcet.md).
//!
//! [`QpSolver::change`] is one active-set change. Its instruction count
//! depends on the data only through a few branches and the loop lengths n, q
//! and the dropped row's position k. A [`ChangeProbe`] sets the solver up with
//! q active rows and a violated row whose inner step takes a chosen path:
//!
//! - [`ChangePath::AddEvery`]: every active row's ratio u_i / r_i is positive
//!   and smaller than the ones before it, so the dual step length t1 is
//!   replaced at every pass of its loop; then the full step, and the row is
//!   added (n - 1 - q rotations).
//! - [`ChangePath::AddOnce`]: the same with t1 set at the first pass only,
//!   the other passes' extra: `AddEvery - AddOnce`.
//! - [`ChangePath::DropFirst`]: a partial step (t1 < t2) that drops active
//!   row 0, the longest drop (q - 1 rotations); t1 is set at the first pass.
//! - [`ChangePath::DualDropFirst`]: no primal direction (q = n), the dual
//!   step only, dropping row 0.
//!
//! The state is built directly (R = I, J' = L^-1 as after set-up, the
//! active rows 0..q): the instruction count does not depend on the values,
//! only on the branches, which the construction fixes with wide margins
//! (ratios 1 apart, step lengths 0.5 and 2 against t1 = 1). [`ChangeProbe::run`]
//! reports the path it took, so a harness can refuse a probe that missed it.

use super::{Change, QpSetupError, QpSolver, Toward};
use crate::real::Real;

/// Which path of the inner step a [`ChangeProbe`] takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChangePath {
    AddEvery,
    AddOnce,
    DropFirst,
    DualDropFirst,
}

impl ChangePath {
    pub const ALL: [ChangePath; 4] = [
        ChangePath::AddEvery,
        ChangePath::AddOnce,
        ChangePath::DropFirst,
        ChangePath::DualDropFirst,
    ];

    /// Whether the path exists with q active rows of n: an addition needs a
    /// free direction (q < n), a drop an active row (q >= 1), the partial
    /// step both; the dual step alone happens when no direction is left
    /// (q = n).
    pub fn exists(self, q: usize, n: usize) -> bool {
        match self {
            ChangePath::AddEvery | ChangePath::AddOnce => q < n,
            ChangePath::DropFirst => q >= 1 && q < n,
            ChangePath::DualDropFirst => q >= 1 && q == n,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            ChangePath::AddEvery => "add-every",
            ChangePath::AddOnce => "add-once",
            ChangePath::DropFirst => "drop-first",
            ChangePath::DualDropFirst => "dual-drop-first",
        }
    }
}

/// What [`ChangeProbe::run`] did, to check against the path asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProbeOutcome {
    Added,
    Dropped(usize),
    Other,
}

/// A solver state and a violated row whose inner step takes a chosen path.
#[derive(Debug, Clone)]
pub struct ChangeProbe<T: Real, const NZ: usize> {
    solver: QpSolver<T, NZ>,
    toward: Toward<T, NZ>,
    z: [T; NZ],
    path: ChangePath,
}

impl<T: Real, const NZ: usize> ChangeProbe<T, NZ> {
    /// The solver of the lower Cholesky factor `chol` (n x n, row-major, a
    /// subsystem's `hessian_chol`) with q active rows, and the row whose
    /// inner step takes `path`. Errors: the factor's ([`QpSolver::new`]),
    /// or [`QpSetupError::Dimension`] if the path does not exist at q
    /// ([`ChangePath::exists`]).
    pub fn new(n: usize, chol: &[T], q: usize, path: ChangePath) -> Result<Self, QpSetupError> {
        let mut solver = QpSolver::new(n, chol)?;
        if !path.exists(q, n) {
            return Err(QpSetupError::Dimension);
        }
        // active row i: r_ii = 1 and d_i = 1, so the dual direction
        // R^-1 d1 is 1 and the ratio u_i / r_i is u_i: q - i (falling, for
        // AddEvery) or i + 1 (rising)
        let mut d = [T::ZERO; NZ];
        let mut rising = T::ZERO;
        let rows = solver.r.iter_mut().zip(solver.act.iter_mut());
        for (i, (((r, act), u), di)) in rows
            .zip(solver.u.iter_mut())
            .zip(d.iter_mut())
            .enumerate()
            .take(q)
        {
            rising += T::ONE;
            if let Some(rii) = r.get_mut(i) {
                *rii = T::ONE;
            }
            *act = i;
            *u = rising;
            *di = T::ONE;
        }
        if path == ChangePath::AddEvery {
            if let Some(head) = solver.u.get_mut(..q) {
                head.reverse();
            }
        }
        solver.q = q;
        // d2 = 1 on the free columns: zn = |d2|^2 = n - q
        let mut free = T::ZERO;
        for di in d.iter_mut().take(n).skip(q) {
            *di = T::ONE;
            free += T::ONE;
        }
        // np = L d, so that J' np = L^-1 np = d (J' = L^-1 after set-up)
        let mut np = [T::ZERO; NZ];
        for (r, npr) in np.iter_mut().enumerate().take(n) {
            let mut s = T::ZERO;
            for (c, dc) in d.iter().enumerate().take(r + 1) {
                s += chol.get(r * n + c).copied().unwrap_or(T::ZERO) * *dc;
            }
            *npr = s;
        }
        // z = 0: slack = -beta, t2 = beta / (n - q): 0.5 to add, 2 to drop
        // (t1 = 1 either way)
        let half = T::ONE / (T::ONE + T::ONE);
        let beta = match path {
            ChangePath::AddEvery | ChangePath::AddOnce => half * free,
            ChangePath::DropFirst | ChangePath::DualDropFirst => (T::ONE + T::ONE) * free,
        };
        Ok(ChangeProbe {
            solver,
            toward: Toward {
                np,
                beta,
                row: n,
                u_plus: T::ZERO,
                row_dd: T::ZERO,
                // a dense row: the longer of the two products d = J' np
                single: None,
            },
            z: [T::ZERO; NZ],
            path,
        })
    }

    pub fn path(&self) -> ChangePath {
        self.path
    }

    /// The inner step (the part to time), once: a probe is used up by it.
    #[inline(never)]
    pub fn run(&mut self) -> ProbeOutcome {
        match self.solver.change(&mut self.toward, &mut self.z) {
            Change::Added => ProbeOutcome::Added,
            Change::Dropped(i) => ProbeOutcome::Dropped(i),
            Change::Stuck | Change::Dependent => ProbeOutcome::Other,
        }
    }

    /// Whether `outcome` is the path this probe was built for.
    pub fn took_its_path(&self, outcome: ProbeOutcome) -> bool {
        match self.path {
            ChangePath::AddEvery | ChangePath::AddOnce => outcome == ProbeOutcome::Added,
            ChangePath::DropFirst | ChangePath::DualDropFirst => {
                outcome == ProbeOutcome::Dropped(0)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A factor of a well-conditioned H (n = 5): L lower triangular.
    fn chol() -> [f32; 25] {
        let mut l = [0f32; 25];
        for r in 0..5 {
            for c in 0..=r {
                l[r * 5 + c] = if r == c { 2.0 + r as f32 * 0.1 } else { 0.3 };
            }
        }
        l
    }

    #[test]
    fn every_probe_takes_its_path_at_every_active_set_size() {
        let l = chol();
        let mut probes = 0;
        for q in 0..=5 {
            for path in ChangePath::ALL {
                let Ok(mut p) = ChangeProbe::<f32, 8>::new(5, &l, q, path) else {
                    assert!(!path.exists(q, 5), "{path:?} at q = {q} refused");
                    continue;
                };
                let out = p.run();
                assert!(p.took_its_path(out), "{path:?} at q = {q}: {out:?}");
                probes += 1;
            }
        }
        // add: q = 0..4 twice; drop-first: q = 1..4; dual: q = 5
        assert_eq!(probes, 5 * 2 + 4 + 1);
    }

    #[test]
    fn the_dual_ratio_is_replaced_at_every_pass_only_for_add_every() {
        let l = chol();
        // kdrop is the last row for AddEvery (every pass replaced t1), the
        // first for the others: seen through a drop with t2 made infinite
        let mut every = ChangeProbe::<f32, 8>::new(5, &l, 4, ChangePath::AddEvery).unwrap();
        every.toward.beta = 1e9; // t2 far beyond t1: a partial step drops kdrop
        assert_eq!(every.run(), ProbeOutcome::Dropped(3));
        let mut once = ChangeProbe::<f32, 8>::new(5, &l, 4, ChangePath::AddOnce).unwrap();
        once.toward.beta = 1e9;
        assert_eq!(once.run(), ProbeOutcome::Dropped(0));
    }
}
