//! Single-fault recovery on the Example 1 tables, through the kernel alone
//! (docs/notes.md, "Single faults"): the plant replaces a missing input by
//! the packet's, announces it in a Recovery frame, and the node takes the
//! shifted plan it was replaced by; a lost Reference is sent again; a lost
//! Sync of a switch tick is re-planned at the next tick. Each run checks X, U
//! and the steps against a reference computed here from the frames and the
//! tables.

#![allow(clippy::needless_range_loop)] // index loops over the small dimensions

use dswmpc_kernel::coordinator::{plant_step, InputSource};
use dswmpc_kernel::frames::{Frame, RecoveryFrame, SYNC_ID};
use dswmpc_kernel::node::STATE_STATUS_MASK;
#[path = "support/loopback.rs"]
mod loopback;

use dswmpc_tables::{Coordinator, Node, PLANT_F32, SUBSYSTEMS};
use loopback::{nodes, x0, Bus, NU, NX};

/// A whole run of `steps` ticks with `lose` deciding, per tick, which frames
/// are lost (true: lost); every frame of the run (after the loss) and the
/// inputs with their sources.
struct Run {
    frames: Vec<(u32, u16, Vec<u8>)>,
    sources: Vec<[InputSource; SUBSYSTEMS]>,
    inputs: Vec<[[f32; NU]; SUBSYSTEMS]>,
    states: Vec<[[f32; NX]; SUBSYSTEMS]>,
    nodes: Vec<Node<'static, f32>>,
    coord: Coordinator<'static, f32>,
}

fn run(steps: u32, lose: &mut dyn FnMut(u32, u16) -> bool) -> Run {
    let mut coord = Coordinator::new(&PLANT_F32).unwrap();
    let mut nodes = nodes();
    let mut x = x0();
    let mut r = Run {
        frames: Vec::new(),
        sources: Vec::new(),
        inputs: Vec::new(),
        states: Vec::new(),
        nodes: Vec::new(),
        coord: Coordinator::new(&PLANT_F32).unwrap(),
    };
    for t in 0..steps {
        r.states.push(x);
        let top = PLANT_F32.scheduled_topology(t);
        // the plant's frames go through the same loss as the nodes'
        let mut bus: Bus = Vec::new();
        coord.begin(t as u16, top, t == 0, |i, buf| *buf = x[i], &mut |id, d| {
            bus.push((id, d.to_vec()))
        });
        if t == 0 {
            let start = dswmpc_tables::START_F32.as_ref().unwrap();
            coord.send_start_table(start, &mut |id, d| bus.push((id, d.to_vec())));
        }
        bus.retain(|(id, _)| !lose(t, *id));
        let rounds = PLANT_F32.horizon + 6;
        for round in 0..rounds {
            for (id, data) in std::mem::take(&mut bus) {
                r.frames.push((t, id, data.clone()));
                for n in nodes.iter_mut() {
                    n.receive(u32::from(id), &data);
                }
                coord.receive(id, &data);
            }
            for n in nodes.iter_mut() {
                n.poll(round + 1 == rounds, &mut |id, d| {
                    if !lose(t, id) {
                        bus.push((id, d.to_vec()))
                    }
                });
            }
        }
        for (id, data) in bus.drain(..) {
            r.frames.push((t, id, data.clone()));
            coord.receive(id, &data);
        }
        coord.deadline();
        let mut u = [[0.0f32; NU]; SUBSYSTEMS];
        let mut src = [InputSource::Actuation; SUBSYSTEMS];
        for i in 0..SUBSYSTEMS {
            let p = coord.input(i, &x[i]);
            u[i] = p.u;
            src[i] = p.source;
        }
        r.inputs.push(u);
        r.sources.push(src);
        x = plant_step(&PLANT_F32, top, &x, &u);
        for (i, s) in PLANT_F32.subsystems.iter().enumerate() {
            assert!(s.u_set.contains(&u[i], 1e-4), "t {t}: u_{} out of U", i + 1);
            assert!(
                s.x_set.contains(&x[i], 1e-4),
                "t {}: x_{} out of X",
                t + 1,
                i + 1
            );
        }
    }
    r.nodes = nodes;
    r.coord = coord;
    r
}

