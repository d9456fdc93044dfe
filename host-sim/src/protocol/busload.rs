//! `dswmpc-sim busload SPEC [SPEC...] [--ring M]`: the load one control period
//! of the protocol of docs/frames.md puts on the bus, and the worst-case
//! response time of its lowest-priority frame.
//!
//! One tick: Sync, M Measurements, M Actuations, M References, M Heartbeats.
//! A switch tick adds N rounds of M Replan frames, the start tick the
//! coordinator's M N start-plan References. Payload lengths come from the
//! kernel's codec (`FrameKind::layout`); the frame bit counts from the CAN
//! frame formats below, with worst-case bit stuffing; the response time from
//! the revised CAN schedulability analysis of Davis, Burns, Bril and Lukkien,
//! "Controller Area Network (CAN) schedulability analysis: Refuted,
//! revisited and revised", Real-Time Systems 35(3):239-272, 2007.

use super::BusPlant;
use crate::app::AppError;
use dswmpc_kernel::frames::{Dims, FrameKind, CLASSIC_PAYLOAD};
use std::fmt::Write;
use std::path::PathBuf;

/// Nominal (arbitration) bit time at 500 kbit/s, ns.
pub const NOMINAL_BIT_NS: u64 = 2_000;
/// Data-phase bit time of CAN FD at 2 Mbit/s (with BRS), ns.
pub const DATA_BIT_NS: u64 = 500;

/// The bit times of a bus, ns: the nominal (arbitration) rate and the CAN FD
/// data rate (classic frames use only the first).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rates {
    pub nominal_ns: u64,
    pub data_ns: u64,
}

impl Rates {
    /// 500 kbit/s arbitration, 2 Mbit/s data: the figures of the README.
    pub const FD_500K_2M: Rates = Rates {
        nominal_ns: NOMINAL_BIT_NS,
        data_ns: DATA_BIT_NS,
    };
    /// 1 Mbit/s arbitration, 5 Mbit/s data.
    pub const FD_1M_5M: Rates = Rates {
        nominal_ns: 1_000,
        data_ns: 200,
    };
    pub fn name(self) -> String {
        let rate = |ns: u64| match 1_000_000_000 / ns {
            r if r % 1_000_000 == 0 => format!("{}M", r / 1_000_000),
            r => format!("{}k", r / 1_000),
        };
        format!("{}/{}", rate(self.nominal_ns), rate(self.data_ns))
    }
}

/// Bit times of the error frame and the recovery after an error, in nominal
/// bits: the error flag (6), its superposition by other nodes (up to 6
/// more), the error delimiter (8) and the intermission (3), rounded up to
/// the 31 of Tindell and Burns' error model, which Davis et al. (2007) keep:
/// each error costs E = 31 tau_bit plus the retransmission of the longest
/// frame of equal or higher priority.
pub const ERROR_FRAME_BITS: u64 = 31;

/// The bits of one frame on the wire, by bit rate, with the worst-case
/// number of (dynamic) stuff bits apart. Fixed stuff bits of the CAN FD CRC
/// field are part of `data`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameBits {
    /// Bits at the nominal rate, without stuff bits.
    pub nominal: u64,
    /// Bits at the data rate (0 for classic CAN), without dynamic stuff bits.
    pub data: u64,
    /// Worst-case stuff bits at the nominal rate.
    pub nominal_stuff: u64,
    /// Worst-case stuff bits at the data rate.
    pub data_stuff: u64,
}

impl FrameBits {
    /// All bits without dynamic stuffing.
    pub fn min_bits(&self) -> u64 {
        self.nominal + self.data
    }
    /// All bits with worst-case stuffing.
    pub fn max_bits(&self) -> u64 {
        self.min_bits() + self.nominal_stuff + self.data_stuff
    }
    /// Time on the bus without dynamic stuffing, ns.
    pub fn min_ns(&self) -> u64 {
        self.nominal * NOMINAL_BIT_NS + self.data * DATA_BIT_NS
    }
    /// Time on the bus with worst-case stuffing, ns.
    pub fn max_ns(&self) -> u64 {
        self.max_ns_at(Rates::FD_500K_2M)
    }
    /// Time on the bus with worst-case stuffing at `r`, ns.
    pub fn max_ns_at(&self, r: Rates) -> u64 {
        (self.nominal + self.nominal_stuff) * r.nominal_ns
            + (self.data + self.data_stuff) * r.data_ns
    }
    /// Time on the bus without dynamic stuffing at `r`, ns.
    pub fn min_ns_at(&self, r: Rates) -> u64 {
        self.nominal * r.nominal_ns + self.data * r.data_ns
    }
}

