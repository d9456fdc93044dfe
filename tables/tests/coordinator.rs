//! The kernel's coordinator (the plant side of the bus) with the four Example 1
//! nodes, on the generated tables and their start plan: the closed loop it
//! runs equals the firmware self-test's, and every kind of bad Actuation
//! traffic is counted by its reason.

use dswmpc_kernel::coordinator::plant_step;
use dswmpc_kernel::frames::{Actuation, Dims, Frame, MAX_PAYLOAD};
use dswmpc_kernel::node::STATE_STATUS_MASK;
#[path = "support/loopback.rs"]
mod loopback;

use dswmpc_kernel::coordinator::CoordinatorError;
use dswmpc_tables::{Coordinator, NODES_F32, PLANT_F32, SUBSYSTEMS};
use loopback::{nodes, own_table_nodes, tick, x0, Bus, NU, NX};

#[test]
fn the_coordinated_loop_keeps_x_and_u_and_counts_nothing_bad() {
    let mut coord = Coordinator::new(&PLANT_F32).unwrap();
    let mut nodes = nodes();
    let mut x = x0();
    let mut sse = 0.0f32;
    for t in 0..15 {
        sse += x.iter().flatten().map(|v| v * v).sum::<f32>();
        let u = tick(&mut coord, &mut nodes, t, &x, &mut |_| true);
        let u: [[f32; NU]; SUBSYSTEMS] = core::array::from_fn(|i| u[i].expect("every input"));
        for (i, s) in PLANT_F32.subsystems.iter().enumerate() {
            let node = nodes[i].last_output().unwrap();
            assert_eq!(node.u, u[i], "t {t}: the decoded input is the node's");
            assert!(s.u_set.contains(&u[i], 1e-4), "t {t}: u_{} out of U", i + 1);
            let r = coord.report(i);
            assert_eq!(r.alarm, 0, "t {t}: node {} alarm", i + 1);
            assert_eq!(
                r.status & STATE_STATUS_MASK,
                0,
                "t {t}: node {} not Optimal",
                i + 1
            );
        }
        x = plant_step(&PLANT_F32, PLANT_F32.scheduled_topology(t), &x, &u);
        for (i, s) in PLANT_F32.subsystems.iter().enumerate() {
            assert!(
                s.x_set.contains(&x[i], 1e-4),
                "t {}: x_{} out of X",
                t + 1,
                i + 1
            );
        }
    }
    let st = coord.stats();
    assert_eq!(
        (
            st.ticks,
            st.missing,
            st.late,
            st.duplicates,
            st.rejected,
            st.encode_errors
        ),
        (15, 0, 0, 0, 0, 0)
    );
    // the firmware self-test prints the same figure (scripts/firmware.sh)
    assert!((sse - 8.963893).abs() < 1e-4, "sse {sse}");
}

#[test]
fn lost_late_duplicated_and_corrupted_actuations_are_counted_by_reason() {
    let mut coord = Coordinator::new(&PLANT_F32).unwrap();
    let mut nodes = nodes();
    let x = x0();
    let is_actuation = |id: u16, node: u16| id == 0x100 + node;
    // t = 0: node 2's actuation lost, node 3's sent twice, node 4's corrupted
    let mut extra: Bus = Vec::new();
    let u = tick(&mut coord, &mut nodes, 0, &x, &mut |f| {
        if is_actuation(f.0, 1) {
            return false;
        }
        if is_actuation(f.0, 2) {
            extra.push(f.clone());
        }
        if is_actuation(f.0, 3) {
            f.1[1] ^= 0x40;
        }
        true
    });
    for (id, d) in &extra {
        coord.receive(*id, d);
    }
    assert!(u[0].is_some() && u[1].is_none() && u[2].is_some() && u[3].is_none());
    let st = coord.stats();
    assert_eq!((st.missing, st.duplicates, st.rejected), (2, 1, 1));
    // t = 1: an actuation of tick 0 arrives late, and one of an unknown node
    let _ = tick(&mut coord, &mut nodes, 1, &x, &mut |_| true);
    let stale = Frame::<NX, NU>::Actuation {
        frame: Actuation {
            node: 0,
            tick: 0,
            status: 0,
            iterations: 1,
            counter: 9,
            u: [0.1; NU],
            offset: [0.0; NU],
        },
        dims: Dims { nx: NX, nu: NU },
    };
    let mut buf = [0u8; MAX_PAYLOAD];
    let len = stale.encode(&mut buf).unwrap();
    coord.receive(stale.can_id().unwrap(), &buf[..len]);
    assert_eq!(coord.stats().late, 1);
    assert_eq!(coord.report(0).u, Some(nodes[0].last_output().unwrap().u));
}

