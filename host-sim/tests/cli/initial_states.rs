use super::*;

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