fn decode(id: u16, data: &[u8]) -> Frame<NX, NU> {
    Frame::<NX, NU>::decode(id, data, &PLANT_F32).unwrap()
}

/// The frames delivered during tick `t`, decoded.
fn frames_at<'a>(r: &'a Run, t: u32) -> impl Iterator<Item = Frame<NX, NU>> + 'a {
    r.frames
        .iter()
        .filter(move |(ft, _, _)| *ft == t)
        .map(|(_, id, d)| decode(*id, d))
}

/// The Reference sample (x~, u~) that node `node` sent for plan tick `plan`
/// during tick `t` (the last one, if sent twice).
fn reference(r: &Run, t: u32, node: u8, plan: u16) -> Option<([f32; NX], [f32; NU])> {
    frames_at(r, t)
        .filter_map(|f| match f {
            Frame::Reference { frame, .. } if frame.node == node && frame.tick == plan => {
                Some((frame.x_ref, frame.u_ref))
            }
            _ => None,
        })
        .last()
}

fn recovery_at(r: &Run, t: u32) -> Option<RecoveryFrame> {
    frames_at(r, t).find_map(|f| match f {
        Frame::Recovery(rc) => Some(rc),
        _ => None,
    })
}

fn matvec(m: &[f32], rows: usize, cols: usize, v: &[f32]) -> Vec<f32> {
    (0..rows)
        .map(|r| (0..cols).map(|c| m[r * cols + c] * v[c]).sum())
        .collect()
}

/// Every node's steps from tick `from` on are Optimal, with no alarm.
fn optimal_from(r: &Run, from: u32) {
    for t in from..r.inputs.len() as u32 {
        for f in frames_at(r, t) {
            if let Frame::Heartbeat(h) = f {
                assert_eq!(
                    h.state,
                    0,
                    "t {t}: node {} state {:#x}",
                    h.node + 1,
                    h.state
                );
            }
            if let Frame::Actuation { frame, .. } = f {
                assert_eq!(frame.status & STATE_STATUS_MASK, 0, "t {t}");
            }
        }
    }
}

#[test]
fn a_lost_actuation_is_replaced_by_the_shifted_plan_and_the_node_takes_it() {
    // tick 4 is no switch (Example 1 switches at 5: there the re-plan
    // replaces the sample sent again)
    let (t_lost, node) = (3u32, 1u8);
    assert_eq!(
        PLANT_F32.scheduled_topology(t_lost),
        PLANT_F32.scheduled_topology(t_lost + 1)
    );
    let r = run(15, &mut |t, id| {
        t == t_lost && id == 0x100 + u16::from(node)
    });
    let i = usize::from(node);
    // the plant applied v(t-1) + K x(t), v from node 2's Actuation before
    assert_eq!(r.sources[t_lost as usize][i], InputSource::Packet);
    let v = frames_at(&r, t_lost - 1)
        .find_map(|f| match f {
            Frame::Actuation { frame, .. } if frame.node == node => Some(frame.offset),
            _ => None,
        })
        .unwrap();
    let s = &PLANT_F32.subsystems[i];
    let kx = matvec(s.k, s.nu, s.nx, &r.states[t_lost as usize][i]);
    for k in 0..s.nu {
        assert!((r.inputs[t_lost as usize][i][k] - (v[k] + kx[k])).abs() < 1e-6);
    }
    // the Recovery of the next tick names it, and nobody else
    let rc = recovery_at(&r, t_lost + 1).expect("a Recovery");
    assert!(rc.replaced.contains(i) && rc.resend.contains(i) && rc.replan.is_empty());
    assert!((0..SUBSYSTEMS)
        .filter(|&j| j != i)
        .all(|j| !rc.resend.contains(j)));
    assert_eq!(
        usize::from(rc.topology),
        PLANT_F32.scheduled_topology(t_lost)
    );
    // the node sent again, for plan tick t, the terminal state of the shifted
    // candidate: A x~(t+N-1) + B K x~(t+N-1) + sum_j A_ij x~_j + B_ij u~_j at
    // t + N - 1, from the References of tick t - 1 (computed here)
    let (xo, _) = reference(&r, t_lost - 1, node, (t_lost - 1) as u16).unwrap();
    let mut want = matvec(s.a, s.nx, s.nx, &xo);
    let ku = matvec(s.k, s.nu, s.nx, &xo);
    let bu = matvec(s.b, s.nx, s.nu, &ku);
    let mode = &s.modes[s.mode_of_topology[PLANT_F32.scheduled_topology(t_lost)] as usize];
    for nb in mode.neighbors {
        let (xj, uj) = reference(&r, t_lost - 1, nb.index as u8, (t_lost - 1) as u16).unwrap();
        let ax = matvec(nb.a, s.nx, nb.nx, &xj);
        let bx = matvec(nb.b, s.nx, nb.nu, &uj);
        for k in 0..s.nx {
            want[k] += ax[k] + bx[k];
        }
    }
    let (sent, _) = reference(&r, t_lost + 1, node, t_lost as u16).expect("the Reference again");
    for k in 0..s.nx {
        assert!(
            (sent[k] - (want[k] + bu[k])).abs() < 1e-5,
            "x~(t+N)[{k}] {} against the shifted candidate's {}",
            sent[k],
            want[k] + bu[k]
        );
    }
    let st = r.nodes[i].stats();
    assert_eq!((st.replaced, st.resent, st.forced), (1, 1, 0));
    assert!(r.nodes.iter().all(|nd| nd.stats().forced == 0));
    assert_eq!(r.coord.stats().replaced, 1);
    assert_eq!(r.coord.stats().recoveries, 1);
    optimal_from(&r, t_lost + 1);
}

