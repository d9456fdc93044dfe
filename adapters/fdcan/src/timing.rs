//! The bus's bit rates from the tables, and their bit timing on the FDCAN.
//!
//! # The rule
//!
//! - **Data rate: 2 Mbit/s** ([`DATA_RATE`]), the highest of the usual CAN FD
//!   data rates (1, 2, 4, 5, 8 Mbit/s) that needs no transmitter delay
//!   compensation: a transmitter reads its own bits back through the
//!   transceiver, and without compensation the data phase's sample point must
//!   come after that loop delay (at most 255 ns for an ISO 11898-2:2016
//!   transceiver, [`LOOP_DELAY_NS`]). At 2 Mbit/s and a 75 % sample point that
//!   is 375 ns; at 4 Mbit/s 187.5 ns, too early. The `fdcan` crate 0.2.1
//!   cannot switch the compensation on (its data bit timing leaves the TDC
//!   bit clear and it has no TDCR offset), so [`bus_timing`] refuses a data
//!   rate that would need it.
//! - **Nominal rate: the lowest of 125, 250, 500 and 1000 kbit/s**
//!   ([`NOMINAL_RATES`]) at which the plant's worst tick fits the bus before
//!   the nodes' deadline ([`choose_rates`]): the frames of a steady tick (Sync,
//!   then per subsystem Measurement, Actuation, Reference, Heartbeat), of a
//!   switch tick (and N rounds of Replan), and of the start tick (and the
//!   coordinator's N start-up References per subsystem), with the payload
//!   lengths of the kernel's codec and worst-case bit stuffing, counted as
//!   `dswmpc-sim busload` counts them (host-sim/src/protocol/busload.rs). A
//!   lower rate tolerates a longer bus and slower edges; a plant whose worst
//!   tick does not fit even at 1 Mbit/s is an error naming the tick.
//! - **Bit timing** ([`solve`]): for the FDCAN kernel clock, the smallest
//!   prescaler (the most time quanta per bit) that divides the clock into an
//!   exact bit rate, the same in both phases where possible (CiA 601-3's
//!   advice), a sample point of 80 % nominal and 75 % data within 2.5 %,
//!   phase segment 2 and the synchronisation jump width of at least 2 time
//!   quanta (the information processing time) and equal. No setting with an
//!   exact bit rate is an error, never a rounded rate.

use dswmpc_kernel::frames::{Dims, FrameKind, CLASSIC_PAYLOAD};
use dswmpc_kernel::tables::PlantTable;
use fdcan::config::{DataBitTiming, NominalBitTiming};

use core::num::{NonZeroU16, NonZeroU8};

/// The data-phase bit rate, bit/s.
pub const DATA_RATE: u32 = 2_000_000;
/// The nominal (arbitration) bit rates to choose from, lowest first, bit/s.
pub const NOMINAL_RATES: [u32; 4] = [125_000, 250_000, 500_000, 1_000_000];
/// The transceiver loop delay the data phase's sample point must follow
/// without delay compensation, ns (ISO 11898-2:2016's bound).
pub const LOOP_DELAY_NS: u32 = 255;

/// Sample point of the nominal phase, per mille.
pub const NOMINAL_SAMPLE_POINT: u16 = 800;
/// Sample point of the data phase, per mille.
pub const DATA_SAMPLE_POINT: u16 = 750;
/// How far the achieved sample point may be from the one asked for, per mille.
pub const SAMPLE_POINT_TOLERANCE: u16 = 25;

/// The two bit rates of a CAN FD bus with bit-rate switch, bit/s.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BusRates {
    pub nominal: u32,
    pub data: u32,
}

// ---------------------------------------------------------------------------
// Frames on the wire (as host-sim/src/protocol/busload.rs counts them)

/// Bits of one frame: at the nominal rate and at the data rate, worst-case
/// stuff bits included.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WireBits {
    pub nominal: u32,
    pub data: u32,
}

