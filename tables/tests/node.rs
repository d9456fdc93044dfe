//! The kernel `Node` on the Example 1 tables: no frame, however malformed or
//! out of order, makes it panic, and after any such traffic it still runs the
//! loop correctly when the right frames arrive.

use dswmpc_kernel::controller::{Settings, StepStatus};
use dswmpc_kernel::frames::{Dims, Frame, Measurement, Replan, SyncFrame, MAX_PAYLOAD};
use dswmpc_kernel::node::{Node, RxEvent, ALARM_REPLAN_LATE};
use dswmpc_tables::PLANT_F32;
use proptest::prelude::*;

type N<'t> = Node<'t, f32, 2, 1, 3, 7, 8, 4>;

fn sync(tick: u16, counter: u8) -> (u32, Vec<u8>) {
    sync_in(tick, counter, 0)
}

fn sync_in(tick: u16, counter: u8, topology: u16) -> (u32, Vec<u8>) {
    let f = SyncFrame {
        tick,
        topology,
        flags: 0,
        counter,
    };
    let mut buf = [0u8; MAX_PAYLOAD];
    let len = f.encode(&mut buf).unwrap();
    (u32::from(f.can_id().unwrap()), buf[..len].to_vec())
}

fn measurement(node: u8, tick: u16, counter: u8, x: [f32; 2]) -> (u32, Vec<u8>) {
    let f = Frame::<2, 1>::Measurement {
        frame: Measurement {
            node,
            tick,
            counter,
            x,
        },
        dims: Dims { nx: 2, nu: 1 },
    };
    let mut buf = [0u8; MAX_PAYLOAD];
    let len = f.encode(&mut buf).unwrap();
    (u32::from(f.can_id().unwrap()), buf[..len].to_vec())
}

fn replan(node: u8, tick: u16, round: u8, counter: u8, x: [f32; 2], u: [f32; 1]) -> (u32, Vec<u8>) {
    let f = Replan {
        node,
        tick,
        round,
        counter,
        x,
        u,
    };
    let mut buf = [0u8; MAX_PAYLOAD];
    let len = f.encode(&mut buf).unwrap();
    (u32::from(f.can_id().unwrap()), buf[..len].to_vec())
}

/// Tick 0 of a node alone: it publishes N start-up references, then (its
/// neighbour's references missing) steps only on the deadline.
fn tick0(node: &mut N) -> (Vec<u16>, Option<StepStatus>) {
    let mut ids = Vec::new();
    let (id, d) = sync(0, 0);
    assert_eq!(node.receive(id, &d), RxEvent::Used);
    let (id, d) = measurement(0, 0, 0, [0.05, -0.02]);
    assert_eq!(node.receive(id, &d), RxEvent::Used);
    let early = node.poll(false, &mut |id, _| ids.push(id));
    assert!(
        early.is_none(),
        "stepped without the neighbour's references"
    );
    let out = node.poll(true, &mut |id, _| ids.push(id));
    (ids, out.map(|o| o.status))
}

