//! `dswmpc-codegen design` end to end: the outputs it writes for the paper's
//! examples (design.json schema, tables.rs, report.md, PNG plots), re-running into
//! its own output directory, refusing a foreign directory, and `--no-plots`.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use dswmpc_tests::{codegen_binary as binary, workspace};

/// `dswmpc-codegen design SPEC --out OUT -q [extra]`, run from the workspace root
/// so that SPEC may be relative.
fn design(spec: &str, out: &Path, extra: &[&str]) -> Output {
    Command::new(binary())
        .current_dir(workspace())
        .args(["design", spec, "--out"])
        .arg(out)
        .arg("-q")
        .args(extra)
        .output()
        .expect("run dswmpc-codegen")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn assert_ok(what: &str, out: &Output) {
    assert_eq!(
        out.status.code(),
        Some(0),
        "{what}:\nstdout: {}\nstderr: {}",
        text(&out.stdout),
        text(&out.stderr)
    );
}

/// A fresh temporary directory under `std::env::temp_dir()`, removed again when
/// the test passes (kept for inspection when it fails).
struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str) -> Self {
        let dir =
            std::env::temp_dir().join(format!("dswmpc-design-cli-{}-{name}", std::process::id()));
        if dir.exists() {
            std::fs::remove_dir_all(&dir).unwrap();
        }
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }
    /// Entries of the scratch directory itself whose name starts with '.': the
    /// atomic writer's temporary directories must not be left behind.
    fn leftovers(&self) -> Vec<String> {
        std::fs::read_dir(&self.0)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with('.'))
            .collect()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// Sorted file names in a directory.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn pngs(dir: &Path) -> Vec<String> {
    names(dir)
        .into_iter()
        .filter(|n| n.ends_with(".png"))
        .collect()
}

fn read_json(path: &Path) -> Value {
    let t = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&t).unwrap_or_else(|e| panic!("{}: not JSON: {e}", path.display()))
}

fn get<'a>(v: &'a Value, key: &str, at: &str) -> &'a Value {
    v.get(key).unwrap_or_else(|| panic!("{at}: no key {key:?}"))
}

fn array<'a>(v: &'a Value, key: &str, at: &str) -> &'a Vec<Value> {
    get(v, key, at)
        .as_array()
        .unwrap_or_else(|| panic!("{at}.{key}: not an array"))
}

/// A matrix: a non-empty list of `rows` rows of `cols` finite numbers (`None`: any).
fn matrix(v: &Value, at: &str, rows: Option<usize>, cols: Option<usize>) -> Vec<Vec<f64>> {
    let m: Vec<Vec<f64>> = v
        .as_array()
        .unwrap_or_else(|| panic!("{at}: not a list of rows"))
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap_or_else(|| panic!("{at}: a row is not a list"))
                .iter()
                .map(|x| {
                    let x = x.as_f64().unwrap_or_else(|| panic!("{at}: not a number"));
                    assert!(x.is_finite(), "{at}: {x}");
                    x
                })
                .collect()
        })
        .collect();
    if let Some(r) = rows {
        assert_eq!(m.len(), r, "{at}: rows");
    }
    for row in &m {
        assert_eq!(row.len(), cols.unwrap_or(m[0].len()), "{at}: columns");
    }
    m
}

/// A set {"H": [[..]], "h": [..]} in dimension `dim`, with the origin inside.
fn set(v: &Value, key: &str, at: &str, dim: usize) {
    let s = get(v, key, at);
    let at = format!("{at}.{key}");
    let obj = s
        .as_object()
        .unwrap_or_else(|| panic!("{at}: not an object"));
    let mut keys: Vec<&String> = obj.keys().collect();
    keys.sort();
    assert_eq!(keys, ["H", "h"], "{at}");
    let hm = matrix(&s["H"], &format!("{at}.H"), None, Some(dim));
    assert!(
        hm.len() > dim,
        "{at}: {} rows cannot bound a set in R^{dim}",
        hm.len()
    );
    let h: Vec<f64> = array(s, "h", &at)
        .iter()
        .map(|x| x.as_f64().unwrap_or_else(|| panic!("{at}.h: not a number")))
        .collect();
    assert_eq!(h.len(), hm.len(), "{at}: as many offsets as rows");
    assert!(
        h.iter().all(|&x| x > 0.0),
        "{at}: the origin must be interior: {h:?}"
    );
}

