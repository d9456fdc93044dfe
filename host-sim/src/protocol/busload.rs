//! `dswmpc-sim busload SPEC [SPEC...] [--ring M]`: the load one control period
//! of the protocol of docs/frames.md puts on the bus, and the worst-case
//! response time of its lowest-priority frame.
//!
//! One tick: Sync, M Measurements, M Actuations, M References, M Heartbeats.
//! A switch tick adds M Replan frames (one per node), the start tick the
//! coordinator's M N start-plan References. Payload lengths come from the
//! kernel's codec (`FrameKind::layout`); the frames of each tick and their
//! bit counts with worst-case bit stuffing from `dswmpc_kernel::frames::wire`
//! (which the board adapter chooses its bit rates by); the response time from
//! the revised CAN schedulability analysis of Davis, Burns, Bril and Lukkien,
//! "Controller Area Network (CAN) schedulability analysis: Refuted,
//! revisited and revised", Real-Time Systems 35(3):239-272, 2007.

use super::BusPlant;
use crate::app::AppError;
use dswmpc_kernel::frames::wire;
pub use dswmpc_kernel::frames::wire::{BitRates, FrameBits, TickKind, TxFrame, ERROR_FRAME_BITS};
use dswmpc_kernel::frames::{FrameKind, CLASSIC_PAYLOAD};
use std::fmt::Write;
use std::path::PathBuf;

/// A rate pair's name: "500k/2M".
pub fn rates_name(r: BitRates) -> String {
    let rate = |bits: u32| match bits {
        b if b % 1_000_000 == 0 => format!("{}M", b / 1_000_000),
        b => format!("{}k", b / 1_000),
    };
    format!("{}/{}", rate(r.nominal), rate(r.data))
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

/// Every frame of one tick of `tick`'s kind, in the order they are queued
/// (`dswmpc_kernel::frames::wire::tick_frames`). [`BusPlant::from_spec`]
/// refuses a plant with a frame the bus cannot carry, so the list is whole.
pub fn tick_frames(plant: &BusPlant, tick: TickKind) -> Vec<TxFrame> {
    let mut out = Vec::new();
    let whole = wire::tick_frames(plant, tick, |f| out.push(f));
    debug_assert!(whole.is_ok(), "{whole:?}");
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
                out.push((f.id, FrameBits::classic(n)));
                left -= n;
            }
        } else if classic_only {
            out.push((f.id, FrameBits::classic(f.len)));
        } else {
            out.push((f.id, FrameBits::of(f.len)));
        }
    }
    out
}

/// The frames on the wire as the response-time analysis takes them: each
/// once per `period_ns`, its worst-case transmission time at `rates`.
pub fn rta_frames(wire: &[(u16, FrameBits)], rates: BitRates, period_ns: u64) -> Vec<RtaFrame> {
    wire.iter()
        .map(|(id, b)| RtaFrame {
            id: u32::from(*id),
            c_ns: b.max_ns(rates),
            period_ns,
        })
        .collect()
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
    tick_load_at(plant, tick, classic_only, BitRates::FD_500K_2M, period_ns)
}

/// [`tick_load`] at the bit rates `rates` (classic CAN at its nominal rate).
pub fn tick_load_at(
    plant: &BusPlant,
    tick: TickKind,
    classic_only: bool,
    rates: BitRates,
    period_ns: u64,
) -> TickLoad {
    let frames = tick_frames(plant, tick);
    let wire = wire_frames(&frames, classic_only);
    let rta = rta_frames(&wire, rates, period_ns);
    // the lowest priority: the highest id, the last queued of it
    let lowest = (0..rta.len()).max_by_key(|&k| (rta[k].id, k));
    let tau = rates.nominal_bit_ns();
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
        ns_min: wire.iter().map(|(_, b)| b.min_ns(rates)).sum(),
        ns_max: wire.iter().map(|(_, b)| b.max_ns(rates)).sum(),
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
        let bits = range(of.iter().map(|f| FrameBits::of(f.len).max_bits()).collect());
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
        (false, BitRates::FD_500K_2M),
        (false, BitRates::FD_1M_5M),
        (true, BitRates::FD_500K_2M),
    ];
    for (classic_only, rates) in buses {
        for tick in TickKind::ALL {
            let l = tick_load_at(plant, tick, classic_only, rates, period_ns);
            let bus = if classic_only {
                "classic 500k".to_string()
            } else {
                format!("CAN FD {}", rates_name(rates))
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
