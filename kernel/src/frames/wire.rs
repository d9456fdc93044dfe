//! The frames on the wire: the bits of one frame as the codec sends it, and
//! the frames of each kind of tick of the protocol (docs/frames.md), in the
//! order they are queued.
//!
//! The one home of these counts: the board adapter chooses its bit rates
//! from them (`dswmpc_fdcan::timing::choose_rates`) and the simulator's
//! `busload` adds the response-time analysis on top of them.
//!
//! Bit counts are worst-case with bit stuffing, after Davis, Burns, Bril and
//! Lukkien, "Controller Area Network (CAN) schedulability analysis: Refuted,
//! revisited and revised", Real-Time Systems 35(3):239-272, 2007 (classic
//! CAN), and ISO 11898-1:2015 (CAN FD).

use super::{Dims, FrameKind, CLASSIC_PAYLOAD};
use crate::tables::PlantTable;

/// The bit rates of a bus, bit/s: the nominal (arbitration) rate and the
/// CAN FD data rate (classic frames use only the first).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BitRates {
    pub nominal: u32,
    pub data: u32,
}

impl BitRates {
    /// 500 kbit/s arbitration, 2 Mbit/s data.
    pub const FD_500K_2M: BitRates = BitRates {
        nominal: 500_000,
        data: 2_000_000,
    };
    /// 1 Mbit/s arbitration, 5 Mbit/s data.
    pub const FD_1M_5M: BitRates = BitRates {
        nominal: 1_000_000,
        data: 5_000_000,
    };
    /// One bit at the nominal rate, ns (rounded up).
    pub const fn nominal_bit_ns(self) -> u64 {
        bits_ns(1, self.nominal)
    }
}

/// `bits` at `rate` bit/s, ns (rounded up). A zero rate carries no bit in
/// any time: a quarter of `u64::MAX`, so that sums of such figures saturate
/// well before they overflow.
const fn bits_ns(bits: u64, rate: u32) -> u64 {
    if bits == 0 {
        return 0;
    }
    if rate == 0 {
        return u64::MAX / 4;
    }
    bits.saturating_mul(1_000_000_000).div_ceil(rate as u64)
}

/// Bit times of the error frame and the recovery after an error, in nominal
/// bits: the error flag (6), its superposition by other nodes (up to 6
/// more), the error delimiter (8) and the intermission (3), rounded up to
/// the 31 of Tindell and Burns' error model, which Davis et al. (2007) keep.
pub const ERROR_FRAME_BITS: u64 = 31;

/// The bits of one frame on the wire, by bit rate, with the worst-case
/// number of (dynamic) stuff bits apart. Fixed stuff bits of the CAN FD CRC
/// field are part of `data`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameBits {
    /// Bits at the nominal rate, without stuff bits.
    pub nominal: u32,
    /// Bits at the data rate (0 for classic CAN), without dynamic stuff bits.
    pub data: u32,
    /// Worst-case stuff bits at the nominal rate.
    pub nominal_stuff: u32,
    /// Worst-case stuff bits at the data rate.
    pub data_stuff: u32,
}

impl FrameBits {
    /// A classic CAN frame with an 11-bit id and `len` <= 8 data bytes, as in
    /// Davis et al. (2007), the transmission time of their system model:
    /// C = (g + 8 s + 13 + floor((g + 8 s - 1) / 4)) bit times with g = 34.
    /// The g + 8 s stuffable bits are SOF, id (11), RTR, IDE, r0, DLC (4),
    /// the data and the CRC (15); the 13 unstuffed ones the CRC delimiter,
    /// ACK slot and delimiter, EOF (7) and the 3-bit interframe space. After
    /// the first 5 bits every 4 can need a stuff bit, hence floor((n - 1) / 4)
    /// for n stuffable bits: for 8 bytes 111 + 24 = 135 bits, the paper's
    /// 55 + 10 s.
    pub const fn classic(len: usize) -> FrameBits {
        // `len` is at most 64 in use: the saturating operations only keep
        // the function total
        let stuffable = (len as u32).saturating_mul(8).saturating_add(34);
        FrameBits {
            nominal: stuffable.saturating_add(13),
            data: 0,
            nominal_stuff: stuffable.saturating_sub(1) / 4,
            data_stuff: 0,
        }
    }

