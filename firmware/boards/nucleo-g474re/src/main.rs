//! One DSwMPC node on a NUCLEO-G474RE (STM32G474RE, Cortex-M4F at 170 MHz):
//! the node of subsystem `DSWMPC_NODE` (0-based, a build-time variable,
//! default 0) of the tables crate's plant, on FDCAN1 through the
//! `dswmpc-fdcan` adapter. Built in the test command (scripts/board.sh),
//! never run there: nothing here has been on a board yet.
//!
//! - **Clocks:** the NUCLEO's 24 MHz HSE crystal into the PLL (/6 x85 = 340
//!   MHz), R /2 = 170 MHz system clock (the part's top, voltage range 1
//!   boost), APB1 undivided: a 170 MHz FDCAN kernel clock (CCIPR.FDCANSEL =
//!   PCLK1; PLL Q's 85 MHz has no exact 2 Mbit/s timing, 170 MHz has: 17 tq
//!   at prescaler 5).
//! - **FDCAN1 on PA11 (RX) and PA12 (TX), AF9**, to a CAN FD transceiver
//!   (the NUCLEO has none; not PB8/PB9: PB8 is BOOT0, and a transceiver's
//!   recessive RXD would hold it high at reset). The bit rates, the bit
//!   timing and the acceptance filters are derived at start from the tables
//!   and the clock the HAL reports (`dswmpc_fdcan::bus_setup`); if they
//!   cannot be, the setup stops and LD2 (PA5) blinks fast.
//! - **Frames in:** the "RX FIFO 0 new message" interrupt (FDCAN1_IT0) moves
//!   the FIFO's frames (3 slots) into a 32-frame queue, since a QP step can
//!   take longer than three frames take on the bus; the main loop hands them
//!   to the node. **Frames out:** the node's frames into a 32-frame queue,
//!   and from it into the controller's 3-slot TX queue (priority by id).
//! - **Time:** the core's cycle counter (DWT CYCCNT, 170 MHz, through the
//!   HAL's `MonoTimer`); the node steps with what it has `DEADLINE_US` after
//!   its tick's Sync. LD2 toggles at every step.
#![no_std]
#![no_main]
#![deny(unsafe_code)]

use core::cell::RefCell;
use core::mem::MaybeUninit;
use core::panic::PanicInfo;

use cortex_m::interrupt::Mutex;
use cortex_m::peripheral::{DWT, NVIC};
use cortex_m_rt::entry;
use stm32g4xx_hal as hal;

use hal::can::{Can, CanExt};
use hal::gpio::{GpioExt, Speed};
use hal::pwr::{PwrExt, VoltageScale};
use hal::rcc::{Config, FdCanClockSource, PllConfig, PllMDiv, PllNMul, PllRDiv, PllSrc, RccExt};
use hal::stm32::{interrupt, Interrupt, Peripherals, FDCAN1};
use hal::time::RateExtU32;
use hal::timer::MonoTimer;

use fdcan::interrupt::{Interrupt as CanInterrupt, InterruptLine};
use fdcan::{FdCanControl, Fifo0, NormalOperationMode, Rx};

use dswmpc_fdcan::{bus_setup, configure, drain_fifo0, Queue, RxStats, Station};
use dswmpc_kernel::controller::Settings;
use dswmpc_kernel::tables::PlantTable;
use dswmpc_tables::{Node, NODES_F32, SUBSYSTEMS};

/// The node of this board: subsystem `DSWMPC_NODE` (0-based) of the plant.
const NODE: usize = match option_env!("DSWMPC_NODE") {
    Some(s) => parse_index(s),
    None => 0,
};
const _: () = assert!(
    NODE < SUBSYSTEMS,
    "DSWMPC_NODE is not a subsystem of the tables' plant"
);
/// This node's own tables (its subsystem in full, the others by their
/// dimensions): indexed by a constant, so the image links no other node's.
const TABLES: &PlantTable<'static, f32> = NODES_F32[NODE];

/// The node steps with what it has this long after its tick's Sync; the
/// tick's frames must fit the bus in that time (the rule of
/// `dswmpc_fdcan::timing`: the lowest nominal rate that does).
const DEADLINE_US: u32 = 8_000;
/// Frames buffered between the FIFO and the node, and the node and the TX queue.
const RX_QUEUE: usize = 32;
const TX_QUEUE: usize = 32;

const fn parse_index(s: &str) -> usize {
    let b = s.as_bytes();
    assert!(!b.is_empty(), "DSWMPC_NODE must be a number");
    let mut v = 0usize;
    let mut k = 0;
    while k < b.len() {
        assert!(b[k].is_ascii_digit(), "DSWMPC_NODE must be a number");
        v = v * 10 + (b[k] - b'0') as usize;
        k += 1;
    }
    v
}

type Can1 = Can<FDCAN1>;
type Ctl = Node<'static, f32>;

/// What the FDCAN1 interrupt and the main loop share.
struct RxSide {
    control: FdCanControl<Can1, NormalOperationMode>,
    fifo: Rx<Can1, NormalOperationMode, Fifo0>,
    stats: RxStats,
}

