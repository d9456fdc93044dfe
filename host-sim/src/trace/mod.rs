//! `dswmpc-sim trace`: record a closed-loop run of the f32 nodes, frame by
//! frame, for the firmware replay harness (`firmware/src/bin/replay.rs`).
//!
//! The run is the in-process closed loop of [`crate::sim::NodeLoop`] (the
//! nodes of `dswmpc-sim run`, in f32) under the spec's switching signal (or,
//! for a spec that scripts none, the seeded random admissible signal of
//! `run`), from the spec's x0 with the host's start-up plan, with exactly one
//! frame lost on the bus ([`LossBus`]: by default subsystem 1's Reference
//! frame of tick 1, so that its neighbours step on a fallback). A [`Tap`]
//! records, in the order the loop did them, for every subsystem:
//! - every frame the node was handed (id and payload),
//! - every poll (the deadline flag), every frame it sent in that poll (id and
//!   payload) and its step's output (status, QP status and iterations, u,
//!   x~(t+N), u~(t+N), x^(0|t), the reference's tick, mode and dwell time, the
//!   floats as their f32 bits).
//!
//! A node of the firmware fed the same frames and polled the same way must
//! send the same bytes and compute the same bits: the replay checks that.
//! The recording is refused unless the run has a switch (and re-plans), a
//! fallback and the lost frame, and every subsystem stepped at every tick.
//!
//! The file is [`Recording`] in postcard (a magic, a version, a header, the
//! events); the firmware reads it with its own decoder of the same wire
//! format (varint lengths and integers, f32 little-endian), so the field
//! order here is the file format: change it only with [`VERSION`].
//! Deterministic: the same spec and options give the same bytes.

use crate::app::{read_inputs, AppError, RunOptions};
use crate::bus::CanFrame;
use crate::plant::Plant;
use crate::sim::{NodeLoop, SimStep, Tap};
use dswmpc_kernel::controller::{Settings, StepStatus};
use dswmpc_kernel::real::Real;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

mod loss;

pub use loss::{Loss, LossBus};

/// The first bytes of a recording.
pub const MAGIC: [u8; 4] = *b"DSWR";
/// The format version (the field order of [`Recording`] and [`Event`]).
pub const VERSION: u8 = 1;
/// A recording is embedded in the replay image (`include_bytes!`): refuse one
/// larger than this.
pub const MAX_BYTES: usize = 96 * 1024;

/// A recorded run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Recording {
    pub magic: [u8; 4],
    pub version: u8,
    /// The spec's name (the tables' `name`): the replay image checks it is
    /// built for the same plant.
    pub spec: String,
    pub horizon: u8,
    /// (nx, nu) per subsystem.
    pub dims: Vec<(u8, u8)>,
    /// Ticks run, steps recorded (every subsystem at every tick).
    pub ticks: u32,
    pub steps: u32,
    /// Switches of the signal in the run, re-plans begun by the nodes, steps
    /// on a fallback (FallbackQp, FallbackReference), frames lost on the bus.
    pub switches: u32,
    pub replans: u32,
    pub fallbacks: u32,
    pub lost: u32,
    pub events: Vec<Event>,
}

/// What happened, in the loop's order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Event {
    /// Tick `t` opens in `topology` (an index into the tables' topologies).
    Tick { t: u32, topology: u32 },
    /// `node` (0-based) was handed this frame.
    Rx { node: u8, id: u16, data: Vec<u8> },
    /// `node` was polled (with the deadline passed or not): the frames it
    /// sent, in order, and its step if one ran.
    Poll {
        node: u8,
        deadline: bool,
        sent: Vec<TxFrame>,
        step: Option<StepRecord>,
    },
}

/// A frame a node sent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TxFrame {
    pub id: u16,
    pub data: Vec<u8>,
}

/// A step's output (`StepOutput`), the vectors cut to the subsystem's sizes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// `StepStatus as u8`, `QpStatus as u8`.
    pub status: u8,
    pub qp_status: u8,
    pub iterations: u16,
    pub ref_tick: u32,
    pub mode: u8,
    pub dwell: u8,
    pub u: Vec<f32>,
    pub x_ref: Vec<f32>,
    pub u_ref: Vec<f32>,
    pub x_nominal: Vec<f32>,
}