/// A classic CAN frame with an 11-bit id and `len` <= 8 data bytes, as in
/// Davis et al. (2007), the transmission time of their system model: C = (g + 8 s + 13 + floor((g + 8 s - 1) / 4))
/// bit times with g = 34. The g + 8 s stuffable bits are SOF, id (11), RTR,
/// IDE, r0, DLC (4), the data and the CRC (15); the 13 unstuffed ones the CRC
/// delimiter, ACK slot and delimiter, EOF (7) and the 3-bit interframe space.
/// After the first 5 bits every 4 can need a stuff bit, hence
/// floor((n - 1) / 4) for n stuffable bits: for 8 bytes 111 + 24 = 135 bits,
/// the paper's 55 + 10 s.
pub fn classic_bits(len: usize) -> FrameBits {
    let stuffable = 34 + 8 * len as u64;
    FrameBits {
        nominal: stuffable + 13,
        data: 0,
        nominal_stuff: (stuffable - 1) / 4,
        data_stuff: 0,
    }
}

/// A CAN FD frame in the base format (11-bit id) with bit rate switching and
/// `len` data bytes, as ISO 11898-1:2015 lays out the FD base frame format:
///
/// - at the nominal rate: SOF, id (11), RRS, IDE, FDF, res, BRS (17 bits;
///   the rate switches at BRS's sample point), and after the CRC delimiter
///   ACK slot, ACK delimiter, EOF (7) and the 3-bit intermission (12 bits);
/// - at the data rate: ESI, DLC (4), the data, the stuff count (3-bit Gray
///   code and a parity bit), the CRC (17 bits for up to 16 data bytes, 21
///   above) and the CRC delimiter (the rate switches back at its sample
///   point), whole bits counted where the switch falls inside one;
/// - fixed stuff bits in the CRC field: one before the stuff count and one
///   after every 4 bits of stuff count and CRC, ceil((4 + crc) / 4): 6 for
///   CRC-17, 7 for CRC-21 (always sent, so counted in `data`);
/// - dynamic stuff bits from SOF to the end of the data (n = 22 + 8 len
///   bits): at most floor((n - 1) / 4), as for classic CAN, of which at most
///   floor((17 - 1) / 4) = 4 fall in the 17 bits at the nominal rate. Counting
///   4 at the nominal rate and the rest at the data rate bounds the time from
///   above whatever the bits.
pub fn fd_bits(len: usize) -> FrameBits {
    let crc: u64 = if len <= 16 { 17 } else { 21 };
    let fixed_stuff = (4 + crc).div_ceil(4);
    let dynamic = (22 + 8 * len as u64 - 1) / 4;
    FrameBits {
        nominal: 17 + 12,
        data: 1 + 4 + 8 * len as u64 + 4 + crc + 1 + fixed_stuff,
        nominal_stuff: 4,
        data_stuff: dynamic - 4,
    }
}

/// The bits of a frame of `len` bytes as the codec sends it: classic CAN up
/// to 8 bytes (CRC-8 payloads), CAN FD with BRS above.
pub fn frame_bits(len: usize) -> FrameBits {
    if len <= CLASSIC_PAYLOAD {
        classic_bits(len)
    } else {
        fd_bits(len)
    }
}

/// A frame for the response-time analysis: priority (the CAN id; lower wins
/// arbitration, equal ids leave one sender's queue in order), worst-case
/// transmission time and period, ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RtaFrame {
    pub id: u32,
    pub c_ns: u64,
    pub period_ns: u64,
}

/// The worst-case response time of `frames[m]` by the revised analysis of
/// Davis et al. (2007) (no queuing jitter, J = 0): blocking
/// B = the longest lower-priority frame (none for the lowest); the busy
/// period t = B + sum over hep(m) of ceil(t / T_k) C_k; Q = ceil(t / T_m)
/// instances; for each q < Q the queuing delay
/// w(q) = B + q C_m + sum over hp(m) of ceil((w + tau_bit) / T_k) C_k and
/// R(q) = w(q) - q T_m + C_m; R = max over q. `None` if the busy period does
/// not end (utilisation >= 1) within 10,000 periods.
pub fn response_time(frames: &[RtaFrame], m: usize, tau_bit_ns: u64) -> Option<u64> {
    response_time_with_errors(frames, m, tau_bit_ns, 0)
}