    /// A CAN FD frame in the base format (11-bit id) with bit rate switching
    /// and `len` data bytes, as ISO 11898-1:2015 lays out the FD base frame
    /// format:
    ///
    /// - at the nominal rate: SOF, id (11), RRS, IDE, FDF, res, BRS (17
    ///   bits; the rate switches at BRS's sample point), and after the CRC
    ///   delimiter ACK slot, ACK delimiter, EOF (7) and the 3-bit
    ///   intermission (12 bits);
    /// - at the data rate: ESI, DLC (4), the data, the stuff count (3-bit
    ///   Gray code and a parity bit), the CRC (17 bits for up to 16 data
    ///   bytes, 21 above) and the CRC delimiter (the rate switches back at its
    ///   sample point), whole bits counted where the switch falls inside one;
    /// - fixed stuff bits in the CRC field: one before the stuff count and
    ///   one after every 4 bits of stuff count and CRC, ceil((4 + crc) / 4):
    ///   6 for CRC-17, 7 for CRC-21 (always sent, so counted in `data`);
    /// - dynamic stuff bits from SOF to the end of the data (n = 22 + 8 len
    ///   bits): at most floor((n - 1) / 4), as for classic CAN, of which at
    ///   most floor((17 - 1) / 4) = 4 fall in the 17 bits at the nominal
    ///   rate. Counting 4 at the nominal rate and the rest at the data rate
    ///   bounds the time from above whatever the bits.
    pub const fn fd(len: usize) -> FrameBits {
        let data_bits = (len as u32).saturating_mul(8);
        // the CRC and its fixed stuff bits, ceil((4 + crc) / 4)
        let (crc, fixed_stuff): (u32, u32) = if len <= 16 { (17, 6) } else { (21, 7) };
        let dynamic = data_bits.saturating_add(22 - 1) / 4;
        FrameBits {
            nominal: 17 + 12,
            // ESI, DLC, data, stuff count, CRC, CRC delimiter, fixed stuff bits
            data: data_bits
                .saturating_add(10)
                .saturating_add(crc)
                .saturating_add(fixed_stuff),
            nominal_stuff: 4,
            data_stuff: dynamic.saturating_sub(4),
        }
    }

    /// The bits of a frame of `len` bytes as the codec sends it: classic CAN
    /// up to 8 bytes (CRC-8 payloads), CAN FD with BRS above.
    pub const fn of(len: usize) -> FrameBits {
        if len <= CLASSIC_PAYLOAD {
            FrameBits::classic(len)
        } else {
            FrameBits::fd(len)
        }
    }

    /// All bits without dynamic stuffing.
    pub const fn min_bits(&self) -> u64 {
        (self.nominal as u64).saturating_add(self.data as u64)
    }
    /// All bits with worst-case stuffing.
    pub const fn max_bits(&self) -> u64 {
        self.min_bits()
            .saturating_add(self.nominal_stuff as u64)
            .saturating_add(self.data_stuff as u64)
    }
    /// Time on the bus without dynamic stuffing at `r`, ns.
    pub const fn min_ns(&self, r: BitRates) -> u64 {
        bits_ns(self.nominal as u64, r.nominal).saturating_add(bits_ns(self.data as u64, r.data))
    }
    /// Time on the bus with worst-case stuffing at `r`, ns.
    pub const fn max_ns(&self, r: BitRates) -> u64 {
        let nominal = (self.nominal as u64).saturating_add(self.nominal_stuff as u64);
        let data = (self.data as u64).saturating_add(self.data_stuff as u64);
        bits_ns(nominal, r.nominal).saturating_add(bits_ns(data, r.data))
    }

    /// `count` frames of these bits.
    const fn times(self, count: u32) -> FrameBits {
        FrameBits {
            nominal: self.nominal.saturating_mul(count),
            data: self.data.saturating_mul(count),
            nominal_stuff: self.nominal_stuff.saturating_mul(count),
            data_stuff: self.data_stuff.saturating_mul(count),
        }
    }

    /// The bits of both, frame after frame.
    const fn plus(self, other: FrameBits) -> FrameBits {
        FrameBits {
            nominal: self.nominal.saturating_add(other.nominal),
            data: self.data.saturating_add(other.data),
            nominal_stuff: self.nominal_stuff.saturating_add(other.nominal_stuff),
            data_stuff: self.data_stuff.saturating_add(other.data_stuff),
        }
    }
}

/// The ticks of the protocol (docs/frames.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TickKind {
    /// Sync, and per subsystem Measurement, Actuation, Reference, Heartbeat.
    Steady,
    /// A steady tick and one Replan per subsystem (its re-plan's y(0)).
    Switch,
    /// A steady tick and the coordinator's N start-up References per subsystem.
    Start,
    /// The worst tick after a single fault (docs/notes.md, "Single faults"):
    /// the tick after a lost Sync of a switch, which carries the Recovery
    /// frame, the whole re-plan (every Replan, finished late) and every
    /// subsystem's Reference sent again besides a steady tick.
    Recovery,
    /// The tick after a node restarted away from a switch (docs/notes.md,
    /// "A restarted node"): the Recovery frame and the windows the plant
    /// sends the node, its own N - 1 entries and N of each potential
    /// neighbour's, as References, for the node with the most, besides a
    /// steady tick.
    Rejoin,
}