/// The [`Tap`] that writes the events.
struct Recorder {
    dims: Vec<(usize, usize)>,
    events: Vec<Event>,
    steps: u32,
    fallbacks: u32,
    /// Steps per subsystem.
    stepped: Vec<u32>,
}

fn cut<T: Real>(v: &[T], n: usize) -> Vec<f32> {
    // the f32 nodes' own values: to_f64 and back is exact
    v.iter().take(n).map(|x| x.to_f64() as f32).collect()
}

impl<T: Real> Tap<T> for Recorder {
    fn tick(&mut self, t: usize, topology: usize) {
        self.events.push(Event::Tick {
            t: t as u32,
            topology: topology as u32,
        });
    }

    fn received(&mut self, node: usize, id: u32, data: &[u8]) {
        self.events.push(Event::Rx {
            node: node as u8,
            id: id as u16,
            data: data.to_vec(),
        });
    }

    fn polled(&mut self, node: usize, deadline: bool, sent: &[CanFrame], out: Option<&SimStep<T>>) {
        let (nx, nu) = self.dims.get(node).copied().unwrap_or((0, 0));
        let step = out.map(|o| {
            self.steps += 1;
            if let Some(s) = self.stepped.get_mut(node) {
                *s += 1;
            }
            if matches!(
                o.status,
                StepStatus::FallbackQp | StepStatus::FallbackReference
            ) {
                self.fallbacks += 1;
            }
            StepRecord {
                status: o.status as u8,
                qp_status: o.qp.status as u8,
                iterations: o.qp.iterations,
                ref_tick: o.ref_tick,
                mode: o.mode,
                dwell: o.dwell,
                u: cut(&o.u, nu),
                x_ref: cut(&o.x_ref, nx),
                u_ref: cut(&o.u_ref, nu),
                x_nominal: cut(&o.x_nominal, nx),
            }
        });
        self.events.push(Event::Poll {
            node: node as u8,
            deadline,
            sent: sent
                .iter()
                .map(|f| TxFrame {
                    id: f.id as u16,
                    data: f.data.clone(),
                })
                .collect(),
            step,
        });
    }
}

/// Options of `trace`.
#[derive(Debug, Clone)]
pub struct TraceOptions {
    pub spec: PathBuf,
    pub out: PathBuf,
    pub steps: usize,
    /// Seed of the random signal of a spec that scripts none.
    pub seed: u64,
    pub loss: Loss,
    /// Also write a copy with one step's recorded u[0] one ulp off (the
    /// replay image must then fail).
    pub corrupt_out: Option<PathBuf>,
    /// The nodes' QP cap, if not the tables' (the replay image must be built
    /// with the same: DSWMPC_REPLAY_CAP).
    pub max_iterations: Option<u16>,
}

/// Record the run (sans-IO but for the design): the recording, checked.
pub fn record(o: &TraceOptions) -> Result<Recording, AppError> {
    let mut ro = RunOptions::new(&o.spec, ".");
    ro.steps = o.steps;
    ro.seed = o.seed;
    let inputs = read_inputs(&ro)?;
    let (spec, signal, x0) = (&inputs.spec, &inputs.signal, &inputs.x0);
    // designed and lowered, not verified: the firmware's tables of the same
    // spec (tables/build.rs) are, and the test command builds them for the
    // replay; skipping it here saves a third of a design
    let nop = &dswmpc_codegen::design::NoProgress;
    let design =
        dswmpc_codegen::pipeline::design(spec, nop).map_err(|e| AppError::design(e.to_string()))?;
    let data = dswmpc_codegen::lower::lower(&design, nop)
        .map_err(|e| AppError::design(e.to_string()))?
        .plant;
    let arena = bumpalo::Bump::new();
    let tables = data.tables_in::<f32>(&arena);
    let plant = Plant::new(spec);
    let r = record_on(tables, &plant, signal, x0, o)?;
    // the loop is deterministic (no clock, no hash order): a second run
    // from the same tables must give the same recording
    if record_on(tables, &plant, signal, x0, o)? != r {
        return Err(AppError::design(
            "two runs from the same tables gave different recordings",
        ));
    }
    Ok(r)
}

