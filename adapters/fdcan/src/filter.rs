//! The node's acceptance filter ([`Node::accepts`]) as FDCAN standard filter
//! elements.
//!
//! The STM32G4's FDCAN has 28 standard filter elements in its message RAM
//! (RM0440, "Standard message ID filter element"). Each is one of
//!
//! - a dual-id element: the frame's id is one of two ids;
//! - a classic (mask) element: `id & mask == filter & mask`, so a cube of
//!   2^k ids that agree outside k "don't care" bits;
//! - a range element, from SFID1 to SFID2. The `fdcan` crate 0.2.1 writes a
//!   range's bounds the wrong way round (`to` into SFID1, `from` into SFID2),
//!   so that a range with `from < to` matches nothing; this module uses none.
//!
//! Elements are tried from element 0, and the first that matches decides.
//! The `fdcan` crate 0.2.1 also cannot keep the global filter's "reject what
//! matches no element" (`set_global_filter` writes the register but not the
//! driver's copy of the configuration, which `into_normal` writes back: the
//! default, "accept into FIFO 0"), so the last element of a [`FilterSet`]
//! rejects every standard id, and [`extended_reject_all`] every extended one.
//!
//! The accepted ids are covered greedily by cubes inside the accepted set:
//! for the lowest id not yet covered, the cube through it that covers the
//! most ids not yet covered (the smallest such); single ids are paired into
//! dual-id elements, larger cubes become mask elements. The cover is exact:
//! every cube lies inside the accepted set. If plain pairs of ids need fewer
//! elements (ceil(n / 2) for n ids), they are taken instead, so n ids never
//! need more than that. For a node, the accepted set is Sync, Recovery, its
//! Measurement and Reference ids, the Reference id of each potential
//! neighbour j (`0x200 + j`) and the Replan id of each other re-plan source
//! k (`0x280 + k`, `SubsystemTable::replan_hood`), 4 + P + S ids for P
//! potential neighbours and S sources besides the node: at most
//! ceil((4 + P + S) / 2) elements plus the reject, so 54 ids always fit,
//! and ids of adjacent indices share elements.
//!
//! [`Node::accepts`]: dswmpc_kernel::node::Node::accepts

use crate::frame::STANDARD_ID_MAX;
use fdcan::filter::{Action, ExtendedFilter, FilterType, StandardFilter, STANDARD_FILTER_MAX};
use fdcan::id::StandardId;

/// Standard filter elements of the STM32G0/G4/L5 FDCAN.
pub const STANDARD_FILTERS: usize = STANDARD_FILTER_MAX as usize;
/// Elements for accepted ids: all but the last, which rejects the rest.
pub const ACCEPT_ELEMENTS: usize = STANDARD_FILTERS - 1;

/// Number of standard ids.
const IDS: usize = STANDARD_ID_MAX as usize + 1;

/// One accepting filter element.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Element {
    /// Dual-id element: either id (the same id twice for one).
    Dual(u16, u16),
    /// Classic element: `id & mask == filter & mask` (`filter` has zeros
    /// where `mask` has).
    Mask { filter: u16, mask: u16 },
}

impl Element {
    /// True if the element matches standard id `id`.
    pub fn matches(&self, id: u16) -> bool {
        match *self {
            Element::Dual(a, b) => id == a || id == b,
            Element::Mask { filter, mask } => id & mask == filter & mask,
        }
    }

    /// The element as the `fdcan` crate's filter, storing into RX FIFO 0.
    pub fn standard_filter(&self) -> StandardFilter {
        let sid = |id: u16| StandardId::new(id & STANDARD_ID_MAX).unwrap_or(StandardId::ZERO);
        let filter = match *self {
            Element::Dual(a, b) => FilterType::DedicatedDual(sid(a), sid(b)),
            Element::Mask { filter, mask } => FilterType::BitMask { filter, mask },
        };
        StandardFilter {
            filter,
            action: Action::StoreInFifo0,
        }
    }
}

/// The acceptance filter does not fit the controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FilterError {
    /// The cover found needs `needed` accepting elements; the controller has
    /// `available` (one more rejects the rest).
    TooMany { needed: usize, available: usize },
}

impl core::fmt::Display for FilterError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            FilterError::TooMany { needed, available } => write!(
                f,
                "the node's acceptance filter needs {needed} FDCAN standard filter \
                 elements, but {available} are free (28, one of them rejecting the rest)"
            ),
        }
    }
}