/// [`response_time`] with a burst of `errors` bus errors during the busy
/// period: the error term of Davis et al. (2007, Section 6), E = errors x
/// (31 tau_bit + the longest C of hep(m)), added to the busy period and to
/// every queuing delay (each error destroys the frame on the bus, which is
/// then sent again, and the error frame takes 31 bit times at most).
pub fn response_time_with_errors(
    frames: &[RtaFrame],
    m: usize,
    tau_bit_ns: u64,
    errors: u64,
) -> Option<u64> {
    let me = *frames.get(m)?;
    // frames of equal id ahead of m in its sender's queue interfere, later ones do not block
    let hp: Vec<RtaFrame> = frames
        .iter()
        .enumerate()
        .filter(|&(k, f)| f.id < me.id || (f.id == me.id && k < m))
        .map(|(_, f)| *f)
        .collect();
    let blocking = frames
        .iter()
        .filter(|f| f.id > me.id)
        .map(|f| f.c_ns)
        .max()
        .unwrap_or(0);
    let longest_hep = hp
        .iter()
        .map(|f| f.c_ns)
        .chain([me.c_ns])
        .max()
        .unwrap_or(0);
    let error_ns = errors.saturating_mul(ERROR_FRAME_BITS * tau_bit_ns + longest_hep);
    let limit = me.period_ns.saturating_mul(10_000);
    let fixed_point = |start: u64, f: &dyn Fn(u64) -> u64| -> Option<u64> {
        let mut w = start;
        loop {
            let next = f(w);
            if next == w {
                return Some(w);
            }
            if next > limit {
                return None;
            }
            w = next;
        }
    };
    let interference = |w: u64, set: &[RtaFrame]| -> u64 {
        set.iter().map(|f| w.div_ceil(f.period_ns) * f.c_ns).sum()
    };
    let busy = fixed_point(me.c_ns, &|t| {
        blocking + error_ns + interference(t, &hp) + t.div_ceil(me.period_ns) * me.c_ns
    })?;
    let instances = busy.div_ceil(me.period_ns).max(1);
    let mut worst = 0;
    for q in 0..instances {
        let w = fixed_point(blocking + error_ns + q * me.c_ns, &|w| {
            blocking + error_ns + q * me.c_ns + interference(w + tau_bit_ns, &hp)
        })?;
        worst = worst.max((w + me.c_ns).saturating_sub(q * me.period_ns));
    }
    Some(worst)
}

/// The ticks of the protocol.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TickKind {
    /// Sync, M Measurements, M Actuations, M References, M Heartbeats.
    Steady,
    /// A steady tick and N rounds of M Replan frames.
    Switch,
    /// A steady tick and the coordinator's M N start-plan References.
    Start,
    /// The worst tick after a single fault (docs/notes.md, "Single
    /// faults"): the tick after a lost Sync of a switch, which carries the
    /// Recovery frame, the whole re-plan (N rounds of M Replan frames,
    /// finished late) and M References sent again besides a steady tick.
    Recovery,
    /// The tick after a node restarted away from a switch (docs/notes.md,
    /// "A restarted node"): the Recovery frame and the windows the plant
    /// sends the node, its own N - 1 entries and N of each potential
    /// neighbour's, as References, for the node with the most, besides a
    /// steady tick. Frame for frame it is no longer than the recovery tick
    /// (the test `the_rejoin_tick_is_within_the_recovery_tick`), so the
    /// board's timing plan, which has the recovery tick, covers it.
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
    pub fn name(self) -> &'static str {
        match self {
            TickKind::Steady => "steady",
            TickKind::Switch => "switch",
            TickKind::Start => "start",
            TickKind::Recovery => "recovery",
            TickKind::Rejoin => "rejoin",
        }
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

