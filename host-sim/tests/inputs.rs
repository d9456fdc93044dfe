//! The simulator's inputs: switching signals (scripted, from CSV, random) and
//! initial states. Good files read back what they say; each bad file is refused
//! with an error naming the file, the line and the field; random signals are
//! admissible by `Spec::check_schedule` and the same for the same seed.

use dswmpc_codegen::spec::generate::ring_spec;
use dswmpc_codegen::spec::{parse_spec, Spec};
use dswmpc_sim::inputs::{parse_x0, read_x0, InputError};
use dswmpc_sim::signal::Signal;
use proptest::prelude::*;
use proptest::test_runner::{Config as ProptestConfig, RngSeed};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const EXAMPLES: [&str; 3] = [
    include_str!("../../examples/paper/example1.toml"),
    include_str!("../../examples/paper/example2.toml"),
    include_str!("../../examples/paper/example3.toml"),
];

/// The paper's examples, parsed once.
fn example(n: usize) -> &'static Spec {
    static CACHE: [OnceLock<Spec>; 3] = [const { OnceLock::new() }; 3];
    CACHE[n - 1].get_or_init(|| {
        parse_spec(EXAMPLES[n - 1], &format!("example{n}.toml")).expect("paper spec parses")
    })
}

/// Ring plants of 3..=12 subsystems, parsed once.
fn ring(m: usize) -> &'static Spec {
    static CACHE: OnceLock<Vec<Spec>> = OnceLock::new();
    &CACHE.get_or_init(|| {
        (3..=12)
            .map(|m| parse_spec(&ring_spec(m), &format!("ring-{m}.toml")).expect("ring parses"))
            .collect()
    })[m - 3]
}

/// A plant of a 2-state and a 3-state subsystem, three topologies in a line
/// A <-> B <-> C (C has no successor but B), dwell time 2; subsystem 2 has a
/// general (non-box) X.
const MIXED: &str = r#"
name = "mixed"
next_topology = "known"
horizon = 3
dwell_time = 2
transitions = [["A", "B"], ["B", "A"], ["B", "C"], ["C", "B"]]

[[subsystem]]
name = "left"
A = [[1.0, 1.0], [0.0, 1.0]]
B = [[0.5], [1.0]]
X = { min = [-1.0, -2.0], max = [1.0, 2.0] }
U = { min = [-1.0], max = [1.0] }

[[subsystem]]
name = "right"
A = [[0.5, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 0.5]]
B = [[1.0], [0.0], [0.0]]
X = { H = [[1.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]], h = [1.0, 1.0, 1.0, 1.0, 3.0, 3.0] }
U = { min = [-1.0], max = [1.0] }

[[coupling]]
to = 1
from = 2
A = [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0]]

[[coupling]]
to = 2
from = 1
A = [[0.01, 0.0], [0.0, 0.01], [0.0, 0.0]]

[[topology]]
name = "A"
neighbors = { 1 = [2], 2 = [1] }

[[topology]]
name = "B"
neighbors = { 1 = [2] }

[[topology]]
name = "C"
neighbors = { 2 = [1] }
"#;

fn mixed() -> &'static Spec {
    static S: OnceLock<Spec> = OnceLock::new();
    S.get_or_init(|| parse_spec(MIXED, "mixed.toml").expect("mixed spec parses"))
}

/// A fresh directory for one test's files.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("inputs")
        .join(name);
    if dir.exists() {
        std::fs::remove_dir_all(&dir).unwrap();
    }
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

// ---------------------------------------------------------------- signals

#[test]
fn the_paper_schedule_from_the_spec() {
    let s = example(1);
    let sig = Signal::from_spec(s, 15)
        .unwrap()
        .expect("example1 has a schedule");
    let names: Vec<&str> = sig
        .as_slice()
        .iter()
        .map(|&k| s.topologies[k].name.as_str())
        .collect();
    // Table 1: T1 on steps 0-4, T2 on 5-9, T3 on 10-14
    let want: Vec<&str> = ["T1"; 5]
        .into_iter()
        .chain(["T2"; 5])
        .chain(["T3"; 5])
        .collect();
    assert_eq!(names, want);
    assert_eq!(sig.len(), 15);
    assert_eq!(sig.switches(), vec![(0, 0), (5, 1), (10, 2)]);
    assert_eq!((sig.at(4), sig.at(5), sig.at(14)), (0, 1, 2));
    assert_eq!(
        sig.to_csv(s),
        "t,mode\n0,T1\n5,T2\n10,T3\n",
        "the compressed form"
    );
    // Example 3: the same neighbour sets at the same steps
    let s3 = example(3);
    let sig3 = Signal::from_spec(s3, 15).unwrap().unwrap();
    for t in 0..15 {
        assert_eq!(
            s3.topologies[sig3.at(t)].neighbors,
            s.topologies[sig.at(t)].neighbors,
            "t = {t}"
        );
    }
    assert_eq!(Signal::from_spec(example(2), 15).unwrap(), None);
}

