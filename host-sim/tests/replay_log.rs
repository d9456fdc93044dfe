//! `dswmpc-sim replay` on logs of an in-process Example 1 run: the log as
//! written replays with every output matching; an Actuation re-encoded (valid
//! CRC) with another input is a mismatch at its tick and node (exit 5); a
//! corrupted byte is a frame the codec rejects (bad CRC) and the node that
//! lost it diverges; a garbage or truncated line is bad input (exit 2) named
//! FILE:LINE. And the replay survives arbitrary frames without a panic.
//!
//! The run and its tables are made once per test process (a few seconds).

use dswmpc_kernel::frames::{Dims, Frame};
use dswmpc_sim::bus::candump::{candump_line, parse_line};
use dswmpc_sim::bus::{CanFrame, Received};
use dswmpc_sim::replay::Replayer;
use proptest::prelude::*;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("host-sim is inside the workspace")
        .to_path_buf()
}

fn sim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dswmpc-sim"))
        .current_dir(workspace())
        .args(args)
        .output()
        .expect("run dswmpc-sim")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// The run's directory: `r1.log` (candump of a 15-step Example 1 run) and
/// `tables.bin`.
fn fixture() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("dswmpc-replay-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let s = |p: &str| dir.join(p).display().to_string();
        let out = sim(&[
            "run",
            "examples/paper/example1.toml",
            "--out",
            &s("run"),
            "--no-plots",
            "--candump",
            &s("r1.log"),
        ]);
        assert!(out.status.success(), "run: {}", text(&out.stderr));
        let out = sim(&[
            "lower",
            "examples/paper/example1.toml",
            "--out",
            &s("tables.bin"),
        ]);
        assert!(out.status.success(), "lower: {}", text(&out.stderr));
        dir
    })
}

fn log_lines() -> Vec<String> {
    let t = std::fs::read_to_string(fixture().join("r1.log")).unwrap();
    t.lines().map(str::to_string).collect()
}

/// Replay `lines` (written to `name`); the exit code, stdout, stderr and the report.
fn replay(name: &str, lines: &[String]) -> (i32, String, String, Option<Value>) {
    let dir = fixture();
    let log = dir.join(name);
    std::fs::write(&log, lines.join("\n") + "\n").unwrap();
    let report = dir.join(format!("{name}.json"));
    let _ = std::fs::remove_file(&report);
    let out = sim(&[
        "replay",
        &log.display().to_string(),
        "--tables",
        &dir.join("tables.bin").display().to_string(),
        "--out",
        &report.display().to_string(),
    ]);
    let json = std::fs::read_to_string(&report)
        .ok()
        .map(|t| serde_json::from_str(&t).unwrap());
    (
        out.status.code().unwrap_or(-1),
        text(&out.stdout),
        text(&out.stderr),
        json,
    )
}

/// The index of the first line with this id (`101`) whose frame's tick is `tick`.
fn find(lines: &[String], id: &str, tick: u16) -> usize {
    lines
        .iter()
        .position(|l| {
            let body = l.split_whitespace().nth(2).unwrap_or("");
            let Some(data) = body.strip_prefix(id).and_then(|r| r.strip_prefix("##1")) else {
                return false;
            };
            // every frame starts with its tick, little-endian
            data.get(..4) == Some(&format!("{:02X}{:02X}", tick & 0xFF, tick >> 8))
        })
        .unwrap_or_else(|| panic!("no {id} frame of tick {tick} in the log"))
}

const PAPER: Dims = Dims { nx: 2, nu: 1 };

