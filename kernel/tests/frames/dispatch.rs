use super::*;

// ---------------------------------------------------------------------------
// Frame: dispatch on the id

#[test]
fn frame_dispatches_every_golden_frame() {
    let (s, id, b) = golden_sync();
    assert_eq!(Frame::<2, 1>::decode(id, &b, &PAPER), Ok(Frame::Sync(s)));
    let (h, id, b) = golden_heartbeat();
    assert_eq!(
        Frame::<2, 1>::decode(id, &b, &PAPER),
        Ok(Frame::Heartbeat(h))
    );
    let (m, id, b) = golden_measurement();
    let fr = Frame::<2, 1>::decode(id, &b, &PAPER).unwrap();
    assert_eq!(
        fr,
        Frame::Measurement {
            frame: m,
            dims: PAPER
        }
    );
    assert_eq!(
        (fr.kind(), fr.node(), fr.tick(), fr.counter()),
        (FrameKind::Measurement, Some(1), 14, 5)
    );
    assert_eq!(fr.x(), &[1.5, -0.25]);
    assert_eq!(fr.u(), &[] as &[f32]);
    let (a, id, b) = golden_actuation();
    let fr = Frame::<2, 1>::decode(id, &b, &PAPER).unwrap();
    assert_eq!(
        fr,
        Frame::Actuation {
            frame: a,
            dims: PAPER
        }
    );
    assert_eq!(fr.u(), &[0.125]);
    let (r, id, b) = golden_reference();
    let fr = Frame::<2, 1>::decode(id, &b, &PAPER).unwrap();
    assert_eq!(
        fr,
        Frame::Reference {
            frame: r,
            dims: PAPER
        }
    );
    assert_eq!((fr.x(), fr.u()), (&[0.5, -1.0][..], &[-0.75][..]));
    // And back.
    for Golden {
        id, bytes, dims, ..
    } in goldens()
    {
        let fr = Frame::<2, 1>::decode(id, &bytes, &dims).unwrap();
        assert_eq!(fr.can_id(), Ok(id));
        assert_eq!(enc(|buf| fr.encode(buf)), bytes);
    }
}

