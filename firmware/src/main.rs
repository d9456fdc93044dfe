//! DSwMPC node firmware for the Cortex-M4F, run on the MPS2-AN386 as
//! qemu-system-arm emulates it.
//!
//! The self-test: the paper's Example 1 closed loop on the target. The four
//! subsystems' nodes (`dswmpc_kernel::node::Node<f32, 2, 1, 3, 7, 8>`, the same
//! sans-IO node as the host simulator's) run one after the other on the one
//! core, as four nodes would in parallel, on a loopback bus: the plant (Eqs.
//! 10-11, the true coupled dynamics, simulated here too) sends Sync and
//! Measurement frames, every frame a node sends is handed to every node and to
//! the plant, and the plant applies the inputs of the decoded Actuation frames.
//! SysTick (core clock) is read around each node's poll (its step and the
//! encoding of its frames) and around the delivery of its frames (decoding).
//!
//! With `--features one-node` the image holds ONE node (subsystem 1): the
//! footprint of a single node. The other three subsystems are then simulated
//! under their terminal law u_j = K_j x_j, and publish Reference frames
//! x~_j(t+N): the N-step prediction of that system from the measured states.
//!
//! At t = 0 the Sync carries `SYNC_FLAG_START_PLAN` and the plant, as the
//! coordinator, sends every node's start-up window from the tables'
//! `START_F32` (the plan from the spec's x0, `dswmpc_codegen::startup`) on the
//! node's own Reference id; the nodes start on it.
//!
//! Output: a calibration line (a loop of a known instruction count), one line
//! per controller step, then the stack and a verdict:
//!
//! ```text
//! calibration instructions=<n> systick=<ticks>
//! sqrt checked=<n> mismatches=0
//! step t=<t> node=<i> topology=<T> x=<x1>,<x2> u=<u> status=<StepStatus> qp=<QpStatus> iterations=<n> systick=<ticks> codec=<ticks>
//! stack used=<bytes> setup=<bytes> loop=<bytes> reserve=<bytes>
//! DONE sse=<sum over t = 0..14 and the subsystems of |x_i(t)|^2>
//! ```
//!
//! `systick` counts the SysTick on the core clock: CPU cycles on hardware; under
//! `qemu-system-arm -icount shift=0` (1 instruction = 1 ns of virtual time, and
//! the board's SysTick at 25 MHz) one tick is 40 instructions, which the
//! calibration line confirms. `stack` is the high-water mark of the painted
//! stack reserve: `setup` while the nodes are built (in place,
//! `Node::new_in`), `loop` in the closed loop. The image exits
//! qemu through semihosting: success, or failure (and a `FAIL` line) if a step
//! was not Optimal, a state left X or an input left U, a frame did not survive
//! the codec, or the stack reserve was exhausted.
//!
//! `--features panic-never` replaces the panic handler by a reference to an
//! undefined symbol: that image links only if no panic path is reachable in the
//! optimized code (the technique of the `panic-never` crate). It need not run.
//!
//! `src/support.rs` holds what this image shares with the replay harness
//! (`src/bin/replay.rs`): console, exit, handlers, SysTick, the stack mark.
#![no_std]
#![no_main]

mod line;
mod support;

use core::mem::MaybeUninit;

use cortex_m::peripheral::SYST;
use cortex_m_rt::entry;

use dswmpc_kernel::controller::StepStatus;
use dswmpc_kernel::coordinator::plant_step;
#[cfg(feature = "one-node")]
use dswmpc_kernel::frames::{Dims, Frame, Reference, Replan, TxCounter, MAX_PAYLOAD};
use dswmpc_kernel::linalg::matvec;
use dswmpc_kernel::tables::{PlantTable, SubsystemTable};
use dswmpc_tables::{Coordinator, CAPACITY, NODES_F32, PLANT_F32, START_F32, SUBSYSTEMS};

use line::Line;
use support::{
    calibrate, exit, fail, init_nodes, qp_name, repaint_stack, report_stack, stack_used,
    start_systick, status_name, ticks, Console, Ctl, StackProbe,
};

/// The plant side of the bus, the same coordinator as the host simulator's.
type Coord = Coordinator<'static, f32>;