#[test]
fn from_schedule_truncates_and_checks() {
    let s = example(1);
    // a switch at or past the end falls outside
    let sig = Signal::from_schedule(s, &[(0, 0), (5, 1), (10, 2)], 7).unwrap();
    assert_eq!(sig.as_slice(), &[0, 0, 0, 0, 0, 1, 1]);
    let sig = Signal::from_schedule(s, &[(0, 0), (5, 1)], 5).unwrap();
    assert_eq!(sig.switches(), vec![(0, 0)]);
    let empty = Signal::from_schedule(s, &[(0, 2)], 0).unwrap();
    assert!(empty.is_empty() && empty.switches().is_empty());
    // the spec's rules, even past the end
    let e = Signal::from_schedule(s, &[(0, 0), (5, 1), (20, 0)], 10).unwrap_err();
    assert_eq!(e.index, 2);
    assert!(e.message.contains("no transition T2 -> T1"), "{e}");
}

#[test]
fn a_signal_file_reads_back() {
    let dir = scratch("signal-good");
    let s = example(1);
    let text = "# the paper's signal\n t , mode \n0,T1\n\n5, T2\n# T3 to the end\n10,T3\n";
    let p = write(&dir, "signal.csv", text);
    let sig = Signal::read_csv(&p, s, 15).unwrap();
    assert_eq!(sig, Signal::from_spec(s, 15).unwrap().unwrap());

    // write_csv / read_csv round trip, systematic names with `+` `/` `:`
    let s3 = example(3);
    let sig = Signal::random_with(s3, 60, 7, None, 0.8);
    let p = dir.join("random.csv");
    sig.write_csv(&p, s3).unwrap();
    assert_eq!(Signal::read_csv(&p, s3, 60).unwrap(), sig);
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.starts_with("t,mode\n0,"), "{text}");
    assert_eq!(text.lines().count(), sig.switches().len() + 1);
}

/// One bad input file: its text, and the line, field and message words its error
/// must have.
struct Bad {
    name: &'static str,
    text: String,
    line: Option<usize>,
    field: Option<&'static str>,
    words: &'static [&'static str],
}

fn bad(
    name: &'static str,
    text: &str,
    line: usize,
    field: &'static str,
    words: &'static [&'static str],
) -> Bad {
    Bad {
        name,
        text: text.to_string(),
        line: Some(line),
        field: Some(field),
        words,
    }
}

/// Run each case through `read`, collecting what is wrong with each error.
fn run_bad(
    dir: &Path,
    cases: &[Bad],
    read: impl Fn(&Path) -> Result<(), InputError>,
) -> Vec<String> {
    let mut failures = Vec::new();
    for (k, c) in cases.iter().enumerate() {
        let path = write(dir, &format!("case{k}.csv"), &c.text);
        let file = path.display().to_string();
        let e = match read(&path) {
            Ok(()) => {
                failures.push(format!("{}: accepted", c.name));
                continue;
            }
            Err(e) => e,
        };
        println!("{:<40} {e}", c.name);
        let mut bad = Vec::new();
        if e.file != file {
            bad.push(format!("file is {:?}", e.file));
        }
        if e.line != c.line {
            bad.push(format!("line is {:?}, expected {:?}", e.line, c.line));
        }
        if e.field.as_deref() != c.field {
            bad.push(format!("field is {:?}, expected {:?}", e.field, c.field));
        }
        for w in c.words {
            if !e.message.contains(w) {
                bad.push(format!("message lacks {w:?}"));
            }
        }
        let mut head = file.clone();
        if let Some(l) = c.line {
            head += &format!(":{l}");
        }
        if let Some(f) = c.field {
            head += &format!(": field `{f}`");
        }
        if !e.to_string().starts_with(&format!("{head}: ")) {
            bad.push(format!(
                "displayed as {:?}, expected {head:?}",
                e.to_string()
            ));
        }
        if !bad.is_empty() {
            failures.push(format!("{}: {} ({e})", c.name, bad.join("; ")));
        }
    }
    failures
}

