use super::*;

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
pub(crate) struct Bad {
    pub(crate) name: &'static str,
    pub(crate) text: String,
    pub(crate) line: Option<usize>,
    pub(crate) field: Option<&'static str>,
    pub(crate) words: &'static [&'static str],
}

pub(crate) fn bad(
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
pub(crate) fn run_bad(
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

/// Every bad signal file: the header, the rows' cells, the rows' order
/// and the mode graph.
pub(crate) fn signal_cases() -> Vec<Bad> {
    [header_cases(), cell_cases(), order_cases()]
        .into_iter()
        .flatten()
        .collect()
}

/// Bad signal files: the header.
fn header_cases() -> Vec<Bad> {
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
    ]
}

/// Bad signal files: the rows' cells.
fn cell_cases() -> Vec<Bad> {
    vec![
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
    ]
}

/// Bad signal files: the rows' order, the mode graph, the dwell time.
fn order_cases() -> Vec<Bad> {
    vec![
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
