//! The re-plan at a topology switch (docs/notes.md, "The re-plan lemma";
//! docs/frames.md, "Re-plan at a switch"), checked on the bus with matrices
//! read from the spec, not from the kernel's tables:
//!
//! - every node sends one Replan frame at each switch tick, its y_i(0) and
//!   u_i(0) = K_i y_i(0);
//! - from those the test runs y_i(l+1) = A_ii y_i(l) + B_ii u_i(l) +
//!   sum_j (A_ij y_j(l) + B_ij u_j(l)) over the new topology's neighbours,
//!   u_i(l) = K_i y_i(l), in f64 over the whole plant, and the linear term of
//!   node i's first QP in the new topology is G (c_0; ..; c_{N-1}) of that y
//!   (c_k = sum_j A_ij y_j(k) + B_ij u_j(k)): the neighbours' windows the
//!   node ran for itself are the coupled terminal law;
//! - the lemma's candidate z = (y_i(0), u_i(0..N-1)) satisfies every row of
//!   node i's first QP in the new topology (A z <= b of the dumped QP);
//! - a lost re-plan frame and a switch inside the dwell time raise the alarms.

use dswmpc_codegen::spec::Spec;
use dswmpc_kernel::frames::Frame;
use dswmpc_kernel::node::ALARM_INADMISSIBLE;
use dswmpc_kernel::tables::PlantTable;
use dswmpc_sim::app::{prepare, Kind, Prepared, RunOptions};
use dswmpc_sim::bus::{Bus, CanFrame, InProcessBus};
use dswmpc_sim::plant::Plant;
use dswmpc_sim::record::Run;
use dswmpc_sim::signal::Signal;
use nalgebra::{DMatrix, DVector};
use serde_json::Value;
use std::path::PathBuf;

fn example(name: &str) -> Prepared {
    let o = RunOptions {
        spec: PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../examples/paper")
            .join(name),
        controllers: vec![Kind::Dswmpc],
        switching: None,
        x0: None,
        steps: 15,
        seed: 3,
        f64: false,
        dump_qp: None,
        candump: None,
        out: std::env::temp_dir().join("unused"),
        plots: false,
        progress: false,
        bus: None,
        tables: None,
    };
    prepare(&o).unwrap_or_else(|e| panic!("{name}: {}", e.message()))
}

/// The in-process bus, recording every frame sent, and dropping those `drop` says.
struct Recorder<F: FnMut(&CanFrame) -> bool> {
    inner: InProcessBus,
    sent: Vec<CanFrame>,
    drop: F,
}

impl<F: FnMut(&CanFrame) -> bool> Bus for Recorder<F> {
    fn send(&mut self, frame: CanFrame) {
        if (self.drop)(&frame) {
            return;
        }
        self.sent.push(frame.clone());
        self.inner.send(frame);
    }
    fn deliver(&mut self) -> Vec<CanFrame> {
        self.inner.deliver()
    }
}

struct Outcome {
    run: Run,
    frames: Vec<CanFrame>,
    /// The dumped QPs: (t, subsystem 0-based, record).
    qps: Vec<(usize, usize, Value)>,
}

fn run<'a>(
    p: &Prepared,
    signal: &Signal,
    arena: &'a bumpalo::Bump,
    drop: impl FnMut(&CanFrame) -> bool,
) -> (Outcome, &'a PlantTable<'a, f32>) {
    let tables: &PlantTable<f32> = p.lowered.plant.tables_in(arena);
    let plan = dswmpc_host::startup::plan(tables, signal.at(0), &p.x0, tables.dwell_time)
        .expect("the example's x0 has a start plan");
    let mut bus = Recorder {
        inner: InProcessBus::new(),
        sent: Vec::new(),
        drop,
    };
    let mut qps = Vec::new();
    let mut sink = |v: Value| {
        let t = v["extra"]["t"].as_u64().unwrap() as usize;
        let i = v["extra"]["subsystem"].as_u64().unwrap() as usize - 1;
        qps.push((t, i, v));
    };
    let run = dswmpc_sim::sim::run_nodes(
        "dswmpc",
        dswmpc_sim::sim::LoopSetup {
            tables,
            plant: &Plant::new(&p.spec),
            signal,
            x0: &p.x0,
            start: Some(&plan),
        },
        &mut bus,
        Some(&mut sink),
    )
    .expect("run");
    (
        Outcome {
            run,
            frames: bus.sent,
            qps,
        },
        tables,
    )
}

