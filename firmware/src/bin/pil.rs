//! The processor-in-the-loop image: one node of the tables, a station on a
//! serial CAN link. It speaks SLCAN with the CAN FD extension
//! (`dswmpc-slcan`, the dialect of the CANable 2.0 that python-can's `slcan`
//! interface speaks) on UART0, which QEMU gives to its first `-serial` back
//! end (a TCP socket: `dswmpc-sim pil`, or python-can's
//! `socket://HOST:PORT`).
//!
//! The node stays sans-IO, as on the board: frames from the link go to
//! `receive`, the frames of `poll` go out on the link, and the deadline is
//! the time since the tick's Sync on the core's own clock (SysTick). Under
//! `-icount shift=0` one instruction is one nanosecond of that clock, and
//! while the core sleeps in `wfi` (nothing received, nothing due) the clock
//! follows the host's: the deadline passes in about real time, as on a
//! board, and the step times are exact instruction counts. The command line
//! (`-semihosting-config arg=...`) names the node (`node=K`, 1-based) and
//! the deadline (`deadline_us=D`). Each step prints a `step` line on the
//! semihosting console with its instructions and the nominal state's bits;
//! the end-of-run Sync ends the image with a `pil stats` line.
#![no_std]
#![no_main]

// line and support are shared with the self-test (src/main.rs)
#[allow(dead_code)]
#[path = "../line.rs"]
mod line;
#[allow(dead_code)]
#[path = "../support.rs"]
mod support;
#[path = "../uart.rs"]
mod uart;

use core::mem::MaybeUninit;

use cortex_m::peripheral::{NVIC, SCB, SYST};
use cortex_m_rt::entry;

use dswmpc_kernel::controller::{Settings, StepOutput, StepStatus};
use dswmpc_kernel::frames::MAX_PAYLOAD;
use dswmpc_slcan::{encode_frame, Command, Decoder, Frame, Id, Kind, Message, BELL, MAX_LINE, OK};
use dswmpc_tables::{CAPACITY, NODES_F32, SUBSYSTEMS};

use line::Line;
use support::{boot, exit, fail, outcome, setup_error_name, Console, Ctl, CALIBRATION_INSNS};
use uart::{Uart, UART0};

/// Frames one poll may send (as the replay image's).
const OUT_CAP: usize = 20;
type Outbox = support::Outbox<OUT_CAP, MAX_PAYLOAD>;
const NX: usize = CAPACITY.nx;
const NU: usize = CAPACITY.nu;
type Output = StepOutput<f32, NX, NU>;

/// The node, in .bss. Written once by `main` before any use.
static mut NODE_MEM: MaybeUninit<Ctl> = MaybeUninit::uninit();

/// What the link counted.
#[derive(Default)]
struct LinkCounts {
    received: u32,
    sent: u32,
    /// Lines that are no SLCAN message.
    malformed: u32,
    /// Frames received while the channel was closed (an adapter would not
    /// have been on the bus).
    closed: u32,
    /// Frames the node sent that SLCAN cannot carry.
    unsendable: u32,
}

/// The SLCAN end of the UART.
struct Link {
    uart: Uart,
    dec: Decoder,
    open: bool,
    counts: LinkCounts,
}

impl Link {
    /// The next frame from the link, answering the commands on the way.
    fn next_frame(&mut self) -> Option<Frame> {
        while let Some(b) = self.uart.read() {
            match self.dec.push(b) {
                None | Some(Ok(Message::Bell)) => {}
                Some(Err(_)) => self.counts.malformed += 1,
                Some(Ok(Message::Command(c))) => self.answer(c),
                Some(Ok(Message::Frame(f))) if self.open => {
                    self.counts.received += 1;
                    return Some(f);
                }
                Some(Ok(Message::Frame(_))) => self.counts.closed += 1,
            }
        }
        None
    }

