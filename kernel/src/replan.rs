//! The re-plan at a switch from one frame per node (docs/frames.md, "Re-plan
//! at a switch"; docs/notes.md, "The re-plan lemma").
//!
//! The lemma's y is the trajectory of the coupled nominal system of the new
//! topology under the terminal law, from y(0) = x^(1|tau-1) of every node:
//! y_j(l+1) = (A_jj + B_jj K_j) y_j(l) + sum_k A_jk y_k(l) + B_jk u_k(l), with
//! u = K y. It is linear in y(0), and y_j(l) depends on y_k(0) only for k
//! within l hops of j. So each node sends y(0) alone, and every station that
//! needs y runs the system itself over the sources it heard: a node over its
//! [`SubsystemTable::replan_hood`] (its own and its neighbours' y(0..N-1)
//! need every y(0) within N hops), the coordinator over the whole plant.
//! So a re-plan costs one frame per node and one round of latency: the
//! steps l > 0 of y are computed where they are needed, not sent.
//!
//! Every station computes each y_j(l) by the same operations in the same
//! order from the same wire values (the sources' f32 samples, the own one
//! included) and the same tables, so the stations hold the same y bit for bit
//! (in f32 as in f64): what one node holds of its neighbour's y is what the
//! neighbour holds, which is what the lemma's feasible candidate needs.

use crate::controller::{add_coupling, coupling_rows};
use crate::linalg::matvec;
use crate::real::Real;
use crate::tables::{PlantTable, SubsystemTable};

/// The y(0), u(0) = K y(0) of a re-plan's sources as they came (the wire's
/// values, widened), for the switch at one tick.
#[derive(Debug, Clone, Copy)]
pub struct Sources<T, const NX: usize, const NU: usize, const NH: usize> {
    /// The switch tick the samples are of (`None`: none yet).
    tick: Option<u32>,
    members: [u8; NH],
    len: usize,
    y: [[T; NX]; NH],
    u: [[T; NU]; NH],
    have: [bool; NH],
}

/// More sources than the capacity NH holds, or not in ascending order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TooManySources;

impl<T: Real, const NX: usize, const NU: usize, const NH: usize> Sources<T, NX, NU, NH> {
    /// The sources `members` (strictly ascending subsystem indices), none
    /// heard yet.
    pub fn new(members: &[u8]) -> Result<Self, TooManySources> {
        if members.len() > NH || members.windows(2).any(|w| w[0] >= w[1]) {
            return Err(TooManySources);
        }
        let mut m = [0u8; NH];
        for (d, s) in m.iter_mut().zip(members) {
            *d = *s;
        }
        Ok(Sources {
            tick: None,
            members: m,
            len: members.len(),
            y: [[T::ZERO; NX]; NH],
            u: [[T::ZERO; NU]; NH],
            have: [false; NH],
        })
    }

    /// No sources.
    pub const fn none() -> Self {
        Sources {
            tick: None,
            members: [0; NH],
            len: 0,
            y: [[T::ZERO; NX]; NH],
            u: [[T::ZERO; NU]; NH],
            have: [false; NH],
        }
    }

    /// Every subsystem `0..count` (the coordinator's sources).
    pub fn all(count: usize) -> Result<Self, TooManySources> {
        if count > NH || count > 256 {
            return Err(TooManySources);
        }
        let mut s = Self::new(&[])?;
        for (k, d) in s.members.iter_mut().enumerate().take(count) {
            *d = k as u8;
        }
        s.len = count;
        Ok(s)
    }

    /// The sources' subsystems.
    pub fn members(&self) -> &[u8] {
        self.members.get(..self.len).unwrap_or(&[])
    }

    /// True if subsystem `j` is a source.
    pub fn contains(&self, j: usize) -> bool {
        self.slot(j).is_some()
    }

    fn slot(&self, j: usize) -> Option<usize> {
        let j = u8::try_from(j).ok()?;
        self.members().binary_search(&j).ok()
    }

    /// Forget every sample: the re-plan of `tick` begins.
    pub fn begin(&mut self, tick: u32) {
        self.tick = Some(tick);
        self.have = [false; NH];
    }

    /// The switch tick whose samples these are.
    pub fn tick(&self) -> Option<u32> {
        self.tick
    }

    /// True if every source's sample is in.
    pub fn complete(&self) -> bool {
        self.have.iter().take(self.len).all(|&h| h)
    }