static RX: Mutex<RefCell<Option<RxSide>>> = Mutex::new(RefCell::new(None));
/// The received frames, apart from `RX`: an empty queue is all zero bytes, so
/// it lives in .bss; inside the `Option` (whose `None` is a non-zero niche)
/// it went to .data and took its 2 KiB of zeros in flash too.
static RX_FRAMES: Mutex<RefCell<Queue<RX_QUEUE>>> = Mutex::new(RefCell::new(Queue::new()));

#[interrupt]
fn FDCAN1_IT0() {
    cortex_m::interrupt::free(|cs| {
        if let Some(s) = RX.borrow(cs).borrow_mut().as_mut() {
            // clear first: a frame that arrives while draining raises it again
            s.control.clear_interrupt(CanInterrupt::RxFifo0NewMsg);
            let mut queue = RX_FRAMES.borrow(cs).borrow_mut();
            drain_fifo0(&mut s.fifo, &mut queue, &mut s.stats);
        }
    });
}

#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    cortex_m::interrupt::disable();
    loop {
        core::hint::spin_loop();
    }
}

/// Blink LD2 fast forever: the setup failed (the reason is in `why`, for a
/// debugger).
fn halt(led: &mut impl FnMut(), why: &dyn core::fmt::Debug) -> ! {
    let _ = why;
    loop {
        led();
        cortex_m::asm::delay(8_500_000); // 50 ms at 170 MHz
    }
}

#[entry]
fn main() -> ! {
    let Some(dp) = Peripherals::take() else {
        panic!("peripherals taken")
    };
    let Some(mut cp) = cortex_m::Peripherals::take() else {
        panic!("core peripherals taken")
    };
    // the 32 KiB below the stack reserve (memory.x) without access: an
    // overflow faults instead of running on into the statics
    if dswmpc_stack_guard::guard_below(&mut cp.MPU, 15).is_err() {
        panic!("stack guard: the reserve is not on a 32 KiB boundary")
    }

    // 24 MHz HSE / 6 * 85 = 340 MHz; R / 2 = 170 MHz system and PCLK1, the FDCAN clock
    let pwr = dp
        .PWR
        .constrain()
        .vos(VoltageScale::Range1 { enable_boost: true })
        .freeze();
    let pll = PllConfig {
        mux: PllSrc::HSE(24.MHz()),
        m: PllMDiv::DIV_6,
        n: PllNMul::MUL_85,
        r: Some(PllRDiv::DIV_2),
        q: None,
        p: None,
    };
    let config = Config::pll()
        .pll_cfg(pll)
        .boost(true)
        .fdcan_src(FdCanClockSource::PCLK);
    let mut rcc = dp.RCC.constrain().freeze(config, pwr);
    let fdcan_hz = rcc.clocks.apb1_clk.raw();
    let cycles_per_us = rcc.clocks.ahb_clk.raw() / 1_000_000;
    let _timer = MonoTimer::new(cp.DWT, cp.DCB, &rcc.clocks);

    let gpioa = dp.GPIOA.split(&mut rcc);
    let mut led = gpioa.pa5.into_push_pull_output();
    let mut toggle = || led.toggle();
    let rx_pin = gpioa.pa11.into_alternate().speed(Speed::VeryHigh);
    let tx_pin = gpioa.pa12.into_alternate().speed(Speed::VeryHigh);
    let mut can = dp.FDCAN1.fdcan(tx_pin, rx_pin, &mut rcc);

    // the node, built in place in a static
    let Some(slot) = cortex_m::singleton!(: MaybeUninit<Ctl> = MaybeUninit::uninit()) else {
        panic!("node slot taken")
    };
    let node = match Ctl::new_in(slot, TABLES, NODE, Settings::default()) {
        Ok(n) => n,
        Err(e) => halt(&mut toggle, &e),
    };

    // rates, timing and filters from the tables and the clock
    let setup = match bus_setup(node, TABLES, fdcan_hz, DEADLINE_US) {
        Ok(s) => s,
        Err(e) => halt(&mut toggle, &e),
    };
    if let Err(e) = configure(&mut can, &setup) {
        halt(&mut toggle, &e)
    }
    can.enable_interrupt_line(InterruptLine::_0, true);
    can.enable_interrupt(CanInterrupt::RxFifo0NewMsg);
    let (control, mut tx, fifo, _fifo1) = can.into_normal().split();
    cortex_m::interrupt::free(|cs| {
        RX.borrow(cs).replace(Some(RxSide {
            control,
            fifo,
            stats: RxStats::default(),
        }));
    });
    // SAFETY: the handler only touches RX and RX_FRAMES, behind the critical section; no
    // other code relies on the interrupt being masked.
    #[allow(unsafe_code)]
    unsafe {
        NVIC::unmask(Interrupt::FDCAN1_IT0)
    };

    let mut station = Station::<TX_QUEUE>::new(DEADLINE_US.saturating_mul(cycles_per_us));
    loop {
        while let Some(f) = cortex_m::interrupt::free(|cs| RX_FRAMES.borrow(cs).borrow_mut().pop())
        {
            station.receive(node, &f, DWT::cycle_count());
        }
        if station.poll(node, DWT::cycle_count()).is_some() {
            toggle();
        }
        station.transmit(&mut tx);
    }
}