impl core::error::Error for FilterError {}

/// The 2048 standard ids as a bit set.
#[derive(Clone, Copy)]
struct IdSet([u64; IDS / 64]);

impl IdSet {
    const fn empty() -> Self {
        IdSet([0; IDS / 64])
    }
    fn has(&self, id: u16) -> bool {
        let id = usize::from(id);
        self.0.get(id / 64).is_some_and(|w| w >> (id % 64) & 1 == 1)
    }
    fn insert(&mut self, id: u16) {
        let id = usize::from(id);
        if let Some(w) = self.0.get_mut(id / 64) {
            *w |= 1 << (id % 64);
        }
    }
}

/// Every id of the cube through `x` with don't-care bits `dc`, `f` on each
/// until it says false; true if it never did.
fn cube_all(x: u16, dc: u16, mut f: impl FnMut(u16) -> bool) -> bool {
    let base = x & !dc;
    let mut sub = dc;
    loop {
        if !f(base | sub) {
            return false;
        }
        if sub == 0 {
            return true;
        }
        sub = (sub - 1) & dc;
    }
}

/// The accepting elements of an acceptance filter, for the FDCAN.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FilterSet {
    elements: [Element; ACCEPT_ELEMENTS],
    len: usize,
}

impl FilterSet {
    /// The elements that accept exactly the standard ids `accepts` says
    /// true for (ids 0..=0x7FF are asked; extended ids are rejected
    /// separately, [`extended_reject_all`]).
    pub fn from_accepts(accepts: impl Fn(u32) -> bool) -> Result<Self, FilterError> {
        let mut set = IdSet::empty();
        let mut ids = 0usize;
        for id in 0..=STANDARD_ID_MAX {
            if accepts(u32::from(id)) {
                set.insert(id);
                ids += 1;
            }
        }
        // the cube cover, unless plain pairs of ids (ceil(ids / 2) dual-id
        // elements, always possible) need fewer
        let mut out = Self::cubes(&set);
        if out.len > ids.div_ceil(2) {
            out = Self::pairs(&set);
        }
        if out.len > ACCEPT_ELEMENTS {
            return Err(FilterError::TooMany {
                needed: out.len,
                available: ACCEPT_ELEMENTS,
            });
        }
        Ok(out)
    }

    /// Append an element (counted beyond the capacity, so that `len` says
    /// how many were needed).
    fn push(&mut self, e: Element) {
        if let Some(slot) = self.elements.get_mut(self.len) {
            *slot = e;
        }
        self.len += 1;
    }

    /// Every id of `set` in dual-id elements, two at a time.
    fn pairs(set: &IdSet) -> Self {
        let mut out = FilterSet {
            elements: [Element::Dual(0, 0); ACCEPT_ELEMENTS],
            len: 0,
        };
        let mut pending: Option<u16> = None;
        for id in (0..=STANDARD_ID_MAX).filter(|&id| set.has(id)) {
            match pending.take() {
                Some(a) => out.push(Element::Dual(a, id)),
                None => pending = Some(id),
            }
        }
        if let Some(a) = pending {
            out.push(Element::Dual(a, a));
        }
        out
    }

    /// The greedy cube cover of `set`: mask elements for cubes of two ids
    /// or more, single ids paired into dual-id elements.
    fn cubes(set: &IdSet) -> Self {
        let mut out = FilterSet {
            elements: [Element::Dual(0, 0); ACCEPT_ELEMENTS],
            len: 0,
        };
        let mut covered = IdSet::empty();
        let mut pending: Option<u16> = None;
        for x in 0..=STANDARD_ID_MAX {
            if !set.has(x) || covered.has(x) {
                continue;
            }
            // the bits whose flip stays in the set: every cube through x inside
            // the set varies only those
            let mut free = 0u16;
            for d in 0..11 {
                if set.has(x ^ (1 << d)) {
                    free |= 1 << d;
                }
            }
            let (mut best, mut best_new) = (0u16, 1u32);
            let mut dc = free;
            while dc != 0 {
                if cube_all(x, dc, |id| set.has(id)) {
                    let mut new = 0u32;
                    cube_all(x, dc, |id| {
                        new += u32::from(!covered.has(id));
                        true
                    });
                    let smaller = dc.count_ones() < best.count_ones();
                    if new > best_new || (new == best_new && smaller) {
                        (best, best_new) = (dc, new);
                    }
                }
                dc = (dc - 1) & free;
            }
            cube_all(x, best, |id| {
                covered.insert(id);
                true
            });
            if best == 0 {
                match pending.take() {
                    Some(a) => out.push(Element::Dual(a, x)),
                    None => pending = Some(x),
                }
            } else {
                out.push(Element::Mask {
                    filter: x & !best,
                    mask: STANDARD_ID_MAX & !best,
                });
            }
        }
        if let Some(a) = pending {
            out.push(Element::Dual(a, a));
        }
        out
    }

