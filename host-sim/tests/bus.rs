//! The real buses against the in-process bus: with no faults, the same spec,
//! signal and x0 give the same rows, bit for bit (every f64 of x, u and the
//! nominal states, every status, iteration count, re-plan and alarm), with
//! the plant in this process and one `dswmpc-sim node` process per subsystem.
//!
//! - UDP multicast (python-can's wire format; Examples 1-3) in a network namespace of its
//!   own: the test re-runs itself under `unshare --net` (never multicast in
//!   the machine's namespace).
//! - SocketCAN on a real vcan: the test re-runs itself in the vcan VM
//!   (`scripts/vcan-vm.sh`; Examples 1 and 3; this machine's kernel has no CAN). The tables are
//!   designed here and passed as a tables file (the VM does not design).
//!
//! If the namespace or the VM cannot be made, the test fails; it never skips.

use dswmpc_host::data::PlantData;
use dswmpc_sim::app::{read_inputs, run_tables, Kind, RealBus, RunOptions, RunSinks};
use dswmpc_sim::bus::BusSpec;
use dswmpc_sim::record::Run;
use dswmpc_sim::stations::{node::NodeTiming, plant::PlantTiming};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn example(k: usize) -> PathBuf {
    root().join(format!("examples/paper/example{k}.toml"))
}

/// Re-run test `name` of this binary as `wrapper... <exe> --exact name`, with
/// `env` set; panics with the child's output unless it passed.
fn rerun(wrapper: &[&str], name: &str, env: &[(&str, String)]) {
    let exe = std::env::current_exe().expect("test binary");
    let mut cmd = Command::new(wrapper[0]);
    cmd.args(&wrapper[1..])
        .arg(&exe)
        .args(["--exact", name, "--nocapture", "--test-threads", "1"]);
    for (k, v) in env {
        cmd.env(k, v);
    }
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot start {wrapper:?}: {e}"));
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    println!("{text}");
    assert!(
        out.status.success(),
        "{name} in {wrapper:?}: {}\n{text}",
        out.status
    );
    // the child must have run the test, not filtered it away
    assert!(
        text.contains("1 passed"),
        "{name}: the child ran no test:\n{text}"
    );
}

/// The rows of both runs agree in everything but the wall times.
fn assert_same(a: &Run, b: &Run, what: &str) {
    assert_eq!(a.rows.len(), b.rows.len(), "{what}: rows");
    assert!(!a.rows.is_empty(), "{what}: no rows");
    for (ra, rb) in a.rows.iter().zip(&b.rows) {
        let key = (ra.t, ra.subsystem + 1);
        assert_eq!((ra.t, ra.subsystem), (rb.t, rb.subsystem), "{what}");
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&ra.x), bits(&rb.x), "{what}: x at (t, i) = {key:?}");
        assert_eq!(bits(&ra.u), bits(&rb.u), "{what}: u at {key:?}");
        assert_eq!(
            bits(&ra.x_nominal),
            bits(&rb.x_nominal),
            "{what}: nominal state at {key:?}"
        );
        assert_eq!(ra.status, rb.status, "{what}: status at {key:?}");
        assert_eq!(ra.qp_status, rb.qp_status, "{what}: QP at {key:?}");
        assert_eq!(
            ra.iterations, rb.iterations,
            "{what}: iterations at {key:?}"
        );
        assert_eq!(ra.replanned, rb.replanned, "{what}: re-plan at {key:?}");
        assert_eq!(ra.alarm, rb.alarm, "{what}: alarm at {key:?}");
        assert_eq!(ra.topology, rb.topology, "{what}: topology at {key:?}");
    }
    let bits = |v: &[Vec<f64>]| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.final_x), bits(&b.final_x), "{what}: final state");
}

/// The bus run lost no frame and passed no deadline: what bit equality
/// presumes, checked first so that a failure names its cause.
fn assert_clean(run: &Run, what: &str) {
    let report = run.bus.as_ref().expect("a bus run has a bus report");
    let stations = std::iter::once(&report.plant).chain(&report.nodes);
    for c in stations {
        let lost = (
            c.dropped,
            c.send_errors,
            c.forced,
            c.missing,
            c.deadline_ticks,
        );
        assert_eq!(
            lost,
            (0, 0, 0, 0, 0),
            "{what}: {} (dropped, send errors, forced steps, missing actuations, ticks on the deadline); {c:?}",
            c.station
        );
    }
}