/// The bits of a frame of `len` payload bytes as the adapter sends it: a
/// classic frame (11-bit id) up to 8 bytes, CAN FD with bit-rate switch
/// above. Classic: 34 + 8 len stuffable bits, 13 unstuffed, a stuff bit
/// after every 4 of the stuffable ones but the first (Davis et al. 2007).
/// CAN FD (ISO 11898-1:2015): 17 bits before and 12 after the data phase at
/// the nominal rate with up to 4 stuff bits; ESI, DLC, the data, the stuff
/// count (4), the CRC (17 bits up to 16 bytes, 21 above), its delimiter and
/// the fixed stuff bits of the CRC field at the data rate, with the rest of
/// the dynamic stuff bits of the 22 + 8 len bits from SOF to the data.
pub const fn wire_bits(len: usize) -> WireBits {
    let len = len as u32;
    if len as usize <= CLASSIC_PAYLOAD {
        let stuffable = 34 + 8 * len;
        return WireBits {
            nominal: stuffable + 13 + (stuffable - 1) / 4,
            data: 0,
        };
    }
    let crc: u32 = if len <= 16 { 17 } else { 21 };
    let fixed_stuff = (4 + crc).div_ceil(4);
    let dynamic = (22 + 8 * len - 1) / 4;
    WireBits {
        nominal: 17 + 12 + 4,
        data: 1 + 4 + 8 * len + 4 + crc + 1 + fixed_stuff + (dynamic - 4),
    }
}

/// `bits` at `rate` bit/s, ns (rounded up).
const fn bits_ns(bits: u32, rate: u32) -> u64 {
    if rate == 0 {
        return u64::MAX / 4;
    }
    (bits as u64 * 1_000_000_000).div_ceil(rate as u64)
}

impl WireBits {
    /// Time on the bus at `rates`, ns (rounded up).
    pub const fn ns(&self, rates: BusRates) -> u64 {
        bits_ns(self.nominal, rates.nominal) + bits_ns(self.data, rates.data)
    }
    pub const fn total(&self) -> u32 {
        self.nominal + self.data
    }
}

/// The ticks of the protocol (docs/frames.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TickKind {
    /// Sync, and per subsystem Measurement, Actuation, Reference, Heartbeat.
    Steady,
    /// A steady tick and N rounds of Replan per subsystem.
    Switch,
    /// A steady tick and the coordinator's N start-up References per subsystem.
    Start,
    /// The worst tick after a single fault (docs/notes.md, "Single faults"):
    /// after a lost Sync of a switch, a switch tick with the Recovery frame
    /// and every subsystem's Reference sent again.
    Recovery,
}

impl TickKind {
    pub const ALL: [TickKind; 4] = [
        TickKind::Steady,
        TickKind::Switch,
        TickKind::Start,
        TickKind::Recovery,
    ];
}

/// One tick's frames on the bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TickLoad {
    pub kind: TickKind,
    pub frames: u32,
    /// Bits with worst-case stuffing.
    pub bits: u64,
    /// Time on the bus at the rates asked for, ns.
    pub ns: u64,
}

/// A frame of a subsystem the codec cannot lay out (the tables' dimensions
/// do not fit a 64-byte payload).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameTooLarge {
    pub subsystem: usize,
    pub kind: FrameKind,
}

