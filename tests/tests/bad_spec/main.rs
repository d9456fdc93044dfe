//! Bad plant specs: each must be refused by `parse_spec` with an error that names
//! the file and the exact field (a 1-based TOML path) and says what is wrong.
//!
//! Every case is a valid spec with one thing broken: either the two-subsystem
//! [`Base`] spec below with one tweak, or a paper example with one replacement.

use dswmpc_codegen::spec::{parse_spec, read_spec, SpecError};

mod design_and_examples;
mod parse_and_subsystems;
mod sets_and_topologies;

use design_and_examples::*;
use parse_and_subsystems::*;
use sets_and_topologies::*;

const FILE: &str = "cases/bad-spec.toml";
const EXAMPLE1: &str = include_str!("../../../examples/paper/example1.toml");
const EXAMPLE2: &str = include_str!("../../../examples/paper/example2.toml");
const EXAMPLE3: &str = include_str!("../../../examples/paper/example3.toml");

/// A valid spec in sections, so that a case can change exactly one thing.
#[derive(Clone)]
struct Base {
    /// Top-level keys (must come before any table).
    header: String,
    /// Bodies of the `[[subsystem]]` tables.
    subsystems: Vec<String>,
    /// Bodies of the `[[coupling]]` tables.
    couplings: Vec<String>,
    /// Everything after the couplings: topologies, possible neighbours, design.
    tail: String,
}

const S1: &str = r#"name = "S1"
A = [[1.0, 1.0], [0.0, 1.0]]
B = [[0.5], [1.0]]
X = { min = [-1.0, -1.0], max = [1.0, 1.0] }
U = { min = [-0.5], max = [0.5] }
Q = 1.0
R = 1.0
x0 = [0.1, -0.1]
"#;

const S2: &str = r#"name = "S2"
A = [[0.9, 0.2], [0.0, 1.1]]
B = [[0.0], [1.0]]
X = { min = [-2.0, -2.0], max = [2.0, 2.0] }
U = { min = [-1.0], max = [1.0] }
"#;

const C12: &str = "to = 1\nfrom = 2\nA = 0.05\n";
const C21: &str = "to = 2\nfrom = 1\nA = [[0.02, 0.0], [0.0, 0.02]]\nB = [[0.0], [0.01]]\n";

const TOPOLOGIES: &str = r#"[[topology]]
name = "T1"
neighbors = { 1 = [2], 2 = [1] }

[[topology]]
name = "T2"
neighbors = { 1 = [2] }
"#;

impl Base {
    /// Two subsystems, two couplings, two topologies, next topology known.
    fn known() -> Base {
        Base {
            header: "name = \"base\"\nnext_topology = \"known\"\nhorizon = 4\ndwell_time = 2\n\
                     transitions = [[\"T1\", \"T2\"], [\"T2\", \"T1\"]]\n"
                .into(),
            subsystems: vec![S1.into(), S2.into()],
            couplings: vec![C12.into(), C21.into()],
            tail: TOPOLOGIES.into(),
        }
    }

    /// The same plant with the next topology unknown.
    fn unknown() -> Base {
        Base {
            header: "name = \"base\"\nnext_topology = \"unknown\"\nhorizon = 4\ndwell_time = 2\n"
                .into(),
            tail: "[possible_neighbors]\n1 = [2]\n2 = [1]\n".into(),
            ..Base::known()
        }
    }

    fn render(&self) -> String {
        let mut s = self.header.clone();
        for b in &self.subsystems {
            s += "\n[[subsystem]]\n";
            s += b;
        }
        for b in &self.couplings {
            s += "\n[[coupling]]\n";
            s += b;
        }
        s += "\n";
        s += &self.tail;
        s
    }
}

/// Replace the one occurrence of `old` in `s` (panics if there is not exactly
/// one, so that a case can never silently leave the base spec valid).
fn edit(s: &mut String, old: &str, new: &str) {
    let n = s.matches(old).count();
    assert_eq!(n, 1, "{old:?} occurs {n} times in\n{s}");
    *s = s.replacen(old, new, 1);
}

/// `text` with one replacement (see [`edit`]).
fn replaced(text: &str, old: &str, new: &str) -> String {
    let mut s = text.to_string();
    edit(&mut s, old, new);
    s
}

/// The known base spec with one tweak.
fn known(f: impl FnOnce(&mut Base)) -> String {
    let mut b = Base::known();
    f(&mut b);
    b.render()
}

