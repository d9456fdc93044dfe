//! The replay harness image: the firmware's nodes checked against the host
//! kernel, step by step, on a recorded closed-loop run (issue 13).
//!
//! The recording (`dswmpc-sim trace SPEC --out FILE`, host-sim/src/trace.rs)
//! holds, in the order the host's in-process loop did them, every frame each
//! f32 node of the host was handed, every poll of it (with the deadline flag),
//! every frame it sent in that poll and its step's output. The run switches
//! topology (the spec's schedule), loses one frame on the bus (so that a
//! neighbour steps on a fallback) and every subsystem steps at every tick.
//! It is embedded here with `include_bytes!` (firmware/build.rs copies the
//! file named by `DSWMPC_REPLAY`), built against the tables of the same spec
//! (`DSWMPC_SPEC`).
//!
//! The image builds every subsystem's node from the tables
//! (`dswmpc_tables::Node`, the self-test's node type, at the tables' exact
//! capacities, not the host's), hands each node the recorded frames in order
//! and polls it as recorded: open loop, so each node sees exactly its
//! recorded inputs. It checks, for every poll:
//! - the frames the node sent: the same ids, in the same order, byte for byte;
//! - whether it stepped, and the step's output bit for bit: status, QP status
//!   and iterations, u, x~(t+N), u~(t+N), x^(0|t) (f32 bits), the
//!   reference's tick, the mode and the dwell time.
//!
//! Bit-equality holds because both sides run the same Rust code on IEEE f32
//! (no FMA contraction: rustc never fuses; `libm::sqrtf` is correctly rounded
//! on both) in the same order of operations; the capacities only size the
//! arrays. No tolerance is allowed.
//!
//! Output (semihosting), one line per step, then the stack and the summary:
//!
//! ```text
//! calibration instructions=<n> systick=<ticks>
//! replay recording spec=<name> ticks=<n> steps=<n> switches=<n> replans=<n> fallbacks=<n> lost=<n> bytes=<n>
//! replay t=<t> node=<i> instructions=<node poll instructions> iterations=<QP iterations> status=<StepStatus> match=<0|1>
//! mismatch t=<t> node=<i> what=<...>          (the first few mismatches)
//! stack used=<bytes> setup=<bytes> loop=<bytes> reserve=<bytes>
//! steps=N mismatches=M worst_instructions=W median_instructions=D
//! ```
//!
//! `instructions` is the SysTick time of the node's poll that ran the step
//! (the step, the QP and the encoding of its frames; not the decoding of the
//! frames it received), in instructions: under `qemu-system-arm -icount
//! shift=0` one tick is 40 instructions, measured by the calibration loop.
//! `node` is 1-based. `status` is the firmware node's. `match=0` if any poll
//! of that node since its previous step differed. M counts the polls that
//! differed (and a recording that cannot be read, or is for other tables,
//! counts as one); N the recorded steps replayed. The median is the lower
//! median over the firmware's steps.
//!
//! The image exits through semihosting with success only if M = 0 and N is
//! the recording's step count. It holds no panic path (`--features
//! panic-never` links it).
#![no_std]
#![no_main]

// line and support are shared with the self-test (src/main.rs), which uses
// all of them
#[allow(dead_code)]
#[path = "../line.rs"]
mod line;
#[path = "replay/recording.rs"]
mod recording;
#[allow(dead_code)]
#[path = "../support.rs"]
mod support;
#[path = "replay/wcet.rs"]
mod wcet;

use core::mem::MaybeUninit;

use cortex_m::peripheral::SYST;
use cortex_m_rt::entry;

use dswmpc_kernel::controller::{Settings, StepOutput};
use dswmpc_kernel::frames::MAX_PAYLOAD;
use dswmpc_kernel::tables::SubsystemTable;
use dswmpc_tables::{CAPACITY, NODES_F32, PLANT_F32, SUBSYSTEMS};

use line::Line;
use recording::{header, step_equal, Bad, Header, Reader};
use support::{
    boot, exit, fail, init_nodes, repaint_stack, report_stack, stack_used, status_name, ticks,
    Console, Ctl, StackProbe, CALIBRATION_INSNS,
};