impl TickKind {
    pub const ALL: [TickKind; 5] = [
        TickKind::Steady,
        TickKind::Switch,
        TickKind::Start,
        TickKind::Recovery,
        TickKind::Rejoin,
    ];
    pub const fn name(self) -> &'static str {
        match self {
            TickKind::Steady => "steady",
            TickKind::Switch => "switch",
            TickKind::Start => "start",
            TickKind::Recovery => "recovery",
            TickKind::Rejoin => "rejoin",
        }
    }
}

/// What the tick counts need of a plant: its nodes' dimensions, the horizon
/// and who listens to whom.
pub trait WirePlant {
    /// Subsystems (nodes) on the bus.
    fn nodes(&self) -> usize;
    /// Node `i`'s dimensions (`i < nodes()`).
    fn dims(&self, i: usize) -> Dims;
    /// The horizon N (start-up References per node).
    fn horizon(&self) -> usize;
    /// Node `i` receives node `j`'s Reference and Replan frames (`j` is a
    /// potential neighbour of `i`).
    fn listens(&self, i: usize, j: usize) -> bool;
}

impl<T> WirePlant for PlantTable<'_, T> {
    fn nodes(&self) -> usize {
        self.subsystems.len()
    }
    fn dims(&self, i: usize) -> Dims {
        self.subsystems
            .get(i)
            .map_or(Dims { nx: 0, nu: 0 }, |s| Dims { nx: s.nx, nu: s.nu })
    }
    fn horizon(&self) -> usize {
        self.horizon
    }
    fn listens(&self, i: usize, j: usize) -> bool {
        self.subsystems
            .get(i)
            .is_some_and(|s| s.potential_neighbors.iter().any(|&p| usize::from(p) == j))
    }
}

/// One frame a tick puts on the bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TxFrame {
    pub kind: FrameKind,
    pub id: u16,
    /// Payload bytes (the codec's length).
    pub len: usize,
}

/// A frame of a subsystem the bus cannot carry: its layout does not fit a
/// 64-byte payload, or its node index has no id.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UnsendableFrame {
    pub subsystem: usize,
    pub kind: FrameKind,
}

/// Node `i`'s frame of `kind`. Not inlined, nor are the helpers below: with
/// `kind` a constant at each call, every call would get its own copy of the
/// layout code, and these run at set-up only.
#[inline(never)]
fn frame(plant: &dyn WirePlant, kind: FrameKind, i: usize) -> Result<TxFrame, UnsendableFrame> {
    let err = UnsendableFrame { subsystem: i, kind };
    let node = u8::try_from(i).map_err(|_| err)?;
    let dims = match kind {
        FrameKind::Sync | FrameKind::Recovery => Dims { nx: 0, nu: 0 },
        _ => plant.dims(i),
    };
    Ok(TxFrame {
        kind,
        id: kind.id(node).map_err(|_| err)?,
        len: kind.layout(dims).map_err(|_| err)?.len,
    })
}

/// Where [`queue`] puts a tick's frames: a frame and how many times in a row.
type Emit<'e> = &'e mut dyn FnMut(TxFrame, usize);

/// `rounds` rounds of every node's frame of `kind`.
#[inline(never)]
fn per_node(
    plant: &dyn WirePlant,
    kind: FrameKind,
    rounds: usize,
    emit: Emit<'_>,
) -> Result<(), UnsendableFrame> {
    for _ in 0..rounds {
        for i in 0..plant.nodes() {
            emit(frame(plant, kind, i)?, 1);
        }
    }
    Ok(())
}

/// The windows the plant sends a rejoining node `i`: its own N - 1
/// entries, then N of each node it listens to, as References.
fn windows(plant: &dyn WirePlant, i: usize, emit: Emit<'_>) -> Result<(), UnsendableFrame> {
    let n = plant.horizon();
    emit(frame(plant, FrameKind::Reference, i)?, n.saturating_sub(1));
    for j in 0..plant.nodes() {
        if plant.listens(i, j) {
            emit(frame(plant, FrameKind::Reference, j)?, n);
        }
    }
    Ok(())
}

/// The windows of the rejoining node with the most bytes of them (the last
/// of equals).
fn rejoin_windows(plant: &dyn WirePlant, emit: Emit<'_>) -> Result<(), UnsendableFrame> {
    let mut worst: Option<(usize, usize)> = None;
    for i in 0..plant.nodes() {
        let mut bytes = 0usize;
        windows(plant, i, &mut |f, count| {
            bytes = bytes.saturating_add(f.len.saturating_mul(count));
        })?;
        if worst.is_none_or(|(_, b)| bytes >= b) {
            worst = Some((i, bytes));
        }
    }
    match worst {
        Some((i, _)) => windows(plant, i, emit),
        None => Ok(()),
    }
}

