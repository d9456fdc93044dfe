//! dswmpc-fdcan: the sans-IO kernel node ([`Node`]) on an STM32 FDCAN
//! controller through the `fdcan` crate (the driver stm32g4xx-hal re-exports),
//! a thin adapter outside the kernel like the host's SocketCAN and UDP
//! transports (host-sim/src/bus/).
//!
//! - [`frame`]: a kernel frame as a controller frame: classic CAN up to 8
//!   bytes, CAN FD with bit-rate switch above, the DLC exact (the codec pads
//!   to the CAN FD lengths);
//! - [`filter`]: [`Node::accepts`] compressed into the FDCAN's 28 standard
//!   filter elements, exactly, or an error;
//! - [`rates`]: the bit rates the tables' bus load needs (the kernel's
//!   [`dswmpc_kernel::frames::wire`] counts the frames of each tick);
//! - [`timing`]: their bit timing for a kernel clock, exact, or an error;
//! - [`Queue`], [`drain_fifo0`] and [`Station`]: frames from RX FIFO 0 into
//!   a queue (from the FDCAN interrupt: the G4's FIFO holds 3 frames, fewer
//!   than arrive during one QP step), from the queue into the node, the
//!   node's frames into a queue and from there into the 3-slot TX queue,
//!   and the node's deadline from a timer the caller reads.
//!
//! No `unsafe` here; the driver's and the HAL's are theirs.
#![no_std]
#![forbid(unsafe_code)]

#[cfg(test)]
extern crate std;

pub mod filter;
pub mod frame;
pub mod rates;
pub mod timing;

use dswmpc_kernel::controller::StepOutput;
use dswmpc_kernel::frames::MAX_PAYLOAD;
use dswmpc_kernel::node::{Node, RxEvent};
use dswmpc_kernel::real::Real;
use dswmpc_kernel::tables::PlantTable;
use fdcan::config::{FrameTransmissionConfig, GlobalFilter};
use fdcan::filter::ExtendedFilterSlot;
use fdcan::{ConfigMode, FdCan, Fifo0, Instance, ReceiveOverrun, Rx, Transmit, Tx};

use filter::{FilterError, FilterSet};
use frame::{rx_kind, tx_header, RxKind};
use rates::{RateError, RatePlan};
use timing::{BusTiming, TimingError};

/// One frame: a standard id and up to 64 payload bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Frame {
    pub id: u16,
    len: u8,
    data: [u8; MAX_PAYLOAD],
}

impl Frame {
    /// A frame of `payload`, if it fits 64 bytes.
    pub fn new(id: u16, payload: &[u8]) -> Option<Self> {
        let len = u8::try_from(payload.len())
            .ok()
            .filter(|&n| usize::from(n) <= MAX_PAYLOAD)?;
        let mut data = [0u8; MAX_PAYLOAD];
        for (d, s) in data.iter_mut().zip(payload) {
            *d = *s;
        }
        Some(Frame { id, len, data })
    }

    pub fn payload(&self) -> &[u8] {
        self.data.get(..usize::from(self.len)).unwrap_or(&[])
    }
}

/// A fixed ring of frames; a frame pushed into a full ring is dropped and
/// counted.
#[derive(Debug, Clone)]
pub struct Queue<const N: usize> {
    buf: [Frame; N],
    head: usize,
    len: usize,
    dropped: u32,
}

impl<const N: usize> Default for Queue<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> Queue<N> {
    pub const fn new() -> Self {
        Queue {
            buf: [Frame {
                id: 0,
                len: 0,
                data: [0; MAX_PAYLOAD],
            }; N],
            head: 0,
            len: 0,
            dropped: 0,
        }
    }

    /// Append; false (and counted) if full.
    pub fn push(&mut self, f: Frame) -> bool {
        if self.len >= N {
            self.dropped = self.dropped.saturating_add(1);
            return false;
        }
        if let Some(slot) = self.buf.get_mut((self.head + self.len) % N) {
            *slot = f;
        }
        self.len += 1;
        true
    }

    /// The oldest frame.
    pub fn front(&self) -> Option<&Frame> {
        if self.len == 0 {
            return None;
        }
        self.buf.get(self.head)
    }

    /// Take the oldest frame.
    pub fn pop(&mut self) -> Option<Frame> {
        let f = *self.front()?;
        self.head = (self.head + 1) % N;
        self.len -= 1;
        Some(f)
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Frames dropped because the queue was full.
    pub fn dropped(&self) -> u32 {
        self.dropped
    }
}

/// What came out of RX FIFO 0.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RxStats {
    /// Data frames with a standard id, queued for the node.
    pub frames: u32,
    /// Extended-id frames, dropped (the protocol has none; the filters
    /// reject them too).
    pub extended: u32,
    /// Remote frames, dropped.
    pub remote: u32,
    /// Reads that found the FIFO had overflowed (frames lost in hardware).
    pub fifo_overruns: u32,
    /// Frames lost because the queue was full.
    pub queue_full: u32,
}

