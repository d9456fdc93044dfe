//! DSwMPC node firmware for the Cortex-M4F, run on the MPS2-AN386 as
//! qemu-system-arm emulates it.
//!
//! The self-test: the paper's Example 1 closed loop on the target. The four
//! subsystems' controllers (`Controller<f32, 2, 1, 3, 7, 8>`, the kernel's node)
//! run one after the other on the one core, as four nodes would in parallel;
//! the plant (Eqs. 10-11, the true coupled dynamics) is simulated here too.
//! Every step's Actuation and Reference frames are encoded with
//! `dswmpc_kernel::frames`, decoded back, checked by the receiver's counter and
//! tick verdict, and only the decoded values are used (the input applied to the
//! plant, the references passed to the other nodes), as on the bus. SysTick
//! (core clock) is read around each controller step.
//!
//! With `--features one-node` the image holds ONE controller (subsystem 1): the
//! footprint of a single node. The other three subsystems are then simulated
//! under their terminal law u_j = K_j x_j, and publish as their reference
//! x~_j(t+N) the N-step prediction of the coupled nominal system under the
//! terminal law from the measured states (see `neighbor_reference`).
//!
//! Output: a calibration line (a loop of a known instruction count), one line
//! per controller step, then the stack and a verdict:
//!
//! ```text
//! calibration instructions=<n> systick=<ticks>
//! step t=<t> node=<i> topology=<T> x=<x1>,<x2> u=<u> status=<StepStatus> qp=<QpStatus> iterations=<n> systick=<ticks> codec=<ticks>
//! stack used=<bytes> setup=<bytes> loop=<bytes> reserve=<bytes>
//! DONE sse=<sum over t = 0..14 and the subsystems of |x_i(t)|^2>
//! ```
//!
//! `systick` counts the SysTick on the core clock: CPU cycles on hardware; under
//! `qemu-system-arm -icount shift=0` (1 instruction = 1 ns of virtual time, and
//! the board's SysTick at 25 MHz) one tick is 40 instructions, which the
//! calibration line confirms. `stack` is the high-water mark of the painted
//! stack reserve: `setup` while the controllers are built (`Controller::new`
//! returns the controller by value), `loop` in the closed loop. The image exits
//! qemu through semihosting: success, or failure (and a `FAIL` line) if a step
//! was not Optimal, a state left X or an input left U, a frame did not survive
//! the codec, or the stack reserve was exhausted.
//!
//! `--features panic-never` replaces the panic handler by a reference to an
//! undefined symbol: that image links only if no panic path is reachable in the
//! optimized code (the technique of the `panic-never` crate). It need not run.
#![no_std]
#![no_main]

mod line;

use core::mem::MaybeUninit;
use core::panic::PanicInfo;

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_rt::{entry, exception, ExceptionFrame};
use cortex_m_semihosting::{debug, hio};

use dswmpc_kernel::controller::{Controller, Settings, StepStatus};
use dswmpc_kernel::frames::{Actuation, Reference, RxPolicy, RxTracker, TxCounter, MAX_PAYLOAD};
use dswmpc_kernel::qp::QpStatus;
use dswmpc_kernel::tables::{PlantTable, SubsystemTable};
use dswmpc_tables::PLANT_F32;

use line::Line;

/// The kernel's node for the paper's subsystems: NX = 2, NU = 1, NB = 3
/// potential neighbours, NZ = nx + N nu = 7, NK = 8 window slots.
type Ctl = Controller<f32, NX, NU, 3, 7, 8>;

const NX: usize = 2;
const NU: usize = 1;
/// Subsystems of Example 1.
const M: usize = 4;
/// Controllers held by this image.
#[cfg(not(feature = "one-node"))]
const NODES: usize = M;
#[cfg(feature = "one-node")]
const NODES: usize = 1;
/// Steps of the closed loop.
const STEPS: u32 = 15;
/// Tolerance on the constraint checks (f32 arithmetic).
const TOL: f32 = 1e-4;

