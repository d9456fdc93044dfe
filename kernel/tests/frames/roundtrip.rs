use super::*;

// ---------------------------------------------------------------------------
// Round trips

pub(crate) fn roundtrip_measurement<const NX: usize>(node: u8, tick: u16, counter: u8) {
    let mut x = [0.0f32; NX];
    for (k, v) in x.iter_mut().enumerate() {
        *v = (k as f32 + 1.0) * -0.37 + f32::EPSILON;
    }
    let f = Measurement {
        node,
        tick,
        counter,
        x,
    };
    let bytes = enc(|b| f.encode(b));
    assert_eq!(bytes.len(), Measurement::<NX>::LEN);
    let id = f.can_id().unwrap();
    assert_eq!(id, 0x180 + u16::from(node));
    assert_eq!(Measurement::<NX>::decode(id, &bytes), Ok(f));
}

pub(crate) fn roundtrip_actuation<const NU: usize>(node: u8, tick: u16, counter: u8) {
    let mut u = [0.0f32; NU];
    for (k, v) in u.iter_mut().enumerate() {
        *v = 1.0e-3 * (k as f32) - 2.5e6;
    }
    let f = Actuation {
        node,
        tick,
        status: 0x5A,
        iterations: 255,
        counter,
        u,
        offset: u.map(|v| -v),
    };
    let bytes = enc(|b| f.encode(b));
    assert_eq!(bytes.len(), Actuation::<NU>::LEN);
    let id = f.can_id().unwrap();
    assert_eq!(id, 0x100 + u16::from(node));
    assert_eq!(Actuation::<NU>::decode(id, &bytes), Ok(f));
}

pub(crate) fn roundtrip_reference<const NX: usize, const NU: usize>(
    node: u8,
    tick: u16,
    counter: u8,
) {
    let mut x_ref = [0.0f32; NX];
    let mut u_ref = [0.0f32; NU];
    for (k, v) in x_ref.iter_mut().enumerate() {
        *v = f32::MAX / (k as f32 + 1.0);
    }
    for (k, v) in u_ref.iter_mut().enumerate() {
        *v = -f32::MIN_POSITIVE * (k as f32 + 1.0);
    }
    let f = Reference {
        node,
        tick,
        counter,
        x_ref,
        u_ref,
    };
    let bytes = enc(|b| f.encode(b));
    assert_eq!(bytes.len(), Reference::<NX, NU>::LEN);
    let id = f.can_id().unwrap();
    assert_eq!(id, 0x200 + u16::from(node));
    assert_eq!(Reference::<NX, NU>::decode(id, &bytes), Ok(f));
}

#[test]
fn roundtrip_every_type_and_several_dims() {
    for (node, tick, counter) in [(0u8, 0u16, 0u8), (3, 14, 1), (0x7F, 0xFFFF, 0xFF)] {
        let s = SyncFrame {
            tick,
            topology: u16::from(node) * 300,
            flags: node,
            counter,
        };
        assert_eq!(SyncFrame::decode(0x080u16, &enc(|b| s.encode(b))), Ok(s));
        let h = Heartbeat {
            node,
            tick,
            state: counter ^ 0x55,
            counter,
            digest: TablesDigest([counter, node, 0x77]),
        };
        let id = h.can_id().unwrap();
        assert_eq!(id, 0x700 + u16::from(node));
        assert_eq!(Heartbeat::decode(id, &enc(|b| h.encode(b))), Ok(h));

        roundtrip_measurement::<1>(node, tick, counter);
        roundtrip_measurement::<2>(node, tick, counter);
        roundtrip_measurement::<3>(node, tick, counter);
        roundtrip_measurement::<6>(node, tick, counter);
        roundtrip_measurement::<14>(node, tick, counter);
        roundtrip_actuation::<1>(node, tick, counter);
        roundtrip_actuation::<2>(node, tick, counter);
        roundtrip_actuation::<7>(node, tick, counter);
        roundtrip_reference::<2, 1>(node, tick, counter);
        roundtrip_reference::<1, 1>(node, tick, counter);
        roundtrip_reference::<3, 2>(node, tick, counter);
        roundtrip_reference::<4, 0>(node, tick, counter);
        roundtrip_reference::<7, 7>(node, tick, counter);
    }
}

#[test]
fn negative_zero_and_subnormals_survive_bit_exactly() {
    let f = Reference::<2, 1> {
        node: 5,
        tick: 1,
        counter: 2,
        x_ref: [-0.0, f32::from_bits(1)],
        u_ref: [f32::MIN],
    };
    let bytes = enc(|b| f.encode(b));
    let g = Reference::<2, 1>::decode(f.can_id().unwrap(), &bytes).unwrap();
    assert_eq!(g.x_ref[0].to_bits(), (-0.0f32).to_bits());
    assert_eq!(g.x_ref[1].to_bits(), 1);
    assert_eq!(g.u_ref[0], f32::MIN);
}