/// Move every frame of RX FIFO 0 into `queue` (in order of arrival); the
/// number moved. Call it from the FDCAN's "RX FIFO 0 new message" interrupt
/// (after clearing the flag) or often enough that 3 frames never pile up.
pub fn drain_fifo0<I: Instance, M, const N: usize>(
    rx: &mut Rx<I, M, Fifo0>,
    queue: &mut Queue<N>,
    stats: &mut RxStats,
) -> usize {
    let mut moved = 0;
    loop {
        // the driver copies `len` bytes into the buffer: 64 always suffice
        let mut buf = [0u8; MAX_PAYLOAD];
        let info = match rx.receive(&mut buf) {
            Ok(ReceiveOverrun::NoOverrun(info)) => info,
            Ok(ReceiveOverrun::Overrun(info)) => {
                stats.fifo_overruns = stats.fifo_overruns.saturating_add(1);
                info
            }
            Err(nb::Error::WouldBlock) => return moved,
            Err(nb::Error::Other(never)) => match never {},
        };
        match rx_kind(&info) {
            RxKind::Data { id, len } => {
                let f = Frame::new(id, buf.get(..len).unwrap_or(&[]));
                if f.is_some_and(|f| queue.push(f)) {
                    stats.frames = stats.frames.saturating_add(1);
                    moved += 1;
                } else {
                    stats.queue_full = stats.queue_full.saturating_add(1);
                }
            }
            RxKind::Extended => stats.extended = stats.extended.saturating_add(1),
            RxKind::Remote => stats.remote = stats.remote.saturating_add(1),
        }
    }
}

/// Counters of a [`Station`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StationStats {
    /// Frames handed to the node.
    pub received: u32,
    /// Frames handed to the controller's TX queue.
    pub sent: u32,
    /// Node frames dropped: the software TX queue was full.
    pub tx_queue_full: u32,
    /// Node frames the controller cannot send as they are (an id above
    /// 0x7FF, a length that is no DLC): never happens with the kernel's codec.
    pub tx_refused: u32,
    /// Steps the node took at the deadline.
    pub deadline_polls: u32,
}

/// The node's side of the adapter: frames in, polls with the deadline,
/// frames out. Time is a free-running `u32` counter the caller reads (any
/// unit; it wraps); the deadline is that many counts after the tick's Sync.
#[derive(Debug, Clone)]
pub struct Station<const TX: usize> {
    tx: Queue<TX>,
    deadline: u32,
    sync_at: Option<u32>,
    stats: StationStats,
}

impl<const TX: usize> Station<TX> {
    /// A station whose node steps with what it has `deadline` counts after a
    /// tick's Sync.
    pub const fn new(deadline: u32) -> Self {
        Station {
            tx: Queue::new(),
            deadline,
            sync_at: None,
            stats: StationStats {
                received: 0,
                sent: 0,
                tx_queue_full: 0,
                tx_refused: 0,
                deadline_polls: 0,
            },
        }
    }

    pub fn stats(&self) -> StationStats {
        self.stats
    }

    /// Frames waiting for the controller.
    pub fn pending(&self) -> usize {
        self.tx.len()
    }

    /// Hand a received frame to the node at time `now`; a frame that starts
    /// a tick (a new Sync) starts the deadline's clock.
    #[allow(clippy::type_complexity)]
    pub fn receive<
        T: Real,
        const NX: usize,
        const NU: usize,
        const NB: usize,
        const NZ: usize,
        const NK: usize,
        const NH: usize,
    >(
        &mut self,
        node: &mut Node<'_, T, NX, NU, NB, NZ, NK, NH>,
        frame: &Frame,
        now: u32,
    ) -> RxEvent {
        let before = node.tick();
        let e = node.receive(u32::from(frame.id), frame.payload());
        self.stats.received = self.stats.received.saturating_add(1);
        if node.tick() != before {
            self.sync_at = Some(now);
        }
        e
    }

    /// Poll the node at time `now` (with the deadline once it has passed);
    /// its frames go into the TX queue. The step's output if one ran.
    pub fn poll<
        T: Real,
        const NX: usize,
        const NU: usize,
        const NB: usize,
        const NZ: usize,
        const NK: usize,
        const NH: usize,
    >(
        &mut self,
        node: &mut Node<'_, T, NX, NU, NB, NZ, NK, NH>,
        now: u32,
    ) -> Option<StepOutput<T, NX, NU>> {
        let late = self
            .sync_at
            .is_some_and(|t| now.wrapping_sub(t) >= self.deadline);
        let (queue, stats) = (&mut self.tx, &mut self.stats);
        let out = node.poll(late, &mut |id, payload| {
            let ok = tx_header(id, payload.len()).is_ok();
            match Frame::new(id, payload) {
                Some(f) if ok => {
                    if !queue.push(f) {
                        stats.tx_queue_full = stats.tx_queue_full.saturating_add(1);
                    }
                }
                _ => stats.tx_refused = stats.tx_refused.saturating_add(1),
            }
        });
        if out.is_some() && late {
            self.stats.deadline_polls = self.stats.deadline_polls.saturating_add(1);
        }
        out
    }