/// One re-plan sample (x, u), None if it never was sent.
type Sample = Option<(DVector<f64>, DVector<f64>)>;

/// The Replan samples y_i(0), u_i(0) of tick `tick` as sent, per node
/// (each node sends one, round 0).
fn replans(frames: &[CanFrame], tables: &PlantTable<f32>, tick: usize, m: usize) -> Vec<Sample> {
    let mut out = vec![None; m];
    for f in frames {
        if let Ok(Frame::<6, 3>::Replan { frame, dims }) = Frame::decode(f.id, &f.data, tables) {
            if usize::from(frame.tick) == tick {
                assert_eq!(frame.round, 0, "a Replan of round {}", frame.round);
                let slot = &mut out[usize::from(frame.node)];
                assert!(slot.is_none(), "a Replan sent twice");
                *slot = Some((
                    DVector::from_iterator(
                        dims.nx,
                        frame.x[..dims.nx].iter().map(|&v| f64::from(v)),
                    ),
                    DVector::from_iterator(
                        dims.nu,
                        frame.u[..dims.nu].iter().map(|&v| f64::from(v)),
                    ),
                ));
            }
        }
    }
    out
}

/// The coupled terminal-law trajectory y(0..N-1), u = K y, of topology `top`
/// from every node's y(0), in f64 with the spec's matrices and the design's
/// gains (not the kernel's tables): per node, per step.
fn coupled_law(
    p: &Prepared,
    top: &dswmpc_codegen::spec::Topology,
    y0: &[DVector<f64>],
) -> Vec<Vec<(DVector<f64>, DVector<f64>)>> {
    let spec = &p.spec;
    let (m, n) = (spec.subsystems.len(), spec.horizon);
    let k = |i: usize| &p.design.subsystems[i].k;
    let mut y: Vec<Vec<(DVector<f64>, DVector<f64>)>> = (0..m)
        .map(|i| vec![(y0[i].clone(), k(i) * &y0[i])])
        .collect();
    for l in 0..n.saturating_sub(1) {
        for i in 0..m {
            let sub = &spec.subsystems[i];
            let (yi, ui) = &y[i][l];
            let mut next = &sub.a * yi + &sub.b * ui;
            for &j in &top.neighbors[i] {
                let (a, b) = coupling(spec, i, j);
                let (yj, uj) = &y[j][l];
                next += a * yj + b * uj;
            }
            let u = k(i) * &next;
            y[i].push((next, u));
        }
    }
    y
}

fn coupling(spec: &Spec, to: usize, from: usize) -> (DMatrix<f64>, DMatrix<f64>) {
    let c = spec
        .couplings
        .iter()
        .find(|c| c.to == to && c.from == from)
        .unwrap_or_else(|| panic!("no coupling {from} -> {to}"));
    (c.a.clone(), c.b.clone())
}