    /// A command's answer, as the CANable's firmware gives it.
    fn answer(&mut self, c: Command) {
        let reply: &[u8] = match c {
            Command::Open | Command::ListenOnly => {
                self.open = true;
                OK
            }
            Command::Close => {
                self.open = false;
                OK
            }
            Command::Bitrate(_) | Command::DataBitrate(_) | Command::Empty => OK,
            Command::Version => b"V1000\r",
            Command::SerialNumber => b"NPIL0\r",
            Command::Other(_) => BELL,
        };
        self.uart.write(reply);
    }

    /// Send one frame: classic up to 8 bytes, CAN FD with bit-rate switch
    /// above (docs/frames.md: Sync and Heartbeat are classic frames).
    fn send(&mut self, id: u16, data: &[u8]) {
        let kind = if data.len() <= 8 {
            Kind::Classic
        } else {
            Kind::FdBrs
        };
        let frame = Id::standard(u32::from(id)).and_then(|id| Frame::new(id, kind, data));
        let mut buf = [0u8; MAX_LINE];
        match frame.map(|f| encode_frame(&f, &mut buf)) {
            Some(Ok(n)) if self.open => {
                self.uart.write(buf.get(..n).unwrap_or(&[]));
                self.counts.sent += 1;
            }
            Some(Ok(_)) => {}
            _ => self.counts.unsendable += 1,
        }
    }
}

/// The core's time: SysTick counting down from `reload`, accumulated at
/// every reading. Its period (a millisecond of the core's clock) is the
/// longest the core sleeps in `wfi`, so no wrap goes unseen and a deadline
/// is noticed within a period.
struct Clock {
    reload: u32,
    last: u32,
    ticks: u64,
}

impl Clock {
    /// Ticks from the reading `before` to `after`, less than a period apart.
    fn elapsed(&self, before: u32, after: u32) -> u32 {
        if before >= after {
            before - after
        } else {
            before.saturating_add(self.reload.saturating_sub(after)) + 1
        }
    }

    fn now(&mut self) -> u64 {
        let c = SYST::get_current();
        self.ticks += u64::from(self.elapsed(self.last, c));
        self.last = c;
        self.ticks
    }
}

/// An interrupt line of the NVIC by number (the image has no device crate).
#[derive(Clone, Copy)]
struct Irq(u16);

// SAFETY: the number is one of the mps2-an386's interrupt lines.
unsafe impl cortex_m::interrupt::InterruptNumber for Irq {
    fn number(self) -> u16 {
        self.0
    }
}

const UART0_RX: Irq = Irq(uart::UART0_RX_IRQ as u16);

/// Sleep until the core has something to do: the receive interrupt and
/// SysTick's wrap wake it from `wfi`. Both stay masked (PRIMASK): pending,
/// they wake the core without a handler, and are cleared here before the
/// check, so a byte that comes after it keeps `wfi` from sleeping.
fn wait_for_work(uart: &mut Uart) {
    uart.clear_rx_interrupt();
    NVIC::unpend(UART0_RX);
    SCB::clear_pendst();
    if !uart.rx_ready() {
        cortex_m::asm::wfi();
    }
}

/// SysTick for the PIL image: a period of 1 ms of the core's clock (`per_tick`
/// instructions a tick, one a nanosecond), its wrap a wake-up of `wfi`; the
/// receive interrupt unmasked at the NVIC, everything masked by PRIMASK.
fn start_wakeups(per_tick: u32) -> u32 {
    cortex_m::interrupt::disable();
    // SAFETY: boot() is done with the peripherals; this is their only user now.
    let mut p = unsafe { cortex_m::Peripherals::steal() };
    let reload = (1_000_000 / per_tick.max(1)).clamp(1_000, 0x00ff_ffff) - 1;
    p.SYST.set_reload(reload);
    p.SYST.clear_current();
    p.SYST.enable_interrupt();
    // SAFETY: PRIMASK is set: the line only wakes the core, no handler runs.
    unsafe { NVIC::unmask(UART0_RX) };
    reload
}

/// What the steps took, in instructions.
#[derive(Default)]
struct StepCounts {
    steps: u32,
    sum: u64,
    worst: u32,
    /// Ticks that ended (a new Sync) before the node stepped.
    missed: u32,
}

