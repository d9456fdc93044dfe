//! DSwMPC node firmware for the Cortex-M4F, run on the MPS2-AN386 as
//! qemu-system-arm emulates it.
//!
//! The self-test: the paper's Example 1 closed loop on the target. The four
//! subsystems' nodes (`dswmpc_kernel::node::Node<f32, 2, 1, 3, 7, 8, 4>`, the same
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

use dswmpc_kernel::controller::{Settings, StepOutput, StepStatus};
use dswmpc_kernel::coordinator::plant_step;
#[cfg(feature = "one-node")]
use dswmpc_kernel::frames::{Dims, Frame, Reference, Replan, TxCounter, MAX_PAYLOAD};
use dswmpc_kernel::linalg::matvec;
use dswmpc_kernel::tables::{PlantTable, StartTable, SubsystemTable};
use dswmpc_tables::{Coordinator, CAPACITY, NODES_F32, PLANT_F32, START_F32, SUBSYSTEMS};

use line::Line;
use support::{
    boot, exit, fail, init_nodes, outcome, repaint_stack, report_stack, stack_used, ticks, Console,
    Ctl, StackProbe,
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

/// Delivery rounds per tick beyond the horizon N (a re-plan at a switch
/// needs one); the last round is the deadline.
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
    // calibration: a loop of a known instruction count (subs + bne)
    let (mut con, _) = boot();
    if cfg!(feature = "overflow-probe") {
        support::overflow_stack(&mut con);
    }
    check_sqrt(&mut con);
    // the coordinator stays in main's frame: the loop borrows it (one copy on
    // the 6 KiB stack)
    let plant: &'static PlantTable<f32> = &PLANT_F32;
    let Ok(mut coord) = Coord::new(plant) else {
        fail("coordinator setup", 0, 0)
    };
    let mut run = ClosedLoop::set_up(con, plant, &mut coord);
    for t in 0..STEPS {
        run.tick(t);
    }
    run.verdict()
}

/// The self-test's closed loop: the plant and coordinator, the nodes, and
/// what is measured of them.
struct ClosedLoop<'c> {
    plant: &'static PlantTable<'static, f32>,
    coord: &'c mut Coord,
    nodes: &'static mut [Ctl; NODES],
    /// The coordinator's start-up plan from the spec's x0, in the tables.
    start: &'static StartTable<'static, f32>,
    con: Console,
    line: Line,
    probe: StackProbe,
    /// The stack the setup needed.
    setup_stack: usize,
    /// The plant's state.
    x: [[f32; NX]; M],
    sse: f32,
    /// The simulated neighbours' Reference and Replan streams.
    #[cfg(feature = "one-node")]
    sims: SimCounters,
}

/// What one node's step took: SysTick ticks of its poll (step and encoding)
/// and of the delivery of its frames (decoding).
struct StepTicks {
    poll: u32,
    codec: u32,
}

impl<'c> ClosedLoop<'c> {
    /// The nodes built in place, the plant at the spec's x0; then the stack
    /// is painted again to measure the loop alone.
    fn set_up(
        con: Console,
        plant: &'static PlantTable<'static, f32>,
        coord: &'c mut Coord,
    ) -> Self {
        // the one-node image simulates the other subsystems itself
        #[cfg(feature = "one-node")]
        for j in NODES..M {
            coord.simulate(j);
        }
        let mem = &raw mut NODES_MEM;
        // SAFETY: main runs once and is the only user of NODES_MEM.
        let mem = unsafe { &mut *mem };
        let nodes = match init_nodes(mem, &NODE_TABLES, Settings::default()) {
            Ok(nodes) => nodes,
            Err((k, why)) => fail(why, 0, k),
        };
        let setup_stack = stack_used();
        repaint_stack();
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
        ClosedLoop {
            plant,
            coord,
            nodes,
            start,
            con,
            line: Line::new(),
            probe: StackProbe::default(),
            setup_stack,
            x,
            sse: 0.0,
            #[cfg(feature = "one-node")]
            sims: SimCounters::new(plant),
        }
    }