/// The checks of the module doc at every switch of `signal`.
fn check_replans(p: &Prepared, signal: &Signal, what: &str) -> usize {
    let arena = bumpalo::Bump::new();
    let (o, tables) = run(p, signal, &arena, |_| false);
    let spec = &p.spec;
    let (m, n) = (spec.subsystems.len(), spec.horizon);
    for r in &o.run.rows {
        assert_eq!(
            r.status,
            dswmpc_sim::record::RowStatus::Optimal,
            "{what}: t {} S{}",
            r.t,
            r.subsystem + 1
        );
        assert_eq!(r.alarm, 0, "{what}: t {} S{}", r.t, r.subsystem + 1);
    }
    let switches: Vec<usize> = signal.switches().iter().skip(1).map(|s| s.0).collect();
    for &tau in &switches {
        let top = &spec.topologies[signal.at(tau)];
        let sent = replans(&o.frames, tables, tau, m);
        let y0: Vec<DVector<f64>> = (0..m)
            .map(|j| {
                let (y, u) = sent[j]
                    .clone()
                    .unwrap_or_else(|| panic!("{what}: t {tau}: S{} sent no Replan", j + 1));
                let err = (&u - &p.design.subsystems[j].k * &y).amax();
                assert!(err < 1e-5, "{what}: t {tau} S{}: u != K y ({err:e})", j + 1);
                y
            })
            .collect();
        let y = coupled_law(p, top, &y0);
        let sample = |j: usize, l: usize| -> (DVector<f64>, DVector<f64>) { y[j][l].clone() };
        for i in 0..m {
            let (_, _, qp) = o
                .qps
                .iter()
                .find(|(t, s, _)| *t == tau && *s == i)
                .unwrap_or_else(|| panic!("{what}: t {tau}: no QP of S{}", i + 1));
            // the linear term from the neighbours' windows: f = G (c_0; ..)
            let sub = &p.lowered.plant.subsystems[i];
            let nx = sub.nx;
            let mut c = vec![0.0; n * nx];
            for &j in &top.neighbors[i] {
                let (a, b) = coupling(spec, i, j);
                for l in 0..n {
                    let (yj, uj) = sample(j, l);
                    let cl = &a * yj + &b * uj;
                    for r in 0..nx {
                        c[l * nx + r] += cl[r];
                    }
                }
            }
            let f: Vec<f64> = qp["f"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            for (r, fr) in f.iter().enumerate() {
                let want: f64 = (0..n * nx).map(|q| sub.f_map[r * n * nx + q] * c[q]).sum();
                let err = (fr - want).abs();
                assert!(
                    err < 1e-4 * (1.0 + want.abs()),
                    "{what}: t {tau} S{}: f[{r}] = {fr}, the coupled terminal law gives {want}",
                    i + 1
                );
            }
            // the lemma's candidate is a feasible point of the first QP
            let mut z: Vec<f64> = sample(i, 0).0.iter().copied().collect();
            for l in 0..n {
                z.extend(sample(i, l).1.iter());
            }
            let a = qp["A"].as_array().unwrap();
            let b = qp["b"].as_array().unwrap();
            let mut worst = f64::NEG_INFINITY;
            for (row, bi) in a.iter().zip(b) {
                let row: Vec<f64> = row
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_f64().unwrap())
                    .collect();
                let lhs: f64 = row.iter().zip(&z).map(|(r, v)| r * v).sum();
                worst = worst.max(lhs - bi.as_f64().unwrap());
            }
            assert!(
                worst < 1e-4,
                "{what}: t {tau} S{}: the re-plan candidate violates a row of the first QP by {worst:e}",
                i + 1
            );
        }
    }
    switches.len()
}

#[test]
fn the_replan_is_the_coupled_terminal_law_and_feasible_for_every_first_qp() {
    let mut checked = 0;
    for name in ["example1.toml", "example2.toml", "example3.toml"] {
        let p = example(name);
        checked += check_replans(&p, &p.signal, &format!("{name}, its signal"));
        // as many switches as the dwell time allows, from the same x0
        for seed in 0..4 {
            let first = p.signal.at(0);
            let s = Signal::random_with(&p.spec, 20, seed, Some(first), 1.0);
            checked += check_replans(&p, &s, &format!("{name}, seed {seed}"));
        }
    }
    assert!(checked >= 40, "only {checked} switches checked");
}

/// A lost re-plan sample is a single fault (docs/notes.md, "Single
/// faults"): the nodes that wait for it do not step at the switch (the plant
/// applies K x, the re-plan's candidate input), the re-plan finishes at the
/// next tick, and every step from then on is Optimal, with no alarm and no
/// violation.
#[test]
fn a_lost_replan_frame_is_recovered_at_the_next_tick() {
    use dswmpc_sim::record::RowStatus;
    let p = example("example1.toml");
    let tau = p.signal.switches()[1].0;
    // node 1's Replan at the first switch never reaches the bus (the first
    // one: the one sent again at the next tick does)
    let arena = bumpalo::Bump::new();
    let mut lost = false;
    let (o, _) = run(&p, &p.signal, &arena, |f| {
        let hit = !lost
            && f.id == 0x281
            && f.data.len() > 2
            && usize::from(u16::from_le_bytes([f.data[0], f.data[1]])) == tau;
        lost |= hit;
        hit
    });
    assert!(lost);
    let top = &p.spec.topologies[p.signal.at(tau)];
    let waiting: Vec<usize> = (0..p.spec.subsystems.len())
        .filter(|&i| top.neighbors[i].contains(&1))
        .collect();
    assert!(!waiting.is_empty());
    for r in o.run.rows.iter() {
        if r.t == tau && waiting.contains(&r.subsystem) {
            assert_eq!(
                r.status,
                RowStatus::NoActuation,
                "t {tau} S{}: a node waiting for the lost sample stepped",
                r.subsystem + 1
            );
        }
        if r.t > tau {
            assert_eq!(
                r.status,
                RowStatus::Optimal,
                "t {} S{}",
                r.t,
                r.subsystem + 1
            );
        }
        assert_eq!(
            r.alarm,
            0,
            "t {} S{}: alarm {:#x}",
            r.t,
            r.subsystem + 1,
            r.alarm
        );
    }
    let plant = Plant::new(&p.spec);
    assert_eq!(
        dswmpc_sim::output::summarize(&o.run, &plant, 100).violations,
        0
    );
}