#[test]
fn a_node_starts_up_and_steps_on_the_deadline() {
    let mut node = N::new(&PLANT_F32, 0, Settings::default()).unwrap();
    let (ids, status) = tick0(&mut node);
    let n = PLANT_F32.horizon;
    // N start-up references, then actuation and heartbeat; with no plan yet
    // (the neighbour's references never came) there is no new reference entry
    assert_eq!(status, Some(StepStatus::NoPlan));
    assert_eq!(ids.len(), n + 2, "{ids:x?}");
    assert!(ids[..n].iter().all(|&id| id == 0x200));
    assert_eq!(&ids[n..], &[0x100, 0x700]);
    assert_eq!(node.stats().forced, 1);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn no_frame_makes_a_node_panic(
        frames in proptest::collection::vec(
            (prop_oneof![Just(0x080u32), Just(0x100), Just(0x180), Just(0x181), Just(0x200),
                         Just(0x201), Just(0x203), Just(0x281), Just(0x283), Just(0x700),
                         0u32..0x800, any::<u32>()],
             proptest::collection::vec(any::<u8>(), 0..70),
             any::<bool>()),
            0..40),
    ) {
        let mut node = N::new(&PLANT_F32, 0, Settings::default()).unwrap();
        for (id, data, deadline) in &frames {
            let _ = node.receive(*id, data);
            let _ = node.poll(*deadline, &mut |_, _| {});
        }
        // after any traffic, the next tick with a valid sync and measurement
        // still runs (two counters each: one of them is not a repetition)
        let next = node.tick().map_or(0, |t| t.wrapping_add(1)) as u16;
        for c in [17u8, 18] {
            let (id, d) = sync(next, c);
            let _ = node.receive(id, &d);
        }
        for c in [17u8, 18] {
            let (id, d) = measurement(0, next, c, [0.05, -0.02]);
            let _ = node.receive(id, &d);
        }
        prop_assert_eq!(node.tick().map(|t| t as u16), Some(next));
        let out = node.poll(true, &mut |_, _| {});
        prop_assert!(out.is_some());
    }

    /// Syncs that switch the topology (re-plans), Replan and Reference frames
    /// of any tick, round and counter, polls with and without the deadline:
    /// nothing panics, and a valid tick afterwards still steps.
    #[test]
    fn replan_traffic_never_panics(
        picks in proptest::collection::vec(
            (0u8..4, 0u16..12, 0u8..8, any::<u8>(), 0u16..4, any::<bool>()), 0..80),
    ) {
        let mut node = N::new(&PLANT_F32, 0, Settings::default()).unwrap();
        for (kind, tick, round, counter, topology, deadline) in picks {
            let (id, d) = match kind {
                0 => sync_in(tick, counter, topology),
                1 => measurement(0, tick, counter, [0.05, -0.02]),
                2 => replan(1 + round % 3, tick, round, counter, [0.01, 0.02], [0.0]),
                _ => replan(1 + round % 3, tick, round, counter, [f32::MAX, 1.0], [0.5]),
            };
            let _ = node.receive(id, &d);
            let _ = node.poll(deadline, &mut |_, _| {});
        }
        let next = node.tick().map_or(0, |t| t.wrapping_add(1)) as u16;
        for c in [17u8, 18] {
            let (id, d) = sync(next, c);
            let _ = node.receive(id, &d);
        }
        for c in [17u8, 18] {
            let (id, d) = measurement(0, next, c, [0.05, -0.02]);
            let _ = node.receive(id, &d);
        }
        // it steps, unless the tick is a switch whose re-plan cannot finish
        // (no neighbour sends its samples): then it withholds the step, for
        // the plant's re-plan candidate input, and says so
        let out = node.poll(true, &mut |_, _| {});
        prop_assert!(out.is_some() || node.alarm() & ALARM_REPLAN_LATE != 0);
    }

    #[test]
    fn valid_frames_out_of_order_never_panic(
        picks in proptest::collection::vec((0u8..4, any::<u16>(), any::<u8>(), any::<bool>()), 0..60),
    ) {
        let mut node = N::new(&PLANT_F32, 1, Settings::default()).unwrap();
        for (kind, tick, counter, deadline) in picks {
            let (id, d) = match kind {
                0 => sync(tick, counter),
                1 => measurement(1, tick, counter, [0.1, 0.1]),
                2 => measurement(0, tick, counter, [0.1, 0.1]),
                _ => measurement(1, tick, counter, [f32::MAX, -f32::MAX]),
            };
            let _ = node.receive(id, &d);
            let _ = node.poll(deadline, &mut |_, _| {});
        }
    }
}

fn reference(node: u8, tick: u16, counter: u8) -> (u32, Vec<u8>) {
    let f = Frame::<2, 1>::Reference {
        frame: dswmpc_kernel::frames::Reference {
            node,
            tick,
            counter,
            x_ref: [0.0; 2],
            u_ref: [0.0],
        },
        dims: Dims { nx: 2, nu: 1 },
    };
    let mut buf = [0u8; MAX_PAYLOAD];
    let len = f.encode(&mut buf).unwrap();
    (u32::from(f.can_id().unwrap()), buf[..len].to_vec())
}

fn sync_with_plan(tick: u16, counter: u8) -> (u32, Vec<u8>) {
    let f = SyncFrame {
        tick,
        topology: 0,
        flags: dswmpc_kernel::frames::SYNC_FLAG_START_PLAN,
        counter,
    };
    let mut buf = [0u8; MAX_PAYLOAD];
    let len = f.encode(&mut buf).unwrap();
    (u32::from(f.can_id().unwrap()), buf[..len].to_vec())
}

