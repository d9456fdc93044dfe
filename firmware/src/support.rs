//! What the firmware images share (`src/main.rs`, the self-test, and
//! `src/bin/replay.rs`, the replay harness): the semihosting console and exit,
//! the panic and fault handlers, the SysTick calibration, the painted-stack
//! high-water mark, the nodes built in place, and the names of the statuses.
//! Nothing here can panic (the panic-free link covers both images).

use core::mem::MaybeUninit;
use core::panic::PanicInfo;

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_rt::{exception, ExceptionFrame};
use cortex_m_semihosting::{debug, hio};

use dswmpc_kernel::controller::{Settings, SetupError, StepStatus};
use dswmpc_kernel::qp::{QpResult, QpStatus};
use dswmpc_kernel::tables::PlantTable;
use dswmpc_tables::Node;

use crate::line::Line;

/// The kernel's node at the capacities the tables were generated for.
pub type Ctl = Node<'static, f32>;

// ---------------------------------------------------------------------------
// Output and exit

/// The host's stdout through semihosting, opened on first use.
pub struct Console(pub Option<hio::HostStream>);

impl Console {
    pub fn write(&mut self, line: &Line) {
        if self.0.is_none() {
            self.0 = hio::hstdout().ok();
        }
        if let Some(out) = self.0.as_mut() {
            let _ = out.write_all(line.as_bytes());
            let _ = out.write_all(b"\n");
        }
    }
}

/// One line on a fresh console (the failure paths: panic, fault, `fail`).
pub fn say(line: &Line) {
    Console(None).write(line);
}

pub fn say_str(s: &str) {
    let mut l = Line::new();
    l.str(s);
    say(&l);
}

pub fn exit(ok: bool) -> ! {
    debug::exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    loop {
        cortex_m::asm::wfi();
    }
}

/// A `FAIL <what> t=<t> node=<node + 1>` line, and exit with failure.
pub fn fail(what: &str, t: u32, node: usize) -> ! {
    let mut l = Line::new();
    l.str("FAIL ")
        .str(what)
        .str(" t=")
        .u32(t)
        .str(" node=")
        .u32(node as u32 + 1);
    say(&l);
    exit(false)
}

#[cfg(not(feature = "panic-never"))]
#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    say_str("FAIL panic");
    exit(false)
}

#[cfg(feature = "panic-never")]
#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    extern "Rust" {
        // No such symbol exists: the link fails if this handler is reachable.
        #[link_name = "\n\nERROR: dswmpc-firmware: a panic path is reachable in the optimized image\n\n"]
        fn panic_path_is_reachable() -> !;
    }
    // SAFETY: never runs; the symbol does not exist, so an image that calls this does not link.
    unsafe { panic_path_is_reachable() }
}

#[exception]
unsafe fn HardFault(_: &ExceptionFrame) -> ! {
    say_str("FAIL hard fault");
    exit(false)
}

pub fn status_name(s: StepStatus) -> &'static str {
    match s {
        StepStatus::Optimal => "Optimal",
        StepStatus::FallbackQp => "FallbackQp",
        StepStatus::FallbackReference => "FallbackReference",
        StepStatus::NoPlan => "NoPlan",
        StepStatus::BadInput => "BadInput",
    }
}

/// A step's outcome as the step lines write it:
/// ` status=S qp=Q iterations=N`.
pub fn outcome(line: &mut Line, status: StepStatus, qp: QpResult) -> &mut Line {
    line.str(" status=")
        .str(status_name(status))
        .str(" qp=")
        .str(qp_name(qp.status))
        .str(" iterations=")
        .u32(u32::from(qp.iterations))
}

pub fn qp_name(s: QpStatus) -> &'static str {
    match s {
        QpStatus::Optimal => "Optimal",
        QpStatus::IterationCap => "IterationCap",
        QpStatus::Infeasible => "Infeasible",
        QpStatus::BadInput => "BadInput",
    }
}

// ---------------------------------------------------------------------------
// SysTick

/// Iterations of [`calibration_loop`]; it runs two instructions per iteration.
const CALIBRATION_ITERATIONS: u32 = 100_000;
pub const CALIBRATION_INSNS: u32 = 2 * CALIBRATION_ITERATIONS;

/// `subs` + `bne` CALIBRATION_ITERATIONS times: a known instruction count, to
/// relate SysTick ticks to instructions under `qemu -icount`.
#[inline(always)]
fn calibration_loop() {
    // SAFETY: a register-only countdown loop; no memory, no stack.
    unsafe {
        core::arch::asm!(
            "2:",
            "subs {n}, {n}, #1",
            "bne 2b",
            n = inout(reg) CALIBRATION_ITERATIONS => _,
            options(nomem, nostack),
        );
    }
}

/// Start SysTick as a free-running 24-bit down-counter on the core clock.
pub fn start_systick(syst: &mut SYST) {
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(0x00ff_ffff);
    syst.clear_current();
    syst.enable_counter();
}