/// Every frame of one tick of `tick`'s kind, in the order they are queued.
pub fn tick_frames(plant: &BusPlant, tick: TickKind) -> Vec<TxFrame> {
    let m = plant.dims.len();
    let frame = |kind: FrameKind, i: usize| -> Option<TxFrame> {
        let dims = plant.dims.get(i).copied().unwrap_or(Dims { nx: 0, nu: 0 });
        Some(TxFrame {
            kind,
            id: kind.id(u8::try_from(i).ok()?).ok()?,
            len: kind.layout(dims).ok()?.len,
        })
    };
    let mut out: Vec<TxFrame> = frame(FrameKind::Sync, 0).into_iter().collect();
    let per_node = |kind: FrameKind, rounds: usize| {
        (0..rounds).flat_map(move |_| (0..m).filter_map(move |i| frame(kind, i)))
    };
    if matches!(tick, TickKind::Recovery | TickKind::Rejoin) {
        out.extend(frame(FrameKind::Recovery, 0));
    }
    if tick == TickKind::Rejoin {
        // node i listens to j when i is among j's subscribers
        let listens = |i: usize| {
            (0..m).filter(move |&j| plant.subscribers.get(j).is_some_and(|s| s.contains(&i)))
        };
        let windows = |i: usize| -> Vec<TxFrame> {
            let own = (1..plant.horizon).filter_map(|_| frame(FrameKind::Reference, i));
            let theirs = listens(i).flat_map(|j| {
                (0..plant.horizon).filter_map(move |_| frame(FrameKind::Reference, j))
            });
            own.chain(theirs).collect()
        };
        let bytes = |v: &Vec<TxFrame>| v.iter().map(|f| f.len).sum::<usize>();
        let worst = (0..m).map(windows).max_by_key(bytes).unwrap_or_default();
        out.extend(worst);
    }
    if tick == TickKind::Start {
        out.extend(per_node(FrameKind::Reference, plant.horizon));
    }
    out.extend(per_node(FrameKind::Measurement, 1));
    if matches!(tick, TickKind::Switch | TickKind::Recovery) {
        out.extend(per_node(FrameKind::Replan, plant.horizon));
    }
    if tick == TickKind::Recovery {
        out.extend(per_node(FrameKind::Reference, 1));
    }
    for kind in [
        FrameKind::Actuation,
        FrameKind::Reference,
        FrameKind::Heartbeat,
    ] {
        out.extend(per_node(kind, 1));
    }
    out
}

/// A tick's frames as the analysis sees them: the codec's frames (FD), or
/// every frame over 8 bytes split into ceil(len / 8) classic frames of the
/// same id (classic CAN only; a hypothetical: the codec has no segmentation,
/// and a real one would add a header to each segment, so these figures are
/// a lower bound for a classic-only bus).
fn wire_frames(frames: &[TxFrame], classic_only: bool) -> Vec<(u16, FrameBits)> {
    let mut out = Vec::new();
    for f in frames {
        if classic_only && f.len > CLASSIC_PAYLOAD {
            let mut left = f.len;
            while left > 0 {
                let n = left.min(CLASSIC_PAYLOAD);
                out.push((f.id, classic_bits(n)));
                left -= n;
            }
        } else if classic_only {
            out.push((f.id, classic_bits(f.len)));
        } else {
            out.push((f.id, frame_bits(f.len)));
        }
    }
    out
}

/// The figures of one tick on one bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TickLoad {
    pub frames: usize,
    pub payload_bytes: usize,
    pub bits_min: u64,
    pub bits_max: u64,
    pub ns_min: u64,
    pub ns_max: u64,
    /// Worst-case response time of the lowest-priority frame, ns (`None`: unbounded).
    pub lowest_response_ns: Option<u64>,
    /// The largest burst of bus errors during the tick after which every
    /// frame still meets the deadline (the period): `None` if even an
    /// error-free tick does not (`MAX_ERRORS` at most is searched).
    pub errors_survived: Option<u64>,
}

/// The largest error burst [`TickLoad::errors_survived`] looks for.
pub const MAX_ERRORS: u64 = 1_000;

/// The load of one tick of `tick`'s kind with period `period_ns`, on CAN FD
/// at 500 kbit/s / 2 Mbit/s or on classic CAN at 500 kbit/s.
pub fn tick_load(plant: &BusPlant, tick: TickKind, classic_only: bool, period_ns: u64) -> TickLoad {
    tick_load_at(plant, tick, classic_only, Rates::FD_500K_2M, period_ns)
}