/// The paper's initial states (Eqs. 36-39, `x0` of examples/paper/example1.toml).
const X0: [[f32; NX]; M] = [[-0.55, 0.9], [-0.8, -0.9], [-0.8, -0.6], [-0.7, 0.8]];
/// The paper's constraint sets X_i, U_i (Eqs. 36-39): (x_lo, x_hi, u_max).
const BOUNDS: [([f32; NX], [f32; NX], f32); M] = [
    ([-1.2, -1.2], [1.0, 1.0], 0.5),
    ([-1.0, -1.0], [1.0, 1.0], 0.6),
    ([-1.3, -1.3], [1.3, 1.3], 1.1),
    ([-1.4, -1.4], [1.4, 1.4], 1.0),
];
/// Topology names of the switching signal: T1 for t < 5, T2 for t < 10, T3 after.
const SIGNAL: [&str; 3] = ["T1", "T2", "T3"];

/// A reference entry received over the (loopback) bus: (tick of the samples, x~, u~).
type Received = Option<(u32, [f32; NX], [f32; NU])>;

/// The controllers, in .bss (so that the RAM figure shows them as static data,
/// not as stack). Written once by `main` before any use.
static mut NODES_MEM: MaybeUninit<[Ctl; NODES]> = MaybeUninit::uninit();

// Bounds of the stack reserve (memory.x), painted with 0xCCCC_CCCC by cortex-m-rt.
extern "C" {
    static _stack_end: u32;
    static _stack_start: u32;
}

// ---------------------------------------------------------------------------
// Output and exit

/// The host's stdout through semihosting, opened on first use.
struct Console(Option<hio::HostStream>);