/// The start of an image: SysTick running on the core clock, the console,
/// and the calibration line; fails if SysTick does not count. Returns the
/// console and the calibration's ticks.
pub fn boot() -> (Console, u32) {
    let Some(mut cp) = cortex_m::Peripherals::take() else {
        fail("peripherals", 0, 0)
    };
    start_systick(&mut cp.SYST);
    // 16 MiB below the reserve: the emulated board answers that range as an
    // unimplemented device (reads are zero, writes are dropped), so without
    // the guard an overflow would not fault but run on with zeroed spills and
    // saved registers. A fault while the stack is gone locks the core up,
    // which QEMU reports as fatal, and exits.
    if dswmpc_stack_guard::guard_below(&mut cp.MPU, 24).is_err() {
        fail(
            "stack guard: the reserve does not start on a 16 MiB boundary",
            0,
            0,
        );
    }
    let mut con = Console(None);
    let calibration = calibrate(&mut con);
    if calibration == 0 {
        fail("calibration: SysTick did not count", 0, 0);
    }
    (con, calibration)
}

/// Run the calibration loop, print `calibration instructions=<n> systick=<ticks>`
/// and return the ticks it took.
pub fn calibrate(con: &mut Console) -> u32 {
    let c0 = SYST::get_current();
    calibration_loop();
    let c1 = SYST::get_current();
    let t = ticks(c0, c1);
    let mut line = Line::new();
    line.str("calibration instructions=")
        .u32(CALIBRATION_INSNS)
        .str(" systick=")
        .u32(t);
    con.write(&line);
    t
}

/// Elapsed SysTick ticks between two readings of the 24-bit down-counter.
pub fn ticks(before: u32, after: u32) -> u32 {
    before.wrapping_sub(after) & 0x00ff_ffff
}

// ---------------------------------------------------------------------------
// The stack high-water mark

/// Overflow the stack on purpose (feature overflow-probe): one frame larger
/// than the reserve, written and read back. Without the guard the writes
/// below the reserve are dropped and the frame returns with what it read
/// (zero); with it, the first of them faults. Returns only in the first case,
/// and then fails.
pub fn overflow_stack(con: &mut Console) {
    #[inline(never)]
    fn deep_frame() -> u32 {
        // written word by word: an initializer would call memset, whose
        // return address would then be pushed below the reserve too
        let mut block = MaybeUninit::<[u32; 2048]>::uninit();
        let words = block.as_mut_ptr() as *mut u32;
        // SAFETY: every word of the block is in this frame; each is written
        // before the one read back.
        unsafe {
            for i in 0..2048 {
                words.add(i).write_volatile(0xA5A5_0000 | i as u32);
            }
            words.read_volatile()
        }
    }
    let mut line = Line::new();
    line.str("overflow-probe: a frame of 8 KiB on the 6 KiB reserve");
    con.write(&line);
    let read = core::hint::black_box(deep_frame());
    line = Line::new();
    line.str("FAIL stack overflow did not fault: read back ")
        .u32(read)
        .str(" for ")
        .u32(0xA5A5_0000);
    con.write(&line);
    exit(false)
}

/// The stack reserve of memory.x: [_stack_end, _stack_start), painted
/// with 0xCCCC_CCCC by cortex-m-rt.
pub fn stack_bounds() -> (usize, usize) {
    dswmpc_stack_guard::reserve()
}

/// Bytes of the stack reserve that were ever used: from the top down to the
/// lowest word whose paint was scrubbed off.
pub fn stack_used() -> usize {
    let (lo, hi) = stack_bounds();
    let mut addr = lo;
    while addr < hi {
        // SAFETY: [lo, hi) is the stack reserve of memory.x, mapped RAM, word aligned.
        let w = unsafe { core::ptr::read_volatile(addr as *const u32) };
        if w != cortex_m_rt::STACK_PAINT_VALUE {
            break;
        }
        addr += 4;
    }
    hi - addr
}

/// The stack a node's poll needs: the deepest it went below the caller's
/// frame (`node`), apart from the harness around it; and the high-water mark of
/// the whole run (`high`), which the repainting before each call would
/// otherwise forget.
#[derive(Default)]
pub struct StackProbe {
    pub node: usize,
    pub high: usize,
}

impl StackProbe {
    /// Run `f` on a freshly painted stack and fold what it used into the figures.
    #[inline(never)]
    pub fn measure<R>(&mut self, f: impl FnOnce() -> R) -> R {
        let (_, hi) = stack_bounds();
        self.high = self.high.max(stack_used());
        let sp = cortex_m::register::msp::read() as usize;
        repaint_stack();
        let r = f();
        let used = stack_used();
        self.high = self.high.max(used);
        self.node = self.node.max(used.saturating_sub(hi.saturating_sub(sp)));
        r
    }
}