/// Record the run of `tables` (the closed loop and its checks).
fn record_on(
    tables: &dswmpc_kernel::tables::PlantTable<'_, f32>,
    plant: &Plant,
    signal: &crate::signal::Signal,
    x0: &[nalgebra::DVector<f64>],
    o: &TraceOptions,
) -> Result<Recording, AppError> {
    let plan = dswmpc_host::startup::plan(tables, signal.at(0), x0, tables.dwell_time)
        .map_err(|e| AppError::design(format!("no start-up plan from the spec's x0: {e}")))?;
    let mut lp = NodeLoop::new(
        "dswmpc",
        tables,
        plant,
        x0,
        Some(&plan),
        Settings {
            max_iterations: o.max_iterations,
            ..Settings::default()
        },
    )
    .map_err(|e| AppError::design(e.to_string()))?;
    let m = tables.subsystems.len();
    let dims: Vec<(usize, usize)> = tables.subsystems.iter().map(|s| (s.nx, s.nu)).collect();
    let mut rec = Recorder {
        dims: dims.clone(),
        events: Vec::new(),
        steps: 0,
        fallbacks: 0,
        stepped: vec![0; m],
    };
    let mut bus = LossBus::new(o.loss);
    for t in 0..signal.len() {
        bus.tick = t;
        lp.step_tapped(signal.at(t), &mut bus, &mut None, &mut rec)
            .map_err(|e| AppError::design(e.to_string()))?;
    }
    let ticks = signal.len();
    let switches = (1..ticks)
        .filter(|&t| signal.at(t) != signal.at(t - 1))
        .count();
    let replans: u32 = (0..m)
        .filter_map(|i| lp.node(i).map(|n| n.stats().replans))
        .sum();
    // steps of a node whose input the plant replaced, and References sent
    // again (docs/notes.md, "Single faults")
    let recovered: u32 = (0..m)
        .filter_map(|i| lp.node(i).map(|n| n.stats().replaced + n.stats().resent))
        .sum();
    let r = Recording {
        magic: MAGIC,
        version: VERSION,
        spec: tables.name.to_string(),
        horizon: tables.horizon as u8,
        dims: dims.iter().map(|&(nx, nu)| (nx as u8, nu as u8)).collect(),
        ticks: ticks as u32,
        steps: rec.steps,
        switches: switches as u32,
        replans,
        fallbacks: rec.fallbacks,
        lost: bus.lost.len() as u32,
        events: rec.events,
    };
    // what the harness is for: refuse a run that does not exercise it
    let mut missing = Vec::new();
    if r.switches == 0 || r.replans == 0 {
        missing.push(format!(
            "a switch with re-plans ({} switches, {} re-plans)",
            r.switches, r.replans
        ));
    }
    if r.fallbacks == 0 && recovered == 0 {
        missing.push("a fallback step or a recovery".to_string());
    }
    if r.lost == 0 {
        missing.push(format!(
            "the lost frame (no frame with id {:#x} at tick {})",
            o.loss.id, o.loss.tick
        ));
    }
    if let Some(i) = rec.stepped.iter().position(|&s| s as usize != ticks) {
        missing.push(format!(
            "every subsystem stepping at every tick (subsystem {} stepped {} times in {ticks} ticks)",
            i + 1,
            rec.stepped[i]
        ));
    }
    if !missing.is_empty() {
        return Err(AppError::design(format!(
            "{}: the recorded run lacks {}; change --steps or --lose",
            o.spec.display(),
            missing.join(", ")
        )));
    }
    Ok(r)
}

/// The recording's bytes (postcard).
pub fn encode(r: &Recording) -> Result<Vec<u8>, AppError> {
    postcard::to_allocvec(r).map_err(|e| AppError::design(format!("cannot encode: {e}")))
}

/// The recording read back (for tests and tools).
pub fn decode(bytes: &[u8]) -> Result<Recording, String> {
    let r: Recording = postcard::from_bytes(bytes).map_err(|e| e.to_string())?;
    if r.magic != MAGIC || r.version != VERSION {
        return Err(format!(
            "not a recording of version {VERSION} (magic {:?}, version {})",
            r.magic, r.version
        ));
    }
    Ok(r)
}