fn signal_cases() -> Vec<Bad> {
    vec![
        bad("empty file", "", 1, "header", &["empty", "`t,mode`"]),
        bad("comments only", "# nothing\n", 1, "header", &["empty"]),
        bad(
            "no header",
            "0,T1\n5,T2\n",
            1,
            "t",
            &["expected the header `t,mode`", "column 1 is `0`"],
        ),
        bad(
            "wrong header name",
            "t,topology\n0,T1\n",
            1,
            "mode",
            &["column 2 is `topology`, expected `mode`"],
        ),
        bad(
            "header missing a column",
            "t\n0\n",
            1,
            "mode",
            &["column 2 (`mode`) is missing"],
        ),
        bad(
            "header with an extra column",
            "t,mode,note\n0,T1,x\n",
            1,
            "column 3",
            &["one too many"],
        ),
        bad(
            "header after a comment is wrong",
            "# a comment\ntime,mode\n0,T1\n",
            2,
            "t",
            &["column 1 is `time`"],
        ),
        bad("no rows", "t,mode\n", 2, "t", &["no rows", "t = 0"]),
        bad(
            "missing mode column",
            "t,mode\n0,T1\n5\n",
            3,
            "mode",
            &["missing"],
        ),
        bad("empty t", "t,mode\n0,T1\n,T2\n", 3, "t", &["missing"]),
        bad(
            "extra cell",
            "t,mode\n0,T1\n5,T2,oops\n",
            3,
            "column 3",
            &["`oops` is past the header's 2 columns"],
        ),
        bad(
            "t not an integer",
            "t,mode\n0,T1\nfive,T2\n",
            3,
            "t",
            &["`five` is not a step"],
        ),
        bad(
            "t a float",
            "t,mode\n0,T1\n5.0,T2\n",
            3,
            "t",
            &["`5.0` is not a step"],
        ),
        bad(
            "t negative",
            "t,mode\n0,T1\n-5,T2\n",
            3,
            "t",
            &["`-5` is not a step"],
        ),
        bad(
            "unknown topology",
            "t,mode\n0,T1\n5,T9\n",
            3,
            "mode",
            &["unknown topology `T9`; the spec has T1, T2, T3"],
        ),
        bad(
            "topology by index",
            "t,mode\n0,1\n",
            2,
            "mode",
            &["unknown topology `1`"],
        ),
        bad(
            "first row after 0",
            "t,mode\n1,T1\n6,T2\n",
            2,
            "t",
            &["first entry must be at t = 0", "at t = 1"],
        ),
        bad(
            "t repeated",
            "t,mode\n0,T1\n5,T2\n5,T3\n",
            4,
            "t",
            &["t = 5 does not come after t = 5"],
        ),
        bad(
            "t decreasing",
            "t,mode\n0,T1\n8,T2\n6,T3\n",
            4,
            "t",
            &["t = 6 does not come after t = 8"],
        ),
        bad(
            "same topology twice",
            "t,mode\n0,T1\n5,T1\n",
            3,
            "mode",
            &["topology `T1` again"],
        ),
        bad(
            "transition not in the mode graph",
            "t,mode\n0,T1\n5,T3\n",
            3,
            "mode",
            &["no transition T1 -> T3 in the mode graph", "allows T2"],
        ),
        bad(
            "below the dwell time",
            "t,mode\n0,T1\n5,T2\n# T2 too short\n7,T3\n",
            3,
            "t",
            &[
                "topology `T2` holds for 2 steps (t = 5 to 6)",
                "less than the dwell time 3",
            ],
        ),
        bad(
            "first segment below the dwell time",
            "t,mode\n0,T1\n1,T2\n",
            2,
            "t",
            &["topology `T1` holds for 1 step", "dwell time 3"],
        ),
        bad(
            "error after blank lines and comments",
            "\n# signal\nt,mode\n\n0,T1\n   \n# next\n5,T2\n\n7,T3\n",
            8,
            "t",
            &["topology `T2` holds for 2 steps", "dwell time 3"],
        ),
        bad(
            "error in a CRLF file",
            "t,mode\r\n0,T1\r\n\r\n5,T2\r\n6,T3\r\n",
            4,
            "t",
            &["topology `T2` holds for 1 step"],
        ),
        bad(
            "violation past the simulated steps",
            "t,mode\n0,T1\n5,T2\n10,T3\n99,T2\n",
            5,
            "mode",
            &["no transition T3 -> T2"],
        ),
        bad(
            "control character in the name",
            "t,mode\n0,T\u{0}1\n",
            2,
            "mode",
            &["unknown topology"],
        ),
    ]
}

