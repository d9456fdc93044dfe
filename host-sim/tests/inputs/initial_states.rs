use super::*;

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

pub(crate) fn x0_cases() -> Vec<Bad> {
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
    for (name, b, line, field, words) in x0_rows() {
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

/// A bad row of an x0 file: case name, the rows under the header, the line
/// and field the error must name, and words it must say.
type X0Row = (
    &'static str,
    &'static str,
    usize,
    &'static str,
    &'static [&'static str],
);

/// The bad rows of an x0 file (under a good header).
fn x0_rows() -> Vec<X0Row> {
    vec![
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
    ]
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