/// The unknown base spec with one tweak.
fn unknown(f: impl FnOnce(&mut Base)) -> String {
    let mut b = Base::unknown();
    f(&mut b);
    b.render()
}

/// "line N", N the 1-based line of the first line of `text` containing `needle`.
fn line_of(text: &str, needle: &str) -> String {
    let n = text
        .lines()
        .position(|l| l.contains(needle))
        .unwrap_or_else(|| panic!("{needle:?} not in\n{text}"));
    format!("line {}", n + 1)
}

enum Expect {
    /// `err.field` is exactly this.
    Field(&'static str),
    /// A TOML-level error (syntax, unknown key, wrong type): no field, and the
    /// message names the line or the key (among the case's words).
    Toml,
}

struct Case {
    name: &'static str,
    text: String,
    expect: Expect,
    /// Each must occur in the message (one starting with `^`: must begin it).
    words: Vec<String>,
}

fn field(name: &'static str, text: String, field: &'static str, words: &[&str]) -> Case {
    Case {
        name,
        text,
        expect: Expect::Field(field),
        words: words.iter().map(|w| w.to_string()).collect(),
    }
}

fn toml(name: &'static str, text: String, words: &[&str]) -> Case {
    Case {
        name,
        text,
        expect: Expect::Toml,
        words: words.iter().map(|w| w.to_string()).collect(),
    }
}

/// A TOML-level case whose message must give the line of `needle`.
fn toml_at(name: &'static str, text: String, needle: &str, words: &[&str]) -> Case {
    let mut c = toml(name, text.clone(), words);
    c.words.push(line_of(&text, needle));
    c
}

/// A 3-state second subsystem (for couplings between blocks of different sizes).
const S2_3D: &str = r#"name = "S2"
A = [[0.5, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 0.5]]
B = [[1.0], [0.0], [0.0]]
X = { min = [-1.0, -1.0, -1.0], max = [1.0, 1.0, 1.0] }
U = { min = [-1.0], max = [1.0] }
"#;

/// `m` scalar subsystems, all pairs coupled, each may have every other as a
/// neighbour: (2^(m-1) - 1)^m topologies.
fn all_to_all(m: usize) -> String {
    let mut s = "next_topology = \"unknown\"\nhorizon = 3\ndwell_time = 1\n".to_string();
    for _ in 0..m {
        s += "\n[[subsystem]]\nA = [[0.5]]\nB = [[1.0]]\nX = { min = [-1.0], max = [1.0] }\n\
              U = { min = [-1.0], max = [1.0] }\n";
    }
    for i in 1..=m {
        for j in (1..=m).filter(|&j| j != i) {
            s += &format!("\n[[coupling]]\nto = {i}\nfrom = {j}\nA = 0.01\n");
        }
    }
    s += "\n[possible_neighbors]\n";
    for i in 1..=m {
        let others: Vec<String> = (1..=m).filter(|&j| j != i).map(|j| j.to_string()).collect();
        s += &format!("{i} = [{}]\n", others.join(", "));
    }
    s
}

/// The base spec's first subsystem with X as `{ H = h_mat, h = h }`.
fn x_h(h_mat: &'static str, h: &'static str) -> impl Fn(&mut Base) {
    move |b: &mut Base| {
        edit(
            &mut b.subsystems[0],
            "X = { min = [-1.0, -1.0], max = [1.0, 1.0] }",
            &format!("X = {{ H = {h_mat}, h = {h} }}"),
        )
    }
}

/// A tweak of the first subsystem's section.
fn s1(old: &'static str, new: &'static str) -> impl Fn(&mut Base) {
    move |b: &mut Base| edit(&mut b.subsystems[0], old, new)
}

/// A tweak of the second subsystem's section.
fn s2(old: &'static str, new: &'static str) -> impl Fn(&mut Base) {
    move |b: &mut Base| edit(&mut b.subsystems[1], old, new)
}

/// A tweak of the first coupling's section.
fn c1(old: &'static str, new: &'static str) -> impl Fn(&mut Base) {
    move |b: &mut Base| edit(&mut b.couplings[0], old, new)
}

/// A tweak of the second coupling's section.
fn c2(old: &'static str, new: &'static str) -> impl Fn(&mut Base) {
    move |b: &mut Base| edit(&mut b.couplings[1], old, new)
}

/// A tweak of the header (the top-level keys).
fn head(old: &'static str, new: &'static str) -> impl Fn(&mut Base) {
    move |b: &mut Base| edit(&mut b.header, old, new)
}

/// A tweak of the tail (topologies, transitions, design).
fn tail(old: &'static str, new: &'static str) -> impl Fn(&mut Base) {
    move |b: &mut Base| edit(&mut b.tail, old, new)
}

/// The first subsystem's X in the base spec.
const X1: &str = "X = { min = [-1.0, -1.0], max = [1.0, 1.0] }";

/// Every case, in the order the groups are written.
fn cases() -> Vec<Case> {
    [
        toml_layer(),
        header(),
        dynamics(),
        constraint_sets_1(),
        constraint_sets_2(),
        weights_and_x0(),
        non_finite(),
        deviation_sets(),
        couplings(),
        topologies(),
        transitions(),
        unknown_next(),
        design_parameters(),
        example1_broken(),
        examples23_broken(),
        switching_signal_1(),
        switching_signal_2(),
    ]
    .into_iter()
    .flatten()
    .collect()
}

/// A tweak of the base spec: the top-level `switching = value`.
fn switching(value: &'static str) -> impl FnOnce(&mut Base) {
    move |b: &mut Base| b.header += &format!("switching = {value}\n")
}

#[test]
fn base_specs_and_examples_are_valid() {
    for (name, text) in [
        ("known base", Base::known().render()),
        ("unknown base", Base::unknown().render()),
        ("example1", EXAMPLE1.to_string()),
        ("example2", EXAMPLE2.to_string()),
        ("example3", EXAMPLE3.to_string()),
    ] {
        if let Err(e) = parse_spec(&text, FILE) {
            panic!("{name} must be valid, got: {e}\n{text}");
        }
    }
    let s = parse_spec(&Base::known().render(), FILE).unwrap();
    assert_eq!(
        (s.subsystems.len(), s.couplings.len(), s.topologies.len()),
        (2, 2, 2)
    );
    let s = parse_spec(&Base::unknown().render(), FILE).unwrap();
    assert_eq!((s.subsystems.len(), s.topologies.len()), (2, 1));
    // a fully connected plant small enough to enumerate is fine
    let s = parse_spec(&all_to_all(3), FILE).unwrap();
    assert_eq!(s.topologies.len(), 27);
}

#[test]
fn switching_schedules_are_read() {
    // the paper's schedule (Table 1): T1 on steps 0-4, T2 on 5-9, T3 from 10
    let ex1 = parse_spec(EXAMPLE1, FILE).unwrap();
    assert_eq!(ex1.switching, Some(vec![(0, 0), (5, 1), (10, 2)]));
    // Example 3 names the same three neighbour sets systematically
    let ex3 = parse_spec(EXAMPLE3, FILE).unwrap();
    let sw3 = ex3.switching.clone().expect("example3 has a schedule");
    assert_eq!(
        sw3.iter().map(|&(t, _)| t).collect::<Vec<_>>(),
        vec![0, 5, 10]
    );
    for (k, &(_, top)) in sw3.iter().enumerate() {
        assert_eq!(
            ex3.topologies[top].neighbors,
            ex1.topologies[k].neighbors,
            "example3's switching[{}] is not Example 1's {}",
            k + 1,
            ex1.topologies[k].name
        );
    }
    // Example 2's possible neighbours exclude Example 1's topologies: no schedule
    assert_eq!(parse_spec(EXAMPLE2, FILE).unwrap().switching, None);
    assert_eq!(
        parse_spec(&Base::known().render(), FILE).unwrap().switching,
        None
    );

    // segments of exactly d steps, and a last segment shorter than d, are fine
    let ok = |text: String, expect: Vec<(usize, usize)>| {
        let s = parse_spec(&text, FILE).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(s.switching, Some(expect));
        s
    };
    ok(
        replaced(
            EXAMPLE1,
            "[10, \"T3\"]]",
            "[8, \"T3\"], [11, \"T1\"], [14, \"T2\"]]",
        ),
        vec![(0, 0), (5, 1), (8, 2), (11, 0), (14, 1)],
    );
    ok(known(switching("[[0, \"T2\"]]")), vec![(0, 1)]);
    ok(
        known(switching("[[0, \"T1\"], [2, \"T2\"], [4, \"T1\"]]")),
        vec![(0, 0), (2, 1), (4, 0)],
    );
    ok(unknown(switching("[[0, \"1:2/2:1\"]]")), vec![(0, 0)]);

    // the rule is one method: check_schedule on the parsed spec
    assert_eq!(ex1.check_schedule(&[(0, 0), (5, 1), (10, 2)]), Ok(()));
    let e = ex1.check_schedule(&[(0, 0), (5, 1), (7, 2)]).unwrap_err();
    assert_eq!(e.index, 1);
    assert!(
        e.to_string()
            .starts_with("entry 2: topology `T2` holds for 2 steps"),
        "{e}"
    );
    let e = ex1.check_schedule(&[(0, 0), (5, 7)]).unwrap_err();
    assert_eq!(e.index, 1);
    assert!(e.message.contains("out of range"), "{e}");
    let e = ex1.check_schedule(&[]).unwrap_err();
    assert_eq!(e.index, 0);
    assert!(e.message.contains("empty"), "{e}");
}

/// The problems with one case's error, if any.
fn check(c: &Case, r: Result<dswmpc_codegen::spec::Spec, SpecError>) -> Vec<String> {
    let e = match r {
        Ok(_) => return vec!["accepted".into()],
        Err(e) => e,
    };
    // shown with --nocapture, to read every message
    println!("{:<45} {e}", c.name);
    let mut bad = Vec::new();
    if e.file != FILE {
        bad.push(format!("file is {:?}", e.file));
    }
    match c.expect {
        Expect::Field(f) => {
            if e.field != f {
                bad.push(format!("field is {:?}, expected {f:?}", e.field));
            }
            let shown = e.to_string();
            let head = format!("{FILE}: field `{f}`: ");
            if !shown.starts_with(&head) {
                bad.push(format!(
                    "displayed as {shown:?}, expected it to start with {head:?}"
                ));
            }
        }
        Expect::Toml => {
            if !e.field.is_empty() {
                bad.push(format!(
                    "field is {:?}, expected none (a TOML error)",
                    e.field
                ));
            }
        }
    }
    for w in &c.words {
        let ok = match w.strip_prefix('^') {
            Some(start) => e.message.starts_with(start),
            None => e.message.contains(w.as_str()),
        };
        if !ok {
            bad.push(format!("message lacks {w:?}"));
        }
    }
    if e.message.trim().is_empty() {
        bad.push("message is empty".into());
    }
    if !bad.is_empty() {
        bad.push(format!("the error: {e}"));
    }
    bad
}

#[test]
fn bad_specs_are_refused_naming_file_and_field() {
    let cases = cases();
    assert!(cases.len() >= 35, "only {} cases", cases.len());
    let mut names = std::collections::BTreeSet::new();
    let mut texts = std::collections::BTreeSet::new();
    for c in &cases {
        assert!(names.insert(c.name), "case name {:?} given twice", c.name);
        assert!(
            texts.insert(c.text.as_str()),
            "case {:?} repeats another case's text",
            c.name
        );
    }
    let mut failures = Vec::new();
    for c in &cases {
        let r = std::panic::catch_unwind(|| parse_spec(&c.text, FILE));
        let problems = match r {
            Ok(r) => check(c, r),
            Err(_) => vec!["parse_spec panicked".into()],
        };
        if !problems.is_empty() {
            failures.push(format!(
                "case {:?}:\n    {}",
                c.name,
                problems.join("\n    ")
            ));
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

#[test]
fn read_spec_names_the_path() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("bad_spec-read_spec");
    std::fs::create_dir_all(&dir).unwrap();

    let missing = dir.join("no-such-spec.toml");
    let e = read_spec(&missing).unwrap_err();
    assert_eq!(e.file, missing.display().to_string());
    assert_eq!(e.field, "");
    assert!(e.message.contains("cannot read"), "{e}");

    let bad = dir.join("bad.toml");
    std::fs::write(&bad, replaced(EXAMPLE1, "dwell_time = 3", "dwell_time = 0")).unwrap();
    let e = read_spec(&bad).unwrap_err();
    assert_eq!(e.file, bad.display().to_string());
    assert_eq!(e.field, "dwell_time");
    assert!(
        e.to_string()
            .starts_with(&format!("{}: field `dwell_time`: ", bad.display())),
        "{e}"
    );
}