fn ints(v: &Value, at: &str) -> Vec<u64> {
    v.as_array()
        .unwrap_or_else(|| panic!("{at}: not a list"))
        .iter()
        .map(|x| x.as_u64().unwrap_or_else(|| panic!("{at}: not an integer")))
        .collect()
}

/// Every check recorded in design.json passed.
fn assert_checks_passed(j: &Value) {
    let checks = array(j, "checks", "design.json");
    assert!(checks.len() > 100, "only {} checks", checks.len());
    for c in checks {
        assert_eq!(c["passed"], Value::Bool(true), "{c}");
    }
}

/// The structure of Example 1's design.json.
fn check_example1_json(j: &Value) {
    let at = "design.json";
    assert_eq!(get(j, "horizon", at), 5);
    assert_eq!(get(j, "dwell_time", at), 3);
    assert_eq!(get(j, "name", at), "paper-example-1");
    // topologies: Table 1 (N3 of T2 read as {2,4})
    let tops = array(j, "topologies", at);
    let table: [(&str, [&[u64]; 4]); 3] = [
        ("T1", [&[2], &[1], &[4], &[3]]),
        ("T2", [&[2, 3], &[3, 4], &[2, 4], &[1, 3]]),
        ("T3", [&[4], &[4], &[2], &[1]]),
    ];
    assert_eq!(tops.len(), 3);
    for (t, (name, nbrs)) in tops.iter().zip(table) {
        assert_eq!(get(t, "name", "topology"), name);
        let map = get(t, "neighbors", name)
            .as_object()
            .unwrap_or_else(|| panic!("{name}.neighbors: not a map"));
        let mut keys: Vec<&String> = map.keys().collect();
        keys.sort();
        assert_eq!(keys, ["1", "2", "3", "4"], "{name}.neighbors");
        for (i, want) in nbrs.iter().enumerate() {
            let key = (i + 1).to_string();
            assert_eq!(ints(&map[&key], &format!("{name}.neighbors.{key}")), *want);
        }
    }
    let trans = array(j, "transitions", at);
    let pairs: Vec<Vec<&str>> = trans
        .iter()
        .map(|p| {
            p.as_array()
                .unwrap_or_else(|| panic!("transitions: {p} is not a pair"))
                .iter()
                .map(|n| n.as_str().expect("a topology name"))
                .collect()
        })
        .collect();
    assert_eq!(pairs, [["T1", "T2"], ["T2", "T3"], ["T3", "T1"]]);
    // subsystems
    let subs = array(j, "subsystems", at);
    assert_eq!(subs.len(), 4);
    for (i, s) in subs.iter().enumerate() {
        let at = format!("subsystems[{i}]");
        assert_eq!(get(s, "index", &at), i + 1);
        for key in ["A", "P", "Q"] {
            matrix(get(s, key, &at), &format!("{at}.{key}"), Some(2), Some(2));
        }
        matrix(get(s, "B", &at), &format!("{at}.B"), Some(2), Some(1));
        matrix(get(s, "K", &at), &format!("{at}.K"), Some(1), Some(2));
        matrix(get(s, "R", &at), &format!("{at}.R"), Some(1), Some(1));
        for (key, dim) in [("X", 2), ("U", 1), ("E", 2), ("Eu", 1)] {
            set(s, key, &at, dim);
        }
        let modes = array(s, "modes", &at);
        assert_eq!(modes.len(), 3, "{at}: one mode per neighbour set");
        for (k, m) in modes.iter().enumerate() {
            let at = format!("{at}.modes[{k}]");
            let nb = ints(
                get(m, "active_neighbors", &at),
                &format!("{at}.active_neighbors"),
            );
            assert_eq!(nb, table[k].1[i], "{at}");
            // one tube per subsystem: every mode's disturbance covers all the
            // subsystem's possible neighbours (the union over the topologies)
            let mut union: Vec<u64> = table.iter().flat_map(|t| t.1[i].iter().copied()).collect();
            union.sort();
            union.dedup();
            let cover = ints(get(m, "neighbors", &at), &format!("{at}.neighbors"));
            assert_eq!(cover, union, "{at}: cover");
            let want = format!(
                "{{{}}}",
                nb.iter()
                    .map(|j| j.to_string())
                    .collect::<Vec<_>>()
                    .join(",")
            );
            assert_eq!(get(m, "name", &at), want.as_str());
            let mt: Vec<&str> = array(m, "topologies", &at)
                .iter()
                .map(|t| t.as_str().expect("a topology name"))
                .collect();
            assert_eq!(mt, [table[k].0], "{at}");
            for (key, dim) in [
                ("W", 2),
                ("Z", 2),
                ("dE", 2),
                ("dU", 1),
                ("Xhat", 2),
                ("Uhat", 1),
                ("Xf", 2),
                ("T", 2),
            ] {
                set(m, key, &at, dim);
            }
        }
    }
    // couplings: A_ij = a I, B_ij = 0 (Eqs. 36-39)
    let couplings = array(j, "couplings", at);
    assert_eq!(couplings.len(), 12);
    let a01 = [
        0.08, 0.05, 0.06, 0.05, 0.04, 0.04, 0.04, 0.04, 0.1, 0.03, 0.03, 0.05,
    ];
    for (c, a) in couplings.iter().zip(a01) {
        let at = format!("coupling {c}");
        let (to, from) = (
            get(c, "to", &at).as_u64().unwrap(),
            get(c, "from", &at).as_u64().unwrap(),
        );
        assert!(
            (1..=4).contains(&to) && (1..=4).contains(&from) && to != from,
            "{at}"
        );
        let am = matrix(get(c, "A", &at), &format!("{at}.A"), Some(2), Some(2));
        assert_eq!(am, [[a, 0.0], [0.0, a]], "{at}");
        let bm = matrix(get(c, "B", &at), &format!("{at}.B"), Some(2), Some(1));
        assert_eq!(bm, [[0.0], [0.0]], "{at}");
    }
    assert_checks_passed(j);
}