    /// Source `j`'s y_j(0), u_j(0) (entries past its dimensions zero). False
    /// if `j` is no source or a value is not finite.
    pub fn set(&mut self, j: usize, y: &[T; NX], u: &[T; NU]) -> bool {
        if y.iter().chain(u).any(|v| !v.is_finite()) {
            return false;
        }
        let Some(k) = self.slot(j) else {
            return false;
        };
        if let (Some(dy), Some(du), Some(h)) =
            (self.y.get_mut(k), self.u.get_mut(k), self.have.get_mut(k))
        {
            *dy = *y;
            *du = *u;
            *h = true;
        }
        true
    }

    /// Run the coupled terminal-law system of `topology` from the samples in:
    /// `out(j, l, y_j(l), u_j(l))` for every source j and l < N whose value
    /// the samples determine (j's sample and, for l > 0, every neighbour of
    /// j's local mode, at l - 1, and the result is finite). A source without
    /// a model ([`SubsystemTable::has_model`]) has y(0) alone.
    pub fn run(
        &self,
        plant: &PlantTable<'_, T>,
        topology: usize,
        mut out: impl FnMut(usize, usize, &[T; NX], &[T; NU]),
    ) {
        let mut cur = Step {
            y: self.y,
            u: self.u,
            valid: self.have,
        };
        let mut next = cur;
        let len = self.len.min(NH);
        for l in 0..plant.horizon {
            for k in 0..len {
                if let (Some(&j), Some(y), Some(u), Some(true)) = (
                    self.members.get(k),
                    cur.y.get(k),
                    cur.u.get(k),
                    cur.valid.get(k).copied(),
                ) {
                    out(usize::from(j), l, y, u);
                }
            }
            if l + 1 == plant.horizon {
                break;
            }
            for k in 0..len {
                let j = self.members.get(k).map_or(usize::MAX, |&j| usize::from(j));
                let stepped = plant
                    .subsystems
                    .get(j)
                    .and_then(|sub| self.advance(sub, topology, k, &cur));
                if let (Some(y), Some(u), Some(v)) =
                    (next.y.get_mut(k), next.u.get_mut(k), next.valid.get_mut(k))
                {
                    *v = stepped.is_some();
                    if let Some((ny, nu)) = stepped {
                        *y = ny;
                        *u = nu;
                    }
                }
            }
            core::mem::swap(&mut cur, &mut next);
        }
    }

    /// y_j(l+1), u_j(l+1) of source k (subsystem `sub`) from step `cur`, the
    /// operations of the own re-plan (`Controller::replan_begin`'s
    /// successors): A y, B u, the coupling, then K. None if a value it needs
    /// is missing.
    fn advance(
        &self,
        sub: &SubsystemTable<'_, T>,
        topology: usize,
        k: usize,
        cur: &Step<T, NX, NU, NH>,
    ) -> Option<([T; NX], [T; NU])> {
        if !cur.valid.get(k).copied().unwrap_or(false) || !sub.has_model() {
            return None;
        }
        let mode = sub
            .mode_of_topology
            .get(topology)
            .and_then(|&m| sub.modes.get(usize::from(m)))?;
        let (nx, nu) = (sub.nx.min(NX), sub.nu.min(NU));
        let mut c = [T::ZERO; NX];
        for nb in mode.neighbors {
            let p = self.slot(nb.index)?;
            if !cur.valid.get(p).copied().unwrap_or(false) {
                return None;
            }
            add_coupling(coupling_rows(nb), cur.y.get(p)?, cur.u.get(p)?, &mut c);
        }
        let (y, u) = (cur.y.get(k)?, cur.u.get(k)?);
        let mut next = [T::ZERO; NX];
        matvec(sub.a, nx, nx, y, &mut next);
        let mut bu = [T::ZERO; NX];
        matvec(sub.b, nx, nu, u, &mut bu);
        for ((n, b), c) in next.iter_mut().zip(&bu).zip(&c).take(nx) {
            *n += *b + *c;
        }
        let mut un = [T::ZERO; NU];
        matvec(sub.k, nu, nx, &next, &mut un);
        // a sample that overflowed is no sample (the wire's are finite)
        next.iter()
            .chain(&un)
            .all(|v| v.is_finite())
            .then_some((next, un))
    }
}

/// One step l of the run: every source's y(l), u(l), and whether it is known.
#[derive(Debug, Clone, Copy)]
struct Step<T, const NX: usize, const NU: usize, const NH: usize> {
    y: [[T; NX]; NH],
    u: [[T; NU]; NH],
    valid: [bool; NH],
}
