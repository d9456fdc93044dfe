//! The control step of Eq. 35: the QP of the mode in force, the fallbacks,
//! the reference entry published.

use super::rows::{Block, Eq35, RowKey};
use super::{Controller, StepOutput, StepStatus};
use crate::linalg::{dot_from, dot_short, matvec};
use crate::qp::{QpResult, QpStatus};
use crate::real::Real;
use crate::tables::ModeTable;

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
    /// One control step at time `tick` with the topology in force and the
    /// measured state. Never panics; always returns an input.
    pub fn step(&mut self, tick: u32, topology: usize, x: &[T]) -> StepOutput<T, NX, NU> {
        let mut out = self.blank_output(tick);
        let Some((m, mode, xs)) = self.step_input(topology, x) else {
            return out;
        };
        // remaining dwell time, Eq. 24
        self.last.valid = false;
        self.advance_dwell(m);
        out.mode = m.min(255) as u8;
        out.dwell = self.dwell.min(255) as u8;
        // the shifted candidate of this tick, before the QP replaces the plan
        self.shift_into_alt(tick, mode);
        // the warm-start rows are those of the last step's QP only
        let warm_len = core::mem::take(&mut self.warm_len);
        let mut refs = HorizonRefs {
            x: [[T::ZERO; NX]; NK],
            u: [[T::ZERO; NU]; NK],
            coupling: [[T::ZERO; NX]; NK],
            complete: true,
        };
        self.horizon_references(mode, tick, &mut refs);
        let psi = self.reference_part(&refs.coupling);
        if refs.complete {
            let qp = QpStep {
                m,
                mode,
                xs: &xs,
                psi: &psi,
                refs: &refs,
                warm_len,
            };
            if self.solve_and_plan(tick, &qp, &mut out) {
                return out;
            }
        }
        self.fall_back(tick, refs.complete, &xs, &mut out);
        out
    }

    /// The output of a step that found nothing to act on (status BadInput).
    fn blank_output(&self, tick: u32) -> StepOutput<T, NX, NU> {
        StepOutput {
            status: StepStatus::BadInput,
            u: [T::ZERO; NU],
            x_ref: [T::ZERO; NX],
            u_ref: [T::ZERO; NU],
            ref_tick: tick.wrapping_add(self.plant.horizon as u32),
            x_nominal: [T::ZERO; NX],
            offset: [T::ZERO; NU],
            qp: QpResult {
                status: QpStatus::BadInput,
                iterations: 0,
                active: 0,
            },
            mode: self.mode.min(255) as u8,
            dwell: self.dwell.min(255) as u8,
        }
    }

    /// The local mode of `topology` and the measured state, if both are
    /// valid (a known topology, nx finite values).
    fn step_input(
        &self,
        topology: usize,
        x: &[T],
    ) -> Option<(usize, &'t ModeTable<'t, T>, [T; NX])> {
        let sub = self.sub;
        let nx = sub.nx.min(NX);
        let m = usize::from(*sub.mode_of_topology.get(topology)?);
        let mode = sub.modes.get(m)?;
        if x.len() < nx || x.iter().take(nx).any(|v| !v.is_finite()) {
            return None;
        }
        let mut xs = [T::ZERO; NX];
        for (d, v) in xs.iter_mut().zip(x) {
            *d = *v;
        }
        Some((m, mode, xs))
    }

    /// The own references over the horizon and the couplings through the
    /// neighbours' (Eq. 32); `complete` is false if any is missing.
    fn horizon_references(
        &self,
        mode: &ModeTable<'_, T>,
        tick: u32,
        refs: &mut HorizonRefs<T, NX, NU, NK>,
    ) {
        let steps = self.plant.horizon.min(NK.saturating_sub(1));
        for (k, (xr, ur)) in refs
            .x
            .iter_mut()
            .zip(refs.u.iter_mut())
            .enumerate()
            .take(steps)
        {
            match self.own.get(tick.wrapping_add(k as u32)) {
                Some((x, u)) => {
                    *xr = *x;
                    *ur = *u;
                }
                None => refs.complete = false,
            }
        }
        if self
            .couplings(mode, tick, steps, &mut refs.coupling)
            .is_none()
        {
            refs.complete = false;
        }
    }

    /// Eq. 35's QP from the warm start; on Optimal the plan, the published
    /// entry and `out` (true). The QP's data are kept for export either way.
    fn solve_and_plan(
        &mut self,
        tick: u32,
        qp: &QpStep<'_, 't, T, NX, NU, NK>,
        out: &mut StepOutput<T, NX, NU>,
    ) -> bool {
        let sub = self.sub;
        let f = self.linear_term(&qp.refs.coupling);
        let cons = Eq35 {
            sub,
            mode: qp.mode,
            horizon: self.plant.horizon,
            delta: self.dwell,
            x: qp.xs,
            psi: qp.psi,
            xref: &qp.refs.x,
            uref: &qp.refs.u,
        };
        let (hint, hint_len) = self.warm_hint(tick, qp, &cons);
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
        self.warm_mode = qp.m;
        if res.status == QpStatus::Optimal {
            for &i in self.qp.active_set() {
                if let (Some(key), Some(slot)) = (cons.locate(i), self.warm.get_mut(self.warm_len))
                {
                    *slot = key;
                    self.warm_len += 1;
                }
            }
        }
        out.qp = res;
        let last = &mut self.last;
        last.valid = true;
        last.mode = qp.m;
        last.delta = self.dwell;
        last.x = *qp.xs;
        last.psi = *qp.psi;
        last.xref = qp.refs.x;
        last.uref = qp.refs.u;
        last.f = f;
        last.z = z;
        last.result = res;
        if res.status != QpStatus::Optimal {
            return false;
        }
        self.plan_from(&z, qp.psi);
        self.plan_tick = Some(tick);
        self.tail_u = None;
        out.status = StepStatus::Optimal;
        self.finish(tick, qp.xs, out);
        true
    }

    /// The warm start: the last optimal active set, one step further on (a
    /// row at step k then is the row at step k - 1 now; the tube row stays),
    /// as row indices of `cons`.
    fn warm_hint(
        &self,
        tick: u32,
        qp: &QpStep<'_, 't, T, NX, NU, NK>,
        cons: &Eq35<'_, T, NX, NU, NK>,
    ) -> ([usize; NZ], usize) {
        let mut hint = [0usize; NZ];
        let mut hint_len = 0;
        let warm_ok = self.settings.warm_start
            && self.warm_mode == qp.m
            && self.plan_tick == Some(tick.wrapping_sub(1));
        if !warm_ok {
            return (hint, 0);
        }
        for key in self.warm.iter().take(qp.warm_len.min(NZ)) {
            let shifted = if key.block == Block::Z {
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
        (hint, hint_len)
    }

    /// The plan of the QP's solution: x^(k) = Phi_k z + psi_k,
    /// u^(k) = z[nx + k nu ..].
    fn plan_from(&mut self, z: &[T; NZ], psi: &[[T; NX]; NK]) {
        let sub = self.sub;
        let (nx, nu, n) = (sub.nx.min(NX), sub.nu.min(NU), self.plant.horizon);
        if sub.nx == NX && sub.nz == NZ {
            // the tables' own capacities: Phi's rows as whole arrays, one
            // flat loop over the (N + 1) nx states (matvec's products and
            // sums, from zero, then psi added)
            let (rows, _) = sub.prediction.as_chunks::<NZ>();
            let steps = n.min(NK.saturating_sub(1)) + 1;
            for ((p, ps), phi_r) in self
                .plan_x
                .as_flattened_mut()
                .iter_mut()
                .zip(psi.as_flattened())
                .zip(rows)
                .take(steps * NX)
            {
                *p = dot_from(T::ZERO, phi_r, z) + *ps;
            }
            for (k, u) in self.plan_u.iter_mut().enumerate().take(n) {
                for (i, ui) in u.iter_mut().enumerate().take(nu) {
                    *ui = z.get(nx + k * nu + i).copied().unwrap_or(T::ZERO);
                }
            }
            return;
        }
        for k in 0..n.min(NK.saturating_sub(1)) + 1 {
            let mut xk = [T::ZERO; NX];
            matvec(
                sub.prediction.get(k * sub.nx * sub.nz..).unwrap_or(&[]),
                nx,
                sub.nz,
                z,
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
    }

    /// Without an optimal QP: the previous plan shifted by one step, closed
    /// with the terminal law; with nothing to fall back on, the terminal law
    /// on the measured state, scaled back along its ray into U (the
    /// actuator's limits still hold).
    fn fall_back(
        &mut self,
        tick: u32,
        refs_ok: bool,
        xs: &[T; NX],
        out: &mut StepOutput<T, NX, NU>,
    ) {
        if self.alt_tick == Some(tick) {
            self.plan_x = self.alt_x;
            self.plan_u = self.alt_u;
            self.plan_tick = Some(tick);
            self.tail_u = None;
            out.status = if refs_ok {
                StepStatus::FallbackQp
            } else {
                StepStatus::FallbackReference
            };
            self.finish(tick, xs, out);
            return;
        }
        let mut ku = [T::ZERO; NU];
        self.sub.terminal_law_in_u(xs, &mut ku);
        out.u = ku;
        out.status = StepStatus::NoPlan;
        self.plan_tick = None;
    }

    /// Eq. 24's remaining dwell time for a step in local mode `m`: d at the
    /// first step (or the settings' start value) and when the mode changes,
    /// one less otherwise.
    pub(super) fn advance_dwell(&mut self, m: usize) {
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
    }

    /// A tick at which the node did not step but the plant applied its plan's
    /// input (it waited for its start window): Eq. 24's remaining dwell time
    /// counts it as a step in `topology`'s local mode.
    #[inline(never)]
    pub fn skip_tick(&mut self, topology: usize) {
        if let Some(&m) = self.sub.mode_of_topology.get(topology) {
            self.advance_dwell(usize::from(m));
        }
    }

    /// The shifted candidate at `tick` from the plan of tick - 1 (Farina and
    /// Scattolini): x^(k|tick) = x^(k+1|tick-1), u^(k|tick) = u^(k+1|tick-1),
    /// closed with the terminal law u^(N-1|tick) = K x^(N|tick-1) (or a
    /// window's last input, `tail_u`) and x^(N|tick) = A x^(N-1) + B u^(N-1)
    /// plus the coupling at tick + N - 1 (zero where a reference is missing),
    /// into `alt_x`, `alt_u`. Nothing (alt_tick None) without a plan of tick - 1.
    #[inline(never)]
    fn shift_into_alt(&mut self, tick: u32, mode: &ModeTable<'_, T>) {
        let sub = self.sub;
        let (nx, nu, n) = (sub.nx.min(NX), sub.nu.min(NU), self.plant.horizon);
        self.alt_tick = None;
        if self.plan_tick != Some(tick.wrapping_sub(1)) || n == 0 || n >= NK {
            return;
        }
        for k in 0..n {
            self.alt_x[k] = self.plan_x[k + 1];
        }
        for k in 0..n - 1 {
            self.alt_u[k] = self.plan_u[k + 1];
        }
        let xn = self.alt_x[n - 1];
        let mut ku = [T::ZERO; NU];
        match self.tail_u {
            Some(u) => ku = u,
            None => matvec(sub.k, nu, nx, &xn, &mut ku),
        }
        self.alt_u[n - 1] = ku;
        let mut next = [T::ZERO; NX];
        matvec(sub.a, nx, nx, &xn, &mut next);
        let mut bu = [T::ZERO; NX];
        matvec(sub.b, nx, nu, &ku, &mut bu);
        let mut c = [T::ZERO; NX];
        let _ = self.coupling(mode, tick.wrapping_add(n as u32).wrapping_sub(1), &mut c);
        for i in 0..nx {
            self.alt_x[n][i] = next[i] + bu[i] + c[i];
        }
        self.alt_tick = Some(tick);
    }

    /// The plant applied the shifted candidate's input at `tick` in place of
    /// this controller's (its Actuation did not come; docs/notes.md, "Single
    /// faults"). The candidate becomes the plan of `tick`, as if the step had
    /// fallen back on it: the plan the plant followed. `topology` is the one
    /// in force at `tick`. Returns the reference entry x~(tick+N), u~(tick+N)
    /// of that plan (stored in the own window, to send again), or None if
    /// there is no plan of tick - 1 to shift (nothing changes).
    #[inline(never)]
    pub fn adopt_shifted(&mut self, tick: u32, topology: usize) -> Option<([T; NX], [T; NU])> {
        let sub = self.sub;
        let m = usize::from(*sub.mode_of_topology.get(topology)?);
        let mode = sub.modes.get(m)?;
        if self.plan_tick == Some(tick) && self.alt_tick == Some(tick) {
            // stepped at `tick`: the candidate computed before its QP
        } else if self.plan_tick == Some(tick.wrapping_sub(1)) {
            // never stepped at `tick` (no Measurement or no Sync): the dwell
            // time counts that tick as a step would
            self.advance_dwell(m);
            self.shift_into_alt(tick, mode);
            self.alt_tick?;
        } else {
            return None;
        }
        self.plan_x = self.alt_x;
        self.plan_u = self.alt_u;
        self.plan_tick = Some(tick);
        self.tail_u = None;
        self.last.valid = false;
        self.warm_len = 0;
        let (nx, nu, n) = (
            sub.nx.min(NX),
            sub.nu.min(NU),
            self.plant.horizon.min(NK.saturating_sub(1)),
        );
        let x_ref = self.plan_x[n];
        let mut u_ref = [T::ZERO; NU];
        matvec(sub.k, nu, nx, &x_ref, &mut u_ref);
        self.own
            .set(tick.wrapping_add(n as u32), &x_ref[..nx], &u_ref[..nu]);
        Some((x_ref, u_ref))
    }

    /// psi_k, the reference part of the predicted state: psi_0 = 0,
    /// psi_{k+1} = A psi_k + c_k with c_k = sum_j A_ij x~_j(t+k) + B_ij u~_j(t+k)
    /// (Eq. 32's coupling through the neighbours' references).
    pub(super) fn reference_part(&self, coupling: &[[T; NX]; NK]) -> [[T; NX]; NK] {
        let sub = self.sub;
        let nx = sub.nx.min(NX);
        let mut psi = [[T::ZERO; NX]; NK];
        for k in 0..self.plant.horizon.min(NK.saturating_sub(1)) {
            let prev = psi[k];
            let rows = sub.a.chunks_exact(nx.max(1));
            for (p, (ar, cc)) in psi[k + 1].iter_mut().zip(rows.zip(&coupling[k])) {
                *p = dot_short(ar, &prev) + *cc;
            }
        }
        psi
    }

    /// The linear term of the condensed cost, f = 2 sum_k Phi_k' W_k psi_k
    /// (W_k = Q for k < N, P at k = N), as the product of the tables' map
    /// `f_map` (made offline, constant per subsystem) with the couplings
    /// c_0..c_{N-1} stacked: one dot product of length N nx per entry.
    pub(super) fn linear_term(&self, coupling: &[[T; NX]; NK]) -> [T; NZ] {
        let sub = self.sub;
        let (nx, nz) = (sub.nx.min(NX), sub.nz.min(NZ));
        let len = self.plant.horizon.min(NK.saturating_sub(1)) * nx;
        // c stacked without the capacity's padding (a copy only where the
        // subsystem has fewer states than the capacity NX)
        let mut stacked;
        let c = if nx == NX {
            coupling.as_flattened()
        } else {
            stacked = [[T::ZERO; NX]; NK];
            let flat = stacked.as_flattened_mut();
            let mut i = 0;
            for ck in coupling.iter() {
                for v in ck.iter().take(nx) {
                    if let Some(d) = flat.get_mut(i) {
                        *d = *v;
                    }
                    i += 1;
                }
            }
            stacked.as_flattened()
        };
        let c = c.get(..len).unwrap_or(&[]);
        let mut f = [T::ZERO; NZ];
        for (fr, g) in f
            .iter_mut()
            .zip(sub.f_map.chunks_exact(len.max(1)))
            .take(nz)
        {
            *fr = dot_from(T::ZERO, g, c);
        }
        f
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
        // the packet: the next tick's candidate input u^(1|t) (K x^(1|t) when
        // N = 1, the terminal law) less K x^(1|t)
        if n >= 2 {
            let mut k1 = [T::ZERO; NU];
            matvec(sub.k, nu, nx, &self.plan_x[1], &mut k1);
            for i in 0..nu {
                out.offset[i] = self.plan_u[1][i] - k1[i];
            }
        }
        out.x_ref = self.plan_x[n];
        matvec(sub.k, nu, nx, &self.plan_x[n], &mut out.u_ref);
        out.ref_tick = tick.wrapping_add(n as u32);
        let (xr, ur) = (out.x_ref, out.u_ref);
        self.own.set(out.ref_tick, &xr[..nx], &ur[..nu]);
    }
}

/// The references a step's QP reads over the horizon.
struct HorizonRefs<T, const NX: usize, const NU: usize, const NK: usize> {
    /// x~(t+k), u~(t+k), the own references.
    x: [[T; NX]; NK],
    u: [[T; NU]; NK],
    /// c_k, the coupling through the neighbours' references (Eq. 32).
    coupling: [[T; NX]; NK],
    /// Every reference the QP reads is in.
    complete: bool,
}

/// What the QP of one step is built from.
struct QpStep<'a, 't, T, const NX: usize, const NU: usize, const NK: usize> {
    /// The local mode and its tables.
    m: usize,
    mode: &'t ModeTable<'t, T>,
    /// The measured state.
    xs: &'a [T; NX],
    /// psi_k, the reference part of the prediction.
    psi: &'a [[T; NX]; NK],
    refs: &'a HorizonRefs<T, NX, NU, NK>,
    /// How many rows of the last step's active set to warm-start from.
    warm_len: usize,
}