/// A coordinator's start-up plan (the origin, from x = 0): the node takes its
/// own part from its own Reference id, steps as soon as its neighbours' parts
/// are in, sends no start-up references of its own, and its Reference stream
/// goes on from the coordinator's counters.
#[test]
fn a_node_starts_on_the_coordinators_plan() {
    let mut node = N::new(&PLANT_F32, 0, Settings::default()).unwrap();
    let n = PLANT_F32.horizon as u16;
    let sub = &PLANT_F32.subsystems[0];
    let mode = &sub.modes[usize::from(sub.mode_of_topology[0])];
    let (id, d) = sync_with_plan(100, 0);
    assert_eq!(node.receive(id, &d), RxEvent::Used);
    let (id, d) = measurement(0, 100, 0, [0.0, 0.0]);
    assert_eq!(node.receive(id, &d), RxEvent::Used);
    // the plan is announced: without it the node waits
    assert!(node.poll(false, &mut |_, _| {}).is_none());
    for k in 0..n {
        let (id, d) = reference(0, 100 - n + k, k as u8);
        assert_eq!(node.receive(id, &d), RxEvent::Used, "own plan {k}");
    }
    assert!(
        node.poll(false, &mut |_, _| {}).is_none(),
        "neighbours missing"
    );
    for nb in mode.neighbors {
        for k in 0..n {
            let (id, d) = reference(nb.index as u8, 100 - n + k, k as u8);
            assert_eq!(node.receive(id, &d), RxEvent::Used);
        }
    }
    let mut sent = Vec::new();
    let out = node
        .poll(false, &mut |id, d| sent.push((id, d.to_vec())))
        .expect("steps once the plan is in");
    assert_eq!(out.status, StepStatus::Optimal);
    let ids: Vec<u16> = sent.iter().map(|(id, _)| *id).collect();
    assert_eq!(ids, vec![0x100, 0x200, 0x700]);
    let Frame::Reference { frame, .. } =
        Frame::<2, 1>::decode(0x200u32, &sent[1].1, &PLANT_F32).unwrap()
    else {
        panic!("not a reference");
    };
    assert_eq!((frame.tick, frame.counter), (100, n as u8));
    // after the start the own id is the node's: a frame on it is ignored
    let (id, d) = reference(0, 100, 99);
    assert_eq!(node.receive(id, &d), RxEvent::Ignored);
}

/// A plan announced but never sent: at the deadline the node does not step
/// (the plant applies the plan's input, and the coordinator would send the
/// window again at the next tick); without it, the next tick starts alone.
#[test]
fn a_node_starts_alone_when_the_announced_plan_does_not_come() {
    let mut node = N::new(&PLANT_F32, 0, Settings::default()).unwrap();
    let (id, d) = sync_with_plan(0, 0);
    node.receive(id, &d);
    let (id, d) = measurement(0, 0, 0, [0.05, -0.02]);
    node.receive(id, &d);
    assert!(node.poll(false, &mut |_, _| {}).is_none());
    let mut ids = Vec::new();
    assert!(node.poll(true, &mut |id, _| ids.push(id)).is_none());
    assert!(node.poll(true, &mut |id, _| ids.push(id)).is_none());
    assert!(ids.is_empty(), "{ids:x?}");
    let (id, d) = sync(1, 1);
    node.receive(id, &d);
    let (id, d) = measurement(0, 1, 1, [0.05, -0.02]);
    node.receive(id, &d);
    assert!(node.poll(true, &mut |id, _| ids.push(id)).is_some());
    let n = PLANT_F32.horizon;
    assert!(ids[..n].iter().all(|&id| id == 0x200), "{ids:x?}");
}

/// The acceptance filter holds exactly Sync, Recovery, the own Measurement, the own
/// and the potential neighbours' Reference ids, and the potential
/// neighbours' Replan ids.
#[test]
fn the_acceptance_filter_matches_what_the_node_uses() {
    let node = N::new(&PLANT_F32, 0, Settings::default()).unwrap();
    let nbrs = PLANT_F32.subsystems[0].potential_neighbors;
    for id in 0u32..0x800 {
        let want = id == 0x080
            || id == 0x081
            || id == 0x180
            || id == 0x200
            || nbrs.iter().any(|&j| id == 0x200 + u32::from(j))
            || nbrs.iter().any(|&j| id == 0x280 + u32::from(j));
        assert_eq!(node.accepts(id), want, "id {id:#x}");
    }
}

/// Setup errors say what is wrong in words (they reach users' logs through
/// `Display`, not `Debug`).
#[test]
fn setup_errors_display_what_is_wrong() {
    use dswmpc_kernel::controller::SetupError;
    use dswmpc_kernel::qp::QpSetupError;
    let e = N::new(&PLANT_F32, 99, Settings::default()).unwrap_err();
    assert_eq!(e, SetupError::NoSuchSubsystem);
    assert_eq!(e.to_string(), "no such subsystem in the tables");
    // a node with a capacity below Example 1's (NB = 0 potential neighbours)
    let e = Node::<'_, f32, 2, 1, 0, 7, 8, 4>::new(&PLANT_F32, 0, Settings::default()).unwrap_err();
    assert!(e.to_string().contains("capacities"), "{e}");
    let q = SetupError::Qp(QpSetupError::NotPositiveDefinite).to_string();
    assert!(q.starts_with("QP setup: ") && q.contains("diagonal"), "{q}");
}