const NX: usize = CAPACITY.nx;
const NU: usize = CAPACITY.nu;
/// Subsystems of the plant.
const M: usize = SUBSYSTEMS;
/// Controllers held by this image.
#[cfg(not(feature = "one-node"))]
const NODES: usize = M;
#[cfg(feature = "one-node")]
const NODES: usize = 1;
/// Each node reads its own tables (`NODES_F32[i]`: the others by their
/// dimensions), as a board's node does; the simulated plant (and the simulated
/// neighbours of the one-node image) read the whole plant's, `PLANT_F32`.
/// Indexed by constants: the one-node image links node 0's table alone.
#[cfg(not(feature = "one-node"))]
const NODE_TABLES: [&PlantTable<'static, f32>; NODES] = NODES_F32;
#[cfg(feature = "one-node")]
const NODE_TABLES: [&PlantTable<'static, f32>; NODES] = [NODES_F32[0]];
/// Steps of the closed loop (the paper's simulation of Example 1).
const STEPS: u32 = 15;
/// Tolerance on the constraint checks (f32 arithmetic).
const TOL: f32 = 1e-4;

/// Delivery rounds per tick beyond the horizon's N re-plan rounds at a
/// switch; the last round is the deadline.
const EXTRA_ROUNDS: usize = 3;
/// Largest payload of this plant's frames (a Reference of 2 states and 1 input is 20 bytes).
const FRAME_BYTES: usize = 24;
/// Frames one poll may send: N start-up references or N re-plan samples, then
/// actuation, reference, heartbeat (N = 5), with room to spare.
const OUT_CAP: usize = 12;

/// The frames one node (or the plant) sends at once, before they are delivered.
type Outbox = support::Outbox<OUT_CAP, FRAME_BYTES>;

#[cfg(feature = "one-node")]
impl Outbox {
    /// Encode a frame of the simulated neighbours and queue it.
    #[cfg(feature = "one-node")]
    fn send(&mut self, frame: &Frame<NX, NU>) {
        let mut buf = [0u8; MAX_PAYLOAD];
        match (frame.can_id(), frame.encode(&mut buf)) {
            (Ok(id), Ok(len)) => self.push(id, buf.get(..len).unwrap_or(&[])),
            _ => self.overflow = true,
        }
    }
}

#[cfg(feature = "one-node")]
const DIMS: Dims = Dims { nx: NX, nu: NU };

/// The controllers, in .bss (so that the RAM figure shows them as static data,
/// not as stack). Written once by `main` before any use.
static mut NODES_MEM: MaybeUninit<[Ctl; NODES]> = MaybeUninit::uninit();

// ---------------------------------------------------------------------------
// The terminal law of the simulated neighbours (linear algebra: dswmpc_kernel::linalg)

/// The terminal law u = K x of subsystem `s`.
fn terminal_law(s: &SubsystemTable<f32>, x: &[f32; NX]) -> [f32; NU] {
    let mut u = [0.0; NU];
    matvec(s.k, s.nu, s.nx, x, &mut u);
    u
}

/// The coupled nominal system under the terminal law, one step in topology `top`.
#[cfg(feature = "one-node")]
fn nominal_step(plant: &PlantTable<f32>, top: usize, x: &[[f32; NX]; M]) -> [[f32; NX]; M] {
    let mut u = [[0.0; NU]; M];
    for ((s, ui), xi) in plant.subsystems.iter().zip(u.iter_mut()).zip(x.iter()) {
        *ui = terminal_law(s, xi);
    }
    plant_step(plant, top, x, &u)
}

/// Hand every frame of `out` to every node (a broadcast bus) and to the
/// coordinator, which takes the inputs of this tick's Actuation frames.
fn deliver(out: &Outbox, nodes: &mut [Ctl; NODES], coord: &mut Coord) {
    for (id, data) in out.frames() {
        for node in nodes.iter_mut() {
            node.receive(u32::from(id), data);
        }
        coord.receive(id, data);
    }
}

// ---------------------------------------------------------------------------

/// The FPU's square root (`dswmpc_fpu::sqrtf`, VSQRT.F32, what the QP's
/// Givens rotations use on this target) against libm's software one, bit for
/// bit: both are correctly rounded, so they must agree. A sweep of the
/// positive floats from the subnormals up, zeros and infinity. Prints
/// `sqrt checked=<n> mismatches=0`, or fails.
fn check_sqrt(con: &mut Console) {
    let mut checked = 0u32;
    let mut check = |v: f32| {
        if dswmpc_fpu::sqrtf(v).to_bits() != libm::sqrtf(v).to_bits() {
            fail("FPU square root differs from libm's", v.to_bits(), 0);
        }
        checked += 1;
    };
    // every 65,521st positive float (a prime stride, so the mantissas vary),
    // from the subnormals to the largest finite one
    for bits in (1u32..0x7f80_0000).step_by(65_521) {
        check(f32::from_bits(bits));
    }
    for v in [0.0, -0.0, f32::INFINITY, f32::MIN_POSITIVE, f32::MAX] {
        check(v);
    }
    let mut line = Line::new();
    line.str("sqrt checked=").u32(checked).str(" mismatches=0");
    con.write(&line);
}

#[entry]
fn main() -> ! {
    let Some(mut cp) = cortex_m::Peripherals::take() else {
        fail("peripherals", 0, 0)
    };
    start_systick(&mut cp.SYST);

    // calibration: a loop of a known instruction count (subs + bne)
    let mut con = Console(None);
    calibrate(&mut con);
    let mut line = Line::new();
    check_sqrt(&mut con);

    let plant: &'static PlantTable<f32> = &PLANT_F32;
    #[cfg(feature = "one-node")]
    let n = plant.horizon as u32;
    let Ok(mut coord) = Coord::new(plant) else {
        fail("coordinator setup", 0, 0)
    };
    // the one-node image simulates the other subsystems itself
    for j in NODES..M {
        coord.simulate(j);
    }

    let mem = &raw mut NODES_MEM;
    // SAFETY: main runs once and is the only user of NODES_MEM.
    let mem = unsafe { &mut *mem };
    let Some(nodes) = init_nodes(mem, &NODE_TABLES) else {
        fail("controller setup", 0, 0)
    };

    // the stack the setup needed; then measure the closed loop alone
    let setup_stack = stack_used();
    repaint_stack();
    let mut probe = StackProbe::default();

    // the coordinator's start-up plan from X0 (the spec's x0), in the tables
    let Some(start) = START_F32.as_ref() else {
        fail("no start-up plan in the tables", 0, 0)
    };
    // the spec's x0, in the tables beside the plan made from it
    let mut x = [[0.0f32; NX]; M];
    for (xi, w) in x.iter_mut().zip(start.windows) {
        for (d, v) in xi.iter_mut().zip(w.x0) {
            *d = *v;
        }
    }
    let mut sse = 0.0f32;
    // the simulated neighbours' Reference streams go on from the plan's N frames
    #[cfg(feature = "one-node")]
    let mut tx_sim = [TxCounter(n as u8); M];
    #[cfg(feature = "one-node")]
    let mut tx_sim_replan = [TxCounter::default(); M];
    let rounds = plant.horizon + EXTRA_ROUNDS;

    for t in 0..STEPS {
        let top = plant.scheduled_topology(t);
        let tick = t as u16;
        for xi in x.iter() {
            for v in xi {
                sse += v * v;
            }
        }
        // the inputs applied: the nodes' decoded Actuation frames; the
        // simulated neighbours of the one-node image use their terminal law
        let mut u = [[0.0f32; NU]; M];
        for ((s, ui), xi) in plant.subsystems.iter().zip(u.iter_mut()).zip(x.iter()) {
            *ui = terminal_law(s, xi);
        }

        // the plant: Sync and every Measurement, through the coordinator
        let mut out = Outbox::new();
        coord.begin(
            tick,
            top,
            t == 0,
            |i, buf| {
                if let Some(xi) = x.get(i) {
                    *buf = *xi;
                }
            },
            &mut |id, d| out.push(id, d),
        );
        if out.overflow {
            fail("outbox overflow", t, 0);
        }
        deliver(&out, nodes, &mut coord);

        // at t = 0 the coordinator sends every node's start-up window on the
        // node's own Reference id: x~_j(k), u~_j(k) with plan tick k - N and
        // counter k (docs/frames.md, "Start-up"), one node's window at a time
        if t == 0 {
            for (j, w) in start.windows.iter().enumerate() {
                let mut out = Outbox::new();
                coord.send_start_window(j, w, &mut |id, d| out.push(id, d));
                if out.overflow {
                    fail("outbox overflow", t, j);
                }
                deliver(&out, nodes, &mut coord);
            }
        }

        // at a switch the simulated neighbours of the one-node image send
        // their re-plan at once: the coupled terminal-law trajectory of the
        // new topology from the measured states (they take x for x^)
        #[cfg(feature = "one-node")]
        if t > 0 && top != plant.scheduled_topology(t - 1) {
            let mut out = Outbox::new();
            let mut p = x;
            for l in 0..n {
                for (j, s) in plant.subsystems.iter().enumerate().skip(NODES) {
                    let Some(yj) = p.get(j) else { continue };
                    out.send(&Frame::Replan {
                        frame: Replan {
                            node: j as u8,
                            tick,
                            round: l as u8,
                            counter: tx_sim_replan
                                .get_mut(j)
                                .map(|c| c.next_value())
                                .unwrap_or(0),
                            x: *yj,
                            u: terminal_law(s, yj),
                        },
                        dims: DIMS,
                    });
                }
                deliver(&out, nodes, &mut coord);
                out = Outbox::new();
                p = nominal_step(plant, top, &p);
            }
        }

        // the simulated neighbours of the one-node image publish their
        // references x~_j(t+N) (plan tick t) after the plan
        #[cfg(feature = "one-node")]
        {
            let mut out = Outbox::new();
            let mut p = x;
            let first = n;
            for k in 0..=n {
                if k >= first {
                    for (j, s) in plant.subsystems.iter().enumerate().skip(NODES) {
                        let Some(xj) = p.get(j) else { continue };
                        out.send(&Frame::Reference {
                            frame: Reference {
                                node: j as u8,
                                tick: (t + k).wrapping_sub(n) as u16,
                                counter: tx_sim.get_mut(j).map(|c| c.next_value()).unwrap_or(0),
                                x_ref: *xj,
                                u_ref: terminal_law(s, xj),
                            },
                            dims: DIMS,
                        });
                    }
                    deliver(&out, nodes, &mut coord);
                    out = Outbox::new();
                }
                p = nominal_step(plant, plant.scheduled_topology(t.wrapping_add(k)), &p);
            }
        }

        // the nodes: rounds of polls, each node's frames delivered at once; the
        // last round is the deadline (a switch tick's re-plan takes N rounds)
        let mut stepped = [false; NODES];
        for round in 0..rounds {
            for i in 0..NODES {
                let mut out = Outbox::new();
                let Some(node) = nodes.get_mut(i) else {
                    continue;
                };
                let (step, t0, t1) = probe.measure(|| {
                    let t0 = SYST::get_current();
                    let step = node.poll(round + 1 == rounds, &mut |id, d| out.push(id, d));
                    (step, t0, SYST::get_current())
                });
                if out.overflow {
                    fail("outbox overflow", t, i);
                }
                let c0 = SYST::get_current();
                deliver(&out, nodes, &mut coord);
                let c1 = SYST::get_current();
                let Some(step) = step else { continue };
                if let Some(s) = stepped.get_mut(i) {
                    *s = true;
                }
                let xi = x.get(i).copied().unwrap_or([0.0; NX]);
                // the input the coordinator decoded is the one the node computed
                let Some(ui) = coord.report(i).u else {
                    fail("frame codec: no actuation", t, i)
                };
                if ui.iter().zip(step.u.iter()).any(|(a, b)| a != b) {
                    fail("frame codec", t, i);
                }
                if let Some(slot) = u.get_mut(i) {
                    *slot = ui;
                }
                line.clear();
                line.str("step t=")
                    .u32(t)
                    .str(" node=")
                    .u32(i as u32 + 1)
                    .str(" topology=")
                    .str(plant.topology_names.get(top).copied().unwrap_or("?"))
                    .str(" x=")
                    .f32s(&xi)
                    .str(" u=")
                    .f32s(&ui)
                    .str(" status=")
                    .str(status_name(step.status))
                    .str(" qp=")
                    .str(qp_name(step.qp.status))
                    .str(" iterations=")
                    .u32(u32::from(step.qp.iterations))
                    .str(" systick=")
                    .u32(ticks(t0, t1))
                    .str(" codec=")
                    .u32(ticks(c0, c1));
                con.write(&line);
                if line.truncated {
                    fail("output line truncated", t, i);
                }
                if step.status != StepStatus::Optimal {
                    fail("step not Optimal", t, i);
                }
                // a re-plan late at the deadline, a switch inside the dwell time
                if nodes.get(i).is_some_and(|n| n.alarm() != 0) {
                    fail("node alarm", t, i);
                }
                // U_i from the tables (Eq. 11)
                if !plant
                    .subsystems
                    .get(i)
                    .is_some_and(|s| s.u_set.contains(&ui, TOL))
                {
                    fail("input out of U", t, i);
                }
            }
        }
        if stepped.iter().any(|s| !s) {
            fail("a node did not step", t, 0);
        }
        // the deadline: every node of this image answered (checked above);
        // the coordinator counts what is missing
        let _ = coord.deadline();

        x = plant_step(plant, top, &x, &u);
        for (i, xi) in x.iter().enumerate() {
            // X_i from the tables (Eq. 11)
            if !plant
                .subsystems
                .get(i)
                .is_some_and(|s| s.x_set.contains(xi, TOL))
            {
                fail("state out of X", t.wrapping_add(1), i);
            }
        }
    }

    let loop_stack = stack_used().max(probe.high);
    if !report_stack(&mut con, setup_stack, loop_stack, probe.node) {
        fail("stack reserve exhausted", STEPS, 0);
    }
    // every node re-planned at each switch of the signal in the run
    let switches = (1..STEPS)
        .filter(|&t| plant.scheduled_topology(t) != plant.scheduled_topology(t - 1))
        .count() as u32;
    let replans: u32 = nodes.iter().map(|n| n.stats().replans).sum();
    if replans != switches * NODES as u32 {
        fail("re-plans at the switches", STEPS, 0);
    }
    let stats = coord.stats();
    if stats.encode_errors != 0 || stats.rejected != 0 || stats.late != 0 || stats.duplicates != 0 {
        fail("coordinator counted a bad frame", STEPS, 0);
    }
    line.clear();
    line.str("DONE sse=").f32(sse);
    con.write(&line);
    exit(!line.truncated)
}
