//! Reference bookkeeping of a controller: the start-up window, the re-plan at
//! a switch, the neighbours' windows and the coupling term of Eq. 32.

use super::window::Window;
use super::{Controller, ReplanOrigin};
use crate::linalg::{dot_short, matvec};
use crate::real::Real;
use crate::replan::Sources;
use crate::tables::{ModeTable, NeighborTable};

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
    /// u~(tick) = K y(0). Without a plan of the previous tick (a node that
    /// rejoined at this tick), y(0) is the point of T with x - y(0) in Z
    /// nearest to the measured state `x` ([`ReplanOrigin::projected`]), or
    /// x itself if there is none (not covered by the lemma). None if there
    /// is neither plan nor x, or x is not finite.
    pub fn replan_begin(&mut self, tick: u32, x: Option<&[T]>) -> Option<ReplanOrigin> {
        let sub = self.sub;
        let (nx, nu) = (sub.nx.min(NX), sub.nu.min(NU));
        let from_plan = self.plan_tick == Some(tick.wrapping_sub(1)) && NK > 1;
        let mut y = [T::ZERO; NX];
        let mut projected = false;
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
            if self.started {
                if let Some(p) = self.lemma_start(&y) {
                    y = p;
                    projected = true;
                }
            }
        }
        let mut u = [T::ZERO; NU];
        matvec(sub.k, nu, nx, &y, &mut u);
        self.own.set(tick, &y[..nx], &u[..nu]);
        Some(ReplanOrigin {
            from_plan,
            projected,
            // (35g) at tick - 1 put x^(1|tick-1) in T only if the remaining
            // dwell time was at most 1 then (Eq. 24): the switch is admissible
            admissible: self.dwell <= 1,
        })
    }

    /// Re-plan part 3: the samples y(0..N-1) of the own subsystem and of
    /// every potential neighbour from the sources' y(0) of the switch at
    /// `tick` in `topology` ([`Sources::run`]), stored as x~(tick + l),
    /// u~(tick + l) = K y(l) (the own y(0) again: the wire's value, which
    /// every station's run starts from). False while the own y(0..N-1) are
    /// not all known (a source's sample is missing).
    #[inline(never)]
    pub fn replan_run<const NH: usize>(
        &mut self,
        tick: u32,
        topology: usize,
        sources: &Sources<T, NX, NU, NH>,
    ) -> bool {
        let plant = self.plant;
        let me = self.sub.index;
        let (nx, nu) = (self.sub.nx.min(NX), self.sub.nu.min(NU));
        sources.run(plant, topology, |j, l, y, u| {
            let t = tick.wrapping_add(l as u32);
            if j == me {
                self.own.set(t, &y[..nx], &u[..nu]);
            } else if let Some(sub) = plant.subsystems.get(j) {
                let (nxj, nuj) = (sub.nx.min(NX), sub.nu.min(NU));
                self.set_reference(j, t, &y[..nxj], &u[..nuj]);
            }
        });
        self.own_ready(tick)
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
        // the window's last input closes the plan (K y(N-1) after a re-plan,
        // the plan's own u~(tick+N-1) for a coordinator's start plan)
        self.tail_u = self
            .own
            .get(tick.wrapping_add(n as u32).wrapping_sub(1))
            .map(|(_, u)| *u);
        self.plan_tick = Some(tick.wrapping_sub(1));
        true
    }

    /// Forget neighbour `owner`'s entry for `tick` (it will be sent again:
    /// docs/notes.md, "Single faults"). False for an owner that is not a
    /// potential neighbour.
    #[inline(never)]
    pub fn forget_reference(&mut self, owner: usize, tick: u32) -> bool {
        let count = self.nbr_count.min(NB);
        match self.nbr_index.iter().take(count).position(|&j| j == owner) {
            Some(k) => {
                if let Some(w) = self.nbr.get_mut(k) {
                    w.forget(tick);
                }
                true
            }
            None => false,
        }
    }

    /// True if the windows hold what [`Self::rejoin`] at `before` in
    /// `topology` reads: the own x~(before+1..before+N-1) and the
    /// neighbours' entries at before+N-1.
    pub fn rejoin_ready(&self, before: u32, topology: usize) -> bool {
        let n = self.plant.horizon as u32;
        (1..n).all(|k| self.own.get(before.wrapping_add(k)).is_some())
            && self.shift_ready(before, topology)
    }

    /// A restarted node takes the state the plant counted for it after some
    /// tick: the local mode of `topology` and the remaining dwell time
    /// `dwell` (Eq. 24), with no plan (docs/notes.md, "A restarted node").
    /// False (nothing changes) for a topology past the tables.
    pub fn rejoin_state(&mut self, topology: usize, dwell: usize) -> bool {
        let Some(&m) = self.sub.mode_of_topology.get(topology) else {
            return false;
        };
        self.mode = usize::from(m);
        self.dwell = dwell.min(self.plant.dwell_time);
        self.started = true;
        self.plan_tick = None;
        self.alt_tick = None;
        self.tail_u = None;
        self.warm_len = 0;
        self.last.valid = false;
        true
    }

    /// A restarted node rejoins at `before + 1` (docs/notes.md, "A restarted
    /// node"), after [`Self::rejoin_state`] of `before - 1`. At `before`
    /// (in `topology`) the plant applied the packet of the plan it lost, so
    /// it followed that plan's shifted candidate c. Of c only the last step
    /// is needed, and the windows hold it: x^_c(N-1) = x~(before+N-1) and
    /// u^_c(N-1) = u~(before+N-1) (the reference convention), so x^_c(N) =
    /// A x^_c(N-1) + B u^_c(N-1) plus the coupling at before+N-1 becomes
    /// x~(before+N), u~(before+N) = K x^_c(N), which is returned (to send
    /// again); the dwell time counts `before` as a step. No plan is kept:
    /// the next step's QP is feasible (c shifted once more is a feasible
    /// point) but has no candidate to fall back on. None (nothing changes)
    /// if an entry is missing.
    pub fn rejoin(&mut self, before: u32, topology: usize) -> Option<([T; NX], [T; NU])> {
        let sub = self.sub;
        let m = usize::from(*sub.mode_of_topology.get(topology)?);
        let mode = sub.modes.get(m)?;
        let (nx, nu, n) = (sub.nx.min(NX), sub.nu.min(NU), self.plant.horizon);
        if n == 0 || n >= NK || !self.started || !self.rejoin_ready(before, topology) {
            return None;
        }
        let last = before.wrapping_add(n as u32).wrapping_sub(1);
        let (x, u) = self.own.get(last).map(|(x, u)| (*x, *u))?;
        let mut c = [T::ZERO; NX];
        self.coupling(mode, last, &mut c)?;
        let mut ax = [T::ZERO; NX];
        matvec(sub.a, nx, nx, &x, &mut ax);
        let mut bu = [T::ZERO; NX];
        matvec(sub.b, nx, nu, &u, &mut bu);
        let mut next = [T::ZERO; NX];
        for (d, ((a, b), c)) in next.iter_mut().zip(ax.iter().zip(&bu).zip(&c)) {
            *d = *a + *b + *c;
        }
        let mut ku = [T::ZERO; NU];
        matvec(sub.k, nu, nx, &next, &mut ku);
        self.own
            .set(before.wrapping_add(n as u32), &next[..nx], &ku[..nu]);
        self.advance_dwell(m);
        Some((next, ku))
    }

    /// True if the neighbours' entries that the shifted candidate at `tick`
    /// reads are in (the coupling of `topology`'s local mode at tick + N - 1,
    /// its last step).
    #[inline(never)]
    pub fn shift_ready(&self, tick: u32, topology: usize) -> bool {
        let Some(mode) = self
            .sub
            .mode_of_topology
            .get(topology)
            .and_then(|&m| self.sub.modes.get(m as usize))
        else {
            return false;
        };
        let t = tick.wrapping_add(self.plant.horizon as u32).wrapping_sub(1);
        mode.neighbors.iter().all(|nb| {
            self.neighbor_window(nb.index)
                .is_some_and(|w| w.get(t).is_some())
        })
    }

    /// True if the own reference window holds x~(tick..tick+N-1): the node
    /// has its start-up plan (or has stepped before).
    pub fn own_ready(&self, tick: u32) -> bool {
        self.own.holds(tick, self.plant.horizon)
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
        let n = self.plant.horizon;
        self.own.holds(tick, n)
            && mode.neighbors.iter().all(|nb| {
                self.neighbor_window(nb.index)
                    .is_some_and(|w| w.holds(tick, n))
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

    pub(super) fn neighbor_window(&self, j: usize) -> Option<&Window<T, NX, NU, NK>> {
        let count = self.nbr_count.min(NB);
        self.nbr_index
            .iter()
            .take(count)
            .position(|&k| k == j)
            .and_then(|k| self.nbr.get(k))
    }

    /// The coupling term sum_j A_ij x~_j(tick) + B_ij u~_j(tick) of `mode`;
    /// None if a reference is missing.
    pub(super) fn coupling(
        &self,
        mode: &ModeTable<'_, T>,
        tick: u32,
        out: &mut [T; NX],
    ) -> Option<()> {
        *out = [T::ZERO; NX];
        for nb in mode.neighbors {
            let (xj, uj) = self.neighbor_window(nb.index)?.get(tick)?;
            add_coupling(coupling_rows(nb), xj, uj, out);
        }
        Some(())
    }

    /// The coupling terms of `mode` at `tick`, `tick + 1`, ..., added into
    /// the first n entries of `out`, which the caller has zeroed (the same
    /// sums as [`Self::coupling`] at each tick, with each neighbour's window
    /// found once); None if a reference is missing.
    pub(super) fn couplings(
        &self,
        mode: &ModeTable<'_, T>,
        tick: u32,
        n: usize,
        out: &mut [[T; NX]; NK],
    ) -> Option<()> {
        for nb in mode.neighbors {
            let w = self.neighbor_window(nb.index)?;
            let rows = coupling_rows(nb);
            for (o, (xj, uj)) in out.iter_mut().zip(w.run(tick, n)?) {
                add_coupling(rows.clone(), xj, uj, o);
            }
        }
        Some(())
    }
}

/// The rows of A_ij and B_ij in pairs: `validate` has checked that both
/// have the subsystem's nx rows and that nb.nx, nb.nu > 0.
pub(crate) fn coupling_rows<'n, T>(
    nb: &'n NeighborTable<'_, T>,
) -> core::iter::Zip<core::slice::ChunksExact<'n, T>, core::slice::ChunksExact<'n, T>> {
    nb.a.chunks_exact(nb.nx.max(1))
        .zip(nb.b.chunks_exact(nb.nu.max(1)))
}

/// out += A_ij x~_j + B_ij u~_j, the two products added one after the other
/// (row by row: each row's two sums are formed from 0 and added in turn),
/// the rows of [`coupling_rows`].
#[inline]
pub(crate) fn add_coupling<'n, T: Real, const NX: usize, const NU: usize>(
    rows: impl Iterator<Item = (&'n [T], &'n [T])>,
    xj: &[T; NX],
    uj: &[T; NU],
    out: &mut [T; NX],
) {
    for (o, (ar, br)) in out.iter_mut().zip(rows) {
        let sa = dot_short(ar, xj);
        let sb = dot_short(br, uj);
        *o += sa;
        *o += sb;
    }
}
