//! The coordinator's start-up plans: every node's window as Reference frames
//! on the node's own id (docs/frames.md, "Reference"), from a plan computed
//! on the host or from the tables' start table, and sent again when a frame
//! of it was lost.

use super::Coordinator;
use crate::frames::{Frame, Reference};
use crate::real::Real;
use crate::tables::{StartTable, StartWindow};

impl<'t, T: Real, const NX: usize, const NU: usize, const M: usize, const NK: usize>
    Coordinator<'t, T, NX, NU, M, NK>
{
    /// One entry of node i's start-up window: x~_i(t+k), u~_i(t+k) as a
    /// Reference on the node's own id with plan tick t + k - N and counter k,
    /// t the tick begun.
    pub fn send_plan_entry(
        &mut self,
        node: usize,
        k: usize,
        x: impl IntoIterator<Item = f32>,
        u: impl IntoIterator<Item = f32>,
        tx: &mut impl FnMut(u16, &[u8]),
    ) {
        let (mut x_ref, mut u_ref) = ([0f32; NX], [0f32; NU]);
        for (d, v) in x_ref.iter_mut().zip(x) {
            *d = v;
        }
        for (d, v) in u_ref.iter_mut().zip(u) {
            *d = v;
        }
        self.plan_sent = true;
        self.plan_entry(node, k, k as u8, &x_ref, &u_ref, tx);
    }

    /// True if node i's Actuation was replaced at the tick before, at which
    /// a plan was sent: the node never started on it (a frame of its window
    /// was lost), and its window is to be sent again for this tick
    /// ([`Self::resend_plan_entry`]; docs/notes.md, "Single faults").
    pub fn plan_resend_due(&self, i: usize) -> bool {
        self.plan_sent_before && self.replaced_before.contains(i)
    }

    /// Entry k of node i's plan window for this tick, x~_i(t+k) and u~_i(t+k)
    /// (`None`: K_i x~_i(t+k), the reference convention of the window's
    /// last entry), sent again after [`Self::plan_resend_due`]: plan tick
    /// t + k - N, counter N + k (the plan stream of the tick before went up
    /// to N - 1).
    pub fn resend_plan_entry(
        &mut self,
        node: usize,
        k: usize,
        x: impl IntoIterator<Item = f32>,
        u: Option<&[f32]>,
        tx: &mut impl FnMut(u16, &[u8]),
    ) {
        let (mut x_ref, mut u_ref) = ([0f32; NX], [0f32; NU]);
        for (d, v) in x_ref.iter_mut().zip(x) {
            *d = v;
        }
        match u {
            Some(u) => {
                for (d, v) in u_ref.iter_mut().zip(u) {
                    *d = *v;
                }
            }
            None => {
                if let Some(sub) = self.plant.subsystems.get(node) {
                    let mut xs = [T::ZERO; NX];
                    for (d, v) in xs.iter_mut().zip(x_ref.iter()) {
                        *d = T::from_f64(f64::from(*v));
                    }
                    let mut ku = [T::ZERO; NU];
                    crate::linalg::matvec(sub.k, sub.nu.min(NU), sub.nx.min(NX), &xs, &mut ku);
                    for (d, v) in u_ref.iter_mut().zip(ku.iter()) {
                        *d = v.to_f64() as f32;
                    }
                }
            }
        }
        let n = self.plant.horizon;
        self.plan_entry(node, k, (n + k) as u8, &x_ref, &u_ref, tx);
    }

    fn plan_entry(
        &mut self,
        node: usize,
        k: usize,
        counter: u8,
        x_ref: &[f32; NX],
        u_ref: &[f32; NU],
        tx: &mut impl FnMut(u16, &[u8]),
    ) {
        let n = self.plant.horizon;
        if k == 0 {
            // the plan is the node's first plan: its candidate input at this
            // tick is u~ + K (x - x~), the packet u~ - K x~
            let packet = self.packet_of(node, x_ref, u_ref);
            if let Some(p) = self.packets.get_mut(node) {
                *p = packet;
            }
        }
        let sample = self.tick.wrapping_add(k as u16);
        // the stations hold this entry now; its counter is the plan stream's,
        // not the node's own Reference stream's
        self.hold(node, sample, None, false, x_ref, u_ref);
        let frame = Frame::Reference {
            frame: Reference {
                node: u8::try_from(node).unwrap_or(u8::MAX),
                // plan ticks t-N..t-1 of the tick begun (t0 = 0 at start-up,
                // later a restart's tick)
                tick: sample.wrapping_sub(n as u16),
                counter,
                x_ref: *x_ref,
                u_ref: *u_ref,
            },
            dims: self.dims(node),
        };
        self.send(&frame, tx);
        if let Some(c) = self.counters.get_mut(node) {
            c.reference = counter.wrapping_add(1);
        }
    }

    /// Node i's start-up window `w` (N entries).
    pub fn send_start_window(
        &mut self,
        node: usize,
        w: &StartWindow<'_, T>,
        tx: &mut impl FnMut(u16, &[u8]),
    ) {
        let (nx, nu) = (self.dims(node).nx, self.dims(node).nu);
        let f = |v: &T| v.to_f64() as f32; // the wire's f32
        for k in 0..self.plant.horizon {
            let x = w.x.get(k * nx..(k + 1) * nx).unwrap_or(&[]);
            let u = w.u.get(k * nu..(k + 1) * nu).unwrap_or(&[]);
            self.send_plan_entry(node, k, x.iter().map(f), u.iter().map(f), tx);
        }
    }

    /// Every node's start-up window of `start` (the tables' plan from x0).
    pub fn send_start_table(&mut self, start: &StartTable<'_, T>, tx: &mut impl FnMut(u16, &[u8])) {
        for (i, w) in start.windows.iter().enumerate() {
            self.send_start_window(i, w, tx);
        }
    }
}