/// [`tick_load`] at the bit rates `rates` (classic CAN at its nominal rate).
pub fn tick_load_at(
    plant: &BusPlant,
    tick: TickKind,
    classic_only: bool,
    rates: Rates,
    period_ns: u64,
) -> TickLoad {
    let frames = tick_frames(plant, tick);
    let wire = wire_frames(&frames, classic_only);
    let rta: Vec<RtaFrame> = wire
        .iter()
        .map(|(id, b)| RtaFrame {
            id: u32::from(*id),
            c_ns: b.max_ns_at(rates),
            period_ns,
        })
        .collect();
    // the lowest priority: the highest id, the last queued of it
    let lowest = (0..rta.len()).max_by_key(|&k| (rta[k].id, k));
    let tau = rates.nominal_ns;
    let meets = |errors: u64| {
        lowest.is_some_and(|m| {
            response_time_with_errors(&rta, m, tau, errors).is_some_and(|r| r <= period_ns)
        })
    };
    // R grows with the burst: bisect the largest burst that meets the deadline
    let errors_survived = meets(0).then(|| {
        let (mut ok, mut bad) = (0u64, MAX_ERRORS + 1);
        while bad - ok > 1 {
            let mid = ok + (bad - ok) / 2;
            if meets(mid) {
                ok = mid;
            } else {
                bad = mid;
            }
        }
        ok
    });
    TickLoad {
        frames: wire.len(),
        payload_bytes: frames.iter().map(|f| f.len).sum(),
        bits_min: wire.iter().map(|(_, b)| b.min_bits()).sum(),
        bits_max: wire.iter().map(|(_, b)| b.max_bits()).sum(),
        ns_min: wire.iter().map(|(_, b)| b.min_ns_at(rates)).sum(),
        ns_max: wire.iter().map(|(_, b)| b.max_ns_at(rates)).sum(),
        lowest_response_ns: lowest.and_then(|m| response_time(&rta, m, tau)),
        errors_survived,
    }
}

/// What to measure.
#[derive(Debug, Clone, PartialEq)]
pub struct BusloadOptions {
    pub specs: Vec<PathBuf>,
    /// Generated rings of these sizes (`dswmpc_codegen::spec::generate::ring_spec`).
    pub rings: Vec<usize>,
    /// The control period, ms (default 10: the spec has no sampling period).
    pub period_ms: Option<f64>,
}

/// The report of every spec and ring, as plain tables.
pub fn busload_command(o: &BusloadOptions) -> Result<String, AppError> {
    if o.specs.is_empty() && o.rings.is_empty() {
        return Err(AppError::input("busload: give a SPEC or --ring M"));
    }
    let period_ms = o.period_ms.unwrap_or(10.0);
    if !(period_ms.is_finite() && period_ms > 0.0 && period_ms <= 60_000.0) {
        return Err(AppError::input(format!(
            "--period-ms {period_ms}: must be a number of milliseconds in (0, 60000]"
        )));
    }
    let period_ns = (period_ms * 1e6).round() as u64;
    let period_note = match o.period_ms {
        Some(_) => "--period-ms".to_string(),
        None => "default: a spec has no sampling period field".to_string(),
    };
    let mut plants = Vec::new();
    for p in &o.specs {
        plants.push((p.display().to_string(), BusPlant::read(p)?));
    }
    for &m in &o.rings {
        let name = format!("--ring {m}, generated");
        let text = dswmpc_codegen::spec::generate::ring_spec(m);
        let spec = dswmpc_codegen::spec::parse_spec(&text, &name)
            .map_err(|e| AppError::input(e.to_string()))?;
        plants.push((name, BusPlant::from_spec(&spec).map_err(AppError::input)?));
    }
    let mut s = String::new();
    for (source, plant) in &plants {
        let _ = writeln!(
            s,
            "busload of {} ({source}): M = {} nodes, N = {}, period {period_ms} ms ({period_note})",
            plant.name,
            plant.dims.len(),
            plant.horizon
        );
        s.push_str(&render(plant, period_ns));
        s.push('\n');
    }
    s.push_str(LEGEND);
    Ok(s.trim_end().to_string())
}