#[test]
fn bad_signal_files_name_file_line_and_field() {
    let dir = scratch("signal-bad");
    let cases = signal_cases();
    let s = example(1);
    let failures = run_bad(&dir, &cases, |p| Signal::read_csv(p, s, 15).map(|_| ()));
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
    // invalid UTF-8 bytes and a missing file
    let p = dir.join("latin1.csv");
    std::fs::write(&p, b"t,mode\n0,T\xe91\n").unwrap();
    let e = Signal::read_csv(&p, s, 15).unwrap_err();
    assert_eq!((e.line, e.field.as_deref()), (Some(2), None), "{e}");
    std::fs::write(&p, b"t,mode\n0,T1\n\n# \xff\n").unwrap();
    let e = Signal::read_csv(&p, s, 15).unwrap_err();
    assert_eq!(e.line, Some(4), "{e}");
    assert!(e.message.contains("UTF-8"), "{e}");
    let p = dir.join("no-such.csv");
    let e = Signal::read_csv(&p, s, 15).unwrap_err();
    assert_eq!(
        (e.file, e.line, e.field),
        (p.display().to_string(), None, None)
    );
    assert!(e.message.contains("cannot read"));
}

#[test]
fn a_topology_without_successor_holds_to_the_end() {
    // mixed: A <-> B <-> C; B is entered from either side; from a spec whose
    // mode graph has a sink, the random signal stays in the sink
    let text = MIXED.replace(
        r#"transitions = [["A", "B"], ["B", "A"], ["B", "C"], ["C", "B"]]"#,
        r#"transitions = [["A", "B"], ["B", "C"]]"#,
    );
    let s = parse_spec(&text, "sink.toml").unwrap();
    for seed in 0..50 {
        let sig = Signal::random_with(&s, 40, seed, Some(0), 1.0);
        // p = 1: every switch as soon as the dwell time allows
        assert_eq!(sig.switches(), vec![(0, 0), (2, 1), (4, 2)], "seed {seed}");
        assert_eq!(sig.at(39), 2);
    }
    let sig = Signal::random(&s, 30, 3, Some(2));
    assert_eq!(sig.switches(), vec![(0, 2)]);
}

// ---------------------------------------------------------------- initial states

#[test]
fn initial_states_read_back() {
    let dir = scratch("x0-good");
    let s = example(1);
    // by index, in the paper's values
    let p = write(
        &dir,
        "x0.csv",
        "subsystem,x1,x2\n1,-0.55,0.9\n2,-0.8,-0.9\n3,-0.8,-0.6\n4,-0.7,0.8\n",
    );
    let x0 = read_x0(&p, s).unwrap();
    for (i, sub) in s.subsystems.iter().enumerate() {
        assert_eq!(Some(&x0[i]), sub.x0.as_ref(), "subsystem {}", i + 1);
    }
    // by name, any order, spaces, comments, on the boundary of X
    let p = write(
        &dir,
        "named.csv",
        "# boundary\nsubsystem , x1 , x2\nS4, 1.4, -1.4\n\nS2,1,-1\nS1,-1.2,1e0\n3,0,0\n",
    );
    let x0 = read_x0(&p, s).unwrap();
    let got: Vec<Vec<f64>> = x0.iter().map(|x| x.as_slice().to_vec()).collect();
    assert_eq!(
        got,
        vec![
            vec![-1.2, 1.0],
            vec![1.0, -1.0],
            vec![0.0, 0.0],
            vec![1.4, -1.4]
        ]
    );
    // mixed dimensions: the 2-state subsystem leaves x3 empty or omits it
    let m = mixed();
    for text in [
        "subsystem,x1,x2,x3\nleft,0.5,-1.5,\nright,0.2,0.7,-3\n",
        "subsystem,x1,x2,x3\n2,0.2,0.7,-3\n1,0.5,-1.5\n",
    ] {
        let x0 = parse_x0(text.as_bytes(), "mixed.csv", m).unwrap();
        assert_eq!(x0[0].as_slice(), &[0.5, -1.5]);
        assert_eq!(x0[1].as_slice(), &[0.2, 0.7, -3.0]);
    }
}