    /// One tick: the plant's frames, the simulated neighbours' (one-node
    /// image), the nodes' rounds, the deadline, and the plant's step with
    /// the state checked against X.
    fn tick(&mut self, t: u32) {
        let plant = self.plant;
        let top = plant.scheduled_topology(t);
        for xi in self.x.iter() {
            for v in xi {
                self.sse += v * v;
            }
        }
        // the inputs applied: the nodes' decoded Actuation frames; the
        // simulated neighbours of the one-node image use their terminal law
        let mut u = [[0.0f32; NU]; M];
        for ((s, ui), xi) in plant.subsystems.iter().zip(u.iter_mut()).zip(self.x.iter()) {
            *ui = terminal_law(s, xi);
        }
        self.plant_frames(t, top);
        #[cfg(feature = "one-node")]
        {
            self.simulated_replan(t, top);
            self.simulated_references(t);
        }
        self.node_rounds(t, top, &mut u);
        // the deadline: every node of this image answered (checked in
        // node_rounds); the coordinator counts what is missing
        let _ = self.coord.deadline();
        self.x = plant_step(plant, top, &self.x, &u);
        for (i, xi) in self.x.iter().enumerate() {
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

    /// The plant's Sync and every Measurement, through the coordinator; at
    /// t = 0 also every node's start-up window on the node's own Reference
    /// id: x~_j(k), u~_j(k) with plan tick k - N and counter k
    /// (docs/frames.md, "Start-up"), one node's window at a time.
    fn plant_frames(&mut self, t: u32, top: usize) {
        let mut out = Outbox::new();
        let x = &self.x;
        self.coord.begin(
            t as u16,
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
        deliver(&out, self.nodes, self.coord);
        if t != 0 {
            return;
        }
        for (j, w) in self.start.windows.iter().enumerate() {
            let mut out = Outbox::new();
            self.coord
                .send_start_window(j, w, &mut |id, d| out.push(id, d));
            if out.overflow {
                fail("outbox overflow", t, j);
            }
            deliver(&out, self.nodes, self.coord);
        }
    }

    /// The nodes: rounds of polls, each node's frames delivered at once; the
    /// last round is the deadline (a switch tick's re-plan takes N rounds).
    /// The decoded inputs go into `u`.
    fn node_rounds(&mut self, t: u32, top: usize, u: &mut [[f32; NU]; M]) {
        let rounds = self.plant.horizon + EXTRA_ROUNDS;
        let mut stepped = [false; NODES];
        for round in 0..rounds {
            for i in 0..NODES {
                let mut out = Outbox::new();
                let Some(node) = self.nodes.get_mut(i) else {
                    continue;
                };
                let (step, t0, t1) = self.probe.measure(|| {
                    let t0 = SYST::get_current();
                    let step = node.poll(round + 1 == rounds, &mut |id, d| out.push(id, d));
                    (step, t0, SYST::get_current())
                });
                if out.overflow {
                    fail("outbox overflow", t, i);
                }
                let c0 = SYST::get_current();
                deliver(&out, self.nodes, self.coord);
                let c1 = SYST::get_current();
                let Some(step) = step else { continue };
                if let Some(s) = stepped.get_mut(i) {
                    *s = true;
                }
                let took = StepTicks {
                    poll: ticks(t0, t1),
                    codec: ticks(c0, c1),
                };
                let ui = self.check_step(t, (i, top), &step, &took);
                if let Some(slot) = u.get_mut(i) {
                    *slot = ui;
                }
            }
        }
        if stepped.iter().any(|s| !s) {
            fail("a node did not step", t, 0);
        }
    }

    /// Node i's step at t in topology `top`: the input the coordinator
    /// decoded is the one the node computed, the step line, then the
    /// verdicts (Optimal, no alarm, the input in U). Returns the input.
    fn check_step(
        &mut self,
        t: u32,
        (i, top): (usize, usize),
        step: &StepOutput<f32, NX, NU>,
        took: &StepTicks,
    ) -> [f32; NU] {
        let plant = self.plant;
        let xi = self.x.get(i).copied().unwrap_or([0.0; NX]);
        let Some(ui) = self.coord.report(i).u else {
            fail("frame codec: no actuation", t, i)
        };
        if ui.iter().zip(step.u.iter()).any(|(a, b)| a != b) {
            fail("frame codec", t, i);
        }
        let line = &mut self.line;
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
            .f32s(&ui);
        outcome(line, step.status, step.qp)
            .str(" systick=")
            .u32(took.poll)
            .str(" codec=")
            .u32(took.codec);
        self.con.write(line);
        if line.truncated {
            fail("output line truncated", t, i);
        }
        if step.status != StepStatus::Optimal {
            fail("step not Optimal", t, i);
        }
        // a re-plan late at the deadline, a switch inside the dwell time
        if self.nodes.get(i).is_some_and(|n| n.alarm() != 0) {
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
        ui
    }

    /// After the loop: the stack, every node's re-plan at each switch, the
    /// coordinator's counts of bad frames, and the SSE line.
    fn verdict(mut self) -> ! {
        let plant = self.plant;
        let loop_stack = stack_used().max(self.probe.high);
        if !report_stack(&mut self.con, self.setup_stack, loop_stack, self.probe.node) {
            fail("stack reserve exhausted", STEPS, 0);
        }
        // every node re-planned at each switch of the signal in the run
        let switches = (1..STEPS)
            .filter(|&t| plant.scheduled_topology(t) != plant.scheduled_topology(t - 1))
            .count() as u32;
        let replans: u32 = self.nodes.iter().map(|n| n.stats().replans).sum();
        if replans != switches * NODES as u32 {
            fail("re-plans at the switches", STEPS, 0);
        }
        let stats = self.coord.stats();
        if stats.encode_errors != 0
            || stats.rejected != 0
            || stats.late != 0
            || stats.duplicates != 0
        {
            fail("coordinator counted a bad frame", STEPS, 0);
        }
        self.line.clear();
        self.line.str("DONE sse=").f32(self.sse);
        self.con.write(&self.line);
        exit(!self.line.truncated)
    }
}

/// The simulated neighbours' Reference streams (they go on from the plan's
/// N frames) and Replan streams, in the one-node image.
#[cfg(feature = "one-node")]
struct SimCounters {
    reference: [TxCounter; M],
    replan: [TxCounter; M],
}

#[cfg(feature = "one-node")]
impl SimCounters {
    fn new(plant: &PlantTable<f32>) -> Self {
        SimCounters {
            reference: [TxCounter(plant.horizon as u8); M],
            replan: [TxCounter::default(); M],
        }
    }
}

#[cfg(feature = "one-node")]
impl ClosedLoop<'_> {
    /// At a switch the simulated neighbours send their re-plan's y(0), their
    /// measured state (they take x for x^); the node runs the re-plan from
    /// them (`dswmpc_kernel::replan`).
    fn simulated_replan(&mut self, t: u32, top: usize) {
        let plant = self.plant;
        if t == 0 || top == plant.scheduled_topology(t - 1) {
            return;
        }
        let mut out = Outbox::new();
        for (j, s) in plant.subsystems.iter().enumerate().skip(NODES) {
            let Some(yj) = self.x.get(j) else { continue };
            out.send(&Frame::Replan {
                frame: Replan {
                    node: j as u8,
                    tick: t as u16,
                    round: 0,
                    counter: self
                        .sims
                        .replan
                        .get_mut(j)
                        .map(|c| c.next_value())
                        .unwrap_or(0),
                    x: *yj,
                    u: terminal_law(s, yj),
                },
                dims: DIMS,
            });
        }
        deliver(&out, self.nodes, self.coord);
    }

    /// The simulated neighbours publish their references x~_j(t+N) (plan
    /// tick t) after the plan.
    fn simulated_references(&mut self, t: u32) {
        let plant = self.plant;
        let n = plant.horizon as u32;
        let mut out = Outbox::new();
        let mut p = self.x;
        for k in 0..=n {
            if k >= n {
                for (j, s) in plant.subsystems.iter().enumerate().skip(NODES) {
                    let Some(xj) = p.get(j) else { continue };
                    out.send(&Frame::Reference {
                        frame: Reference {
                            node: j as u8,
                            tick: (t + k).wrapping_sub(n) as u16,
                            counter: self
                                .sims
                                .reference
                                .get_mut(j)
                                .map(|c| c.next_value())
                                .unwrap_or(0),
                            x_ref: *xj,
                            u_ref: terminal_law(s, xj),
                        },
                        dims: DIMS,
                    });
                }
                deliver(&out, self.nodes, self.coord);
                out = Outbox::new();
            }
            p = nominal_step(plant, plant.scheduled_topology(t.wrapping_add(k)), &p);
        }
    }
}