#[test]
fn frame_with_mixed_dimensions_widens_and_narrows() {
    // A plant with subsystems of different sizes; the receiver's capacity is (4, 2).
    let dims = |node: u8| match node {
        0 => Some(Dims { nx: 2, nu: 1 }),
        1 => Some(Dims { nx: 4, nu: 2 }),
        2 => Some(Dims { nx: 1, nu: 1 }),
        _ => None,
    };
    // Node 0's reference, typed with its own (2, 1): widened into Reference<4, 2>.
    let (r, id, bytes) = golden_reference();
    let fr = Frame::<4, 2>::decode(id, &bytes, &dims).unwrap();
    let Frame::Reference { frame, dims: d } = fr else {
        panic!("not a reference: {fr:?}")
    };
    assert_eq!(d, Dims { nx: 2, nu: 1 });
    assert_eq!(frame.x_ref, [0.5, -1.0, 0.0, 0.0]);
    assert_eq!(frame.u_ref, [-0.75, 0.0]);
    assert_eq!(
        (frame.node, frame.tick, frame.counter),
        (r.node, r.tick, r.counter)
    );
    assert_eq!(fr.x(), &r.x_ref);
    assert_eq!(enc(|b| fr.encode(b)), bytes);

    // Node 1 at full capacity; node 2 a classic 8-byte measurement.
    let r1 = Reference::<4, 2> {
        node: 1,
        tick: 77,
        counter: 3,
        x_ref: [1.0, 2.0, 3.0, 4.0],
        u_ref: [5.0, 6.0],
    };
    let b1 = enc(|b| r1.encode(b));
    assert_eq!(
        Frame::<4, 2>::decode(0x201u16, &b1, &dims),
        Ok(Frame::Reference {
            frame: r1,
            dims: Dims { nx: 4, nu: 2 }
        })
    );
    let m2 = Measurement::<1> {
        node: 2,
        tick: 8,
        counter: 1,
        x: [0.5],
    };
    let b2 = enc(|b| m2.encode(b));
    let fr = Frame::<4, 2>::decode(0x182u16, &b2, &dims).unwrap();
    assert_eq!(fr.x(), &[0.5]);
    assert_eq!(enc(|b| fr.encode(b)), b2);

    // A node the lookup does not know, and one larger than the capacity.
    assert_eq!(
        Frame::<4, 2>::decode(0x203u16, &bytes, &dims),
        Err(FrameError::UnknownNode)
    );
    assert_eq!(
        Frame::<2, 1>::decode(0x201u16, &b1, &dims),
        Err(FrameError::DimsTooLarge)
    );
    // Sync and heartbeats need no dimensions.
    let (_, id, b) = golden_heartbeat();
    assert!(Frame::<4, 2>::decode(id, &b, &dims).is_ok());
    // A frame sent with the wrong dimensions for its sender: wrong length.
    let (_, _, bm) = golden_measurement();
    assert_eq!(
        Frame::<4, 2>::decode(0x181u16, &bm, &dims),
        Err(FrameError::WrongLength)
    );
    // Encoding sends only the first dims entries; non-finite ones are refused.
    let mut wide = Frame::<4, 2>::Measurement {
        frame: Measurement {
            node: 0,
            tick: 1,
            counter: 1,
            x: [1.0, 2.0, f32::NAN, f32::NAN],
        },
        dims: Dims { nx: 2, nu: 1 },
    };
    let sent = enc(|b| wide.encode(b));
    assert_eq!(sent.len(), Measurement::<2>::LEN);
    assert_eq!(
        Measurement::<2>::decode(0x180u16, &sent).unwrap().x,
        [1.0, 2.0]
    );
    if let Frame::Measurement { frame, .. } = &mut wide {
        frame.x[1] = f32::INFINITY;
    }
    assert_eq!(wide.encode(&mut [0; 64]), Err(FrameError::NonFinite));
    if let Frame::Measurement { dims, .. } = &mut wide {
        dims.nx = 5;
    }
    assert_eq!(wide.encode(&mut [0; 64]), Err(FrameError::DimsTooLarge));
}

pub(crate) static EMPTY: [f32; 0] = [];

pub(crate) fn subsystem(index: usize, nx: usize, nu: usize) -> SubsystemTable<'static, f32> {
    SubsystemTable {
        index,
        nx,
        nu,
        a: &EMPTY,
        b: &EMPTY,
        k: &EMPTY,
        q: &EMPTY,
        r: &EMPTY,
        p: &EMPTY,
        x_set: dswmpc_kernel::tables::SetTable {
            rows: 0,
            cols: nx,
            h_mat: &EMPTY,
            h: &EMPTY,
            pairs: 0,
        },
        u_set: dswmpc_kernel::tables::SetTable {
            rows: 0,
            cols: nu,
            h_mat: &EMPTY,
            h: &EMPTY,
            pairs: 0,
        },
        modes: &[],
        mode_of_topology: &[],
        transitions: &[],
        potential_neighbors: &[],
        replan_hood: &[],
        nz: 0,
        prediction: &EMPTY,
        hessian: &EMPTY,
        hessian_chol: &EMPTY,
        f_map: &EMPTY,
        max_iterations: 0,
    }
}

#[test]
fn plant_tables_give_the_senders_dimensions() {
    let subsystems = &[subsystem(0, 2, 1), subsystem(1, 2, 1), subsystem(2, 3, 2)];
    let plant = PlantTable {
        name: "test",
        digest: TablesDigest::default(),
        horizon: 5,
        dwell_time: 3,
        next_known: true,
        topology_count: 0,
        topology_names: &[],
        subsystems,
        switching: &[],
    };
    assert_eq!(plant.dims(2), Some(Dims { nx: 3, nu: 2 }));
    assert_eq!(plant.dims(3), None);
    let (r, id, bytes) = golden_reference();
    assert_eq!(
        Frame::<3, 2>::decode(id, &bytes, &plant).map(|f| f.x().to_vec()),
        Ok(r.x_ref.to_vec())
    );
    assert_eq!(
        Frame::<3, 2>::decode(0x203u16, &bytes, &plant),
        Err(FrameError::UnknownNode)
    );
}