/// The frames of one tick of `kind` for `plant`, on a bus at `rates`.
pub fn tick_load<T>(
    plant: &PlantTable<'_, T>,
    kind: TickKind,
    rates: BusRates,
) -> Result<TickLoad, FrameTooLarge> {
    let mut load = TickLoad {
        kind,
        frames: 0,
        bits: 0,
        ns: 0,
    };
    let mut add = |len: usize, count: usize| {
        let b = wire_bits(len);
        load.frames += count as u32;
        load.bits += count as u64 * u64::from(b.total());
        load.ns += count as u64 * b.ns(rates);
    };
    let sync = FrameKind::Sync.layout(Dims { nx: 0, nu: 0 });
    add(sync.map_or(0, |l| l.len), 1);
    if kind == TickKind::Recovery {
        let r = FrameKind::Recovery.layout(Dims { nx: 0, nu: 0 });
        add(r.map_or(0, |l| l.len), 1);
    }
    let n = plant.horizon;
    for (i, sub) in plant.subsystems.iter().enumerate() {
        let dims = Dims {
            nx: sub.nx,
            nu: sub.nu,
        };
        let len = |kind: FrameKind| {
            kind.layout(dims)
                .map(|l| l.len)
                .map_err(|_| FrameTooLarge { subsystem: i, kind })
        };
        for k in [
            FrameKind::Measurement,
            FrameKind::Actuation,
            FrameKind::Reference,
            FrameKind::Heartbeat,
        ] {
            add(len(k)?, 1);
        }
        match kind {
            TickKind::Steady => {}
            TickKind::Switch => add(len(FrameKind::Replan)?, n),
            TickKind::Start => add(len(FrameKind::Reference)?, n),
            TickKind::Recovery => {
                add(len(FrameKind::Replan)?, n);
                add(len(FrameKind::Reference)?, 1);
            }
        }
    }
    Ok(load)
}

/// The bit rates of [`choose_rates`] and the tick that decided them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RatePlan {
    pub rates: BusRates,
    /// The longest tick at these rates.
    pub worst: TickLoad,
    /// The time the frames of a tick must fit in, us.
    pub budget_us: u32,
}

/// Why no bit rate carries the plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RateError {
    /// Even at the highest nominal rate the worst tick takes `worst.ns`,
    /// more than the budget.
    TooSlow {
        worst: TickLoad,
        budget_us: u32,
    },
    Frame(FrameTooLarge),
}

impl core::fmt::Display for RateError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            RateError::TooSlow { worst, budget_us } => write!(
                f,
                "the {:?} tick's {} frames take {} us at {} kbit/s / {} Mbit/s with \
                 worst-case stuffing, more than the {} us before the deadline",
                worst.kind,
                worst.frames,
                worst.ns.div_ceil(1000),
                NOMINAL_RATES[NOMINAL_RATES.len() - 1] / 1000,
                DATA_RATE / 1_000_000,
                budget_us
            ),
            RateError::Frame(e) => write!(
                f,
                "subsystem {}'s {:?} frame does not fit a CAN FD payload",
                e.subsystem + 1,
                e.kind
            ),
        }
    }
}

impl core::error::Error for RateError {}

/// The lowest nominal rate of [`NOMINAL_RATES`] (data rate [`DATA_RATE`])
/// at which every tick of `plant` fits `budget_us` (the nodes' deadline
/// after the Sync).
pub fn choose_rates<T>(plant: &PlantTable<'_, T>, budget_us: u32) -> Result<RatePlan, RateError> {
    let mut last = None;
    for nominal in NOMINAL_RATES {
        let rates = BusRates {
            nominal,
            data: DATA_RATE,
        };
        let mut worst: Option<TickLoad> = None;
        for kind in TickKind::ALL {
            let t = tick_load(plant, kind, rates).map_err(RateError::Frame)?;
            if worst.is_none_or(|w| t.ns > w.ns) {
                worst = Some(t);
            }
        }
        let Some(worst) = worst else { continue };
        if worst.ns <= u64::from(budget_us) * 1000 {
            return Ok(RatePlan {
                rates,
                worst,
                budget_us,
            });
        }
        last = Some(worst);
    }
    match last {
        Some(worst) => Err(RateError::TooSlow { worst, budget_us }),
        None => unreachable_rates(),
    }
}

#[cold]
fn unreachable_rates() -> Result<RatePlan, RateError> {
    // NOMINAL_RATES is not empty
    Err(RateError::TooSlow {
        worst: TickLoad {
            kind: TickKind::Steady,
            frames: 0,
            bits: 0,
            ns: 0,
        },
        budget_us: 0,
    })
}

