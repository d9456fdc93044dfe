//! The `dswmpc-sim` binary on bad inputs: an unknown topology name, a switch
//! that breaks the dwell time or the mode graph, wrong or missing columns,
//! non-finite numbers, an initial state outside the constraints, a bad spec, an
//! output directory it must not replace. Each is refused with the documented
//! exit code (2 bad input, 4 cannot write), a message on stderr naming the file,
//! and where there is one the line and the field, nothing on stdout, and
//! nothing half-written: the `--out` directory is not created (or is left as it
//! was) and no `.NAME.partial-*` staging directory is left beside it.
//!
//! One success case per subcommand shows the contract is not vacuous: `run`
//! writes summary.json and trajectory.csv and honours valid `--switching` and
//! `--x0` files; `montecarlo` writes montecarlo.json.
//!
//! Bad inputs are refused before the design, so those cases take milliseconds;
//! only the success cases and `--dump-qp` design Example 1 (a few seconds each).

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The paper's Example 1, relative to the workspace root (the binary's working
/// directory here): four subsystems S1..S4 of two states, topologies T1, T2, T3,
/// mode graph T1 -> T2 -> T3 -> T1, dwell time 3.
const EXAMPLE1: &str = "examples/paper/example1.toml";

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("host-sim is inside the workspace")
        .to_path_buf()
}

/// `dswmpc-sim ARGS`, run from the workspace root.
fn sim<I, S>(args: I) -> Output
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    Command::new(env!("CARGO_BIN_EXE_dswmpc-sim"))
        .current_dir(workspace())
        .args(args)
        .output()
        .expect("run dswmpc-sim")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A fresh directory of one test under the system's temp dir, removed on drop.
struct Scratch {
    dir: PathBuf,
}

impl Scratch {
    fn new(name: &str) -> Scratch {
        static COUNT: AtomicUsize = AtomicUsize::new(0);
        let dir = std::env::temp_dir().join(format!(
            "dswmpc-sim-cli-{name}-{}-{}",
            std::process::id(),
            COUNT.fetch_add(1, Ordering::Relaxed)
        ));
        if dir.exists() {
            std::fs::remove_dir_all(&dir).unwrap();
        }
        std::fs::create_dir_all(&dir).unwrap();
        Scratch { dir }
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    fn write(&self, name: &str, contents: &str) -> PathBuf {
        let p = self.path(name);
        std::fs::write(&p, contents).unwrap();
        p
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// The `.NAME.partial-*` staging directories left beside `out`.
fn leftovers(out: &Path) -> Vec<String> {
    let name = out.file_name().unwrap().to_string_lossy().to_string();
    let prefix = format!(".{name}.partial-");
    let Ok(entries) = std::fs::read_dir(out.parent().unwrap()) else {
        return Vec::new();
    };
    entries
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.starts_with(&prefix))
        .collect()
}

/// Every file under `dir` (relative paths, sorted) with its contents.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<(PathBuf, Vec<u8>)>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.push((
                    p.strip_prefix(root).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                ));
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// What is wrong with a refusal (empty if none): `out` must have exited with
/// `code`, printed nothing on stdout, one message on stderr starting with
/// `dswmpc-sim: ` that contains every one of `wants` and no panic, and left no
/// `out_dir` and no staging directory beside it.
fn refusal_problems(out: &Output, code: i32, wants: &[String], out_dir: &Path) -> Vec<String> {
    let stderr = text(&out.stderr);
    let mut bad = Vec::new();
    if out.status.code() != Some(code) {
        bad.push(format!(
            "exit code {:?}, expected {code}",
            out.status.code()
        ));
    }
    if !out.stdout.is_empty() {
        bad.push(format!("stdout is not empty: {:?}", text(&out.stdout)));
    }
    if !stderr.starts_with("dswmpc-sim: ") {
        bad.push("stderr does not start with `dswmpc-sim: `".into());
    }
    if stderr.contains("panicked") {
        bad.push("it panicked".into());
    }
    for w in wants {
        if !stderr.contains(w.as_str()) {
            bad.push(format!("stderr lacks {w:?}"));
        }
    }
    if out_dir.exists() {
        bad.push(format!("{} was created", out_dir.display()));
    }
    let left = leftovers(out_dir);
    if !left.is_empty() {
        bad.push(format!("staging directories left: {left:?}"));
    }
    if !bad.is_empty() {
        bad.push(format!("stderr: {stderr}"));
    }
    bad
}