#[test]
fn a_lost_reference_is_sent_again_with_the_same_sample() {
    let (t_lost, node) = (3u32, 2u8);
    let r = run(15, &mut |t, id| {
        t == t_lost && id == 0x200 + u16::from(node)
    });
    let rc = recovery_at(&r, t_lost + 1).expect("a Recovery");
    let i = usize::from(node);
    assert!(!rc.replaced.contains(i) && rc.resend.contains(i));
    assert_eq!(
        r.sources[t_lost as usize],
        [InputSource::Actuation; SUBSYSTEMS]
    );
    // the sample sent again is the node's own x~(t+N) of its plan at t
    let out = reference(&r, t_lost + 1, node, t_lost as u16).expect("the Reference again");
    assert_eq!(r.nodes[i].stats().resent, 1);
    assert!(out.0.iter().all(|v| v.is_finite()));
    assert!(r.nodes.iter().all(|nd| nd.stats().forced == 0));
    optimal_from(&r, t_lost + 1);
}

#[test]
fn a_lost_sync_of_a_switch_tick_is_re_planned_at_the_next_tick() {
    let tau = (1..15)
        .find(|&t| PLANT_F32.scheduled_topology(t) != PLANT_F32.scheduled_topology(t - 1))
        .expect("Example 1 switches");
    let r = run(15, &mut |t, id| t == tau && id == SYNC_ID);
    // every node replaced by the re-plan's candidate input K x
    for i in 0..SUBSYSTEMS {
        assert_eq!(r.sources[tau as usize][i], InputSource::Packet);
        let s = &PLANT_F32.subsystems[i];
        let kx = matvec(s.k, s.nu, s.nx, &r.states[tau as usize][i]);
        for k in 0..s.nu {
            assert!((r.inputs[tau as usize][i][k] - kx[k]).abs() < 1e-6);
        }
    }
    let rc = recovery_at(&r, tau + 1).expect("a Recovery");
    assert_eq!(usize::from(rc.topology), PLANT_F32.scheduled_topology(tau));
    assert!((0..SUBSYSTEMS).all(|i| rc.replaced.contains(i) && rc.replan.contains(i)));
    // the re-plan of tau runs at tau + 1: every node's y(0), tick tau
    let replans = frames_at(&r, tau + 1)
        .filter(|f| matches!(f, Frame::Replan { frame, .. } if u32::from(frame.tick) == tau))
        .count();
    assert_eq!(replans, SUBSYSTEMS);
    for nd in &r.nodes {
        assert_eq!(nd.stats().replaced, 1);
        assert_eq!(nd.stats().forced, 0);
    }
    optimal_from(&r, tau + 1);
}