struct Pil {
    node: &'static mut Ctl,
    link: Link,
    clock: Clock,
    con: Console,
    /// Instructions per SysTick tick (the calibration).
    per_tick: u32,
    deadline_ticks: u64,
    tick: Option<u32>,
    sync_at: Option<u64>,
    /// A tick ended before the node stepped, and no step since had its
    /// references in: the node is behind its link, and steps as soon as it
    /// can (with what is in) instead of waiting for a deadline that the next
    /// Sync would pass first, tick after tick.
    late: bool,
    steps: StepCounts,
}

impl Pil {
    /// Every frame waiting on the link into the node; a new tick starts the
    /// deadline.
    fn receive(&mut self) {
        while let Some(f) = self.link.next_frame() {
            let id = f.id.raw();
            if f.id.is_extended() || !self.node.accepts(id) {
                continue;
            }
            self.node.receive(id, f.data());
            if self.node.ended() {
                // the end-of-run Sync cut this tick before the node stepped
                if self.sync_at.take().is_some() {
                    self.steps.missed += 1;
                }
                continue;
            }
            if self.node.tick() != self.tick {
                if self.sync_at.is_some() {
                    self.steps.missed += 1;
                    self.late = true;
                }
                self.tick = self.node.tick();
                self.sync_at = Some(self.clock.now());
            }
        }
    }

    /// The node's poll, timed; its frames go out after it.
    fn poll(&mut self) {
        let now = self.clock.now();
        let due = self.late
            || self
                .sync_at
                .is_some_and(|s| now.saturating_sub(s) >= self.deadline_ticks);
        let mut out = Outbox::new();
        let c0 = SYST::get_current();
        let step = self.node.poll(due, &mut |id, data| out.push(id, data));
        let c1 = SYST::get_current();
        let poll_ticks = self.clock.elapsed(c0, c1);
        for (id, data) in out.frames() {
            self.link.send(id, data);
        }
        if out.overflow {
            self.link.counts.unsendable += 1;
        }
        if let Some(step) = step {
            self.sync_at = None;
            self.late &= step.status == StepStatus::FallbackReference;
            let insns = poll_ticks.saturating_mul(self.per_tick);
            self.report_step(&step, insns, due);
        }
    }

    fn report_step(&mut self, s: &Output, insns: u32, forced: bool) {
        let c = &mut self.steps;
        c.steps += 1;
        c.sum += u64::from(insns);
        c.worst = c.worst.max(insns);
        let nx = self.node.controller().subsystem().nx;
        let mut line = Line::new();
        line.str("step t=").u32(self.tick.unwrap_or(0));
        outcome(&mut line, s.status, s.qp)
            .str(" instructions=")
            .u32(insns)
            .str(" forced=")
            .u32(u32::from(forced))
            .str(" xn=");
        for (k, v) in s.x_nominal.iter().take(nx).enumerate() {
            if k > 0 {
                line.str(",");
            }
            hex32(&mut line, v.to_bits());
        }
        self.con.write(&line);
    }

    fn report_end(&mut self) {
        let n = self.node.stats();
        let c = &self.steps;
        let l = &self.link.counts;
        let mean = c.sum / u64::from(c.steps.max(1));
        let mut line = Line::new();
        line.str("pil stats steps=")
            .u32(c.steps)
            .str(" worst=")
            .u32(c.worst)
            .str(" mean=")
            .u32(mean as u32)
            .str(" missed=")
            .u32(c.missed)
            .str(" sent=")
            .u32(l.sent)
            .str(" received=")
            .u32(l.received)
            .str(" malformed=")
            .u32(l.malformed)
            .str(" closed=")
            .u32(l.closed)
            .str(" unsendable=")
            .u32(l.unsendable)
            .str(" rejected=")
            .u32(n.rejected)
            .str(" stale=")
            .u32(n.stale)
            .str(" forced=")
            .u32(n.forced)
            .str(" replans=")
            .u32(n.replans)
            .str(" replans_late=")
            .u32(n.replans_late)
            .str(" restarts=")
            .u32(n.restarts);
        self.con.write(&line);
    }
}