// ---------------------------------------------------------------------------
// Bit timing

/// Which phase of a CAN FD frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Nominal,
    Data,
}

/// One phase's bit timing in time quanta (tq): a bit is 1 (sync) + `seg1`
/// (propagation and phase segment 1) + `seg2` (phase segment 2) tq of
/// `prescaler` kernel clock cycles; the sample point is after 1 + `seg1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BitTiming {
    pub prescaler: u16,
    pub seg1: u16,
    pub seg2: u16,
    pub sjw: u16,
}

/// What the FDCAN (RM0440, FDCAN_NBTP and FDCAN_DBTP) and the `fdcan` crate
/// 0.2.1 accept for one phase: the crate writes each value minus one into
/// the register field after masking it to the field's width, so the top
/// value of each field (512, 128, 32, 16) is out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    pub prescaler: (u16, u16),
    pub seg1: (u16, u16),
    pub seg2: (u16, u16),
    pub sjw_max: u16,
}

/// NBRP 9 bits, NTSEG1 8 bits, NTSEG2 and NSJW 7 bits.
pub const NOMINAL_LIMITS: Limits = Limits {
    prescaler: (1, 511),
    seg1: (2, 255),
    seg2: (2, 127),
    sjw_max: 127,
};
/// DBRP and DTSEG1 5 bits, DTSEG2 and DSJW 4 bits.
pub const DATA_LIMITS: Limits = Limits {
    prescaler: (1, 31),
    seg1: (2, 31),
    seg2: (2, 15),
    sjw_max: 15,
};

impl BitTiming {
    /// Time quanta per bit.
    pub const fn quanta(&self) -> u32 {
        1 + self.seg1 as u32 + self.seg2 as u32
    }

    /// The bit rate at kernel clock `clock_hz`, if exact.
    pub const fn bit_rate(&self, clock_hz: u32) -> Option<u32> {
        let div = self.prescaler as u32 * self.quanta();
        if div == 0 || !clock_hz.is_multiple_of(div) {
            None
        } else {
            Some(clock_hz / div)
        }
    }

    /// The sample point, per mille of the bit (rounded to nearest).
    pub const fn sample_point(&self) -> u32 {
        ((1 + self.seg1 as u32) * 1000 + self.quanta() / 2) / self.quanta()
    }

    /// Time from the start of the bit to the sample point, ns (rounded down).
    pub const fn sample_ns(&self, clock_hz: u32) -> u64 {
        (self.prescaler as u64 * (1 + self.seg1 as u64) * 1_000_000_000) / clock_hz as u64
    }

    fn within(&self, l: &Limits) -> bool {
        let inr = |v: u16, (lo, hi): (u16, u16)| lo <= v && v <= hi;
        inr(self.prescaler, l.prescaler)
            && inr(self.seg1, l.seg1)
            && inr(self.seg2, l.seg2)
            && self.sjw >= 1
            && self.sjw <= l.sjw_max
            && self.sjw <= self.seg2
            && self.sjw <= self.seg1
    }

    /// The `fdcan` crate's nominal timing (`None` outside [`NOMINAL_LIMITS`]).
    pub fn nominal(&self) -> Option<NominalBitTiming> {
        if !self.within(&NOMINAL_LIMITS) {
            return None;
        }
        Some(NominalBitTiming {
            prescaler: NonZeroU16::new(self.prescaler)?,
            seg1: NonZeroU8::new(u8::try_from(self.seg1).ok()?)?,
            seg2: NonZeroU8::new(u8::try_from(self.seg2).ok()?)?,
            sync_jump_width: NonZeroU8::new(u8::try_from(self.sjw).ok()?)?,
        })
    }