/// The recording (firmware/build.rs: the file named by `DSWMPC_REPLAY`, or
/// nothing).
static RECORDING: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/replay.bin"));

const NX: usize = CAPACITY.nx;
const NU: usize = CAPACITY.nu;
const M: usize = SUBSYSTEMS;

/// Frames one poll may send: N start-up references or N re-plan samples, then
/// actuation, reference, heartbeat, with room for a horizon of 16.
const OUT_CAP: usize = 20;
/// Steps whose instruction counts are kept for the median.
const MAX_STEPS: usize = 2048;
/// Mismatches described in detail (the rest are only counted).
const MAX_DETAILS: u32 = 8;

type Output = StepOutput<f32, NX, NU>;

/// The nodes, in .bss. Written once by `main` before any use.
static mut NODES_MEM: MaybeUninit<[Ctl; M]> = MaybeUninit::uninit();
/// The worst-case probes' scratch (wcet.rs), in .bss.
static mut PROBE_SCRATCH: [f32; wcet::SCRATCH] = [0.0; wcet::SCRATCH];
/// Instructions of every step's poll, for the median.
static mut STEP_INSNS: [u32; MAX_STEPS] = [0; MAX_STEPS];

// ---------------------------------------------------------------------------

/// The frames one poll sent, as sent.
type Outbox = support::Outbox<OUT_CAP, MAX_PAYLOAD>;

/// Sort in place (insertion sort: a few hundred values, no panic path).
fn sort(v: &mut [u32]) {
    for i in 1..v.len() {
        let mut j = i;
        while j > 0 {
            match v.get_mut(j - 1..=j) {
                Some([a, b]) if *a > *b => core::mem::swap(a, b),
                _ => break,
            }
            j -= 1;
        }
    }
}

/// What the replay counted.
struct Tally {
    steps: u32,
    mismatches: u32,
    worst: u32,
    /// Instructions of the firmware's steps (`STEP_INSNS`), kept.
    kept: usize,
    /// The stack of the nodes' polls, and of the whole run.
    stack: StackProbe,
}

/// The nodes' QP cap, if the recording was made with one below the tables'
/// (`dswmpc-sim trace --max-iterations K`): DSWMPC_REPLAY_CAP=K at build
/// time. Unset or unreadable: the tables' own.
const REPLAY_CAP: Option<u16> = match option_env!("DSWMPC_REPLAY_CAP") {
    Some(v) => parse_u16(v.as_bytes()),
    None => None,
};

/// A decimal u16 (None for anything else), at compile time.
const fn parse_u16(b: &[u8]) -> Option<u16> {
    if b.is_empty() {
        return None;
    }
    let (mut i, mut v) = (0, 0u32);
    while i < b.len() {
        let d = b[i];
        if d < b'0' || d > b'9' {
            return None;
        }
        v = v * 10 + (d - b'0') as u32;
        if v > u16::MAX as u32 {
            return None;
        }
        i += 1;
    }
    Some(v as u16)
}

/// The nodes' settings: the defaults, with the replay's cap.
pub fn settings() -> Settings {
    Settings {
        max_iterations: REPLAY_CAP,
        ..Settings::default()
    }
}

/// One poll of a node and the SysTick before and after it. Out of line: the
/// poll that `scripts/wcet.py` finds in QEMU's instruction trace.
#[inline(never)]
fn timed_poll(node: &mut Ctl, deadline: bool, out: &mut Outbox) -> (Option<Output>, u32, u32) {
    let t0 = SYST::get_current();
    let step = node.poll(deadline, &mut |id, d| out.push(id, d));
    (step, t0, SYST::get_current())
}