/// The image's command line (QEMU's `-semihosting-config arg=...`, the args
/// joined by spaces) in `buf`, or `None` if the host gives none.
fn cmdline(buf: &mut [u8]) -> Option<&[u8]> {
    let mut block = [buf.as_mut_ptr() as usize, buf.len()];
    // SAFETY: SYS_GET_CMDLINE writes at most block[1] bytes at block[0] (a
    // buffer this function borrows mutably) and the length into block[1]
    // (a local array, passed by its address).
    let r = unsafe {
        cortex_m_semihosting::syscall1(
            cortex_m_semihosting::nr::GET_CMDLINE,
            block.as_mut_ptr() as usize,
        )
    };
    if r != 0 {
        return None;
    }
    buf.get(..block[1])
}

/// The value of `key=<decimal>` among the words of `line`.
fn arg_u32(line: &[u8], key: &[u8]) -> Option<u32> {
    line.split(|&b| b == b' ').find_map(|w| {
        let v = w.strip_prefix(key)?.strip_prefix(b"=")?;
        if v.is_empty() || v.len() > 9 {
            return None;
        }
        v.iter().try_fold(0u32, |acc, &d| {
            d.is_ascii_digit().then(|| acc * 10 + u32::from(d - b'0'))
        })
    })
}

/// Eight upper-case hex digits (an f32's bits, exactly).
fn hex32(line: &mut Line, v: u32) {
    for k in (0..8).rev() {
        let d = ((v >> (4 * k)) & 0xF) as u8;
        line.byte(if d < 10 { b'0' + d } else { b'A' + d - 10 });
    }
}

/// The tables' identity (the Heartbeat's digest) as one word, for the host
/// to check against the tables file of the run.
fn digest_word(d: [u8; 3]) -> u32 {
    u32::from(d[0]) << 16 | u32::from(d[1]) << 8 | u32::from(d[2])
}

#[entry]
fn main() -> ! {
    let (mut con, calibration) = boot();
    let mut args = [0u8; 160];
    let args = cmdline(&mut args).unwrap_or(&[]);
    let id = arg_u32(args, b"node").unwrap_or(1);
    let deadline_us = arg_u32(args, b"deadline_us").unwrap_or(500_000);
    let index = id.saturating_sub(1) as usize;
    let Some(tables) = NODES_F32
        .get(index)
        .filter(|_| id >= 1 && index < SUBSYSTEMS)
    else {
        fail("pil: node=K names no subsystem of the tables", 0, index)
    };
    let mem = &raw mut NODE_MEM;
    // SAFETY: main runs once and is the only user of NODE_MEM.
    let slot = unsafe { &mut *mem };
    let node = match Ctl::new_in(slot, tables, index, Settings::default()) {
        Ok(node) => node,
        Err(e) => fail(setup_error_name(&e), 0, index),
    };
    let per_tick = (CALIBRATION_INSNS / calibration.max(1)).max(1);
    // SAFETY: UART0 is this image's only serial line, used nowhere else.
    let uart = unsafe { Uart::new(UART0) };
    let mut line = Line::new();
    line.str("pil node=")
        .u32(id)
        .str(" deadline_us=")
        .u32(deadline_us)
        .str(" digest=");
    hex32(&mut line, digest_word(tables.digest.0));
    con.write(&line);
    let mut pil = Pil {
        node,
        link: Link {
            uart,
            dec: Decoder::new(),
            open: false,
            counts: LinkCounts::default(),
        },
        clock: Clock {
            reload: start_wakeups(per_tick),
            last: SYST::get_current(),
            ticks: 0,
        },
        con,
        per_tick,
        // one instruction a nanosecond under -icount shift=0
        deadline_ticks: u64::from(deadline_us) * 1000 / u64::from(per_tick),
        tick: None,
        sync_at: None,
        late: false,
        steps: StepCounts::default(),
    };
    while !pil.node.ended() {
        pil.receive();
        pil.poll();
        wait_for_work(&mut pil.link.uart);
    }
    pil.report_end();
    exit(true)
}