fn assert_refused(what: &str, out: &Output, code: i32, wants: &[String], out_dir: &Path) {
    let bad = refusal_problems(out, code, wants, out_dir);
    assert!(bad.is_empty(), "{what}:\n  {}", bad.join("\n  "));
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

/// The head of an input-file error: `FILE:LINE: field `FIELD`: `.
fn at(file: &Path, line: usize, field: &str) -> String {
    format!("{}:{line}: field `{field}`: ", file.display())
}

/// One bad input file: its name and text, and what its error must say (the
/// file's path is filled in by [`run_cases`]).
struct Case {
    name: &'static str,
    text: &'static str,
    /// (line, field) of the error; line None when no one line is at fault.
    at: (Option<usize>, &'static str),
    words: &'static [&'static str],
}

fn case(
    name: &'static str,
    text: &'static str,
    line: usize,
    field: &'static str,
    words: &'static [&'static str],
) -> Case {
    Case {
        name,
        text,
        at: (Some(line), field),
        words,
    }
}

/// `run EXAMPLE1 --steps 4 --no-plots OPTION FILE --out DIR` on each case; every
/// one must be refused with exit code 2, naming the file, line and field.
fn run_cases(scratch: &Scratch, option: &str, cases: &[Case]) {
    let mut failures = Vec::new();
    for (k, c) in cases.iter().enumerate() {
        let file = scratch.write(&format!("case{k}.csv"), c.text);
        let out_dir = scratch.path(&format!("out{k}"));
        let out = sim([
            OsStr::new("run"),
            OsStr::new(EXAMPLE1),
            OsStr::new("--steps"),
            OsStr::new("4"),
            OsStr::new("--no-plots"),
            OsStr::new(option),
            file.as_os_str(),
            OsStr::new("--out"),
            out_dir.as_os_str(),
        ]);
        let head = match c.at {
            (Some(line), field) => at(&file, line, field),
            (None, field) => format!("{}: field `{field}`: ", file.display()),
        };
        let mut wants = vec![format!("dswmpc-sim: {head}")];
        wants.extend(c.words.iter().map(|w| w.to_string()));
        let bad = refusal_problems(&out, 2, &wants, &out_dir);
        if !bad.is_empty() {
            failures.push(format!("{}:\n  {}", c.name, bad.join("\n  ")));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

// ------------------------------------------------------ switching signals

#[test]
fn bad_switching_files_are_refused_naming_file_line_and_field() {
    let scratch = Scratch::new("switching");
    let cases = [
        case(
            "unknown topology",
            "t,mode\n0,T1\n5,T9\n",
            3,
            "mode",
            &["unknown topology `T9`", "T1, T2, T3"],
        ),
        // the dwell-time error points at the entry whose topology holds too
        // briefly (T1 from t = 0), as Spec::check_schedule does
        case(
            "switch before the dwell time",
            "t,mode\n0,T1\n2,T2\n",
            2,
            "t",
            &[
                "topology `T1` holds for 2 steps (t = 0 to 1)",
                "less than the dwell time 3",
                "at t = 3 at the earliest",
            ],
        ),
        case(
            "transition not in the mode graph",
            "t,mode\n0,T1\n3,T3\n",
            3,
            "mode",
            &["no transition T1 -> T3 in the mode graph", "allows T2"],
        ),
        case(
            "the same topology again",
            "t,mode\n0,T2\n3,T2\n",
            3,
            "mode",
            &["topology `T2` again"],
        ),
        case(
            "wrong header",
            "time,mode\n0,T1\n",
            1,
            "t",
            &["expected the header `t,mode`", "column 1 is `time`"],
        ),
        case(
            "header missing a column",
            "t\n0\n",
            1,
            "mode",
            &["column 2 (`mode`) is missing"],
        ),
        case(
            "no header",
            "0,T1\n5,T2\n",
            1,
            "t",
            &["expected the header `t,mode`"],
        ),
        case(
            "row missing the mode",
            "t,mode\n0,T1\n5\n",
            3,
            "mode",
            &["missing"],
        ),
        case(
            "row with a cell too many",
            "t,mode\n0,T1\n5,T2,x\n",
            3,
            "column 3",
            &["`x` is past the header's 2 columns"],
        ),
        case(
            "t not a number",
            "t,mode\n0,T1\nfive,T2\n",
            3,
            "t",
            &["`five` is not a step"],
        ),
        case(
            "t negative",
            "t,mode\n0,T1\n-5,T2\n",
            3,
            "t",
            &["`-5` is not a step"],
        ),
        case(
            "t not an integer",
            "t,mode\n0,T1\n5.5,T2\n",
            3,
            "t",
            &["`5.5` is not a step"],
        ),
        case(
            "t NaN",
            "t,mode\nNaN,T1\n",
            2,
            "t",
            &["`NaN` is not a step"],
        ),
        case(
            "t not increasing",
            "t,mode\n0,T1\n5,T2\n# back in time\n4,T3\n",
            5,
            "t",
            &["t = 4 does not come after t = 5"],
        ),
        case(
            "t repeated",
            "t,mode\n0,T1\n5,T2\n5,T3\n",
            4,
            "t",
            &["t = 5 does not come after t = 5"],
        ),
        case(
            "first row not at t = 0",
            "t,mode\n3,T1\n",
            2,
            "t",
            &["the first entry must be at t = 0", "it is at t = 3"],
        ),
        case(
            "no rows",
            "t,mode\n",
            2,
            "t",
            &["no rows after the header", "t = 0"],
        ),
        case(
            "empty file",
            "",
            1,
            "header",
            &["the file is empty", "`t,mode`"],
        ),
        // admissibility is checked on the whole file, past the simulated steps
        case(
            "bad switch past the last step",
            "t,mode\n0,T1\n5,T2\n10,T1\n",
            4,
            "mode",
            &["no transition T2 -> T1"],
        ),
    ];
    run_cases(&scratch, "--switching", &cases);
}

// ------------------------------------------------------ initial states

#[test]
fn bad_x0_files_are_refused_naming_file_line_and_field() {
    let scratch = Scratch::new("x0");
    let cases = [
        Case {
            name: "a subsystem without a row",
            text: "subsystem,x1,x2\n1,0,0\n2,0,0\n3,0,0\n",
            at: (None, "subsystem"),
            words: &["subsystem 4 (S4) has no row"],
        },
        case(
            "a subsystem twice",
            "subsystem,x1,x2\n1,0,0\n2,0,0\nS1,0.1,0\n3,0,0\n4,0,0\n",
            4,
            "subsystem",
            &["subsystem 1 (S1) is given twice (first on line 2)"],
        ),
        case(
            "an unknown subsystem name",
            "subsystem,x1,x2\n1,0,0\nS9,0,0\n3,0,0\n4,0,0\n",
            3,
            "subsystem",
            &["unknown subsystem `S9`", "S1, S2, S3, S4"],
        ),
        case(
            "a subsystem index out of range",
            "subsystem,x1,x2\n1,0,0\n2,0,0\n3,0,0\n5,0,0\n",
            5,
            "subsystem",
            &["subsystem index 5 is out of range 1..=4"],
        ),
        case(
            "subsystem index 0",
            "subsystem,x1,x2\n0,0,0\n",
            2,
            "subsystem",
            &["subsystem index 0 is out of range 1..=4"],
        ),
        case(
            "a header with a column too few",
            "subsystem,x1\n1,0\n2,0\n3,0\n4,0\n",
            1,
            "x2",
            &[
                "expected the header `subsystem,x1,x2`",
                "column 3 (`x2`) is missing",
            ],
        ),
        case(
            "a header with a column too many",
            "subsystem,x1,x2,x3\n1,0,0,0\n",
            1,
            "column 4",
            &["one too many"],
        ),
        case(
            "a row with a cell too many",
            "subsystem,x1,x2\n1,0,0\n2,0,0,7\n3,0,0\n4,0,0\n",
            3,
            "column 4",
            &["`7` is past the header's 3 columns"],
        ),
        case(
            "a row with a cell too few",
            "subsystem,x1,x2\n1,0,0\n2,0\n3,0,0\n4,0,0\n",
            3,
            "x2",
            &["missing (subsystem 2 (S2) has 2 states)"],
        ),
        case(
            "not a number",
            "subsystem,x1,x2\n1,0,0\n2,zero,0\n3,0,0\n4,0,0\n",
            3,
            "x1",
            &["`zero` is not a number"],
        ),
        case(
            "NaN",
            "subsystem,x1,x2\n1,0,0\n2,0,NaN\n3,0,0\n4,0,0\n",
            3,
            "x2",
            &["is NaN (numbers must be finite)"],
        ),
        case(
            "inf",
            "subsystem,x1,x2\n1,0,0\n2,0,0\n3,inf,0\n4,0,0\n",
            4,
            "x1",
            &["is inf (numbers must be finite)"],
        ),
        case(
            "-inf",
            "subsystem,x1,x2\n1,-inf,0\n2,0,0\n3,0,0\n4,0,0\n",
            2,
            "x1",
            &["is -inf (numbers must be finite)"],
        ),
        case(
            "a state outside X",
            "subsystem,x1,x2\n1,0,0\n2,0,0\n3,0,0\nS4,0,5.0\n",
            5,
            "x2",
            &["the initial state of subsystem 4 (S4) is outside X: x2 = 5 is above its upper bound 1.4"],
        ),
        case(
            "a state below X",
            "subsystem,x1,x2\n1,-1.25,0\n2,0,0\n3,0,0\n4,0,0\n",
            2,
            "x1",
            &["x1 = -1.25 is below its lower bound -1.2"],
        ),
    ];
    run_cases(&scratch, "--x0", &cases);
}

#[test]
fn missing_input_files_are_refused() {
    let scratch = Scratch::new("missing-inputs");
    for option in ["--switching", "--x0"] {
        let file = scratch.path("no-such-file.csv");
        let out_dir = scratch.path("out");
        let out = sim([
            OsStr::new("run"),
            OsStr::new(EXAMPLE1),
            OsStr::new("--steps"),
            OsStr::new("4"),
            OsStr::new("--no-plots"),
            OsStr::new(option),
            file.as_os_str(),
            OsStr::new("--out"),
            out_dir.as_os_str(),
        ]);
        assert_refused(
            option,
            &out,
            2,
            &[format!("{}: cannot read the file", file.display())],
            &out_dir,
        );
    }
}

#[test]
fn a_bad_input_leaves_an_earlier_run_output_untouched() {
    let scratch = Scratch::new("earlier-output");
    // a run's output directory (it has a summary.json): `run` may replace it,
    // but not when it refuses its inputs
    let out_dir = scratch.path("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    std::fs::write(out_dir.join("summary.json"), "{\"earlier\": true}\n").unwrap();
    std::fs::write(out_dir.join("trajectory.csv"), "t\n0\n").unwrap();
    let before = snapshot(&out_dir);
    let file = scratch.write("switching.csv", "t,mode\n0,T1\n1,T2\n");
    let out = sim([
        OsStr::new("run"),
        OsStr::new(EXAMPLE1),
        OsStr::new("--steps"),
        OsStr::new("4"),
        OsStr::new("--no-plots"),
        OsStr::new("--switching"),
        file.as_os_str(),
        OsStr::new("--out"),
        out_dir.as_os_str(),
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains(&at(&file, 2, "t")),
        "{}",
        text(&out.stderr)
    );
    assert_eq!(snapshot(&out_dir), before, "the earlier output changed");
    assert!(leftovers(&out_dir).is_empty(), "{:?}", leftovers(&out_dir));
}

// ------------------------------------------------------ specs

/// Example 1 with `old` (which must occur) replaced by `new` at its first
/// occurrence.
fn example1_with(old: &str, new: &str) -> String {
    let text = std::fs::read_to_string(workspace().join(EXAMPLE1)).unwrap();
    assert!(text.contains(old), "{old:?} is not in {EXAMPLE1}");
    text.replacen(old, new, 1)
}

#[test]
fn bad_specs_are_refused_naming_file_and_field() {
    let scratch = Scratch::new("specs");
    // (file, spec text (None: no such file), what stderr must say after the path)
    let cases: Vec<(&str, Option<String>, &[&str])> = vec![
        ("no-such-spec.toml", None, &[": cannot read the file"]),
        (
            "b-rows.toml",
            Some(example1_with("B = [[0.5], [1.0]]", "B = [[0.5]]")),
            &[": field `subsystem[1].B`: ", "must have 2 rows"],
        ),
        (
            "u-bound.toml",
            Some(example1_with(
                "U = { min = [-0.5], max = [0.5] }",
                "U = { min = [0.5], max = [-0.5] }",
            )),
            &[": field `subsystem[1].U`: ", "is not below max[1]"],
        ),
        (
            "x-min-length.toml",
            Some(example1_with(
                "X = { min = [-1.3, -1.3], max = [1.3, 1.3] }",
                "X = { min = [-1.3], max = [1.3] }",
            )),
            &[": field `subsystem[3].X.min`: "],
        ),
        (
            "x0-outside.toml",
            Some(example1_with("x0 = [-0.55, 0.9]", "x0 = [-0.55, 5.0]")),
            &[": field `subsystem[1].x0`: ", "outside X"],
        ),
        (
            "coupling-nan.toml",
            Some(example1_with("A = 0.08", "A = nan")),
            &[": field `coupling[1].A`: ", "NaN"],
        ),
        (
            "switching-dwell.toml",
            Some(example1_with(
                "switching = [[0, \"T1\"], [5, \"T2\"], [10, \"T3\"]]",
                "switching = [[0, \"T1\"], [2, \"T2\"]]",
            )),
            &[": field `switching[1]`: ", "less than the dwell time 3"],
        ),
        (
            "dwell-type.toml",
            Some(example1_with("dwell_time = 3", "dwell_time = \"three\"")),
            &[": not a valid spec", "line 14", "dwell_time"],
        ),
    ];
    let mut failures = Vec::new();
    for (name, contents, words) in &cases {
        let spec = match contents {
            Some(t) => scratch.write(name, t),
            None => scratch.path(name),
        };
        let wants: Vec<String> = words
            .iter()
            .enumerate()
            .map(|(k, w)| {
                if k == 0 {
                    format!("dswmpc-sim: {}{w}", spec.display())
                } else {
                    w.to_string()
                }
            })
            .collect();
        for sub in ["run", "montecarlo"] {
            let out_dir = scratch.path(&format!("out-{sub}-{name}"));
            let mut args = vec![
                OsStr::new(sub),
                spec.as_os_str(),
                OsStr::new("--steps"),
                OsStr::new("4"),
                OsStr::new("--out"),
                out_dir.as_os_str(),
            ];
            if sub == "run" {
                args.push(OsStr::new("--no-plots"));
            } else {
                args.extend([OsStr::new("--runs"), OsStr::new("2")]);
            }
            let out = sim(&args);
            // montecarlo makes its own signals: the spec's `switching` is still checked
            let bad = refusal_problems(&out, 2, &wants, &out_dir);
            if !bad.is_empty() {
                failures.push(format!("{sub} {name}:\n  {}", bad.join("\n  ")));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

// ------------------------------------------------------ outputs

#[test]
fn a_foreign_output_directory_is_refused_and_left_untouched() {
    let scratch = Scratch::new("foreign");
    let foreign = scratch.path("notes");
    std::fs::create_dir_all(foreign.join("sub")).unwrap();
    std::fs::write(foreign.join("notes.txt"), "keep me\n").unwrap();
    std::fs::write(foreign.join("sub").join("data.csv"), "a,b\n1,2\n").unwrap();
    let before = snapshot(&foreign);
    let runs: [Vec<&OsStr>; 2] = [
        vec![
            OsStr::new("run"),
            OsStr::new(EXAMPLE1),
            OsStr::new("--steps"),
            OsStr::new("4"),
            OsStr::new("--no-plots"),
            OsStr::new("--out"),
            foreign.as_os_str(),
        ],
        vec![
            OsStr::new("montecarlo"),
            OsStr::new(EXAMPLE1),
            OsStr::new("--runs"),
            OsStr::new("2"),
            OsStr::new("--steps"),
            OsStr::new("4"),
            OsStr::new("--out"),
            foreign.as_os_str(),
        ],
    ];
    for args in &runs {
        let out = sim(args);
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(4), "{args:?}: {stderr}");
        assert!(out.stdout.is_empty(), "{args:?}: {}", text(&out.stdout));
        assert!(
            stderr.contains(&format!(
                "{} exists and is not a run's output directory",
                foreign.display()
            )),
            "{args:?}: {stderr}"
        );
        assert_eq!(
            snapshot(&foreign),
            before,
            "{args:?}: the directory changed"
        );
        assert!(leftovers(&foreign).is_empty(), "{:?}", leftovers(&foreign));
    }
}

#[test]
fn dump_qp_into_a_missing_directory_cannot_write() {
    let scratch = Scratch::new("dump-qp");
    let dump = scratch.path("no-such-dir").join("qp.jsonl");
    let out_dir = scratch.path("out");
    let out = sim([
        OsStr::new("run"),
        OsStr::new(EXAMPLE1),
        OsStr::new("--steps"),
        OsStr::new("4"),
        OsStr::new("--no-plots"),
        OsStr::new("--dump-qp"),
        dump.as_os_str(),
        OsStr::new("--out"),
        out_dir.as_os_str(),
    ]);
    // refused before the design: nothing is created
    assert_refused(
        "--dump-qp",
        &out,
        4,
        &[format!("dswmpc-sim: {}", dump.display())],
        &out_dir,
    );
    assert!(!scratch.path("no-such-dir").exists());
}

/// A side file that cannot be written (the candump log's path is a
/// directory) is refused before the design, and no other file (the
/// `--dump-qp` file, the output directory) is created.
#[test]
fn a_failed_run_leaves_no_side_file() {
    let scratch = Scratch::new("side-files");
    let dump = scratch.path("qp.jsonl");
    let busdir = scratch.path("bus.log");
    std::fs::create_dir(&busdir).unwrap();
    let out_dir = scratch.path("out");
    let out = sim([
        OsStr::new("run"),
        OsStr::new(EXAMPLE1),
        OsStr::new("--steps"),
        OsStr::new("4"),
        OsStr::new("--no-plots"),
        OsStr::new("--dump-qp"),
        dump.as_os_str(),
        OsStr::new("--candump"),
        busdir.as_os_str(),
        OsStr::new("--out"),
        out_dir.as_os_str(),
    ]);
    assert_eq!(out.status.code(), Some(4), "{}", text(&out.stderr));
    let left: Vec<String> = std::fs::read_dir(&scratch.dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    assert_eq!(left, vec!["bus.log".to_string()], "left behind");
}

#[test]
fn run_refuses_zero_steps() {
    let scratch = Scratch::new("run-zero");
    let out_dir = scratch.path("out");
    let out = sim([
        OsStr::new("run"),
        OsStr::new(EXAMPLE1),
        OsStr::new("--steps"),
        OsStr::new("0"),
        OsStr::new("--out"),
        out_dir.as_os_str(),
    ]);
    assert_refused("--steps 0", &out, 2, &["--steps".to_string()], &out_dir);
}

// ------------------------------------------------------ success

#[test]
fn run_writes_its_outputs() {
    let scratch = Scratch::new("run-ok");
    let out_dir = scratch.path("out");
    let out = sim([
        OsStr::new("run"),
        OsStr::new(EXAMPLE1),
        OsStr::new("--steps"),
        OsStr::new("4"),
        OsStr::new("--no-plots"),
        OsStr::new("--out"),
        out_dir.as_os_str(),
    ]);
    assert_ok("run", &out);
    assert!(text(&out.stdout).contains(&format!("outputs in {}", out_dir.display())));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["steps"], 4, "{summary}");
    assert_eq!(summary["feasible_design"], true, "{summary}");
    let trajectory = std::fs::read_to_string(out_dir.join("trajectory.csv")).unwrap();
    assert!(
        trajectory.starts_with("t,subsystem,mode,x1,x2,u1,"),
        "{trajectory}"
    );
    // 4 steps x 4 subsystems, after the header
    assert_eq!(trajectory.lines().count(), 1 + 16, "{trajectory}");
    assert!(leftovers(&out_dir).is_empty(), "{:?}", leftovers(&out_dir));
}

#[test]
fn valid_switching_and_x0_files_are_accepted() {
    let scratch = Scratch::new("inputs-ok");
    // T2 from the start, T3 after the dwell time; a comment, a blank line and
    // spaces; the x0 rows out of order, by name and by index
    let switching = scratch.write(
        "switching.csv",
        "# start in T2\n t , mode \n0,T2\n\n3, T3\n",
    );
    let x0 = scratch.write(
        "x0.csv",
        "subsystem,x1,x2\nS4,-0.7,0.8\n2,-0.8,-0.9\n1,-0.55,0.9\nS3,-0.8,-0.6\n",
    );
    let out_dir = scratch.path("out");
    let out = sim([
        OsStr::new("run"),
        OsStr::new(EXAMPLE1),
        OsStr::new("--steps"),
        OsStr::new("4"),
        OsStr::new("--no-plots"),
        OsStr::new("--switching"),
        switching.as_os_str(),
        OsStr::new("--x0"),
        x0.as_os_str(),
        OsStr::new("--out"),
        out_dir.as_os_str(),
    ]);
    assert_ok("run --switching --x0", &out);
    let trajectory = std::fs::read_to_string(out_dir.join("trajectory.csv")).unwrap();
    let want_x0 = [[-0.55, 0.9], [-0.8, -0.9], [-0.8, -0.6], [-0.7, 0.8]];
    let mut rows = 0;
    for line in trajectory.lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        let t: usize = cells[0].parse().unwrap();
        let i: usize = cells[1].parse().unwrap();
        let mode = if t < 3 { "T2" } else { "T3" };
        assert_eq!(cells[2], mode, "the signal of the file: {line}");
        if t == 0 {
            let x: Vec<f64> = cells[3..5].iter().map(|c| c.parse().unwrap()).collect();
            for (k, (got, want)) in x.iter().zip(want_x0[i - 1]).enumerate() {
                assert!(
                    (got - want).abs() < 1e-12,
                    "x{}(0) of subsystem {i}: {got} != {want}",
                    k + 1
                );
            }
        }
        rows += 1;
    }
    assert_eq!(rows, 16, "{trajectory}");
    assert!(out_dir.join("summary.json").is_file());
}

#[test]
fn montecarlo_writes_its_report() {
    let scratch = Scratch::new("mc-ok");
    let out_dir = scratch.path("out");
    let out = sim([
        OsStr::new("montecarlo"),
        OsStr::new(EXAMPLE1),
        OsStr::new("--runs"),
        OsStr::new("3"),
        OsStr::new("--steps"),
        OsStr::new("5"),
        OsStr::new("--threads"),
        OsStr::new("2"),
        OsStr::new("--out"),
        out_dir.as_os_str(),
    ]);
    assert_ok("montecarlo", &out);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("montecarlo.json")).unwrap())
            .unwrap();
    assert_eq!(report["runs"], 3, "{report}");
    assert_eq!(report["steps_per_run"], 5, "{report}");
    assert_eq!(report["subsystem_steps"], 3 * 5 * 4, "{report}");
    assert!(leftovers(&out_dir).is_empty(), "{:?}", leftovers(&out_dir));
}

#[test]
fn montecarlo_refuses_zero_runs_or_steps() {
    let scratch = Scratch::new("mc-zero");
    for (runs, steps) in [("0", "5"), ("3", "0")] {
        let out_dir = scratch.path("out");
        let out = sim([
            OsStr::new("montecarlo"),
            OsStr::new(EXAMPLE1),
            OsStr::new("--runs"),
            OsStr::new(runs),
            OsStr::new("--steps"),
            OsStr::new(steps),
            OsStr::new("--out"),
            out_dir.as_os_str(),
        ]);
        assert_refused(
            &format!("--runs {runs} --steps {steps}"),
            &out,
            2,
            &["--runs and --steps must be at least 1".into()],
            &out_dir,
        );
    }
}

/// A step count beyond the limit is refused at the command line with
/// the limit named, before anything is designed or written; it used to abort
/// with an allocation failure.
#[test]
fn an_absurd_step_count_is_refused_naming_the_limit() {
    let scratch = Scratch::new("steps");
    let out_dir = scratch.path("out");
    for (command, steps) in [
        ("run", "99999999999"),
        ("montecarlo", "1000001"),
        ("falsify", "99999999999"),
    ] {
        let out = sim([
            command,
            "examples/paper/example1.toml",
            "--steps",
            steps,
            "--out",
            out_dir.to_str().unwrap(),
        ]);
        let stderr = text(&out.stderr);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{command} --steps {steps}: {stderr}"
        );
        assert!(
            stderr.starts_with("dswmpc-sim: ")
                && stderr.contains("--steps")
                && stderr.contains("at most 1000000"),
            "{command} --steps {steps}: {stderr}"
        );
        assert!(!stderr.contains("panicked") && !stderr.contains("memory allocation"));
        assert!(
            !out_dir.exists(),
            "{command}: {} was created",
            out_dir.display()
        );
    }
}

/// A tables file carries the SHA-256 of its body: a flipped bit, a
/// truncation or a file of the former format is refused by `run --tables`
/// and by `node --tables`, naming the file, and the intact file runs.
#[test]
fn a_corrupt_or_truncated_tables_file_is_refused() {
    let scratch = Scratch::new("tables-digest");
    let good = scratch.path("example1.tables");
    assert_ok(
        "lower",
        &sim([
            OsStr::new("lower"),
            OsStr::new(EXAMPLE1),
            OsStr::new("--out"),
            good.as_os_str(),
        ]),
    );
    let bytes = std::fs::read(&good).unwrap();
    assert!(bytes.len() > 5000);
    let mut flipped = bytes.clone();
    flipped[5000] ^= 0x40;
    let mut v1 = bytes.clone();
    v1[15] = b'1';
    let cases: [(&str, Vec<u8>, &str); 4] = [
        ("one bit flipped", flipped, "corrupt or truncated"),
        (
            "truncated",
            bytes[..bytes.len() - 100].to_vec(),
            "corrupt or truncated",
        ),
        ("cut inside the digest", bytes[..40].to_vec(), "truncated"),
        ("format v1", v1, "format v1"),
    ];
    let run_with = |tables: &Path, out_dir: &Path| {
        sim([
            OsStr::new("run"),
            OsStr::new(EXAMPLE1),
            OsStr::new("--tables"),
            tables.as_os_str(),
            OsStr::new("--steps"),
            OsStr::new("3"),
            OsStr::new("--no-plots"),
            OsStr::new("--out"),
            out_dir.as_os_str(),
        ])
    };
    for (what, data, want) in cases {
        let bad = scratch.path(&format!("{}.tables", what.replace(' ', "-")));
        std::fs::write(&bad, data).unwrap();
        let out_dir = scratch.path("out");
        let wants = [bad.display().to_string(), want.to_string()];
        let out = run_with(&bad, &out_dir);
        let code = out.status.code().unwrap_or(-1);
        assert!(code != 0, "{what}: run --tables accepted it");
        assert_refused(
            &format!("run --tables, {what}"),
            &out,
            code,
            &wants,
            &out_dir,
        );
        let node = sim([
            OsStr::new("node"),
            OsStr::new("--tables"),
            bad.as_os_str(),
            OsStr::new("--id"),
            OsStr::new("1"),
            OsStr::new("--bus"),
            OsStr::new("udp-multicast"),
        ]);
        assert_ne!(
            node.status.code(),
            Some(0),
            "{what}: node --tables accepted it"
        );
        let stderr = text(&node.stderr);
        assert!(
            stderr.contains(&bad.display().to_string())
                && stderr.contains(want)
                && !stderr.contains("panicked"),
            "{what}: node --tables: {stderr}"
        );
    }
    let out_dir = scratch.path("out-good");
    assert_ok("run --tables, intact", &run_with(&good, &out_dir));
}