/// The recorded frames and step of a poll against what the node did: whether
/// the host stepped, and the first difference, if any.
fn judge_poll(
    r: &mut Reader,
    out: &Outbox,
    step: Option<&Output>,
    sub: &SubsystemTable<'_, f32>,
    tally: &mut Tally,
) -> Result<(bool, Option<&'static str>), Bad> {
    let mut wrong = None;
    if out.overflow {
        wrong = Some("more frames than the outbox holds");
    }
    let sent = r.varint()? as usize;
    if sent != out.n && wrong.is_none() {
        wrong = Some("number of frames sent");
    }
    for k in 0..sent {
        let id = r.u16()?;
        let data = r.bytes()?;
        if out.frame(k) != Some((id, data)) && wrong.is_none() {
            wrong = Some("a frame sent (id or bytes)");
        }
    }
    let recorded = match r.u8()? {
        0 => false,
        1 => true,
        _ => return Err(Bad("bad option tag")),
    };
    if recorded {
        tally.steps += 1;
        if !step_equal(r, step, sub.nx, sub.nu)? && wrong.is_none() {
            wrong = Some(if step.is_some() {
                "the step's output (status, QP, bits of u, x_ref, u_ref, x_nominal, tick, mode, dwell)"
            } else {
                "no step where the host stepped"
            });
        }
    } else if step.is_some() && wrong.is_none() {
        wrong = Some("a step where the host did not step");
    }
    Ok((recorded, wrong))
}

/// Replay the events; Err for a recording that cannot be read.
fn replay(
    r: &mut Reader,
    h: &Header,
    nodes: &mut [Ctl; M],
    insns: &mut [u32; MAX_STEPS],
    per_tick: u64,
    con: &mut Console,
    tally: &mut Tally,
) -> Result<(), Bad> {
    let mut t: u32 = 0;
    // per node: a poll since its previous step differed
    let mut dirty = [false; M];
    let mut line = Line::new();
    let mut details = 0u32;
    let mut mismatch = |line: &mut Line, con: &mut Console, t: u32, node: usize, what: &str| {
        if details < MAX_DETAILS {
            details += 1;
            line.clear();
            line.str("mismatch t=")
                .u32(t)
                .str(" node=")
                .u32(node as u32 + 1)
                .str(" what=")
                .str(what);
            con.write(line);
        }
    };
    for _ in 0..h.events {
        match r.varint()? {
            // Tick { t, topology }
            0 => {
                t = r.varint()?;
                r.varint()?;
            }
            // Rx { node, id, data }
            1 => {
                let i = usize::from(r.u8()?);
                let id = r.u16()?;
                let data = r.bytes()?;
                let node = nodes.get_mut(i).ok_or(Bad("node index"))?;
                node.receive(u32::from(id), data);
            }
            // Poll { node, deadline, sent, step }
            2 => {
                let i = usize::from(r.u8()?);
                let deadline = r.bool()?;
                let node = nodes.get_mut(i).ok_or(Bad("node index"))?;
                let sub = PLANT_F32.subsystems.get(i).ok_or(Bad("node index"))?;
                let mut out = Outbox::new();
                let (step, t0, t1) = tally.stack.measure(|| timed_poll(node, deadline, &mut out));
                let (recorded, wrong) = judge_poll(r, &out, step.as_ref(), sub, tally)?;
                let ok = wrong.is_none();
                let what = wrong.unwrap_or("");
                let flag = dirty.get_mut(i).ok_or(Bad("node index"))?;
                if !ok {
                    tally.mismatches += 1;
                    *flag = true;
                    mismatch(&mut line, con, t, i, what);
                }
                if recorded || step.is_some() {
                    let n = ticks(t0, t1);
                    let instructions =
                        u32::try_from(u64::from(n) * u64::from(CALIBRATION_INSNS) / per_tick)
                            .unwrap_or(u32::MAX);
                    if step.is_some() {
                        tally.worst = tally.worst.max(instructions);
                        let slot = insns
                            .get_mut(tally.kept)
                            .ok_or(Bad("more steps than the image keeps for the median"))?;
                        *slot = instructions;
                        tally.kept += 1;
                    }
                    line.clear();
                    line.str("replay t=")
                        .u32(t)
                        .str(" node=")
                        .u32(i as u32 + 1)
                        .str(" instructions=")
                        .u32(instructions)
                        .str(" iterations=")
                        .u32(step.map_or(0, |s| u32::from(s.qp.iterations)))
                        .str(" status=")
                        .str(step.map_or("None", |s| status_name(s.status)))
                        .str(" match=")
                        .u32(u32::from(!*flag));
                    con.write(&line);
                    *flag = false;
                }
            }
            _ => return Err(Bad("unknown event")),
        }
    }
    if !r.done() {
        return Err(Bad("bytes after the last event"));
    }
    Ok(())
}

