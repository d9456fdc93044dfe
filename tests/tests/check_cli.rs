//! The `dswmpc-codegen` binary on good and bad specs: `check` exits 0 on the paper
//! examples and 2 on a bad spec, naming the file and the field on stderr with
//! nothing on stdout; `design` on a bad spec fails before writing anything.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const EXAMPLE1: &str = include_str!("../../examples/paper/example1.toml");

use dswmpc_tests::{codegen_binary as binary, workspace};

fn run(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(binary())
        .args(args)
        .output()
        .expect("run dswmpc-codegen")
}

fn check(spec: &Path) -> Output {
    run(&["check".as_ref(), spec.as_os_str()])
}

/// A fresh, empty directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("check_cli")
        .join(name);
    if dir.exists() {
        std::fs::remove_dir_all(&dir).unwrap();
    }
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn replaced(old: &str, new: &str) -> String {
    assert_eq!(EXAMPLE1.matches(old).count(), 1, "{old:?}");
    EXAMPLE1.replacen(old, new, 1)
}

/// (file name, spec text, field the error must name)
fn bad_specs() -> Vec<(&'static str, String, &'static str)> {
    vec![
        ("no-horizon.toml", replaced("horizon = 5\n", ""), "horizon"),
        (
            "x-min-length.toml",
            replaced(
                "X = { min = [-1.3, -1.3], max = [1.3, 1.3] }",
                "X = { min = [-1.3], max = [1.3] }",
            ),
            "subsystem[3].X.min",
        ),
        (
            "coupling-to.toml",
            replaced("to = 4\nfrom = 3", "to = 5\nfrom = 3"),
            "coupling[12].to",
        ),
        (
            "self-neighbour.toml",
            replaced("3 = [4], 4 = [3] }", "3 = [3], 4 = [3] }"),
            "topology[1].neighbors.3",
        ),
        (
            "transition.toml",
            replaced("[\"T3\", \"T1\"]", "[\"T3\", \"T4\"]"),
            "transitions[3]",
        ),
        (
            "r-zero.toml",
            replaced("R = 1.0\nx0 = [-0.7, 0.8]", "R = 0.0\nx0 = [-0.7, 0.8]"),
            "subsystem[4].R",
        ),
    ]
}

#[test]
fn check_accepts_the_paper_examples() {
    for n in 1..=3 {
        let spec = workspace().join(format!("examples/paper/example{n}.toml"));
        let out = check(&spec);
        assert_eq!(
            out.status.code(),
            Some(0),
            "check {}:\nstdout: {}\nstderr: {}",
            spec.display(),
            text(&out.stdout),
            text(&out.stderr)
        );
        let stdout = text(&out.stdout);
        assert!(
            stdout.contains(&spec.display().to_string()) && stdout.contains("ok"),
            "{stdout}"
        );
    }
}

#[test]
fn check_refuses_bad_specs_naming_file_and_field() {
    let dir = scratch("bad");
    for (name, spec, field) in bad_specs() {
        let path = dir.join(name);
        std::fs::write(&path, spec).unwrap();
        let out = check(&path);
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "check {name}: stderr: {stderr}");
        let head = format!("error: {}: field `{field}`: ", path.display());
        assert!(
            stderr.starts_with(&head),
            "check {name}: expected stderr to start with {head:?}, got {stderr:?}"
        );
        assert_eq!(
            stderr.lines().count(),
            1,
            "check {name}: one line of error, got {stderr:?}"
        );
        assert!(
            out.stdout.is_empty(),
            "check {name}: stdout must be empty, got {:?}",
            text(&out.stdout)
        );
    }
}

#[test]
fn check_refuses_a_toml_syntax_error_with_its_line() {
    let dir = scratch("syntax");
    let path = dir.join("syntax.toml");
    std::fs::write(&path, replaced("dwell_time = 3", "dwell_time = 3 3")).unwrap();
    let out = check(&path);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.starts_with(&format!("error: {}: ", path.display())),
        "{stderr}"
    );
    assert!(stderr.contains("line 14"), "{stderr}");
    assert!(out.stdout.is_empty());
}

#[test]
fn check_refuses_a_missing_file_naming_it() {
    let dir = scratch("missing");
    let path = dir.join("no-such-spec.toml");
    let out = check(&path);
    let stderr = text(&out.stderr);
    assert_ne!(out.status.code(), Some(0), "{stderr}");
    assert!(out.status.code().is_some(), "killed by a signal: {stderr}");
    assert!(stderr.contains(&path.display().to_string()), "{stderr}");
    assert!(stderr.contains("cannot read"), "{stderr}");
    assert!(out.stdout.is_empty());
}

/// Every entry under `dir`, if it exists.
fn entries(dir: &Path) -> Vec<PathBuf> {
    match std::fs::read_dir(dir) {
        Ok(rd) => rd.map(|e| e.unwrap().path()).collect(),
        Err(_) => Vec::new(),
    }
}

#[test]
fn design_of_a_bad_spec_writes_nothing() {
    let dir = scratch("design");
    for (name, spec, field) in bad_specs() {
        let path = dir.join(name);
        std::fs::write(&path, spec).unwrap();
        // --out not there yet (may stay absent or be left empty), and --out there
        // and empty (must stay so)
        for pre_existing in [false, true] {
            let out_dir = dir.join(format!("{name}.out-{pre_existing}"));
            if pre_existing {
                std::fs::create_dir(&out_dir).unwrap();
            }
            let out = run(&[
                "design".as_ref(),
                path.as_os_str(),
                "--out".as_ref(),
                out_dir.as_os_str(),
                "--quiet".as_ref(),
                "--no-plots".as_ref(),
            ]);
            let stderr = text(&out.stderr);
            // a spec error is exit code 2, as for `check`
            assert_eq!(
                out.status.code(),
                Some(2),
                "design {name}: stderr: {stderr}"
            );
            let head = format!("error: {}: field `{field}`: ", path.display());
            assert!(
                stderr.starts_with(&head),
                "design {name}: expected stderr to start with {head:?}, got {stderr:?}"
            );
            if pre_existing {
                assert!(out_dir.is_dir(), "design {name}: the --out dir was removed");
            }
            let left = entries(&out_dir);
            assert!(left.is_empty(), "design {name} left {left:?}");
        }
    }
}