    /// The `fdcan` crate's data timing, without delay compensation (`None`
    /// outside [`DATA_LIMITS`]).
    pub fn data(&self) -> Option<DataBitTiming> {
        if !self.within(&DATA_LIMITS) {
            return None;
        }
        Some(DataBitTiming {
            transceiver_delay_compensation: false,
            prescaler: NonZeroU8::new(u8::try_from(self.prescaler).ok()?)?,
            seg1: NonZeroU8::new(u8::try_from(self.seg1).ok()?)?,
            seg2: NonZeroU8::new(u8::try_from(self.seg2).ok()?)?,
            sync_jump_width: NonZeroU8::new(u8::try_from(self.sjw).ok()?)?,
        })
    }
}

/// Why a phase has no bit timing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimingError {
    /// No prescaler divides the clock into this bit rate with a number of
    /// time quanta the phase can hold.
    NoExactSetting {
        phase: Phase,
        clock_hz: u32,
        bit_rate: u32,
    },
    /// Exact settings exist, but none has its sample point within the
    /// tolerance; `best` is the closest, per mille.
    SamplePoint {
        phase: Phase,
        clock_hz: u32,
        bit_rate: u32,
        wanted: u16,
        best: u32,
    },
    /// The data phase's sample point comes `sample_ns` after the bit's
    /// start, before the transceiver loop delay: the rate needs transmitter
    /// delay compensation, which the driver cannot set.
    NeedsDelayCompensation { sample_ns: u64, loop_delay_ns: u32 },
    /// The data rate is below the nominal rate.
    DataSlowerThanNominal { nominal: u32, data: u32 },
    /// A value outside the register fields (a hand-made [`BitTiming`]).
    OutOfRange { phase: Phase },
}

impl core::fmt::Display for TimingError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            TimingError::NoExactSetting {
                phase,
                clock_hz,
                bit_rate,
            } => write!(
                f,
                "{phase:?} phase: no prescaler and segments give exactly {bit_rate} bit/s \
                 from a {clock_hz} Hz FDCAN clock"
            ),
            TimingError::SamplePoint {
                phase,
                clock_hz,
                bit_rate,
                wanted,
                best,
            } => write!(
                f,
                "{phase:?} phase: {bit_rate} bit/s from {clock_hz} Hz has no sample point \
                 within {SAMPLE_POINT_TOLERANCE} per mille of {wanted} (closest {best})"
            ),
            TimingError::NeedsDelayCompensation {
                sample_ns,
                loop_delay_ns,
            } => write!(
                f,
                "data phase: the sample point {sample_ns} ns into the bit is before the \
                 {loop_delay_ns} ns transceiver loop delay (needs delay compensation)"
            ),
            TimingError::DataSlowerThanNominal { nominal, data } => {
                write!(
                    f,
                    "data rate {data} bit/s below the nominal {nominal} bit/s"
                )
            }
            TimingError::OutOfRange { phase } => {
                write!(
                    f,
                    "{phase:?} phase: a value outside the FDCAN's register fields"
                )
            }
        }
    }
}

impl core::error::Error for TimingError {}

/// The bit timing of one phase with prescaler `p`, if exact and within the
/// limits: phase segment 2 from the sample point asked for, the SJW equal to
/// it. Returns the timing and whether its sample point is within tolerance.
fn with_prescaler(
    clock_hz: u32,
    bit_rate: u32,
    sample_point: u16,
    p: u16,
    limits: &Limits,
) -> Option<(BitTiming, bool)> {
    let div = u64::from(p) * u64::from(bit_rate);
    if div == 0 || !u64::from(clock_hz).is_multiple_of(div) {
        return None;
    }
    let n = u64::from(clock_hz) / div;
    let n = u16::try_from(n).ok()?;
    let max_n = 1 + limits.seg1.1 + limits.seg2.1;
    if n < 1 + limits.seg1.0 + limits.seg2.0 || n > max_n {
        return None;
    }
    // phase segment 2: the rest of the bit after the sample point, rounded
    let after = (u32::from(n) * (1000 - u32::from(sample_point.min(1000))) + 500) / 1000;
    let seg2 = (after as u16).clamp(limits.seg2.0, limits.seg2.1);
    let seg1 = (n - 1).saturating_sub(seg2).min(limits.seg1.1);
    let seg2 = n - 1 - seg1;
    let sjw = seg2.min(seg1).min(limits.sjw_max);
    let t = BitTiming {
        prescaler: p,
        seg1,
        seg2,
        sjw,
    };
    if !t.within(limits) || t.bit_rate(clock_hz) != Some(bit_rate) {
        return None;
    }
    // |(1 + seg1) / n - sp| <= tol, in integers
    let at = 1000 * (1 + u64::from(seg1));
    let want = u64::from(sample_point) * u64::from(n);
    let ok = at.abs_diff(want) <= u64::from(SAMPLE_POINT_TOLERANCE) * u64::from(n);
    Some((t, ok))
}