#[test]
fn a_run_replays_with_every_output_matching() {
    let (code, stdout, stderr, json) = replay("clean.log", &log_lines());
    assert_eq!(code, 0, "{stdout}{stderr}");
    assert!(
        stdout.contains("every replayed output matches the log"),
        "{stdout}"
    );
    let r = json.expect("report.json");
    assert_eq!(r["differences_total"], 0);
    assert_eq!(r["ticks"], 15);
    assert_eq!(r["rejected"].as_object().unwrap().len(), 0);
    let nodes = r["nodes"].as_array().unwrap();
    assert_eq!(nodes.len(), 4);
    for n in nodes {
        assert_eq!(n["steps"], 15, "{n}");
        assert_eq!(n["deadline_steps"], 0, "{n}");
        assert_eq!(n["mismatches"], 0, "{n}");
        assert_eq!(n["missing"], 0, "{n}");
        assert_eq!(n["extra"], 0, "{n}");
        assert!(n["matches"].as_u64().unwrap() >= 45, "{n}");
        assert_eq!(n["matches"], n["logged"], "{n}");
    }
    // the coordinator's start-up plan: N = 5 frames per node, the plant's
    assert_eq!(r["start_plan_frames"], 20);
}

#[test]
fn an_altered_actuation_is_a_mismatch_at_its_tick_and_node() {
    let mut lines = log_lines();
    let k = find(&lines, "101", 3);
    let l = parse_line(&lines[k]).unwrap();
    let Received::Frame(f) = l.frame else {
        panic!("not a frame")
    };
    // re-encoded by the codec: a valid frame (CRC and all), another input
    let mut frame = Frame::<2, 1>::decode(f.id, &f.data, &PAPER).unwrap();
    let Frame::Actuation { frame: a, .. } = &mut frame else {
        panic!("not an Actuation")
    };
    let logged_u = a.u[0] + 0.25;
    a.u[0] = logged_u;
    let mut buf = [0u8; 64];
    let n = frame.encode(&mut buf).unwrap();
    let altered = CanFrame {
        id: f.id,
        data: buf[..n].to_vec(),
    };
    lines[k] = candump_line(l.time_us, &l.iface, &altered);

    let (code, stdout, stderr, json) = replay("altered.log", &lines);
    assert_eq!(code, 5, "{stdout}{stderr}");
    assert!(
        stdout.contains("tick 3 node 1 Actuation 0x101 Mismatch"),
        "{stdout}"
    );
    let r = json.expect("report.json");
    // nothing consumes an Actuation but the plant: the one frame differs
    assert_eq!(r["differences_total"], 1, "{r}");
    assert_eq!(r["rejected"].as_object().unwrap().len(), 0);
    let d = &r["differences"][0];
    assert_eq!(d["what"], "mismatch");
    assert_eq!(d["tick"], 3);
    assert_eq!(d["node"], 1);
    assert_eq!(d["id"], "0x101");
    assert_eq!(d["kind"], "Actuation");
    assert_eq!(d["logged"]["line"], k + 1);
    assert_eq!(
        d["logged"]["decoded"]["u"][0].as_f64().unwrap() as f32,
        logged_u
    );
    let replayed = d["replayed"]["decoded"]["u"][0].as_f64().unwrap() as f32;
    assert!((replayed - (logged_u - 0.25)).abs() < 1e-6, "{d}");
    assert_eq!(
        d["logged"]["decoded"]["status"],
        d["replayed"]["decoded"]["status"]
    );
    assert_eq!(r["nodes"][1]["mismatches"], 1);
    assert_eq!(r["nodes"][0]["mismatches"], 0);
}