/// `r` with one ulp flipped in u[0] of its middle step: a copy the replay
/// must reject (bit-equal outputs are required).
pub fn corrupted(r: &Recording) -> Recording {
    let mut c = r.clone();
    let target = r.steps / 2;
    let mut k = 0;
    for e in &mut c.events {
        if let Event::Poll { step: Some(s), .. } = e {
            if k == target {
                if let Some(u) = s.u.first_mut() {
                    *u = f32::from_bits(u.to_bits() ^ 1);
                }
                break;
            }
            k += 1;
        }
    }
    c
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), AppError> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "recording".into());
    let tmp = path.with_file_name(format!(".{name}.partial-{}", std::process::id()));
    std::fs::write(&tmp, bytes)
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            AppError::io(format!("{}: {e}", path.display()))
        })
}

/// `dswmpc-sim trace`: record, check, write; a one-line report.
pub fn trace_command(o: &TraceOptions) -> Result<String, AppError> {
    if o.steps == 0 {
        return Err(AppError::input("--steps must be at least 1"));
    }
    let r = record(o)?;
    let bytes = encode(&r)?;
    if bytes.len() > MAX_BYTES {
        return Err(AppError::design(format!(
            "the recording has {} bytes, more than the {MAX_BYTES} a replay image embeds; record fewer --steps",
            bytes.len()
        )));
    }
    write_atomic(&o.out, &bytes)?;
    if let Some(p) = &o.corrupt_out {
        write_atomic(p, &encode(&corrupted(&r))?)?;
    }
    let (mut rx, mut polls, mut tx) = (0usize, 0usize, 0usize);
    for e in &r.events {
        match e {
            Event::Tick { .. } => {}
            Event::Rx { .. } => rx += 1,
            Event::Poll { sent, .. } => {
                polls += 1;
                tx += sent.len();
            }
        }
    }
    Ok(format!(
        "trace {}: ticks={} subsystems={} steps={} polls={polls} received={rx} sent={tx} switches={} replans={} fallbacks={} lost={} bytes={} -> {}",
        r.spec,
        r.ticks,
        r.dims.len(),
        r.steps,
        r.switches,
        r.replans,
        r.fallbacks,
        r.lost,
        bytes.len(),
        o.out.display()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Recording {
        Recording {
            magic: MAGIC,
            version: VERSION,
            spec: "p".into(),
            horizon: 5,
            dims: vec![(2, 1)],
            ticks: 1,
            steps: 1,
            switches: 0,
            replans: 0,
            fallbacks: 0,
            lost: 0,
            events: vec![
                Event::Tick { t: 0, topology: 0 },
                Event::Rx {
                    node: 0,
                    id: 0x80,
                    data: vec![1, 2, 3],
                },
                Event::Poll {
                    node: 0,
                    deadline: true,
                    sent: vec![TxFrame {
                        id: 0x100,
                        data: vec![9],
                    }],
                    step: Some(StepRecord {
                        status: 0,
                        qp_status: 0,
                        iterations: 300,
                        ref_tick: 5,
                        mode: 0,
                        dwell: 3,
                        u: vec![0.25],
                        x_ref: vec![1.0, -1.0],
                        u_ref: vec![0.0],
                        x_nominal: vec![0.5, 0.5],
                    }),
                },
            ],
        }
    }

    #[test]
    fn round_trip_and_wire_format() {
        let r = sample();
        let bytes = encode(&r).unwrap();
        assert_eq!(decode(&bytes).unwrap(), r);
        // the layout the firmware decoder reads: magic, version, the name
        // (varint length + bytes), horizon, dims (varint count + pairs)
        assert_eq!(&bytes[..4], b"DSWR");
        assert_eq!(&bytes[4..10], &[VERSION, 1, b'p', 5, 1, 2]);
        // the step's u: four little-endian bytes after its varint length 1
        let u = 0.25f32.to_le_bytes();
        assert!(bytes.windows(5).any(|w| w[0] == 1 && w[1..] == u));
    }

    #[test]
    fn corruption_flips_one_ulp() {
        let r = sample();
        let c = corrupted(&r);
        assert_ne!(c, r);
        let Event::Poll { step: Some(s), .. } = &c.events[2] else {
            panic!("no step")
        };
        assert_eq!(s.u[0].to_bits(), 0.25f32.to_bits() ^ 1);
    }

    #[test]
    fn decode_refuses_other_bytes() {
        let mut bytes = encode(&sample()).unwrap();
        bytes[0] = b'X';
        assert!(decode(&bytes).is_err());
        assert!(decode(&bytes[..3]).is_err());
    }
}
