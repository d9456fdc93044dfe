use super::*;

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

/// `busplan`: a ring that needs several buses is planned (its rules on the
/// named interfaces); a plan that cannot keep the limit exits 3 naming the
/// node and the tick, a bad flag 2 naming the flag; nothing on stdout then.
#[test]
fn busplan_plans_a_ring_and_refuses_what_does_not_fit() {
    let dir = Scratch::new("busplan");
    let json = dir.path("plan.json");
    let json_arg = json.to_string_lossy().to_string();
    let out = sim([
        "busplan",
        "--ring",
        "12",
        "--period-ms",
        "20",
        "--iface-prefix",
        "vcan",
        "--json",
        json_arg.as_str(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let s = text(&out.stdout);
    assert!(
        s.contains("busplan of ring-12") && s.contains("cangw -A -s vcan0 -d vcan1 -X -f "),
        "{s}"
    );
    // the JSON: every node on a bus, the rules those printed
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let buses = v["interfaces"].as_array().unwrap().len();
    assert!(buses > 1);
    let of = v["bus_of_node"].as_array().unwrap();
    assert_eq!(of.len(), 12);
    assert!(of.iter().all(|b| (b.as_u64().unwrap() as usize) < buses));
    let rules: Vec<&str> = v["cangw"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_str().unwrap())
        .collect();
    let printed: Vec<&str> = s.lines().filter(|l| l.starts_with("cangw ")).collect();
    assert_eq!(rules, printed);
    assert_eq!(rules.len(), v["crossings"].as_array().unwrap().len());
    // a refused plan writes no file
    let none = dir.path("none.json");
    let none_arg = none.to_string_lossy().to_string();
    let refused = sim([
        "busplan",
        "--ring",
        "12",
        "--buses",
        "1",
        "--json",
        none_arg.as_str(),
    ]);
    assert_eq!(refused.status.code(), Some(3));
    assert!(!none.exists());
    let no = sim(["busplan", EXAMPLE1, "--period-ms", "10"]);
    assert_eq!(no.status.code(), Some(3), "{}", text(&no.stderr));
    assert!(no.stdout.is_empty());
    let e = text(&no.stderr);
    assert!(
        e.contains(EXAMPLE1) && e.contains("node 1 alone") && e.contains("rejoin tick"),
        "{e}"
    );
    let bad = sim(["busplan", "--ring", "12", "--rates", "3M/8M"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(
        text(&bad.stderr).contains("--rates 3M/8M"),
        "{}",
        text(&bad.stderr)
    );
    let none = sim(["busplan"]);
    assert_eq!(none.status.code(), Some(2));
}