#[test]
fn a_switch_inside_the_dwell_time_raises_the_inadmissible_alarm() {
    let p = example("example1.toml");
    assert!(p.spec.dwell_time >= 2);
    // T1 at t = 0, T2 from t = 1: one step after the start, inside the dwell time
    let mut topology = vec![p.signal.at(0); 8];
    let other = (0..p.spec.topologies.len())
        .find(|&k| k != topology[0])
        .unwrap();
    for t in topology.iter_mut().skip(1) {
        *t = other;
    }
    let arena = bumpalo::Bump::new();
    let (o, _) = run(&p, &Signal::from_indices(topology), &arena, |_| false);
    for r in &o.run.rows {
        let flagged = r.alarm & ALARM_INADMISSIBLE != 0;
        assert_eq!(
            flagged,
            r.t == 1,
            "t {} S{}: alarm {:#x}",
            r.t,
            r.subsystem + 1,
            r.alarm
        );
        assert!(r.replanned == (r.t == 1));
    }
}

/// What one node was handed and did, in the loop's order.
#[derive(Debug, Clone)]
enum Seen {
    Rx(u32, Vec<u8>),
    Poll(bool),
}

/// A tap on one node: its frames in, its polls, and per poll what it sent
/// and stepped.
struct Watch {
    node: usize,
    seen: Vec<Seen>,
    did: Vec<Did>,
}

/// A poll's frames, and its step bit for bit (`{:?}` of an f32 is exact).
type Did = (Vec<CanFrame>, Option<String>);

impl dswmpc_sim::sim::Tap<f32> for Watch {
    fn received(&mut self, node: usize, id: u32, data: &[u8]) {
        if node == self.node {
            self.seen.push(Seen::Rx(id, data.to_vec()));
        }
    }
    fn polled(
        &mut self,
        node: usize,
        deadline: bool,
        sent: &[CanFrame],
        out: Option<&dswmpc_sim::sim::SimStep<f32>>,
    ) {
        if node == self.node {
            self.seen.push(Seen::Poll(deadline));
            self.did.push(did(sent, out));
        }
    }
}

fn did(sent: &[CanFrame], out: Option<&dswmpc_sim::sim::SimStep<f32>>) -> Did {
    (sent.to_vec(), out.map(|o| format!("{o:?}")))
}

/// The tick a neighbour's Reference or Replan frame is of (None for others).
fn neighbour_tick(id: u32, data: &[u8], tables: &PlantTable<f32>, node: usize) -> Option<u16> {
    match Frame::<6, 3>::decode(id, data, tables).ok()? {
        Frame::Reference { frame, .. } if usize::from(frame.node) != node => Some(frame.tick),
        Frame::Replan { frame, .. } => Some(frame.tick),
        _ => None,
    }
}

/// A bus that is not one medium (vcan or UDP multicast on several CPUs)
/// can hand a node a neighbour's answer to a Sync before the Sync itself:
/// the node holds it and uses it once the Sync is in, so that its frames
/// and steps are those of the run in one order. Checked by replaying what
/// every node of Examples 1 and 3 was handed with, at every tick, the
/// first neighbour's frame of that tick moved before the tick's Sync (at a
/// switch, a Replan of round 0; else a Reference).
#[test]
fn frames_that_overtake_their_sync_are_held_until_it() {
    for name in ["example1.toml", "example3.toml"] {
        let p = example(name);
        for node in 0..p.spec.subsystems.len() {
            overtaken(&p, node, &format!("{name} node {}", node + 1));
        }
    }
}