/// How many rounds of every node's frame a tick queues: one, or N.
#[derive(Clone, Copy)]
enum Rounds {
    One,
    Horizon,
}

/// The per-node frames of each tick after its Sync, Recovery and rejoin
/// windows, in queue order.
const fn per_node_frames(tick: TickKind) -> &'static [(FrameKind, Rounds)] {
    use FrameKind::*;
    use Rounds::*;
    match tick {
        TickKind::Steady | TickKind::Rejoin => &[
            (Measurement, One),
            (Actuation, One),
            (Reference, One),
            (Heartbeat, One),
        ],
        TickKind::Switch => &[
            (Measurement, One),
            (Replan, One),
            (Actuation, One),
            (Reference, One),
            (Heartbeat, One),
        ],
        TickKind::Start => &[
            (Reference, Horizon),
            (Measurement, One),
            (Actuation, One),
            (Reference, One),
            (Heartbeat, One),
        ],
        TickKind::Recovery => &[
            (Measurement, One),
            (Replan, One),
            (Reference, One),
            (Actuation, One),
            (Reference, One),
            (Heartbeat, One),
        ],
    }
}

/// The frames of one tick, in queue order (one copy of the code for every
/// plant type and tick).
#[inline(never)]
fn queue(plant: &dyn WirePlant, tick: TickKind, emit: Emit<'_>) -> Result<(), UnsendableFrame> {
    emit(frame(plant, FrameKind::Sync, 0)?, 1);
    if matches!(tick, TickKind::Recovery | TickKind::Rejoin) {
        emit(frame(plant, FrameKind::Recovery, 0)?, 1);
    }
    if tick == TickKind::Rejoin {
        rejoin_windows(plant, emit)?;
    }
    for &(kind, rounds) in per_node_frames(tick) {
        let rounds = match rounds {
            Rounds::One => 1,
            Rounds::Horizon => plant.horizon(),
        };
        per_node(plant, kind, rounds, emit)?;
    }
    Ok(())
}

/// Every frame of one tick of `tick`'s kind, in the order they are queued
/// (which the response-time analysis needs: frames of one id leave their
/// sender's queue in order).
pub fn tick_frames<P: WirePlant>(
    plant: &P,
    tick: TickKind,
    mut emit: impl FnMut(TxFrame),
) -> Result<(), UnsendableFrame> {
    queue(plant, tick, &mut |f, count| {
        for _ in 0..count {
            emit(f);
        }
    })
}

/// The totals of one tick's frames on one bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TickSum {
    pub kind: TickKind,
    pub frames: usize,
    pub payload_bytes: usize,
    /// The bits of all frames, by rate, with the worst-case stuff bits apart.
    pub bits: FrameBits,
}

impl TickSum {
    pub const fn empty(kind: TickKind) -> TickSum {
        TickSum {
            kind,
            frames: 0,
            payload_bytes: 0,
            bits: FrameBits {
                nominal: 0,
                data: 0,
                nominal_stuff: 0,
                data_stuff: 0,
            },
        }
    }

    /// Adds `count` frames of `len` payload bytes.
    pub fn add(&mut self, len: usize, count: usize) {
        let n = u32::try_from(count).unwrap_or(u32::MAX);
        self.frames = self.frames.saturating_add(count);
        self.payload_bytes = self.payload_bytes.saturating_add(len.saturating_mul(count));
        self.bits = self.bits.plus(FrameBits::of(len).times(n));
    }

    /// All bits without dynamic stuffing.
    pub const fn bits_min(&self) -> u64 {
        self.bits.min_bits()
    }
    /// All bits with worst-case stuffing.
    pub const fn bits_max(&self) -> u64 {
        self.bits.max_bits()
    }
    /// Time on the bus without dynamic stuffing at `r`, ns (rounded up once:
    /// the frames follow each other on the wire).
    pub const fn ns_min(&self, r: BitRates) -> u64 {
        self.bits.min_ns(r)
    }
    /// Time on the bus with worst-case stuffing at `r`, ns.
    #[inline(never)]
    pub const fn ns_max(&self, r: BitRates) -> u64 {
        self.bits.max_ns(r)
    }
}

/// The totals of one tick of `tick`'s kind for `plant`, every frame as the
/// codec sends it ([`FrameBits::of`]).
pub fn tick_sum<P: WirePlant>(plant: &P, tick: TickKind) -> Result<TickSum, UnsendableFrame> {
    let mut sum = TickSum::empty(tick);
    queue(plant, tick, &mut |f, count| sum.add(f.len, count))?;
    Ok(sum)
}
