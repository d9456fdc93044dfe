use super::*;

// ------------------------------------------------------ switching signals

#[test]
fn bad_switching_files_are_refused_naming_file_line_and_field() {
    let scratch = Scratch::new("switching");
    let mut cases = signal_cases();
    cases.extend(form_cases());
    run_cases(&scratch, "--switching", &cases);
}

/// Bad `--switching` files: what the signal says.
fn signal_cases() -> Vec<Case> {
    vec![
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
    ]
}

/// Bad `--switching` files: the file's form.
fn form_cases() -> Vec<Case> {
    vec![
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
    ]
}