impl Console {
    fn write(&mut self, line: &Line) {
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
fn say(line: &Line) {
    Console(None).write(line);
}

fn say_str(s: &str) {
    let mut l = Line::new();
    l.str(s);
    say(&l);
}

fn exit(ok: bool) -> ! {
    debug::exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    loop {
        cortex_m::asm::wfi();
    }
}

fn fail(what: &str, t: u32, node: usize) -> ! {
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

// ---------------------------------------------------------------------------
// Small linear algebra on the table slices (never panics: out-of-range reads are 0)

fn at(m: &[f32], i: usize) -> f32 {
    m.get(i).copied().unwrap_or(0.0)
}

/// y += M v, M rows x cols row-major.
fn mul_add(m: &[f32], rows: usize, cols: usize, v: &[f32], y: &mut [f32]) {
    for (r, yr) in y.iter_mut().enumerate().take(rows) {
        for (c, vc) in v.iter().enumerate().take(cols) {
            *yr += at(m, r * cols + c) * *vc;
        }
    }
}

/// The terminal law u = K x of subsystem `s`.
fn terminal_law(s: &SubsystemTable<f32>, x: &[f32; NX]) -> [f32; NU] {
    let mut u = [0.0; NU];
    mul_add(s.k, s.nu, s.nx, x, &mut u);
    u
}

/// One step of the coupled plant (Eqs. 10-11) in topology `top`:
/// x_i+ = A_i x_i + B_i u_i + sum_j (A_ij x_j + B_ij u_j).
fn plant_step(
    plant: &PlantTable<f32>,
    top: usize,
    x: &[[f32; NX]; M],
    u: &[[f32; NU]; M],
) -> [[f32; NX]; M] {
    let mut next = [[0.0; NX]; M];
    for (i, (s, xn)) in plant.subsystems.iter().zip(next.iter_mut()).enumerate() {
        let (xi, ui) = match (x.get(i), u.get(i)) {
            (Some(xi), Some(ui)) => (xi, ui),
            _ => continue,
        };
        mul_add(s.a, s.nx, s.nx, xi, xn);
        mul_add(s.b, s.nx, s.nu, ui, xn);
        let mode = s
            .mode_of_topology
            .get(top)
            .and_then(|&m| s.modes.get(m as usize));
        for nb in mode.map(|m| m.neighbors).unwrap_or(&[]) {
            if let (Some(xj), Some(uj)) = (x.get(nb.index), u.get(nb.index)) {
                mul_add(nb.a, s.nx, nb.nx, xj, xn);
                mul_add(nb.b, s.nx, nb.nu, uj, xn);
            }
        }
    }
    next
}

/// The coupled nominal system under the terminal law, one step in topology `top`.
fn nominal_step(plant: &PlantTable<f32>, top: usize, x: &[[f32; NX]; M]) -> [[f32; NX]; M] {
    let mut u = [[0.0; NU]; M];
    for ((s, ui), xi) in plant.subsystems.iter().zip(u.iter_mut()).zip(x.iter()) {
        *ui = terminal_law(s, xi);
    }
    plant_step(plant, top, x, &u)
}

/// The topology index of the switching signal at time t.
fn topology_at(topologies: &[usize; 3], t: u32) -> usize {
    let k = if t < 5 {
        0
    } else if t < 10 {
        1
    } else {
        2
    };
    topologies.get(k).copied().unwrap_or(0)
}

/// One-node image: the reference x~_j(t+N) a simulated neighbour j publishes
/// at time t, the N-step prediction of the coupled nominal system under the
/// terminal law from the measured states.
#[cfg(feature = "one-node")]
fn neighbor_reference(
    plant: &PlantTable<f32>,
    topologies: &[usize; 3],
    t: u32,
    x: &[[f32; NX]; M],
) -> [[f32; NX]; M] {
    let mut p = *x;
    for k in 0..plant.horizon as u32 {
        p = nominal_step(plant, topology_at(topologies, t.wrapping_add(k)), &p);
    }
    p
}

fn status_name(s: StepStatus) -> &'static str {
    match s {
        StepStatus::Optimal => "Optimal",
        StepStatus::FallbackQp => "FallbackQp",
        StepStatus::FallbackReference => "FallbackReference",
        StepStatus::NoPlan => "NoPlan",
        StepStatus::BadInput => "BadInput",
    }
}

fn qp_name(s: QpStatus) -> &'static str {
    match s {
        QpStatus::Optimal => "Optimal",
        QpStatus::IterationCap => "IterationCap",
        QpStatus::Infeasible => "Infeasible",
        QpStatus::BadInput => "BadInput",
    }
}

/// Iterations of [`calibration_loop`]; it runs two instructions per iteration.
const CALIBRATION_ITERATIONS: u32 = 100_000;
const CALIBRATION_INSNS: u32 = 2 * CALIBRATION_ITERATIONS;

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

/// Elapsed SysTick ticks between two readings of the 24-bit down-counter.
fn ticks(before: u32, after: u32) -> u32 {
    before.wrapping_sub(after) & 0x00ff_ffff
}

/// The stack reserve of memory.x: [_stack_end, _stack_start).
fn stack_bounds() -> (usize, usize) {
    (
        &raw const _stack_end as usize,
        &raw const _stack_start as usize,
    )
}

/// Bytes of the stack reserve that were ever used: from the top down to the
/// lowest word whose paint was scrubbed off.
fn stack_used() -> usize {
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

/// Paint the free part of the stack again (below the stack pointer, minus a
/// margin for this function's own frame), so that a later [`stack_used`]
/// measures what ran after this call.
#[inline(never)]
fn repaint_stack() {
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

/// Build the controllers in place in .bss. Out of line, so that the
/// temporaries of `Controller::new` (a `Result<Controller>` by value) live in
/// this frame only and not in `main`'s for the whole run.
#[inline(never)]
fn init_nodes(
    mem: &'static mut MaybeUninit<[Ctl; NODES]>,
    plant: &'static PlantTable<f32>,
) -> Option<&'static mut [Ctl; NODES]> {
    // SAFETY: every element is written before the array is used as initialized.
    unsafe {
        let base = mem.as_mut_ptr() as *mut Ctl;
        for k in 0..NODES {
            match Ctl::new(plant, k, Settings::default()) {
                Ok(c) => base.add(k).write(c),
                Err(_) => return None,
            }
        }
        Some(mem.assume_init_mut())
    }
}

// ---------------------------------------------------------------------------

#[entry]
fn main() -> ! {
    let Some(mut cp) = cortex_m::Peripherals::take() else {
        fail("peripherals", 0, 0)
    };
    cp.SYST.set_clock_source(SystClkSource::Core);
    cp.SYST.set_reload(0x00ff_ffff);
    cp.SYST.clear_current();
    cp.SYST.enable_counter();

    // calibration: a loop of exactly CALIBRATION_INSNS instructions (subs + bne)
    let c0 = SYST::get_current();
    calibration_loop();
    let c1 = SYST::get_current();
    let mut con = Console(None);
    let mut line = Line::new();
    line.str("calibration instructions=")
        .u32(CALIBRATION_INSNS)
        .str(" systick=")
        .u32(ticks(c0, c1));
    con.write(&line);

    let plant: &'static PlantTable<f32> = &PLANT_F32;
    if plant.subsystems.len() != M || plant.horizon + 1 > 8 {
        fail("tables are not Example 1's", 0, 0);
    }
    let n = plant.horizon as u32;
    let mut topologies = [0usize; 3];
    for (slot, name) in topologies.iter_mut().zip(SIGNAL) {
        match plant.topologies.iter().position(|t| *t == name) {
            Some(k) => *slot = k,
            None => fail("topology missing", 0, 0),
        }
    }

    let mem = &raw mut NODES_MEM;
    // SAFETY: main runs once and is the only user of NODES_MEM.
    let mem = unsafe { &mut *mem };
    let Some(nodes) = init_nodes(mem, plant) else {
        fail("controller setup", 0, 0)
    };

    // the stack the setup needed; then measure the closed loop alone
    let setup_stack = stack_used();
    repaint_stack();

    // initial references: the trajectory of the coupled nominal system under
    // the terminal law, x~_i(k), u~_i(k) = K_i x~_i(k) for k = 0..N-1
    let mut traj = X0;
    for k in 0..n {
        for (i, s) in plant.subsystems.iter().enumerate() {
            let Some(xi) = traj.get(i) else { continue };
            let ui = terminal_law(s, xi);
            for c in nodes.iter_mut() {
                c.set_reference(i, k, xi, &ui);
            }
        }
        traj = nominal_step(plant, topology_at(&topologies, k), &traj);
    }

    let mut x = X0;
    let mut sse = 0.0f32;
    let mut tx_act = [TxCounter::default(); M];
    let mut tx_ref = [TxCounter::default(); M];
    let mut rx_act = RxTracker::<M>::new();
    let mut rx_ref = RxTracker::<M>::new();
    let policy = RxPolicy::default();
    let mut buf = [0u8; MAX_PAYLOAD];

    for t in 0..STEPS {
        let top = topology_at(&topologies, t);
        let tick = t as u16;
        for xi in x.iter() {
            for v in xi {
                sse += v * v;
            }
        }
        // the inputs applied (decoded Actuation frames); the simulated
        // neighbours of the one-node image use their terminal law
        let mut u = [[0.0f32; NU]; M];
        for ((s, ui), xi) in plant.subsystems.iter().zip(u.iter_mut()).zip(x.iter()) {
            *ui = terminal_law(s, xi);
        }
        // references received this step: (tick of the samples, x~, u~)
        let mut refs: [Received; M] = [None; M];

        for (i, ctl) in nodes.iter_mut().enumerate() {
            let Some(xi) = x.get(i) else { continue };
            let t0 = SYST::get_current();
            let out = ctl.step(t, top, xi);
            let t1 = SYST::get_current();
            let step_ticks = ticks(t0, t1);

            // the node's frames through the codec
            let node = i as u8;
            let act = Actuation::<NU> {
                node,
                tick,
                status: out.status as u8,
                iterations: out.qp.iterations.min(255) as u8,
                counter: tx_act.get_mut(i).map(|c| c.next_value()).unwrap_or(0),
                u: out.u,
            };
            let reference = Reference::<NX, NU> {
                node,
                tick,
                counter: tx_ref.get_mut(i).map(|c| c.next_value()).unwrap_or(0),
                x_ref: out.x_ref,
                u_ref: out.u_ref,
            };
            let c0 = SYST::get_current();
            let act_rx = act
                .can_id()
                .and_then(|id| act.encode(&mut buf).map(|len| (id, len)))
                .and_then(|(id, len)| Actuation::<NU>::decode(id, buf.get(..len).unwrap_or(&[])));
            let ref_rx = reference
                .can_id()
                .and_then(|id| reference.encode(&mut buf).map(|len| (id, len)))
                .and_then(|(id, len)| {
                    Reference::<NX, NU>::decode(id, buf.get(..len).unwrap_or(&[]))
                });
            let c1 = SYST::get_current();
            let (act_rx, ref_rx) = match (act_rx, ref_rx) {
                (Ok(a), Ok(r)) if a == act && r == reference => (a, r),
                _ => fail("frame codec", t, i),
            };
            let fresh = |v: Result<dswmpc_kernel::frames::Verdict, _>| {
                v.map(|v| v.accepted()).unwrap_or(false)
            };
            if !fresh(rx_act.check(act_rx.node, act_rx.counter, act_rx.tick, tick, policy))
                || !fresh(rx_ref.check(ref_rx.node, ref_rx.counter, ref_rx.tick, tick, policy))
            {
                fail("frame verdict", t, i);
            }
            if let Some(ui) = u.get_mut(usize::from(act_rx.node)) {
                *ui = act_rx.u;
            }
            if let Some(r) = refs.get_mut(usize::from(ref_rx.node)) {
                *r = Some((
                    u32::from(ref_rx.tick).wrapping_add(n),
                    ref_rx.x_ref,
                    ref_rx.u_ref,
                ));
            }

            line.clear();
            line.str("step t=")
                .u32(t)
                .str(" node=")
                .u32(i as u32 + 1)
                .str(" topology=")
                .str(SIGNAL.get(top).copied().unwrap_or("?"))
                .str(" x=")
                .f32s(xi)
                .str(" u=")
                .f32s(&act_rx.u)
                .str(" status=")
                .str(status_name(out.status))
                .str(" qp=")
                .str(qp_name(out.qp.status))
                .str(" iterations=")
                .u32(u32::from(out.qp.iterations))
                .str(" systick=")
                .u32(step_ticks)
                .str(" codec=")
                .u32(ticks(c0, c1));
            con.write(&line);
            if line.truncated {
                fail("output line truncated", t, i);
            }
            if out.status != StepStatus::Optimal {
                fail("step not Optimal", t, i);
            }
            let (_, _, umax) = BOUNDS
                .get(i)
                .copied()
                .unwrap_or(([0.0; NX], [0.0; NX], 0.0));
            if act_rx
                .u
                .iter()
                .any(|v| !v.is_finite() || v.abs() > umax + TOL)
            {
                fail("input out of U", t, i);
            }
        }

        // the simulated neighbours of the one-node image publish their references
        #[cfg(feature = "one-node")]
        {
            let pred = neighbor_reference(plant, &topologies, t, &x);
            for (j, s) in plant.subsystems.iter().enumerate().skip(NODES) {
                if let (Some(r), Some(xj)) = (refs.get_mut(j), pred.get(j)) {
                    *r = Some((t.wrapping_add(n), *xj, terminal_law(s, xj)));
                }
            }
        }
        // every node receives every reference (each keeps those of its potential neighbours)
        for (j, r) in refs.iter().enumerate() {
            if let Some((rt, xr, ur)) = r {
                for c in nodes.iter_mut() {
                    c.set_reference(j, *rt, xr, ur);
                }
            }
        }

        x = plant_step(plant, top, &x, &u);
        for (i, xi) in x.iter().enumerate() {
            let (lo, hi, _) = BOUNDS
                .get(i)
                .copied()
                .unwrap_or(([0.0; NX], [0.0; NX], 0.0));
            let inside = xi
                .iter()
                .zip(lo.iter().zip(hi.iter()))
                .all(|(v, (l, h))| *v >= *l - TOL && *v <= *h + TOL);
            if !inside {
                fail("state out of X", t.wrapping_add(1), i);
            }
        }
    }

    let loop_stack = stack_used();
    let (lo, hi) = stack_bounds();
    let reserve = hi - lo;
    let used = setup_stack.max(loop_stack);
    line.clear();
    line.str("stack used=")
        .u32(used as u32)
        .str(" setup=")
        .u32(setup_stack as u32)
        .str(" loop=")
        .u32(loop_stack as u32)
        .str(" reserve=")
        .u32(reserve as u32);
    con.write(&line);
    if used >= reserve {
        fail("stack reserve exhausted", STEPS, 0);
    }
    line.clear();
    line.str("DONE sse=").f32(sse);
    con.write(&line);
    exit(!line.truncated)
}