const LEGEND: &str = "CAN FD: 11-bit ids, arbitration 500 kbit/s / data phase 2 Mbit/s (BRS), and 1 Mbit/s / 5 Mbit/s; frames of <= 8 bytes classic CAN at the arbitration rate (as the codec sends them).
classic only: every frame at 500 kbit/s, a frame over 8 bytes split into ceil(len/8) classic frames of its id (no segmentation header: a lower bound).
bits: min without stuff bits, max with worst-case stuffing (Davis et al. 2007; ISO 11898-1:2015 for CAN FD); time and utilisation with worst-case stuffing.
R lowest: worst-case response time of the lowest-priority frame of the tick (the last node's Heartbeat) by the revised CAN analysis of Davis et al. (2007), every frame of the tick queued at once (the critical instant) and every tick like this one.
recovery: the worst tick after a single fault, the one after a lost Sync of a switch tick (the Recovery frame, the re-plan finished late, every Reference sent again; docs/notes.md, Single faults).
errors: the largest burst of bus errors in one tick after which every frame still meets the deadline T (the period), by the error term of Davis et al. (2007): each error costs 31 bit times at the nominal rate and the retransmission of the longest frame of equal or higher priority; '-': the tick misses T without errors.";

/// The two tables of one plant: frames by kind, then the ticks on both buses.
fn render(plant: &BusPlant, period_ns: u64) -> String {
    let mut s = String::new();
    let switch = tick_frames(plant, TickKind::Switch);
    let recovery = tick_frames(plant, TickKind::Recovery);
    let _ = writeln!(
        s,
        "{:<12} {:>12} {:>10} {:>12} {:>16}",
        "frame", "per tick", "bytes", "bits max", "classic split"
    );
    for kind in FrameKind::ALL {
        let from = if kind == FrameKind::Recovery {
            &recovery
        } else {
            &switch
        };
        let of: Vec<&TxFrame> = from.iter().filter(|f| f.kind == kind).collect();
        let per_tick = match kind {
            FrameKind::Replan => format!("{} (switch)", of.len()),
            FrameKind::Recovery => format!("{} (recovery)", of.len()),
            _ => of.len().to_string(),
        };
        let range = |v: Vec<u64>| {
            let (lo, hi) = (
                v.iter().min().copied().unwrap_or(0),
                v.iter().max().copied().unwrap_or(0),
            );
            if lo == hi {
                lo.to_string()
            } else {
                format!("{lo}..{hi}")
            }
        };
        let bytes = range(of.iter().map(|f| f.len as u64).collect());
        let bits = range(of.iter().map(|f| frame_bits(f.len).max_bits()).collect());
        let classic = range(
            of.iter()
                .map(|f| f.len.div_ceil(CLASSIC_PAYLOAD).max(1) as u64)
                .collect(),
        );
        let _ = writeln!(
            s,
            "{:<12} {per_tick:>12} {bytes:>10} {bits:>12} {classic:>16}",
            format!("{kind:?}")
        );
    }
    let start_refs = plant.dims.len() * plant.horizon;
    let _ = writeln!(
        s,
        "{:<12} {:>12} (start tick: the coordinator's plan, id {:#05x}+i)\n",
        "Reference",
        format!("+{start_refs}"),
        FrameKind::Reference.base()
    );
    let _ = writeln!(
        s,
        "{:<20} {:>7} {:>8} {:>9} {:>9} {:>10} {:>10} {:>7} {:>11} {:>7} {:>7}",
        "bus / tick",
        "frames",
        "payload",
        "bits min",
        "bits max",
        "us min",
        "us max",
        "util %",
        "R lowest us",
        "R <= T",
        "errors"
    );
    let buses = [
        (false, Rates::FD_500K_2M),
        (false, Rates::FD_1M_5M),
        (true, Rates::FD_500K_2M),
    ];
    for (classic_only, rates) in buses {
        for tick in TickKind::ALL {
            let l = tick_load_at(plant, tick, classic_only, rates, period_ns);
            let bus = if classic_only {
                "classic 500k".to_string()
            } else {
                format!("CAN FD {}", rates.name())
            };
            let (r, ok) = match l.lowest_response_ns {
                Some(r) => (
                    format!("{:.1}", r as f64 / 1e3),
                    if r <= period_ns { "yes" } else { "NO" },
                ),
                None => ("unbounded".to_string(), "NO"),
            };
            let errors = match l.errors_survived {
                Some(k) if k >= MAX_ERRORS => format!(">={MAX_ERRORS}"),
                Some(k) => k.to_string(),
                None => "-".to_string(),
            };
            let _ = writeln!(
                s,
                "{:<20} {:>7} {:>8} {:>9} {:>9} {:>10.1} {:>10.1} {:>7.2} {r:>11} {ok:>7} {errors:>7}",
                format!("{bus} {}", tick.name()),
                l.frames,
                l.payload_bytes,
                l.bits_min,
                l.bits_max,
                l.ns_min as f64 / 1e3,
                l.ns_max as f64 / 1e3,
                100.0 * l.ns_max as f64 / period_ns as f64,
            );
        }
    }
    s
}