/// Nodes on their own tables (`NODES_F32[i]`: the other subsystems by their
/// dimensions only) send the same frames, bit for bit, as nodes on the whole
/// plant's tables, over the whole coordinated loop; the coordinator refuses a
/// node's tables.
#[test]
fn nodes_on_their_own_tables_run_the_same_loop() {
    for (i, t) in NODES_F32.iter().enumerate() {
        assert_eq!(
            Coordinator::new(t).err(),
            Some(CoordinatorError::NotWhole),
            "node {i}'s tables accepted as a plant"
        );
    }
    let run = |mut nodes: Vec<dswmpc_tables::Node<'static, f32>>| {
        let mut coord = Coordinator::new(&PLANT_F32).unwrap();
        let mut x = x0();
        let mut frames = Vec::new();
        for t in 0..15 {
            let u = tick(&mut coord, &mut nodes, t, &x, &mut |f| {
                frames.push(f.clone());
                true
            });
            let u: [[f32; NU]; SUBSYSTEMS] = core::array::from_fn(|i| u[i].expect("every input"));
            x = plant_step(&PLANT_F32, PLANT_F32.scheduled_topology(t), &x, &u);
        }
        (frames, x)
    };
    let (whole, x_whole) = run(nodes());
    let (own, x_own) = run(own_table_nodes());
    assert!(whole.len() > 15 * SUBSYSTEMS, "{} frames", whole.len());
    assert_eq!(whole, own, "the frames differ");
    assert_eq!(x_whole, x_own);
}

/// Every node announces the tables' digest in its Heartbeat, the generated
/// tables carry it, and the coordinator flags a Heartbeat with another
/// digest (a node of another design) in the tick's report and its counts.
#[test]
fn a_heartbeat_of_another_design_is_flagged() {
    use dswmpc_kernel::frames::Heartbeat;
    use dswmpc_kernel::tables::TablesDigest;
    assert_ne!(PLANT_F32.digest, TablesDigest::default());
    for t in NODES_F32.iter() {
        assert_eq!(
            t.digest, PLANT_F32.digest,
            "a node's tables carry the plant's digest"
        );
    }
    let mut coord = Coordinator::new(&PLANT_F32).unwrap();
    let mut nodes = nodes();
    let x = x0();
    // t = 0: the nodes' own Heartbeats carry the digest
    let mut beats = Vec::new();
    let _ = tick(&mut coord, &mut nodes, 0, &x, &mut |f| {
        if (0x700..0x704).contains(&f.0) {
            beats.push(f.1.clone());
        }
        true
    });
    assert_eq!(beats.len(), SUBSYSTEMS);
    for b in &beats {
        assert_eq!(&b[4..7], &PLANT_F32.digest.0[..], "{b:02x?}");
    }
    assert!((0..SUBSYSTEMS).all(|i| coord.report(i).foreign.is_none()));
    assert_eq!(coord.stats().foreign_tables, 0);
    // t = 1: node 3's Heartbeat replaced by one of another design
    let mut other = PLANT_F32.digest;
    other.0[2] ^= 1;
    let _ = tick(&mut coord, &mut nodes, 1, &x, &mut |f| f.0 != 0x702);
    let forged = Frame::<NX, NU>::Heartbeat(Heartbeat {
        node: 2,
        tick: 1,
        state: 0,
        counter: 1,
        digest: other,
    });
    let mut buf = [0u8; MAX_PAYLOAD];
    let len = forged.encode(&mut buf).unwrap();
    coord.receive(0x702u16, &buf[..len]);
    assert_eq!(coord.report(2).foreign, Some(other));
    assert!(coord.report(2).heartbeat);
    assert_eq!(coord.report(1).foreign, None);
    assert_eq!(coord.stats().foreign_tables, 1);
}