fn x0_cases() -> Vec<Bad> {
    const H: &str = "subsystem,x1,x2\n";
    let rows = |body: &str| format!("{H}{body}");
    let mut v = vec![
        bad("x0 empty file", "", 1, "header", &["`subsystem,x1,x2`"]),
        bad(
            "x0 header too short",
            "subsystem,x1\n1,0\n",
            1,
            "x2",
            &["column 3 (`x2`) is missing"],
        ),
        bad(
            "x0 header too long",
            "subsystem,x1,x2,x3\n1,0,0,\n",
            1,
            "column 4",
            &["one too many"],
        ),
        bad(
            "x0 header misnamed",
            "sub,x1,x2\n1,0,0\n",
            1,
            "subsystem",
            &["column 1 is `sub`, expected `subsystem`"],
        ),
    ];
    let body = [
        (
            "x0 subsystem missing",
            ",0,0\n",
            2,
            "subsystem",
            &["missing"][..],
        ),
        (
            "x0 index 0",
            "0,0,0\n",
            2,
            "subsystem",
            &["out of range 1..=4"],
        ),
        (
            "x0 index 5",
            "5,0,0\n",
            2,
            "subsystem",
            &["index 5 is out of range"],
        ),
        (
            "x0 unknown name",
            "S1,0,0\nS9,0,0\n",
            3,
            "subsystem",
            &["unknown subsystem `S9`", "S1, S2, S3, S4"],
        ),
        (
            "x0 subsystem twice",
            "1,0,0\n2,0,0\nS1,0.1,0\n",
            4,
            "subsystem",
            &["subsystem 1 (S1) is given twice (first on line 2)"],
        ),
        (
            "x0 value missing",
            "1,0,0\n2,0.5,\n",
            3,
            "x2",
            &["missing", "2 states"],
        ),
        ("x0 row short", "1,0.5\n", 2, "x2", &["missing"]),
        (
            "x0 not a number",
            "1,0,zero\n",
            2,
            "x2",
            &["`zero` is not a number"],
        ),
        ("x0 NaN", "1,NaN,0\n", 2, "x1", &["NaN", "finite"]),
        ("x0 infinite", "1,0,-inf\n", 2, "x2", &["-inf", "finite"]),
        (
            "x0 extra cell",
            "1,0,0,7\n",
            2,
            "column 4",
            &["`7` is past the header's 3 columns"],
        ),
        (
            "x0 above the upper bound",
            "1,0,0\n2,1.5,0\n",
            3,
            "x1",
            &[
                "subsystem 2 (S2)",
                "outside X",
                "x1 = 1.5 is above its upper bound 1",
            ],
        ),
        (
            "x0 below the lower bound",
            "S1,-0.55,-1.25\n",
            2,
            "x2",
            &[
                "subsystem 1 (S1)",
                "x2 = -1.25 is below its lower bound -1.2",
            ],
        ),
    ];
    for (name, b, line, field, words) in body {
        v.push(Bad {
            name,
            text: rows(b),
            line: Some(line),
            field: Some(field),
            words,
        });
    }
    v.push(Bad {
        name: "x0 subsystem without a row",
        text: rows("1,0,0\n2,0,0\n4,0,0\n"),
        line: None,
        field: Some("subsystem"),
        words: &["subsystem 3 (S3) has no row"],
    });
    v
}