/// The bit timing of one phase: the smallest prescaler giving exactly
/// `bit_rate` from `clock_hz` with the sample point within
/// [`SAMPLE_POINT_TOLERANCE`] of `sample_point` (per mille).
pub fn solve(
    phase: Phase,
    clock_hz: u32,
    bit_rate: u32,
    sample_point: u16,
    limits: &Limits,
) -> Result<BitTiming, TimingError> {
    let mut best: Option<BitTiming> = None;
    for p in limits.prescaler.0..=limits.prescaler.1 {
        let Some((t, ok)) = with_prescaler(clock_hz, bit_rate, sample_point, p, limits) else {
            continue;
        };
        if ok {
            return Ok(t);
        }
        let off = |t: &BitTiming| t.sample_point().abs_diff(u32::from(sample_point));
        if best.is_none_or(|b| off(&t) < off(&b)) {
            best = Some(t);
        }
    }
    Err(match best {
        Some(b) => TimingError::SamplePoint {
            phase,
            clock_hz,
            bit_rate,
            wanted: sample_point,
            best: b.sample_point(),
        },
        None => TimingError::NoExactSetting {
            phase,
            clock_hz,
            bit_rate,
        },
    })
}

/// Both phases' bit timing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BusTiming {
    pub clock_hz: u32,
    pub rates: BusRates,
    pub nominal: BitTiming,
    pub data: BitTiming,
}

impl BusTiming {
    /// The `fdcan` crate's two settings.
    pub fn fdcan(&self) -> Result<(NominalBitTiming, DataBitTiming), TimingError> {
        let n = self.nominal.nominal().ok_or(TimingError::OutOfRange {
            phase: Phase::Nominal,
        })?;
        let d = self
            .data
            .data()
            .ok_or(TimingError::OutOfRange { phase: Phase::Data })?;
        Ok((n, d))
    }
}

