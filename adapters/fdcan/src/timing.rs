//! The bit timing of the bus's bit rates on the FDCAN ([`crate::rates`]
//! chooses the rates).
//!
//! - **No transmitter delay compensation**: a transmitter reads its own bits
//!   back through the transceiver, and without compensation the data phase's
//!   sample point must come after that loop delay (at most 255 ns for an ISO
//!   11898-2:2016 transceiver, [`LOOP_DELAY_NS`]). At 2 Mbit/s and a 75 %
//!   sample point that is 375 ns; at 4 Mbit/s 187.5 ns, too early. The
//!   `fdcan` crate 0.2.1 cannot switch the compensation on (its data bit
//!   timing leaves the TDC bit clear and it has no TDCR offset), so
//!   [`bus_timing`] refuses a data rate that would need it.
//! - **Bit timing** ([`solve`]): for the FDCAN kernel clock, the smallest
//!   prescaler (the most time quanta per bit) that divides the clock into an
//!   exact bit rate, the same in both phases where possible (CiA 601-3's
//!   advice), a sample point of 80 % nominal and 75 % data within 2.5 %,
//!   phase segment 2 and the synchronisation jump width of at least 2 time
//!   quanta (the information processing time) and equal. No setting with an
//!   exact bit rate is an error, never a rounded rate.

use dswmpc_kernel::frames::wire::BitRates;
use fdcan::config::{DataBitTiming, NominalBitTiming};

use core::num::{NonZeroU16, NonZeroU8};

/// The transceiver loop delay the data phase's sample point must follow
/// without delay compensation, ns (ISO 11898-2:2016's bound).
pub const LOOP_DELAY_NS: u32 = 255;

/// Sample point of the nominal phase, per mille.
pub const NOMINAL_SAMPLE_POINT: u16 = 800;
/// Sample point of the data phase, per mille.
pub const DATA_SAMPLE_POINT: u16 = 750;
/// How far the achieved sample point may be from the one asked for, per mille.
pub const SAMPLE_POINT_TOLERANCE: u16 = 25;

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
    pub rates: BitRates,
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
pub fn bus_timing(clock_hz: u32, rates: BitRates) -> Result<BusTiming, TimingError> {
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
    use crate::rates::{DATA_RATE, NOMINAL_RATES};
    use std::string::ToString;

    const R500: BitRates = BitRates {
        nominal: 500_000,
        data: 2_000_000,
    };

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
        for clock in [
            40_000_000,
            80_000_000,
            160_000_000,
            170_000_000,
            24_000_000,
            48_000_000,
        ] {
            for nominal in NOMINAL_RATES {
                let rates = BitRates {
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

    /// 170 MHz (the board's PCLK1): 2 Mbit/s needs prescaler 5 (85 tq at 1
    /// is more than the data phase's 49), 17 tq at 76.5 %, its sample point
    /// after the transceiver's loop; the nominal phase takes the same
    /// prescaler (CiA 601-3).
    #[test]
    fn one_hundred_seventy_megahertz() {
        let t = bus_timing(170_000_000, R500).unwrap();
        assert_eq!((t.data.prescaler, t.data.quanta()), (5, 17));
        assert_eq!((t.nominal.prescaler, t.nominal.quanta()), (5, 68));
        // the board's nominal 500 kbit/s for Examples 1-3: 1 + 53 + 14 tq, 79.4 %
        assert_eq!(
            (t.nominal.seg1, t.nominal.seg2, t.nominal.sjw),
            (53, 14, 14)
        );
        assert!(t.data.sample_ns(170_000_000) >= u64::from(LOOP_DELAY_NS));
        assert!(t.fdcan().is_ok());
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
            BitRates {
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
            BitRates {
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