#[test]
fn design_example1_writes_every_output_and_reruns() {
    let tmp = Scratch::new("example1");
    let out = tmp.0.join("out");
    let run = design("examples/paper/example1.toml", &out, &[]);
    assert_ok("design example 1", &run);
    let stdout = text(&run.stdout);
    assert!(
        stdout.contains("paper-example-1: designed 4 subsystems, 12 local modes, 3 topologies"),
        "{stdout}"
    );
    let mut want: Vec<String> = ["design.json", "report.md", "tables.rs"]
        .iter()
        .map(|s| s.to_string())
        .chain((1..=4).map(|i| format!("sets_subsystem{i}.png")))
        .collect();
    want.sort();
    assert_eq!(names(&out), want);
    for i in 1..=4 {
        let png = std::fs::read(out.join(format!("sets_subsystem{i}.png"))).unwrap();
        assert!(
            png.len() > 1000,
            "sets_subsystem{i}.png: {} bytes",
            png.len()
        );
        assert_eq!(
            &png[..8],
            b"\x89PNG\r\n\x1a\n",
            "sets_subsystem{i}.png: no PNG signature"
        );
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("paper-example-1"), "{report}");
    let tables = std::fs::read_to_string(out.join("tables.rs")).unwrap();
    assert!(
        tables.contains("PLANT_F64") && tables.contains("PLANT_F32"),
        "tables.rs"
    );
    let json_text = std::fs::read_to_string(out.join("design.json")).unwrap();
    check_example1_json(&read_json(&out.join("design.json")));
    assert!(tmp.leftovers().is_empty(), "{:?}", tmp.leftovers());

    // again into its own output directory, without plots: replaced as a whole
    let rerun = design("examples/paper/example1.toml", &out, &["--no-plots"]);
    assert_ok("design example 1 again", &rerun);
    assert!(pngs(&out).is_empty(), "--no-plots left {:?}", pngs(&out));
    assert_eq!(names(&out), ["design.json", "report.md", "tables.rs"]);
    // the design is deterministic: the same design.json and tables.rs
    assert!(
        std::fs::read_to_string(out.join("design.json")).unwrap() == json_text,
        "design.json differs between two runs"
    );
    assert!(
        std::fs::read_to_string(out.join("tables.rs")).unwrap() == tables,
        "tables.rs differs between two runs"
    );
    assert!(tmp.leftovers().is_empty(), "{:?}", tmp.leftovers());
}

