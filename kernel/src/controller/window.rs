//! The reference window: entries x~(t), u~(t) by absolute time, a ring of NK slots.

use crate::real::Real;

/// A window of reference entries indexed by absolute time (ring of NK slots).
#[derive(Debug, Clone, Copy)]
pub(super) struct Window<T: Real, const NX: usize, const NU: usize, const NK: usize> {
    tick: [u32; NK],
    valid: [bool; NK],
    x: [[T; NX]; NK],
    u: [[T; NU]; NK],
}

impl<T: Real, const NX: usize, const NU: usize, const NK: usize> Window<T, NX, NU, NK> {
    pub(super) fn new() -> Self {
        Window {
            tick: [0; NK],
            valid: [false; NK],
            x: [[T::ZERO; NX]; NK],
            u: [[T::ZERO; NU]; NK],
        }
    }
    pub(super) fn set(&mut self, tick: u32, x: &[T], u: &[T]) {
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
    pub(super) fn forget_from(&mut self, tick: u32) {
        for (t, v) in self.tick.iter().zip(self.valid.iter_mut()) {
            if (t.wrapping_sub(tick) as i32) >= 0 {
                *v = false;
            }
        }
    }
    /// Forget the entry for `tick` alone.
    pub(super) fn forget(&mut self, tick: u32) {
        if NK == 0 {
            return;
        }
        let s = (tick as usize) % NK;
        if let (Some(t), Some(v)) = (self.tick.get(s), self.valid.get_mut(s)) {
            if *t == tick {
                *v = false;
            }
        }
    }
    /// True if the entries for `tick..tick + n` are all held (n <= NK: a
    /// ring holds no more). One pass over the slots from `tick`'s on.
    pub(super) fn holds(&self, tick: u32, n: usize) -> bool {
        if NK == 0 || n > NK {
            return n == 0;
        }
        let mut s = (tick as usize) % NK;
        let mut t = tick;
        for _ in 0..n {
            match (self.tick.get(s), self.valid.get(s)) {
                (Some(&held), Some(true)) if held == t => {}
                _ => return false,
            }
            s += 1;
            if s == NK {
                s = 0;
            }
            t = t.wrapping_add(1);
        }
        true
    }

    /// The entries for `tick..tick + n`, in order, if they are all held:
    /// the ring's slots from `tick`'s on, without a slot computed for each.
    pub(super) fn run(
        &self,
        tick: u32,
        n: usize,
    ) -> Option<impl Iterator<Item = (&[T; NX], &[T; NU])> + '_> {
        if NK == 0 || !self.holds(tick, n) {
            return None;
        }
        let s = (tick as usize) % NK;
        let (xa, xb) = self.x.split_at_checked(s)?;
        let (ua, ub) = self.u.split_at_checked(s)?;
        Some(xb.iter().chain(xa).zip(ub.iter().chain(ua)).take(n))
    }

    pub(super) fn get(&self, tick: u32) -> Option<(&[T; NX], &[T; NU])> {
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