/// Paint the free part of the stack again (below the stack pointer, minus a
/// margin for this function's own frame), so that a later [`stack_used`]
/// measures what ran after this call.
#[inline(never)]
pub fn repaint_stack() {
    let (lo, hi) = stack_bounds();
    let sp = cortex_m::register::msp::read() as usize;
    let top = sp.saturating_sub(128).min(hi) & !3;
    let mut addr = lo;
    while addr < top {
        // SAFETY: [lo, top) is in the stack reserve and below the live stack;
        // no interrupt is enabled, so nothing else uses it meanwhile.
        unsafe { core::ptr::write_volatile(addr as *mut u32, cortex_m_rt::STACK_PAINT_VALUE) };
        addr += 4;
    }
}

/// The `stack used=<max> setup=<setup> loop=<loop> reserve=<bytes> node=<bytes>`
/// line (`node`: the deepest a node's poll went, [`StackProbe`]); false if the
/// reserve was exhausted.
pub fn report_stack(con: &mut Console, setup: usize, looped: usize, node: usize) -> bool {
    let (lo, hi) = stack_bounds();
    let reserve = hi - lo;
    let used = setup.max(looped);
    let mut line = Line::new();
    line.str("stack used=")
        .u32(used as u32)
        .str(" setup=")
        .u32(setup as u32)
        .str(" loop=")
        .u32(looped as u32)
        .str(" reserve=")
        .u32(reserve as u32)
        .str(" node=")
        .u32(node as u32);
    con.write(&line);
    used < reserve
}

// ---------------------------------------------------------------------------

/// Build the nodes of subsystems 0..K in place (`Node::new_in`: no copy of a
/// node through the 6 KiB stack); on failure, the node that failed and why.
#[inline(never)]
pub fn init_nodes<const K: usize>(
    mem: &'static mut MaybeUninit<[Ctl; K]>,
    tables: &[&'static PlantTable<'static, f32>; K],
    settings: Settings,
) -> Result<&'static mut [Ctl; K], (usize, &'static str)> {
    // SAFETY: `[Ctl; K]` and `[MaybeUninit<Ctl>; K]` have the same layout;
    // every element is written before the array is used as initialized.
    unsafe {
        let base = mem.as_mut_ptr() as *mut MaybeUninit<Ctl>;
        for (k, t) in tables.iter().enumerate() {
            if let Err(e) = Ctl::new_in(&mut *base.add(k), t, k, settings) {
                return Err((k, setup_error_name(&e)));
            }
        }
        Ok(mem.assume_init_mut())
    }
}

/// A node's set-up error as the FAIL line names it.
pub fn setup_error_name(e: &SetupError) -> &'static str {
    match e {
        SetupError::NoSuchSubsystem => "controller setup: no such subsystem in the tables",
        SetupError::Capacity => "controller setup: the tables exceed the node's capacities",
        SetupError::Tables => "controller setup: inconsistent tables",
        SetupError::Qp(_) => "controller setup: QP setup",
    }
}

// ---------------------------------------------------------------------------

/// Frames queued before delivery: up to CAP frames of up to BYTES bytes each,
/// as they were pushed; `overflow` records a frame that did not fit.
pub struct Outbox<const CAP: usize, const BYTES: usize> {
    pub n: usize,
    id: [u16; CAP],
    len: [u8; CAP],
    data: [[u8; BYTES]; CAP],
    pub overflow: bool,
}

impl<const CAP: usize, const BYTES: usize> Outbox<CAP, BYTES> {
    pub const fn new() -> Self {
        Outbox {
            n: 0,
            id: [0; CAP],
            len: [0; CAP],
            data: [[0; BYTES]; CAP],
            overflow: false,
        }
    }

    pub fn push(&mut self, id: u16, payload: &[u8]) {
        match (
            self.id.get_mut(self.n),
            self.len.get_mut(self.n),
            self.data.get_mut(self.n),
        ) {
            (Some(i), Some(l), Some(d)) if payload.len() <= BYTES => {
                *i = id;
                *l = payload.len() as u8;
                for (dst, src) in d.iter_mut().zip(payload) {
                    *dst = *src;
                }
                self.n += 1;
            }
            _ => self.overflow = true,
        }
    }

    /// The queued frames, in order.
    #[allow(dead_code)] // the self-test's, not the replay's
    pub fn frames(&self) -> impl Iterator<Item = (u16, &[u8])> {
        self.id
            .iter()
            .zip(self.len.iter().zip(self.data.iter()))
            .take(self.n)
            .map(|(id, (len, d))| (*id, d.get(..usize::from(*len)).unwrap_or(&[])))
    }

    /// Frame k, if queued.
    #[allow(dead_code)] // the replay's, not the self-test's
    pub fn frame(&self, k: usize) -> Option<(u16, &[u8])> {
        if k >= self.n {
            return None;
        }
        let id = *self.id.get(k)?;
        let len = usize::from(*self.len.get(k)?);
        Some((id, self.data.get(k)?.get(..len)?))
    }
}
