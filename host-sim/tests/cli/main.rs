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

mod initial_states;
mod outputs;
mod signals;
mod specs;
mod success;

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
