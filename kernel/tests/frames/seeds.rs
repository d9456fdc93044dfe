use super::*;

// ---------------------------------------------------------------------------
// Seeds of the fuzz target (fuzz/seeds/decode): valid frames, so that the
// fuzzer starts past the CRC

pub(crate) fn fuzz_seeds() -> Vec<(&'static str, Vec<u8>)> {
    fn seed(id: u16, n: usize, buf: &[u8; 64]) -> Vec<u8> {
        let mut d = id.to_le_bytes().to_vec();
        d.extend_from_slice(&buf[..n]);
        d
    }
    let mut out = Vec::new();
    let mut buf = [0u8; 64];
    for Golden { id, bytes, .. } in goldens() {
        let name = match (id >> 7, bytes.len()) {
            (0x01, _) => "sync",
            (0x0E, _) => "heartbeat3",
            (0x03, 8) => "measurement1_nx1",
            (0x03, _) => "measurement1_nx2",
            (0x02, _) => "actuation2_nu1",
            _ => "reference0_nx2_nu1",
        };
        let mut d = id.to_le_bytes().to_vec();
        d.extend_from_slice(&bytes);
        out.push((name, d));
    }
    let m = Measurement::<4> {
        node: 0,
        tick: 3,
        counter: 1,
        x: [1.0, 2.0, 3.0, 4.0],
    };
    let n = m.encode(&mut buf).unwrap();
    out.push(("measurement0_nx4", seed(m.can_id().unwrap(), n, &buf)));
    let a = Actuation::<2> {
        node: 2,
        tick: 14,
        status: 0,
        iterations: 3,
        counter: 9,
        u: [0.125, -8.0],
        offset: [0.5, 2.0],
    };
    let n = a.encode(&mut buf).unwrap();
    out.push(("actuation2_nu2", seed(a.can_id().unwrap(), n, &buf)));
    let r = Reference::<1, 1> {
        node: 1,
        tick: 9,
        counter: 255,
        x_ref: [0.5],
        u_ref: [-1.0],
    };
    let n = r.encode(&mut buf).unwrap();
    out.push(("reference1_nx1_nu1", seed(r.can_id().unwrap(), n, &buf)));
    let r = Reference::<4, 2> {
        node: 2,
        tick: 9,
        counter: 1,
        x_ref: [1.0, 2.0, 3.0, 4.0],
        u_ref: [5.0, 6.0],
    };
    let n = r.encode(&mut buf).unwrap();
    out.push(("reference2_nx4_nu2", seed(r.can_id().unwrap(), n, &buf)));
    let mut x_ref = [0.0f32; 7];
    let mut u_ref = [0.0f32; 7];
    for k in 0..7 {
        x_ref[k] = k as f32;
        u_ref[k] = (k + 7) as f32;
    }
    let r = Reference::<7, 7> {
        node: 0,
        tick: 9,
        counter: 1,
        x_ref,
        u_ref,
    };
    let n = r.encode(&mut buf).unwrap();
    out.push(("reference0_nx7_nu7", seed(r.can_id().unwrap(), n, &buf)));
    let mut replaced = NodeMask::default();
    replaced.insert(1);
    let mut resend = replaced;
    resend.insert(2);
    let mut replan = NodeMask::default();
    replan.insert(127);
    let rc = RecoveryFrame {
        tick: 7,
        topology: 1,
        counter: 3,
        replaced,
        resend,
        replan,
        rejoin: RejoinGrant {
            node: 1,
            dwell: 2,
            topology: 1,
            actuation: 3,
            reference: 4,
            replan: 5,
            heartbeat: 6,
        },
    };
    let n = rc.encode(&mut buf).unwrap();
    out.push(("recovery", seed(rc.can_id().unwrap(), n, &buf)));
    out
}

pub(crate) const SEED_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../fuzz/seeds/decode");

/// The fuzz seeds in fuzz/seeds/decode are valid frames of the current layout.
/// After a layout change, rewrite them with
/// `DSWMPC_WRITE_SEEDS=1 cargo test -p dswmpc-kernel --test frames fuzz_seeds`.
#[test]
fn fuzz_seeds_are_current_and_accepted() {
    let write = std::env::var_os("DSWMPC_WRITE_SEEDS").is_some();
    if write {
        std::fs::create_dir_all(SEED_DIR).unwrap();
    }
    for (name, data) in fuzz_seeds() {
        assert!(fuzz_decode(&data).unwrap() >= 1, "{name}");
        let path = format!("{SEED_DIR}/{name}.bin");
        if write {
            std::fs::write(&path, &data).unwrap();
        }
        let stored = std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
        assert_eq!(stored, data, "{path} is stale: rewrite with DSWMPC_WRITE_SEEDS=1 cargo test -p dswmpc-kernel --test frames fuzz_seeds");
    }
}