    /// The accepting elements, in the order they are written.
    pub fn elements(&self) -> &[Element] {
        self.elements.get(..self.len).unwrap_or(&[])
    }

    /// True if one of the elements accepts `id` (a standard id).
    pub fn accepts(&self, id: u32) -> bool {
        u16::try_from(id)
            .ok()
            .filter(|&id| id <= STANDARD_ID_MAX)
            .is_some_and(|id| self.elements().iter().any(|e| e.matches(id)))
    }

    /// The 28 standard filter elements to write (`FdCan::set_standard_filters`):
    /// the accepting elements into RX FIFO 0, then one that rejects every
    /// standard id, then disabled ones.
    pub fn standard_filters(&self) -> [StandardFilter; STANDARD_FILTERS] {
        let mut out = [StandardFilter::disable(); STANDARD_FILTERS];
        for (slot, e) in out.iter_mut().zip(self.elements()) {
            *slot = e.standard_filter();
        }
        if let Some(slot) = out.get_mut(self.len) {
            *slot = StandardFilter::reject_all();
        }
        out
    }
}

/// An extended filter element that rejects every extended id (slot 0): the
/// protocol has none, and the `fdcan` crate's global filter accepts them.
pub fn extended_reject_all() -> ExtendedFilter {
    ExtendedFilter::reject_all()
}

/// What the FDCAN does with a standard-id data frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Stored in RX FIFO 0 or 1, by element `Some(k)` or by the global filter.
    Stored { fifo: u8, element: Option<usize> },
    /// Rejected by element k.
    Rejected(usize),
}

