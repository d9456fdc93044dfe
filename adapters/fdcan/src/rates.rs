//! The bus's bit rates from the tables.
//!
//! - **Data rate: 2 Mbit/s** ([`DATA_RATE`]), the highest of the usual CAN FD
//!   data rates (1, 2, 4, 5, 8 Mbit/s) that needs no transmitter delay
//!   compensation (see [`crate::timing`]).
//! - **Nominal rate: the lowest of 125, 250, 500 and 1000 kbit/s**
//!   ([`NOMINAL_RATES`]) at which the plant's worst tick fits the bus before
//!   the nodes' deadline ([`choose_rates`]): every kind of tick of
//!   [`TickKind`], with the payload lengths of the kernel's codec and
//!   worst-case bit stuffing, counted by the kernel's
//!   [`dswmpc_kernel::frames::wire`] as `dswmpc-sim busload` counts them. A
//!   lower rate tolerates a longer bus and slower edges; a plant whose worst
//!   tick does not fit even at 1 Mbit/s is an error naming the tick.

use dswmpc_kernel::frames::wire::{tick_sum, BitRates, TickKind, TickSum, UnsendableFrame};
use dswmpc_kernel::tables::PlantTable;

/// The data-phase bit rate, bit/s.
pub const DATA_RATE: u32 = 2_000_000;
/// The nominal (arbitration) bit rates to choose from, lowest first, bit/s.
pub const NOMINAL_RATES: [u32; 4] = [125_000, 250_000, 500_000, 1_000_000];

/// The fastest rates [`choose_rates`] tries.
const FASTEST: BitRates = BitRates {
    nominal: NOMINAL_RATES[NOMINAL_RATES.len() - 1],
    data: DATA_RATE,
};

/// The bit rates of [`choose_rates`] and the tick that decided them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RatePlan {
    pub rates: BitRates,
    /// The longest tick at these rates.
    pub worst: TickSum,
    /// The time the frames of a tick must fit in, us.
    pub budget_us: u32,
}

/// Why no bit rate carries the plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RateError {
    /// Even at the highest nominal rate the worst tick takes longer than the
    /// budget.
    TooSlow {
        worst: TickSum,
        budget_us: u32,
    },
    Frame(UnsendableFrame),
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
                worst.ns_max(FASTEST).div_ceil(1000),
                FASTEST.nominal / 1000,
                FASTEST.data / 1_000_000,
                budget_us
            ),
            RateError::Frame(e) => write!(
                f,
                "subsystem {}'s {:?} frame has no CAN FD frame (over 64 bytes, or past node 128)",
                e.subsystem + 1,
                e.kind
            ),
        }
    }
}

impl core::error::Error for RateError {}

/// The longest of `ticks` at `rates` (the first of equals).
fn longest(ticks: &[TickSum; TickKind::ALL.len()], rates: BitRates) -> TickSum {
    let mut worst = ticks[0];
    for t in ticks {
        if t.ns_max(rates) > worst.ns_max(rates) {
            worst = *t;
        }
    }
    worst
}

/// The lowest nominal rate of [`NOMINAL_RATES`] (data rate [`DATA_RATE`])
/// at which every tick of `plant` fits `budget_us` (the nodes' deadline
/// after the Sync).
pub fn choose_rates<T>(plant: &PlantTable<'_, T>, budget_us: u32) -> Result<RatePlan, RateError> {
    let mut ticks = [TickSum::empty(TickKind::Steady); TickKind::ALL.len()];
    for (t, kind) in ticks.iter_mut().zip(TickKind::ALL) {
        *t = tick_sum(plant, kind).map_err(RateError::Frame)?;
    }
    let budget_ns = u64::from(budget_us) * 1000;
    for nominal in NOMINAL_RATES {
        let rates = BitRates {
            nominal,
            data: DATA_RATE,
        };
        let worst = longest(&ticks, rates);
        if worst.ns_max(rates) <= budget_ns {
            return Ok(RatePlan {
                rates,
                worst,
                budget_us,
            });
        }
    }
    Err(RateError::TooSlow {
        worst: longest(&ticks, FASTEST),
        budget_us,
    })
}
