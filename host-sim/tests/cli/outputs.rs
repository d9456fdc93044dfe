use super::*;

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