    /// Move queued frames into the controller's TX queue while it has a free
    /// slot (never into a full one: the driver would cancel a pending frame
    /// of lower priority to make room). The number moved.
    pub fn transmit<I: Instance, M: Transmit>(&mut self, tx: &mut Tx<I, M>) -> usize {
        let mut moved = 0;
        while !tx.tx_queue_is_full() {
            let Some(f) = self.tx.front() else { break };
            let Ok(header) = tx_header(f.id, f.payload().len()) else {
                // checked when queued; drop rather than block the queue
                self.tx.pop();
                self.stats.tx_refused = self.stats.tx_refused.saturating_add(1);
                continue;
            };
            match tx.transmit(header, f.payload()) {
                Ok(_) => {
                    self.tx.pop();
                    self.stats.sent = self.stats.sent.saturating_add(1);
                    moved += 1;
                }
                Err(nb::Error::WouldBlock) => break,
                Err(nb::Error::Other(never)) => match never {},
            }
        }
        moved
    }
}

/// Why a node cannot go on this controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SetupError {
    Filter(FilterError),
    Rate(RateError),
    Timing(TimingError),
}

impl core::fmt::Display for SetupError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SetupError::Filter(e) => e.fmt(f),
            SetupError::Rate(e) => e.fmt(f),
            SetupError::Timing(e) => e.fmt(f),
        }
    }
}

impl core::error::Error for SetupError {}

/// Everything the controller is configured with, derived from the tables.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BusSetup {
    pub filters: FilterSet,
    pub plan: RatePlan,
    pub timing: BusTiming,
}

/// The setup of `node` (of `plant`) on an FDCAN with kernel clock
/// `clock_hz`, its ticks' frames due within `budget_us` of the Sync.
pub fn bus_setup<
    T: Real,
    const NX: usize,
    const NU: usize,
    const NB: usize,
    const NZ: usize,
    const NK: usize,
    const NH: usize,
>(
    node: &Node<'_, T, NX, NU, NB, NZ, NK, NH>,
    plant: &PlantTable<'_, T>,
    clock_hz: u32,
    budget_us: u32,
) -> Result<BusSetup, SetupError> {
    let filters = FilterSet::from_accepts(|id| node.accepts(id)).map_err(SetupError::Filter)?;
    let plan = rates::choose_rates(plant, budget_us).map_err(SetupError::Rate)?;
    let timing = timing::bus_timing(clock_hz, plan.rates).map_err(SetupError::Timing)?;
    Ok(BusSetup {
        filters,
        plan,
        timing,
    })
}

/// Write `setup` into a controller in configuration mode: both bit timings,
/// CAN FD with bit-rate switch, automatic retransmission, the standard
/// filter elements (the last rejecting the rest) and an extended element
/// rejecting every extended id.
pub fn configure<I: Instance>(
    can: &mut FdCan<I, ConfigMode>,
    setup: &BusSetup,
) -> Result<(), SetupError> {
    let (nominal, data) = setup.timing.fdcan().map_err(SetupError::Timing)?;
    can.set_nominal_bit_timing(nominal);
    can.set_data_bit_timing(data);
    can.set_frame_transmit(FrameTransmissionConfig::AllowFdCanAndBRS);
    can.set_automatic_retransmit(true);
    can.set_standard_filters(&setup.filters.standard_filters());
    can.set_extended_filter(ExtendedFilterSlot::_0, filter::extended_reject_all());
    // has no lasting effect with fdcan 0.2.1 (into_normal writes the
    // default back); the filter elements above reject what matches none
    can.set_global_filter(GlobalFilter::reject_all());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn queue_is_a_ring() {
        let mut q = Queue::<3>::new();
        for id in 0..5u16 {
            let ok = q.push(Frame::new(id, &[id as u8; 3]).unwrap());
            assert_eq!(ok, id < 3);
        }
        assert_eq!((q.len(), q.dropped()), (3, 2));
        assert_eq!(q.pop().unwrap().id, 0);
        assert!(q.push(Frame::new(9, &[1; 64]).unwrap()));
        let ids: [u16; 3] = core::array::from_fn(|_| q.pop().unwrap().id);
        assert_eq!(ids, [1, 2, 9]);
        assert!(q.pop().is_none() && q.is_empty());
        assert!(Frame::new(1, &[0; 65]).is_none());
        assert_eq!(Frame::new(1, &[7; 12]).unwrap().payload(), &[7; 12]);
    }
}