#[test]
fn a_corrupted_byte_is_a_rejected_frame() {
    let mut lines = log_lines();
    // a byte of x in node 2's Measurement of tick 3: the CRC no longer matches
    let k = find(&lines, "182", 3);
    let (head, data) = lines[k].split_once("##1").unwrap();
    let mut bytes: Vec<u8> = (0..data.len() / 2)
        .map(|i| u8::from_str_radix(&data[2 * i..2 * i + 2], 16).unwrap())
        .collect();
    bytes[5] ^= 0x10;
    let hex: String = bytes.iter().map(|b| format!("{b:02X}")).collect();
    lines[k] = format!("{head}##1{hex}");

    let (code, stdout, stderr, json) = replay("corrupt.log", &lines);
    let r = json.expect("report.json");
    assert_eq!(r["rejected"]["CRC mismatch"], 1, "{r}");
    assert_eq!(r["rejected_frames"][0]["line"], k + 1);
    assert_eq!(r["rejected_frames"][0]["id"], "0x182");
    assert!(
        stdout.contains("rejected by the codec: 1 (CRC mismatch: 1)"),
        "{stdout}"
    );
    // the replayed node 2 lost its measurement: no step at tick 3, where the
    // original (which had it) stepped
    assert_eq!(code, 5, "{stdout}{stderr}");
    assert_eq!(r["nodes"][2]["steps"], 14, "{r}");
    let d = &r["differences"][0];
    assert_eq!(
        (d["tick"].as_i64(), d["node"].as_u64()),
        (Some(3), Some(2)),
        "{d}"
    );
    assert_eq!(d["what"], "missing");
    for i in [0, 1, 3] {
        assert_eq!(r["nodes"][i]["steps"], 15);
    }
}

#[test]
fn a_bad_line_is_bad_input_named_by_file_and_line() {
    let mut lines = log_lines();
    lines.insert(16, "garbage".into());
    let (code, stdout, stderr, json) = replay("garbage.log", &lines);
    assert_eq!(code, 2, "{stdout}{stderr}");
    assert!(stderr.contains("garbage.log:17: "), "{stderr}");
    assert!(stdout.is_empty(), "{stdout}");
    assert!(json.is_none(), "no report for a bad log");

    // a line cut in the middle of a byte (the end of a log being written)
    let mut lines = log_lines();
    let last = lines.len();
    let cut = lines[last - 1].len() - 3;
    lines[last - 1].truncate(cut);
    let (code, _, stderr, _) = replay("truncated.log", &lines);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains(&format!("truncated.log:{last}: ")),
        "{stderr}"
    );

    // no tick at all: nothing to replay, not "everything matches"
    let (code, _, stderr, _) = replay("empty.log", &[]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("empty.log: no Sync frame"), "{stderr}");

    // not a file at all
    let out = sim(&[
        "replay",
        "/nonexistent/r.log",
        "--tables",
        &fixture().join("tables.bin").display().to_string(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("/nonexistent/r.log"));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Arbitrary frames mixed into the log, and arbitrary mutations of its
    /// frames: the replay ends with a report and without a panic.
    #[test]
    fn any_frames_replay_without_a_panic(
        inserts in proptest::collection::vec(
            (0usize..320, 0u32..0x800, proptest::collection::vec(any::<u8>(), 0..64)),
            0..40,
        ),
        flips in proptest::collection::vec((0usize..320, 0usize..64, any::<u8>()), 0..20),
    ) {
        let data = dswmpc_host::file::read(&fixture().join("tables.bin")).unwrap();
        let arena = bumpalo::Bump::new();
        let tables = data.tables_in::<f32>(&arena);
        let mut frames: Vec<CanFrame> = log_lines()
            .iter()
            .filter_map(|l| match parse_line(l).ok()?.frame {
                Received::Frame(f) => Some(f),
                Received::Error(_) => None,
            })
            .collect();
        for (at, byte, x) in flips {
            let n = frames.len();
            if let Some(b) = frames[at % n].data.get_mut(byte) {
                *b ^= x;
            }
        }
        for (at, id, data) in inserts {
            let n = frames.len();
            frames.insert(at % n, CanFrame { id, data });
        }
        let mut r = Replayer::new(tables, Default::default()).unwrap();
        for (k, f) in frames.iter().enumerate() {
            let line = parse_line(&candump_line(k as u64, "vcan0", f)).unwrap();
            r.feed(k + 1, &line);
        }
        let report = r.finish();
        prop_assert_eq!(report.frames, frames.len() as u64);
    }
}