#[test]
fn design_refuses_a_foreign_directory_and_leaves_it_alone() {
    let tmp = Scratch::new("foreign");
    let out = tmp.0.join("mine");
    std::fs::create_dir_all(out.join("sub")).unwrap();
    std::fs::write(out.join("notes.txt"), "my notes\n").unwrap();
    std::fs::write(out.join("sub").join("keep.dat"), [1u8, 2, 3]).unwrap();
    let run = design("examples/paper/example1.toml", &out, &["--no-plots"]);
    let stderr = text(&run.stderr);
    assert!(run.status.code().is_some(), "killed by a signal: {stderr}");
    assert_ne!(run.status.code(), Some(0), "must refuse {}", out.display());
    assert!(
        stderr.contains("design.json") && stderr.contains(&out.display().to_string()),
        "{stderr}"
    );
    assert!(run.stdout.is_empty(), "{}", text(&run.stdout));
    assert_eq!(names(&out), ["notes.txt", "sub"]);
    assert_eq!(names(&out.join("sub")), ["keep.dat"]);
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "my notes\n"
    );
    assert_eq!(
        std::fs::read(out.join("sub").join("keep.dat")).unwrap(),
        [1, 2, 3]
    );
    assert_eq!(names(&tmp.0), ["mine"], "nothing else written next to it");
}

#[test]
fn design_example3_lists_every_topology() {
    let tmp = Scratch::new("example3");
    let out = tmp.0.join("out");
    let run = design("examples/paper/example3.toml", &out, &["--no-plots"]);
    assert_ok("design example 3", &run);
    assert_eq!(names(&out), ["design.json", "report.md", "tables.rs"]);
    let j = read_json(&out.join("design.json"));
    let tops = array(&j, "topologies", "design.json");
    assert_eq!(tops.len(), 2401);
    let names: Vec<&str> = tops
        .iter()
        .map(|t| t["name"].as_str().expect("a topology name"))
        .collect();
    assert!(
        names.contains(&"1:2+3+4/2:1+3+4/3:1+2+4/4:1+2+3"),
        "{:?}",
        &names[..5]
    );
    let mut distinct = names.clone();
    distinct.sort();
    distinct.dedup();
    assert_eq!(distinct.len(), 2401, "topology names are unique");
    // every name spells its neighbour map: "i:j+k/..." for i = 1..4
    for t in tops {
        let name = t["name"].as_str().unwrap();
        let spelled: Vec<String> = (1..=4)
            .map(|i| {
                let nb = ints(&t["neighbors"][i.to_string()], name);
                assert!(!nb.is_empty() && !nb.contains(&(i as u64)), "{name}");
                format!(
                    "{i}:{}",
                    nb.iter()
                        .map(|j| j.to_string())
                        .collect::<Vec<_>>()
                        .join("+")
                )
            })
            .collect();
        assert_eq!(name, spelled.join("/"));
    }
    assert_eq!(j["transitions"], "any");
    assert_eq!(j["next_topology"], "unknown");
    let subs = array(&j, "subsystems", "design.json");
    assert_eq!(subs.len(), 4);
    for s in subs {
        let modes = array(s, "modes", "subsystem");
        assert_eq!(modes.len(), 7);
        for m in modes {
            // every mode covers all three possible neighbours
            assert_eq!(ints(&m["neighbors"], "neighbors").len(), 3, "{}", m["name"]);
        }
    }
    assert_eq!(j["baselines"]["deswmpc"]["feasible"], false);
    assert_checks_passed(&j);
}