/// [`frames_that_overtake_their_sync_are_held_until_it`] for one node.
fn overtaken(p: &Prepared, node: usize, what: &str) {
    use dswmpc_kernel::frames::SYNC_ID;
    let arena = bumpalo::Bump::new();
    let tables: &PlantTable<f32> = p.lowered.plant.tables_in(&arena);
    let plan = dswmpc_host::startup::plan(tables, p.signal.at(0), &p.x0, tables.dwell_time)
        .expect("a start plan");
    let plant = Plant::new(&p.spec);
    let settings = dswmpc_kernel::controller::Settings::default();
    let mut lp =
        dswmpc_sim::sim::NodeLoop::new("dswmpc", tables, &plant, &p.x0, Some(&plan), settings)
            .unwrap();
    let mut watch = Watch {
        node,
        seen: Vec::new(),
        did: Vec::new(),
    };
    let mut bus = InProcessBus::new();
    for t in 0..p.signal.len() {
        lp.step_tapped(p.signal.at(t), &mut bus, &mut None, &mut watch)
            .unwrap();
    }
    // the reordering: at each Sync (after the first), the first neighbour's
    // frame of the Sync's tick that follows it goes before it
    let mut seen = watch.seen.clone();
    let syncs: Vec<usize> = (0..seen.len())
        .filter(|&k| matches!(&seen[k], Seen::Rx(id, _) if *id == u32::from(SYNC_ID)))
        .collect();
    let mut moved = (0, 0); // (Replan, Reference)
    for &s in syncs.iter().skip(1).rev() {
        let Seen::Rx(_, sync) = &seen[s] else {
            unreachable!()
        };
        let tick = u16::from_le_bytes([sync[0], sync[1]]);
        let next_sync = (s + 1..seen.len())
            .find(|&k| matches!(&seen[k], Seen::Rx(id, _) if *id == u32::from(SYNC_ID)))
            .unwrap_or(seen.len());
        let first = (s + 1..next_sync).find(|&k| match &seen[k] {
            Seen::Rx(id, d) => neighbour_tick(*id, d, tables, node) == Some(tick),
            Seen::Poll(_) => false,
        });
        if let Some(k) = first {
            let f = seen.remove(k);
            if let Seen::Rx(id, _) = &f {
                if dswmpc_kernel::frames::FrameKind::classify(*id).map(|c| c.0)
                    == Ok(dswmpc_kernel::frames::FrameKind::Replan)
                {
                    moved.0 += 1;
                } else {
                    moved.1 += 1;
                }
            }
            seen.insert(s, f);
        }
    }
    assert!(
        moved.0 >= 2 && moved.1 >= 5,
        "{what}: frames moved {moved:?}"
    );
    // the replay: a fresh node handed the reordered frames, polled as before
    let mut fresh = dswmpc_sim::sim::SimNode::<f32>::new(tables, node, settings).unwrap();
    let mut did_now = Vec::new();
    for e in &seen {
        match e {
            Seen::Rx(id, d) => {
                fresh.receive(*id, d);
            }
            Seen::Poll(deadline) => {
                let mut sent = Vec::new();
                let out = fresh.poll(*deadline, &mut |id, d| {
                    sent.push(CanFrame {
                        id: u32::from(id),
                        data: d.to_vec(),
                    })
                });
                did_now.push(did(&sent, out.as_ref()));
            }
        }
    }
    // per tick, the same frames and steps (a held frame may let the node
    // send in an earlier poll of the tick than in the recorded order)
    let joined = |did: &[Did], seen: &[Seen]| -> Vec<Did> {
        let mut ticks: Vec<Did> = vec![Default::default()];
        let mut polls = did.iter();
        for e in seen {
            match e {
                Seen::Rx(id, _) if *id == u32::from(SYNC_ID) => ticks.push(Default::default()),
                Seen::Rx(..) => {}
                Seen::Poll(_) => {
                    let (sent, step) = polls.next().unwrap();
                    let tick = ticks.last_mut().unwrap();
                    tick.0.extend(sent.iter().cloned());
                    if let Some(s) = step {
                        assert!(tick.1.replace(s.clone()).is_none(), "two steps in a tick");
                    }
                }
            }
        }
        ticks
    };
    let want = joined(&watch.did, &watch.seen);
    let got = joined(&did_now, &seen);
    assert_eq!(want.len(), got.len());
    for (t, (w, g)) in want.iter().zip(&got).enumerate() {
        assert_eq!(w, g, "{what}: tick {} differs", t as i64 - 1);
    }
    assert!(fresh.stats().early >= (moved.0 + moved.1) as u32, "{what}");
}