#[entry]
fn main() -> ! {
    let (mut con, calibration) = boot();

    let mut line = Line::new();
    let mut tally = Tally {
        steps: 0,
        mismatches: 0,
        worst: 0,
        kept: 0,
        stack: StackProbe::default(),
    };
    let mut r = Reader {
        buf: RECORDING,
        pos: 0,
    };
    let mut expected_steps = None;
    let mut setup_stack = 0;
    let result = if RECORDING.is_empty() {
        Err(Bad("no recording (build with DSWMPC_REPLAY=FILE)"))
    } else {
        header(&mut r).and_then(|h| {
            line.str("replay recording spec=")
                .str(core::str::from_utf8(h.spec).unwrap_or("?"))
                .str(" ticks=")
                .u32(h.ticks)
                .str(" steps=")
                .u32(h.steps)
                .str(" switches=")
                .u32(h.switches)
                .str(" replans=")
                .u32(h.replans)
                .str(" fallbacks=")
                .u32(h.fallbacks)
                .str(" lost=")
                .u32(h.lost)
                .str(" bytes=")
                .u32(RECORDING.len() as u32);
            con.write(&line);
            expected_steps = Some(h.steps);

            let mem = &raw mut NODES_MEM;
            // SAFETY: main runs once and is the only user of NODES_MEM.
            let mem = unsafe { &mut *mem };
            let nodes = match init_nodes(mem, &NODES_F32, settings()) {
                Ok(nodes) => nodes,
                Err((k, why)) => fail(why, 0, k),
            };
            let insns = &raw mut STEP_INSNS;
            // SAFETY: main runs once and is the only user of STEP_INSNS.
            let insns = unsafe { &mut *insns };
            setup_stack = stack_used();
            repaint_stack();
            replay(
                &mut r,
                &h,
                nodes,
                insns,
                u64::from(calibration),
                &mut con,
                &mut tally,
            )
        })
    };
    if let Err(Bad(why)) = result {
        tally.mismatches += 1;
        line.clear();
        line.str("FAIL recording: ")
            .str(why)
            .str(" at byte ")
            .u32(r.pos as u32);
        con.write(&line);
    }
    let loop_stack = stack_used().max(tally.stack.high);
    // the worst-case probes, after the replay (their stack is not the loop's)
    let scratch = &raw mut PROBE_SCRATCH;
    // SAFETY: main runs once and is the only user of PROBE_SCRATCH.
    let probes = wcet::run(&mut con, &mut line, unsafe { &mut *scratch });
    let stack_ok = report_stack(&mut con, setup_stack, loop_stack, tally.stack.node);

    let insns = &raw mut STEP_INSNS;
    // SAFETY: the replay is over; main is the only user of STEP_INSNS.
    let insns = unsafe { &mut *insns };
    let kept = insns.get_mut(..tally.kept).unwrap_or(&mut []);
    sort(kept);
    let median = kept
        .get(kept.len().saturating_sub(1) / 2)
        .copied()
        .unwrap_or(0);
    line.clear();
    line.str("steps=")
        .u32(tally.steps)
        .str(" mismatches=")
        .u32(tally.mismatches)
        .str(" worst_instructions=")
        .u32(tally.worst)
        .str(" median_instructions=")
        .u32(median);
    con.write(&line);
    let ok = tally.mismatches == 0
        && expected_steps == Some(tally.steps)
        && stack_ok
        && !line.truncated
        && probes.missed == 0;
    exit(ok)
}