/// The controller's verdict on standard id `id` given `filters` (element 0
/// first) as the `fdcan` crate 0.2.1 writes them into the message RAM:
/// SFID1 and SFID2 as it encodes them (a range with its bounds swapped),
/// 11 bits each, and the element's type and configuration, evaluated as
/// RM0440 says: range SFID1 <= id <= SFID2, dual id == SFID1 or SFID2,
/// classic id & SFID2 == SFID1 & SFID2; a disabled element is skipped; the
/// first match decides; no match goes to the global filter, which this
/// driver leaves at "accept into FIFO 0".
pub fn hardware_verdict(filters: &[StandardFilter], id: u16) -> Verdict {
    let id = id & STANDARD_ID_MAX;
    for (k, f) in filters.iter().enumerate() {
        let (sft, sfid1, sfid2) = match f.filter {
            FilterType::Range { from, to } => (0b00, to.as_raw(), from.as_raw()),
            FilterType::DedicatedSingle(a) => (0b01, a.as_raw(), a.as_raw()),
            FilterType::DedicatedDual(a, b) => (0b01, a.as_raw(), b.as_raw()),
            FilterType::BitMask { filter, mask } => (0b10, filter, mask),
            FilterType::Disabled => (0b11, 0, 0),
        };
        let (sfid1, sfid2) = (sfid1 & STANDARD_ID_MAX, sfid2 & STANDARD_ID_MAX);
        let hit = match sft {
            0b00 => sfid1 <= id && id <= sfid2,
            0b01 => id == sfid1 || id == sfid2,
            0b10 => id & sfid2 == sfid1 & sfid2,
            _ => continue,
        };
        if !hit {
            continue;
        }
        match f.action {
            Action::Disable => continue,
            Action::StoreInFifo0 | Action::FlagHighPrioAndStoreInFifo0 => {
                return Verdict::Stored {
                    fifo: 0,
                    element: Some(k),
                }
            }
            Action::StoreInFifo1 | Action::FlagHighPrioAndStoreInFifo1 => {
                return Verdict::Stored {
                    fifo: 1,
                    element: Some(k),
                }
            }
            // matched, not stored
            Action::Reject | Action::FlagHighPrio => return Verdict::Rejected(k),
        }
    }
    Verdict::Stored {
        fifo: 0,
        element: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::string::ToString;

    fn exact(accepts: impl Fn(u32) -> bool + Copy) -> FilterSet {
        let set = FilterSet::from_accepts(accepts).unwrap();
        let hw = set.standard_filters();
        for id in 0..=STANDARD_ID_MAX {
            let want = accepts(u32::from(id));
            assert_eq!(set.accepts(u32::from(id)), want, "model, id {id:#05x}");
            let stored = matches!(hardware_verdict(&hw, id), Verdict::Stored { .. });
            assert_eq!(stored, want, "hardware, id {id:#05x}");
        }
        set
    }

    #[test]
    fn empty_and_full() {
        let none = exact(|_| false);
        assert!(none.elements().is_empty());
        let all = exact(|id| id <= 0x7FF);
        assert_eq!(all.elements(), &[Element::Mask { filter: 0, mask: 0 }]);
    }

    /// A node of the paper's examples: Sync, Measurement, own Reference, and
    /// the Reference and Replan of two neighbours.
    #[test]
    fn a_paper_node() {
        let ids = [0x080, 0x181, 0x201, 0x200, 0x280, 0x202, 0x282];
        let set = exact(|id| ids.contains(&id));
        // 0x200/0x202/0x280/0x282 is one cube; 0x080, 0x181, 0x201 two duals
        assert_eq!(set.elements().len(), 3, "{:?}", set.elements());
    }

    #[test]
    fn runs_and_scattered_sets() {
        exact(|id| (0x123..=0x1F7).contains(&id));
        exact(|id| id.is_multiple_of(3) && id < 0x40);
        exact(|id| (0x200..0x280).contains(&id) || (0x280..0x300).contains(&id) || id == 0x080);
        // even-parity ids differ in two bits or more: no cube holds two,
        // so 54 of them (one of each pair 2k, 2k + 1) need 27 duals; 55 do not fit
        let even = |id: u32| id.count_ones().is_multiple_of(2);
        let set = exact(move |id| id < 108 && even(id));
        assert!(set
            .elements()
            .iter()
            .all(|e| matches!(e, Element::Dual(..))));
        assert_eq!(set.elements().len(), 27);
        let e = FilterSet::from_accepts(|id| id < 110 && even(id)).unwrap_err();
        assert_eq!(
            e,
            FilterError::TooMany {
                needed: 28,
                available: 27
            }
        );
        assert!(e.to_string().contains("28 FDCAN standard filter elements"));
    }

    /// Random nodes of a 128-node bus (a deterministic LCG): exact, and at
    /// most P + 2 elements for P potential neighbours; 25 always fit.
    #[test]
    fn random_nodes() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move |n: u64| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 33) % n
        };
        for _ in 0..400 {
            let me = next(128) as u32;
            let p = next(26) as usize;
            let mut nb = [false; 128];
            let mut k = 0;
            while k < p {
                let j = next(128) as usize;
                if j != me as usize && !nb[j] {
                    nb[j] = true;
                    k += 1;
                }
            }
            let accepts = move |id: u32| {
                let per = |base: u32| id.checked_sub(base).filter(|&j| j < 128);
                id == 0x080
                    || id == 0x180 + me
                    || id == 0x200 + me
                    || per(0x200).is_some_and(|j| nb[j as usize])
                    || per(0x280).is_some_and(|j| nb[j as usize])
            };
            let set = exact(accepts);
            assert!(
                set.elements().len() <= p + 2,
                "{me} {p}: {:?}",
                set.elements()
            );
        }
    }

    /// Without the final reject, the driver's global filter takes every id.
    #[test]
    fn the_reject_element_is_needed() {
        let set = FilterSet::from_accepts(|id| id == 0x080).unwrap();
        let mut hw = set.standard_filters();
        assert!(matches!(hardware_verdict(&hw, 0x081), Verdict::Rejected(1)));
        hw[1] = StandardFilter::disable();
        assert!(matches!(
            hardware_verdict(&hw, 0x081),
            Verdict::Stored { element: None, .. }
        ));
    }

    /// The driver's range element matches nothing for from < to.
    #[test]
    fn fdcan_ranges_are_swapped() {
        let r = StandardFilter {
            filter: FilterType::Range {
                from: StandardId::new(0x100).unwrap(),
                to: StandardId::new(0x1FF).unwrap(),
            },
            action: Action::StoreInFifo0,
        };
        let hw = [r, StandardFilter::reject_all()];
        assert!(matches!(hardware_verdict(&hw, 0x150), Verdict::Rejected(1)));
    }
}
