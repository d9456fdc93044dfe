use super::*;

// ------------------------------------------------------ specs

/// Example 1 with `old` (which must occur) replaced by `new` at its first
/// occurrence.
pub(crate) fn example1_with(old: &str, new: &str) -> String {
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