/// The bit timing of `rates` from an FDCAN kernel clock of `clock_hz`: the
/// same prescaler in both phases if one works (the smallest such), otherwise
/// each phase's smallest; the data phase checked against the loop delay.
pub fn bus_timing(clock_hz: u32, rates: BusRates) -> Result<BusTiming, TimingError> {
    if rates.data < rates.nominal {
        return Err(TimingError::DataSlowerThanNominal {
            nominal: rates.nominal,
            data: rates.data,
        });
    }
    let common = (DATA_LIMITS.prescaler.0..=DATA_LIMITS.prescaler.1).find_map(|p| {
        let n = with_prescaler(
            clock_hz,
            rates.nominal,
            NOMINAL_SAMPLE_POINT,
            p,
            &NOMINAL_LIMITS,
        )?;
        let d = with_prescaler(clock_hz, rates.data, DATA_SAMPLE_POINT, p, &DATA_LIMITS)?;
        (n.1 && d.1).then_some((n.0, d.0))
    });
    let (nominal, data) = match common {
        Some(pair) => pair,
        None => (
            solve(
                Phase::Nominal,
                clock_hz,
                rates.nominal,
                NOMINAL_SAMPLE_POINT,
                &NOMINAL_LIMITS,
            )?,
            solve(
                Phase::Data,
                clock_hz,
                rates.data,
                DATA_SAMPLE_POINT,
                &DATA_LIMITS,
            )?,
        ),
    };
    let sample_ns = data.sample_ns(clock_hz);
    if sample_ns <= u64::from(LOOP_DELAY_NS) {
        return Err(TimingError::NeedsDelayCompensation {
            sample_ns,
            loop_delay_ns: LOOP_DELAY_NS,
        });
    }
    let t = BusTiming {
        clock_hz,
        rates,
        nominal,
        data,
    };
    t.fdcan()?;
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::string::ToString;

    const R500: BusRates = BusRates {
        nominal: 500_000,
        data: 2_000_000,
    };

    /// The formulas of host-sim/src/protocol/busload.rs: 8 bytes classic is
    /// 135 bits (Davis et al.'s 55 + 10 s); a 20-byte FD frame.
    #[test]
    fn wire_bits_as_busload_counts_them() {
        assert_eq!(
            wire_bits(8),
            WireBits {
                nominal: 135,
                data: 0
            }
        );
        assert_eq!(
            wire_bits(0),
            WireBits {
                nominal: 55,
                data: 0
            }
        );
        // 20 bytes: 1 + 4 + 160 + 4 + 21 + 1 + 7 + (181 / 4 - 4) = 239
        assert_eq!(
            wire_bits(20),
            WireBits {
                nominal: 33,
                data: 239
            }
        );
        // 12 bytes: CRC-17, 6 fixed stuff bits: 1+4+96+4+17+1+6 + (117/4 - 4)
        assert_eq!(wire_bits(12).data, 129 + 25);
        assert_eq!(wire_bits(20).ns(R500), 33 * 2000 + 239 * 500);
    }

    /// 80 MHz (the board's PLL Q): one prescaler, 160 and 40 tq.
    #[test]
    fn eighty_megahertz() {
        let t = bus_timing(80_000_000, R500).unwrap();
        assert_eq!(
            t.nominal,
            BitTiming {
                prescaler: 1,
                seg1: 127,
                seg2: 32,
                sjw: 32
            }
        );
        assert_eq!(
            t.data,
            BitTiming {
                prescaler: 1,
                seg1: 29,
                seg2: 10,
                sjw: 10
            }
        );
        assert_eq!(t.nominal.bit_rate(80_000_000), Some(500_000));
        assert_eq!(t.data.bit_rate(80_000_000), Some(2_000_000));
        assert_eq!(
            (t.nominal.sample_point(), t.data.sample_point()),
            (800, 750)
        );
        assert_eq!(t.data.sample_ns(80_000_000), 375);
        assert!(t.fdcan().is_ok());
    }

    /// Every rate of the ladder from the usual kernel clocks: exact, sample
    /// points within tolerance, every value inside the registers' fields.
    #[test]
    fn the_ladder_from_usual_clocks() {
        for clock in [40_000_000, 80_000_000, 160_000_000, 24_000_000, 48_000_000] {
            for nominal in NOMINAL_RATES {
                let rates = BusRates {
                    nominal,
                    data: DATA_RATE,
                };
                let t =
                    bus_timing(clock, rates).unwrap_or_else(|e| panic!("{clock} {nominal}: {e}"));
                assert_eq!(t.nominal.bit_rate(clock), Some(nominal));
                assert_eq!(t.data.bit_rate(clock), Some(DATA_RATE));
                assert!(t.nominal.sample_point().abs_diff(800) <= 25);
                assert!(t.data.sample_point().abs_diff(750) <= 25);
                assert!(t.fdcan().is_ok(), "{clock} {nominal}");
                assert!(t.nominal.sjw <= t.nominal.seg2 && t.data.sjw <= t.data.seg2);
            }
        }
        // 24 MHz (the NUCLEO's HSE): 12 tq of 41.7 ns in the data phase
        let t = bus_timing(24_000_000, R500).unwrap();
        assert_eq!(t.data.quanta(), 12);
        assert_eq!(t.nominal.prescaler, 1);
    }

    /// The HAL example's setting (24 MHz, 125 kbit/s: prescaler 12, 13 + 2
    /// tq, 87.5 %) is one the solver also finds at that sample point.
    #[test]
    fn agrees_with_a_known_setting() {
        let t = solve(Phase::Nominal, 24_000_000, 125_000, 875, &NOMINAL_LIMITS).unwrap();
        assert_eq!(t.bit_rate(24_000_000), Some(125_000));
        assert_eq!(t.sample_point(), 875);
        // the smallest prescaler: 1, with 192 tq
        assert_eq!((t.prescaler, t.quanta()), (1, 192));
    }

    #[test]
    fn typed_errors() {
        // 85 MHz (170 MHz PLL / 2) cannot give 2 Mbit/s exactly
        let e = bus_timing(85_000_000, R500).unwrap_err();
        assert_eq!(
            e,
            TimingError::NoExactSetting {
                phase: Phase::Data,
                clock_hz: 85_000_000,
                bit_rate: 2_000_000
            }
        );
        assert!(e.to_string().contains("85000000 Hz"));
        // 5 Mbit/s needs delay compensation (150 ns < 255 ns)
        let e = bus_timing(
            80_000_000,
            BusRates {
                nominal: 1_000_000,
                data: 5_000_000,
            },
        )
        .unwrap_err();
        assert_eq!(
            e,
            TimingError::NeedsDelayCompensation {
                sample_ns: 150,
                loop_delay_ns: 255
            }
        );
        // 4 tq per bit: exact, but no room for a 75 % sample point and 2 tq of seg2
        let e = solve(Phase::Data, 8_000_000, 2_000_000, 750, &DATA_LIMITS).unwrap_err();
        assert!(matches!(e, TimingError::NoExactSetting { .. }), "{e:?}");
        // exact, sample point impossible within 2.5 %: 6 tq, 75 % wanted
        let e = solve(Phase::Data, 12_000_000, 2_000_000, 750, &DATA_LIMITS).unwrap_err();
        assert!(
            matches!(e, TimingError::SamplePoint { best: 667, .. }),
            "{e:?}"
        );
        // 20 MHz: 10 tq per data bit, 70 % or 80 %, neither within 2.5 % of 75 %
        let e = bus_timing(20_000_000, R500).unwrap_err();
        assert!(
            matches!(
                e,
                TimingError::SamplePoint {
                    phase: Phase::Data,
                    best: 700,
                    ..
                }
            ),
            "{e:?}"
        );
        let e = bus_timing(
            80_000_000,
            BusRates {
                nominal: 1_000_000,
                data: 500_000,
            },
        )
        .unwrap_err();
        assert!(matches!(e, TimingError::DataSlowerThanNominal { .. }));
    }

    /// An exhaustive check over clocks 1..=200 MHz in 1 MHz steps: whatever
    /// the solver returns is exact, inside the fields, near the sample point.
    #[test]
    fn whatever_it_returns_holds() {
        let mut found = 0;
        for mhz in 1..=200u32 {
            let clock = mhz * 1_000_000;
            for (phase, rate, sp, limits) in [
                (Phase::Nominal, 500_000, 800, &NOMINAL_LIMITS),
                (Phase::Nominal, 1_000_000, 800, &NOMINAL_LIMITS),
                (Phase::Data, 2_000_000, 750, &DATA_LIMITS),
            ] {
                if let Ok(t) = solve(phase, clock, rate, sp, limits) {
                    found += 1;
                    assert_eq!(t.bit_rate(clock), Some(rate), "{clock} {rate}");
                    assert!(t.within(limits));
                    assert!(t.sample_point().abs_diff(u32::from(sp)) <= 25);
                    // no smaller prescaler would have done
                    for p in 1..t.prescaler {
                        assert!(!with_prescaler(clock, rate, sp, p, limits).is_some_and(|x| x.1));
                    }
                }
            }
        }
        assert!(found > 100, "{found}");
    }
}