/// Example k in-process and over `bus`, from the tables in `data`.
fn compare(k: usize, steps: usize, data: &PlantData, bus: BusSpec, f64_nodes: bool) {
    let mut o = RunOptions::new(example(k), "/nonexistent");
    o.steps = steps;
    o.seed = 7; // Example 2 scripts no signal: a random admissible one
    let inputs = read_inputs(&o).expect("inputs");
    let i = (&inputs.spec, &inputs.signal, &inputs.x0[..]);
    let (local, _) =
        run_tables(Kind::Dswmpc, data, i, f64_nodes, RunSinks::default()).expect("in-process");
    let real = RealBus {
        spec: bus.clone(),
        plant: PlantTiming {
            period: Duration::ZERO,
            deadline: Duration::from_secs(5),
        },
        // far beyond any step: a forced step would make the runs differ
        node: NodeTiming {
            deadline: Duration::from_secs(4),
            idle_timeout: Duration::from_secs(30),
        },
        exe: PathBuf::from(env!("CARGO_BIN_EXE_dswmpc-sim")),
        isolate: false,
        pil: Default::default(),
    };
    let (remote, _) = run_tables(
        Kind::Dswmpc,
        data,
        i,
        f64_nodes,
        RunSinks {
            bus: Some(&real),
            ..RunSinks::default()
        },
    )
    .expect("bus run");
    let what = format!(
        "example {k} over {bus} ({})",
        if f64_nodes { "f64" } else { "f32" }
    );
    assert_clean(&remote, &what);
    assert_same(&local, &remote, &what);
    let replans = local.rows.iter().filter(|r| r.replanned).count();
    let stale: Vec<u32> = remote
        .bus
        .iter()
        .flat_map(|b| &b.nodes)
        .map(|c| c.stale)
        .collect();
    println!(
        "{what}: {} rows identical, {replans} re-plans; stale frames per node {stale:?}",
        local.rows.len()
    );
}

fn tables(k: usize) -> PlantData {
    let spec = dswmpc_codegen::spec::read_spec(&example(k)).expect("spec");
    dswmpc_sim::app::design(&spec, false)
        .unwrap_or_else(|e| panic!("example {k}: {}", e.message()))
        .lowered
        .plant
}

#[test]
fn udp_multicast_runs_equal_in_process_bit_for_bit() {
    const NAME: &str = "udp_multicast_runs_equal_in_process_bit_for_bit";
    if std::env::var("DSWMPC_TEST_NETNS").as_deref() != Ok("1") {
        // a fresh network namespace: lo up, multicast routed over it
        let setup = "ip link set lo up && ip link set lo multicast on && \
                     ip route add 224.0.0.0/4 dev lo && exec \"$@\"";
        rerun(
            &["unshare", "--net", "--", "sh", "-c", setup, "sh"],
            NAME,
            &[("DSWMPC_TEST_NETNS", "1".into())],
        );
        return;
    }
    let bus: BusSpec = "udp-multicast:239.74.163.2:43150".parse().unwrap();
    let t1 = tables(1);
    compare(1, 15, &t1, bus.clone(), false);
    compare(1, 15, &t1, bus.clone(), true);
    compare(2, 30, &tables(2), bus.clone(), false);
    compare(3, 15, &tables(3), bus, false);
}

#[test]
fn socketcan_vcan_runs_equal_in_process_bit_for_bit() {
    const NAME: &str = "socketcan_vcan_runs_equal_in_process_bit_for_bit";
    if std::env::var("DSWMPC_IN_VM").as_deref() != Ok("1") {
        // design here; the VM only runs (it designs slowly under TCG)
        let dir = root().join("target/bus-test");
        std::fs::create_dir_all(&dir).unwrap();
        for k in [1, 3] {
            let f = dir.join(format!("example{k}.tables"));
            dswmpc_host::file::write(&f, &tables(k)).unwrap();
        }
        let vm = root().join("scripts/vcan-vm.sh");
        let vm = vm.to_str().unwrap();
        rerun(
            &[vm, "--ifaces", "1", "--"],
            NAME,
            &[("DSWMPC_TEST_TABLES", dir.display().to_string())],
        );
        return;
    }
    let dir = PathBuf::from(std::env::var("DSWMPC_TEST_TABLES").expect("DSWMPC_TEST_TABLES"));
    let read = |k: usize| {
        dswmpc_host::file::read(&Path::new(&dir).join(format!("example{k}.tables")))
            .expect("tables file")
    };
    let bus: BusSpec = "socketcan:vcan0".parse().unwrap();
    compare(1, 15, &read(1), bus.clone(), false);
    compare(3, 15, &read(3), bus, false);
}