#[test]
fn bad_initial_state_files_name_file_line_and_field() {
    let dir = scratch("x0-bad");
    let cases = x0_cases();
    let s = example(1);
    let mut failures = run_bad(&dir, &cases, |p| read_x0(p, s).map(|_| ()));
    // the mixed plant: the 2-state subsystem's x3, the general facet of X
    let m = mixed();
    let mixed_cases = [
        bad(
            "x0 x3 of a 2-state subsystem",
            "subsystem,x1,x2,x3\nleft,0,0,0.5\nright,0,0,0\n",
            2,
            "x3",
            &["subsystem 1 (left) has 2 states: leave x3 empty"],
        ),
        bad(
            "x0 x3 of a 3-state subsystem missing",
            "subsystem,x1,x2,x3\nleft,0,0\nright,0,0\n",
            3,
            "x3",
            &["missing (subsystem 2 (right) has 3 states)"],
        ),
        bad(
            "x0 outside a general facet",
            "subsystem,x1,x2,x3\nleft,0,0\nright,0.6,0.6,0\n",
            3,
            "x1,x2",
            &["half-space 1 of X", "1 x1 + 1 x2 <= 1", "1.2 > 1"],
        ),
        bad(
            "x0 mixed header of 2 states",
            "subsystem,x1,x2\nleft,0,0\n",
            1,
            "x3",
            &["expected the header `subsystem,x1,x2,x3`"],
        ),
    ];
    failures.extend(run_bad(&dir, &mixed_cases, |p| read_x0(p, m).map(|_| ())));
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len() + mixed_cases.len(),
        failures.join("\n")
    );
    let p = dir.join("no-such.csv");
    let e = read_x0(&p, s).unwrap_err();
    assert_eq!((e.line, e.field), (None, None));
    assert!(e.message.contains("cannot read"));
}

// ---------------------------------------------------------------- random signals

/// The plants the properties run on: the paper's examples and rings.
fn plants() -> Vec<&'static Spec> {
    let mut v: Vec<&Spec> = (1..=3).map(example).collect();
    v.extend((3..=12).map(ring));
    v
}

/// Reproducible runs (a fixed seed), no regression files.
fn cfg(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        rng_seed: RngSeed::Fixed(0x51_6e61_15ee_d000),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(cfg(300))]

    #[test]
    fn random_signals_are_admissible(
        plant in 0..13usize,
        steps in 0..120usize,
        seed in any::<u64>(),
        start in proptest::option::of(0..3usize),
        p in 0.05..=1.0f64,
    ) {
        let spec = plants()[plant];
        let start = start.map(|s| s % spec.topologies.len());
        let sig = Signal::random_with(spec, steps, seed, start, p);
        prop_assert_eq!(sig.len(), steps);
        let sw = sig.switches();
        if steps > 0 {
            prop_assert_eq!(spec.check_schedule(&sw), Ok(()));
            if let Some(s) = start {
                prop_assert_eq!(sig.at(0), s);
            }
        } else {
            prop_assert!(sw.is_empty());
        }
        // the signal is its own schedule, and reads back from its CSV
        if steps > 0 {
            prop_assert_eq!(&Signal::from_schedule(spec, &sw, steps).unwrap(), &sig);
            let csv = sig.to_csv(spec);
            let back = Signal::parse_csv(csv.as_bytes(), "signal.csv", spec, steps).unwrap();
            prop_assert_eq!(&back, &sig);
        }
    }

    #[test]
    fn the_default_random_signal_is_admissible(
        plant in 0..13usize,
        seed in any::<u64>(),
    ) {
        let spec = plants()[plant];
        let sig = Signal::random(spec, 200, seed, None);
        prop_assert_eq!(spec.check_schedule(&sig.switches()), Ok(()));
        // with p = 1/2 past d, 200 steps switch (unless the start has no successor)
        prop_assert!(sig.switches().len() > 1);
    }

    #[test]
    fn random_signals_are_deterministic(
        plant in 0..13usize,
        steps in 1..150usize,
        seed in any::<u64>(),
    ) {
        let spec = plants()[plant];
        let a = Signal::random(spec, steps, seed, None);
        prop_assert_eq!(&a, &Signal::random(spec, steps, seed, None));
        // a longer signal of the same seed extends the shorter one
        let longer = Signal::random(spec, steps + 30, seed, None);
        prop_assert_eq!(&longer.as_slice()[..steps], a.as_slice());
    }
}

#[test]
fn seeds_give_different_signals() {
    let s = example(3);
    let signals: std::collections::BTreeSet<Vec<usize>> = (0..20)
        .map(|seed| Signal::random(s, 50, seed, None).as_slice().to_vec())
        .collect();
    assert_eq!(signals.len(), 20);
    // the hold times past d: geometric, about one step on average
    let spec = example(1);
    let mut extra = 0;
    let mut segments = 0;
    for seed in 0..200 {
        let sw = Signal::random(spec, 300, seed, Some(0)).switches();
        for w in sw.windows(2) {
            extra += w[1].0 - w[0].0 - spec.dwell_time;
            segments += 1;
        }
    }
    let mean = extra as f64 / segments as f64;
    assert!((0.8..1.2).contains(&mean), "mean hold past d: {mean}");
}
