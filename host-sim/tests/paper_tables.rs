//! `dswmpc-sim tables` on the repo's examples: both tables, the paper's
//! figures beside ours, "-" where the paper has it, and the markdown written
//! atomically with --out.

use dswmpc_sim::paper::{tables_command, write_atomic, TablesOptions, PAPER_TABLE2_SUM};
use std::path::PathBuf;

/// The cells of the markdown table row whose first cell is `first` (and
/// whose second is `second`, if given).
fn row_cells(text: &str, first: &str, second: Option<&str>) -> Vec<String> {
    text.lines()
        .filter(|l| l.starts_with('|'))
        .map(|l| {
            l.trim()
                .trim_matches('|')
                .split('|')
                .map(|c| c.trim().to_string())
                .collect::<Vec<_>>()
        })
        .find(|c| c[0] == first && second.is_none_or(|s| c.get(1).map(String::as_str) == Some(s)))
        .unwrap_or_else(|| panic!("no row {first} {second:?} in\n{text}"))
}

/// A cell's number: "9.0683 (0 viol., 0 fb., ...)" or "**9.0683**".
fn number(cell: &str) -> f64 {
    let head = cell
        .trim_matches('*')
        .split_whitespace()
        .next()
        .unwrap_or("");
    head.trim_matches('*')
        .parse()
        .unwrap_or_else(|_| panic!("not a number: {cell:?}"))
}

/// "- [n]" (our "-" with its footnote mark) or "-".
fn is_dash(cell: &str) -> bool {
    let c = cell.trim();
    c == "-"
        || c.strip_prefix("- [")
            .and_then(|r| r.strip_suffix(']'))
            .is_some_and(|n| n.parse::<usize>().is_ok())
}

#[test]
fn tables_2_and_3_on_the_paper_examples() {
    let dir = std::env::temp_dir().join(format!("dswmpc-paper-tables-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("tables.md");
    let o = TablesOptions {
        examples: PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../examples/paper"),
        f64: false,
        seed: 1,
        out: Some(out.clone()),
        progress: false,
    };
    let text = tables_command(&o).unwrap_or_else(|e| panic!("{}", e.message()));
    println!("{text}");

    assert!(text.contains("Table 2: State square errors of DSwMPC for Examples 1-3"));
    assert!(text.contains(
        "Table 3: Sum state square errors of CSwMPC, DeSwMPC and DSwMPC on Examples 1-3"
    ));
    for sum in ["8.3129", "8.4326", "8.8579", "8.1124", "8.2829", "8.5480"] {
        assert!(text.contains(sum), "paper figure {sum} missing");
    }
    assert!(
        text.contains("seed 1"),
        "the note on Example 2's random signal"
    );

    // Table 2: ours and the paper's per example, 8 states and the sum
    for (n, paper_sum) in PAPER_TABLE2_SUM.iter().enumerate() {
        let label = format!("Example {}", n + 1);
        let ours = row_cells(&text, &label, Some("ours"));
        let paper = row_cells(&text, &label, Some("paper"));
        assert_eq!(ours.len(), 2 + 8 + 1, "{ours:?}");
        assert_eq!(paper.len(), ours.len());
        assert_eq!(number(&paper[10]), *paper_sum);
        let per_state: Vec<f64> = ours[2..10].iter().map(|c| number(c)).collect();
        let sum = number(&ours[10]);
        assert!(
            sum.is_finite() && (6.0..=12.0).contains(&sum),
            "{label}: {sum}"
        );
        let total: f64 = per_state.iter().sum();
        assert!(
            (total - sum).abs() < 1e-3,
            "{label}: states {total} vs sum {sum}"
        );
    }

    // Table 3: Method, then (ours, paper) per example
    let cs = row_cells(&text, "CSwMPC", None);
    let de = row_cells(&text, "DeSwMPC", None);
    let ds = row_cells(&text, "DSwMPC", None);
    for r in [&cs, &de, &ds] {
        assert_eq!(r.len(), 7, "{r:?}");
    }
    // the paper's "-" and ours
    for (row, col) in [(&cs, 3), (&cs, 5), (&de, 5)] {
        assert!(is_dash(&row[col]), "ours: {:?}", row[col]);
        assert_eq!(row[col + 1], "-", "paper: {:?}", row[col + 1]);
    }
    for (n, paper_sum) in PAPER_TABLE2_SUM.iter().enumerate() {
        let cell = &ds[1 + 2 * n];
        let sum = number(cell);
        assert!(sum.is_finite() && (6.0..=12.0).contains(&sum), "{cell}");
        assert!(cell.contains("0 viol.") && cell.contains("0 fb."), "{cell}");
        assert!(cell.contains("coordinated start"), "{cell}");
        assert_eq!(number(&ds[2 + 2 * n]), *paper_sum);
    }
    assert!(number(&cs[1]).is_finite() && number(&de[1]).is_finite());
    // DeSwMPC cannot start from the paper's x0 of Example 2: no SSE, a footnote
    assert!(de[3].starts_with("cannot start ["), "{}", de[3]);
    // the clairvoyant bound: below every SSE of its example, each SSE given as
    // a ratio to it; on Example 1 the bound measured outside the project, 8.668
    let bound = row_cells(&text, "clairvoyant bound", None);
    assert_eq!(bound.len(), 7, "{bound:?}");
    assert!((number(&bound[1]) - 8.668).abs() < 2e-3, "{bound:?}");
    for (n, b) in [(0, &bound[1]), (1, &bound[3]), (2, &bound[5])] {
        let b = number(b);
        for r in [&cs, &de, &ds] {
            let cell = &r[1 + 2 * n];
            if let Ok(v) = cell.split_whitespace().next().unwrap_or("").parse::<f64>() {
                assert!(v >= b - 1e-6, "{cell} below the bound {b}");
                let ratio = format!("{:.3} x bound", v / b);
                assert!(cell.contains(&ratio), "{cell}: no {ratio}");
            }
        }
    }
    // the footnotes give the reasons
    assert!(text.contains("[1] CSwMPC on Examples 2 and 3:"), "{text}");
    assert!(
        text.contains("[2] DeSwMPC on Example 2: no start-up plan exists"),
        "{text}"
    );
    assert!(
        text.contains("[3] DeSwMPC on Example 3: subsystem"),
        "{text}"
    );

    // --out: the same markdown, and no temporary file left beside it
    assert_eq!(std::fs::read_to_string(&out).unwrap(), text);
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, vec![std::ffi::OsString::from("tables.md")]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn write_atomic_leaves_nothing_on_error() {
    let dir = std::env::temp_dir().join(format!("dswmpc-paper-atomic-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // the target is a non-empty directory: the rename fails
    let target = dir.join("tables.md");
    std::fs::create_dir_all(target.join("inside")).unwrap();
    assert!(write_atomic(&target, "x").is_err());
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, vec![std::ffi::OsString::from("tables.md")]);
    assert!(target.join("inside").is_dir());
    // a missing directory: an error, no file
    let missing = dir.join("no/such/dir/t.md");
    assert!(write_atomic(&missing, "x").is_err());
    assert!(!dir.join("no").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_missing_example_is_an_input_error_before_any_run() {
    let dir = std::env::temp_dir().join(format!("dswmpc-paper-missing-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let e = tables_command(&TablesOptions {
        examples: dir.clone(),
        f64: false,
        seed: 1,
        out: None,
        progress: false,
    })
    .expect_err("no examples");
    assert_eq!(e.exit_code(), 2);
    assert!(e.message().contains("example1.toml"), "{}", e.message());
    std::fs::remove_dir_all(&dir).unwrap();
}
