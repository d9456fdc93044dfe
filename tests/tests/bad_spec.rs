//! Bad plant specs: each must be refused by `parse_spec` with an error that names
//! the file and the exact field (a 1-based TOML path) and says what is wrong.
//!
//! Every case is a valid spec with one thing broken: either the two-subsystem
//! [`Base`] spec below with one tweak, or a paper example with one replacement.

use dswmpc_codegen::spec::{parse_spec, read_spec, SpecError};

const FILE: &str = "cases/bad-spec.toml";
const EXAMPLE1: &str = include_str!("../../examples/paper/example1.toml");
const EXAMPLE2: &str = include_str!("../../examples/paper/example2.toml");
const EXAMPLE3: &str = include_str!("../../examples/paper/example3.toml");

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

fn cases() -> Vec<Case> {
    let x_h = |h_mat: &'static str, h: &'static str| {
        move |b: &mut Base| {
            edit(
                &mut b.subsystems[0],
                "X = { min = [-1.0, -1.0], max = [1.0, 1.0] }",
                &format!("X = {{ H = {h_mat}, h = {h} }}"),
            )
        }
    };
    let s1 = |old: &'static str, new: &'static str| {
        move |b: &mut Base| edit(&mut b.subsystems[0], old, new)
    };
    let s2 = |old: &'static str, new: &'static str| {
        move |b: &mut Base| edit(&mut b.subsystems[1], old, new)
    };
    let c1 = |old: &'static str, new: &'static str| {
        move |b: &mut Base| edit(&mut b.couplings[0], old, new)
    };
    let c2 = |old: &'static str, new: &'static str| {
        move |b: &mut Base| edit(&mut b.couplings[1], old, new)
    };
    let head =
        |old: &'static str, new: &'static str| move |b: &mut Base| edit(&mut b.header, old, new);
    let tail =
        |old: &'static str, new: &'static str| move |b: &mut Base| edit(&mut b.tail, old, new);
    const X1: &str = "X = { min = [-1.0, -1.0], max = [1.0, 1.0] }";

    vec![
        // ---- the TOML layer: no field, the line or the key in the message
        toml_at(
            "toml syntax error",
            known(head("horizon = 4", "horizon = = 4")),
            "horizon = = 4",
            &[],
        ),
        // the parser notices the missing `]` on the next line
        toml_at(
            "unclosed array",
            known(s1("B = [[0.5], [1.0]]", "B = [[0.5], [1.0]")),
            "X = { min = [-1.0, -1.0]",
            &["expected `]`"],
        ),
        toml_at(
            "duplicate key",
            known(head("horizon = 4\n", "horizon = 4\nhorizon = 5\n")),
            "horizon = 5",
            &["duplicate key"],
        ),
        toml_at(
            "unknown top-level key",
            known(head("horizon = 4\n", "horizon = 4\ncolour = \"red\"\n")),
            "colour",
            &["colour"],
        ),
        toml_at(
            "unknown subsystem key",
            known(s1("R = 1.0\n", "R = 1.0\nC = [[1.0, 0.0]]\n")),
            "C = [[1.0",
            &["`C`"],
        ),
        toml_at(
            "unknown set key",
            known(s1(
                X1,
                "X = { min = [-1.0, -1.0], max = [1.0, 1.0], mid = [0.0, 0.0] }",
            )),
            "mid",
            &["mid"],
        ),
        toml_at(
            "unknown coupling key",
            known(c1("A = 0.05\n", "A = 0.05\nweight = 2\n")),
            "weight",
            &["weight"],
        ),
        toml_at(
            "unknown design key",
            known(|b| b.tail += "\n[design]\nrpi_eps = 0.1\n"),
            "rpi_eps",
            &["rpi_eps"],
        ),
        toml_at(
            "horizon is a string",
            known(head("horizon = 4", "horizon = \"4\"")),
            "horizon = \"4\"",
            &["string"],
        ),
        toml_at(
            "matrix of strings",
            known(s1("B = [[0.5], [1.0]]", "B = [[\"a\"], [1.0]]")),
            "B = [[\"a\"]",
            &[],
        ),
        toml_at(
            "coupling A is a string",
            known(c1("A = 0.05", "A = \"big\"")),
            "A = \"big\"",
            &["number or a matrix"],
        ),
        toml_at(
            "transitions is a number",
            known(head(
                "transitions = [[\"T1\", \"T2\"], [\"T2\", \"T1\"]]",
                "transitions = 5",
            )),
            "transitions = 5",
            &["\"any\""],
        ),
        toml_at(
            "neighbour index not an integer",
            known(tail("{ 1 = [2] }", "{ 1 = [2.5] }")),
            "[2.5]",
            &[],
        ),
        // ---- header
        field("empty file", String::new(), "horizon", &["missing"]),
        field(
            "header only",
            Base::known().header,
            "subsystem",
            &["no [[subsystem]]"],
        ),
        field(
            "missing horizon",
            known(head("horizon = 4\n", "")),
            "horizon",
            &["missing"],
        ),
        field(
            "horizon zero",
            known(head("horizon = 4", "horizon = 0")),
            "horizon",
            &["1..=100", "0"],
        ),
        field(
            "horizon negative",
            known(head("horizon = 4", "horizon = -3")),
            "horizon",
            &["1..=100", "-3"],
        ),
        field(
            "horizon too large",
            known(head("horizon = 4", "horizon = 101")),
            "horizon",
            &["1..=100", "101"],
        ),
        field(
            "missing dwell_time",
            known(head("dwell_time = 2\n", "")),
            "dwell_time",
            &["missing"],
        ),
        field(
            "dwell_time zero",
            known(head("dwell_time = 2", "dwell_time = 0")),
            "dwell_time",
            &["at least 1"],
        ),
        field(
            "N < d",
            known(head("dwell_time = 2", "dwell_time = 5")),
            "horizon",
            &["N >= d", "N = 4 < d = 5"],
        ),
        field(
            "missing next_topology",
            known(head("next_topology = \"known\"\n", "")),
            "next_topology",
            &["missing"],
        ),
        field(
            "bad next_topology",
            known(head("\"known\"", "\"sometimes\"")),
            "next_topology",
            &["\"known\" or \"unknown\"", "sometimes"],
        ),
        // ---- subsystems: dynamics
        field(
            "no subsystem",
            known(|b| {
                b.subsystems.clear();
                b.couplings.clear();
                b.tail.clear();
            }),
            "subsystem",
            &["no [[subsystem]]"],
        ),
        field(
            "missing A",
            known(s2("A = [[0.9, 0.2], [0.0, 1.1]]\n", "")),
            "subsystem[2].A",
            &["missing"],
        ),
        field(
            "A not square",
            known(s1(
                "A = [[1.0, 1.0], [0.0, 1.0]]",
                "A = [[1.0, 1.0, 0.0], [0.0, 1.0, 0.0]]",
            )),
            "subsystem[1].A",
            &["square", "2x3"],
        ),
        field(
            "A ragged rows",
            known(s1(
                "A = [[1.0, 1.0], [0.0, 1.0]]",
                "A = [[1.0, 1.0], [0.0]]",
            )),
            "subsystem[1].A",
            &["row 2 has 1 entries"],
        ),
        field(
            "A empty",
            known(s1("A = [[1.0, 1.0], [0.0, 1.0]]", "A = []")),
            "subsystem[1].A",
            &["empty"],
        ),
        field(
            "A empty row",
            known(s1("A = [[1.0, 1.0], [0.0, 1.0]]", "A = [[]]")),
            "subsystem[1].A",
            &["empty"],
        ),
        field(
            "missing B",
            known(s1("B = [[0.5], [1.0]]\n", "")),
            "subsystem[1].B",
            &["missing"],
        ),
        field(
            "B wrong row count",
            known(s1("B = [[0.5], [1.0]]", "B = [[0.5]]")),
            "subsystem[1].B",
            &["2 rows", "has 1"],
        ),
        field(
            "B no columns",
            known(s1("B = [[0.5], [1.0]]", "B = [[], []]")),
            "subsystem[1].B",
            &["empty"],
        ),
        field(
            "unstabilizable pair",
            known(s2(
                "A = [[0.9, 0.2], [0.0, 1.1]]\nB = [[0.0], [1.0]]",
                "A = [[2.0, 0.0], [0.0, 0.5]]\nB = [[0.0], [1.0]]",
            )),
            "subsystem[2].A",
            &["not stabilizable"],
        ),
        // ---- subsystems: constraint sets
        field(
            "missing X",
            known(s1("X = { min = [-1.0, -1.0], max = [1.0, 1.0] }\n", "")),
            "subsystem[1].X",
            &["missing", "state constraint"],
        ),
        field(
            "X min not below max",
            known(s1(X1, "X = { min = [-1.0, 1.0], max = [1.0, 1.0] }")),
            "subsystem[1].X",
            &["min[2] = 1 is not below max[2] = 1"],
        ),
        field(
            "X min above max",
            known(s1(X1, "X = { min = [2.0, -1.0], max = [1.0, 1.0] }")),
            "subsystem[1].X",
            &["min[1] = 2 is not below max[1] = 1"],
        ),
        field(
            "X wrong length",
            known(s1(
                X1,
                "X = { min = [-1.0, -1.0, -1.0], max = [1.0, 1.0, 1.0] }",
            )),
            "subsystem[1].X.min",
            &["2 entries", "has 3"],
        ),
        field(
            "X max wrong length",
            known(s1(X1, "X = { min = [-1.0, -1.0], max = [1.0] }")),
            "subsystem[1].X.max",
            &["2 entries", "has 1"],
        ),
        field(
            "X both box and H",
            known(s1(
                X1,
                "X = { min = [-1.0, -1.0], max = [1.0, 1.0], H = [[1.0, 0.0]], h = [1.0] }",
            )),
            "subsystem[1].X",
            &["exactly one of"],
        ),
        field(
            "X only min",
            known(s1(X1, "X = { min = [-1.0, -1.0] }")),
            "subsystem[1].X",
            &["exactly one of"],
        ),
        field(
            "X H without h",
            known(s1(X1, "X = { H = [[1.0, 0.0], [-1.0, 0.0]] }")),
            "subsystem[1].X",
            &["exactly one of"],
        ),
        field(
            "X scale (E only)",
            known(s1(X1, "X = { scale = 0.5 }")),
            "subsystem[1].X",
            &["exactly one of `{min, max}` or `{H, h}`"],
        ),
        field(
            "X H/h row mismatch",
            known(x_h(
                "[[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]",
                "[1.0, 1.0, 1.0]",
            )),
            "subsystem[1].X.h",
            &["4 entries", "has 3"],
        ),
        field(
            "X H wrong column count",
            known(x_h("[[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]", "[1.0, 1.0]")),
            "subsystem[1].X.H",
            &["2 columns", "has 3"],
        ),
        field(
            "X H ragged",
            known(x_h("[[1.0, 0.0], [-1.0]]", "[1.0, 1.0]")),
            "subsystem[1].X.H",
            &["row 2 has 1 entries"],
        ),
        field(
            "X unbounded half-plane",
            known(x_h("[[1.0, 0.0]]", "[1.0]")),
            "subsystem[1].X",
            &["unbounded"],
        ),
        field(
            "X unbounded strip",
            known(x_h("[[1.0, 0.0], [-1.0, 0.0]]", "[1.0, 1.0]")),
            "subsystem[1].X",
            &["unbounded"],
        ),
        field(
            "X empty",
            known(x_h(
                "[[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0], [1.0, 0.0]]",
                "[1.0, 1.0, 1.0, 1.0, -2.0]",
            )),
            "subsystem[1].X",
            &["empty"],
        ),
        field(
            "X origin outside (H)",
            known(x_h(
                "[[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]",
                "[1.0, -0.5, 1.0, 1.0]",
            )),
            "subsystem[1].X",
            &["origin", "interior", "row 2"],
        ),
        field(
            "X origin on the boundary (box)",
            known(s1(X1, "X = { min = [0.0, -1.0], max = [1.0, 1.0] }")),
            "subsystem[1].X",
            &["origin", "interior", "min[1] = 0"],
        ),
        field(
            "missing U",
            known(s1("U = { min = [-0.5], max = [0.5] }\n", "")),
            "subsystem[1].U",
            &["missing", "input constraint"],
        ),
        field(
            "U wrong length",
            known(s1(
                "U = { min = [-0.5], max = [0.5] }",
                "U = { min = [-0.5, -0.5], max = [0.5, 0.5] }",
            )),
            "subsystem[1].U.min",
            &["1 entries", "has 2"],
        ),
        field(
            "U min above max",
            known(s2(
                "U = { min = [-1.0], max = [1.0] }",
                "U = { min = [1.0], max = [-1.0] }",
            )),
            "subsystem[2].U",
            &["not below"],
        ),
        field(
            "U origin outside",
            known(s1(
                "U = { min = [-0.5], max = [0.5] }",
                "U = { min = [0.1], max = [0.5] }",
            )),
            "subsystem[1].U",
            &["origin"],
        ),
        // ---- subsystems: weights and initial state
        field(
            "Q not symmetric",
            known(s1("Q = 1.0", "Q = [[1.0, 0.5], [0.0, 1.0]]")),
            "subsystem[1].Q",
            &["symmetric"],
        ),
        field(
            "Q wrong size",
            known(s1("Q = 1.0", "Q = [[1.0]]")),
            "subsystem[1].Q",
            &["2x2", "1x1"],
        ),
        field(
            "Q negative",
            known(s1("Q = 1.0", "Q = -1.0")),
            "subsystem[1].Q",
            &["positive semidefinite"],
        ),
        field(
            "R zero",
            known(s1("R = 1.0", "R = 0.0")),
            "subsystem[1].R",
            &["positive definite"],
        ),
        field(
            "R indefinite matrix",
            known(s1("R = 1.0", "R = [[-2.0]]")),
            "subsystem[1].R",
            &["positive definite"],
        ),
        field(
            "x0 wrong length",
            known(s1("x0 = [0.1, -0.1]", "x0 = [0.1]")),
            "subsystem[1].x0",
            &["2 entries", "has 1"],
        ),
        field(
            "x0 outside X",
            known(s1("x0 = [0.1, -0.1]", "x0 = [0.1, -1.5]")),
            "subsystem[1].x0",
            &["outside X"],
        ),
        // ---- non-finite numbers
        field(
            "NaN in A",
            known(s1(
                "A = [[1.0, 1.0], [0.0, 1.0]]",
                "A = [[1.0, 1.0], [nan, 1.0]]",
            )),
            "subsystem[1].A[2]",
            &["entry 1", "NaN", "finite"],
        ),
        field(
            "inf in A",
            known(s2(
                "A = [[0.9, 0.2], [0.0, 1.1]]",
                "A = [[0.9, inf], [0.0, 1.1]]",
            )),
            "subsystem[2].A[1]",
            &["entry 2", "inf", "finite"],
        ),
        toml_at(
            "overflowing literal in B",
            known(s1("B = [[0.5], [1.0]]", "B = [[0.5], [1e400]]")),
            "1e400",
            &["invalid floating-point number"],
        ),
        field(
            "NaN in X min",
            known(s1(X1, "X = { min = [-1.0, nan], max = [1.0, 1.0] }")),
            "subsystem[1].X.min",
            &["entry 2", "NaN"],
        ),
        field(
            "inf in X max",
            known(s1(X1, "X = { min = [-1.0, -1.0], max = [inf, 1.0] }")),
            "subsystem[1].X.max",
            &["entry 1", "inf"],
        ),
        field(
            "inf in X H",
            known(x_h(
                "[[1.0, 0.0], [-inf, 0.0], [0.0, 1.0], [0.0, -1.0]]",
                "[1.0, 1.0, 1.0, 1.0]",
            )),
            "subsystem[1].X.H[2]",
            &["-inf", "finite"],
        ),
        field(
            "-inf in X h",
            known(x_h(
                "[[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]",
                "[1.0, 1.0, 1.0, -inf]",
            )),
            "subsystem[1].X.h",
            &["entry 4", "-inf"],
        ),
        field(
            "NaN in x0",
            known(s1("x0 = [0.1, -0.1]", "x0 = [nan, -0.1]")),
            "subsystem[1].x0",
            &["NaN"],
        ),
        field(
            "NaN scalar Q",
            known(s1("Q = 1.0", "Q = nan")),
            "subsystem[1].Q",
            &["^is NaN", "finite"],
        ),
        field(
            "NaN in a coupling",
            known(c1("A = 0.05", "A = nan")),
            "coupling[1].A",
            &["^is NaN", "finite"],
        ),
        field(
            "inf in a coupling matrix",
            known(c2("B = [[0.0], [0.01]]", "B = [[0.0], [inf]]")),
            "coupling[2].B[2]",
            &["inf", "finite"],
        ),
        // ---- deviation sets
        field(
            "E scale above 1",
            known(s1(
                "x0 = [0.1, -0.1]\n",
                "x0 = [0.1, -0.1]\nE = { scale = 1.5 }\n",
            )),
            "subsystem[1].E.scale",
            &["(0, 1]", "1.5"],
        ),
        field(
            "E scale zero",
            known(s1(
                "x0 = [0.1, -0.1]\n",
                "x0 = [0.1, -0.1]\nE = { scale = 0.0 }\n",
            )),
            "subsystem[1].E.scale",
            &["(0, 1]"],
        ),
        field(
            "Eu scale negative",
            known(s2(
                "U = { min = [-1.0], max = [1.0] }\n",
                "U = { min = [-1.0], max = [1.0] }\nEu = { scale = -0.2 }\n",
            )),
            "subsystem[2].Eu.scale",
            &["(0, 1]", "-0.2"],
        ),
        field(
            "E scale NaN",
            known(s1(
                "x0 = [0.1, -0.1]\n",
                "x0 = [0.1, -0.1]\nE = { scale = nan }\n",
            )),
            "subsystem[1].E.scale",
            &["^is NaN"],
        ),
        field(
            "E polytope without the origin",
            known(s1(
                "x0 = [0.1, -0.1]\n",
                "x0 = [0.1, -0.1]\nE = { min = [0.1, 0.1], max = [0.5, 0.5] }\n",
            )),
            "subsystem[1].E",
            &["origin", "interior"],
        ),
        field(
            "E scale and box",
            known(s1(
                "x0 = [0.1, -0.1]\n",
                "x0 = [0.1, -0.1]\nE = { scale = 0.5, min = [-0.1, -0.1], max = [0.1, 0.1] }\n",
            )),
            "subsystem[1].E",
            &["exactly one of", "{scale}"],
        ),
        field(
            "Eu wrong length",
            known(s1(
                "x0 = [0.1, -0.1]\n",
                "x0 = [0.1, -0.1]\nEu = { min = [-0.1, -0.1], max = [0.1, 0.1] }\n",
            )),
            "subsystem[1].Eu.min",
            &["1 entries"],
        ),
        // ---- couplings
        field(
            "coupling to = 0",
            known(c1("to = 1", "to = 0")),
            "coupling[1].to",
            &["out of range 1..=2", "0"],
        ),
        field(
            "coupling to = M+1",
            known(c1("to = 1", "to = 3")),
            "coupling[1].to",
            &["out of range 1..=2", "3"],
        ),
        field(
            "coupling from = 0",
            known(c2("from = 1", "from = 0")),
            "coupling[2].from",
            &["out of range 1..=2"],
        ),
        field(
            "coupling from = M+1",
            known(c2("from = 1", "from = 3")),
            "coupling[2].from",
            &["out of range 1..=2", "3"],
        ),
        field(
            "coupling missing to",
            known(c1("to = 1\n", "")),
            "coupling[1].to",
            &["missing"],
        ),
        field(
            "coupling missing from",
            known(c2("from = 1\n", "")),
            "coupling[2].from",
            &["missing"],
        ),
        field(
            "coupling to == from",
            known(c1("from = 2", "from = 1")),
            "coupling[1]",
            &["different", "to != from"],
        ),
        field(
            "duplicate coupling",
            known(|b| b.couplings.push("to = 1\nfrom = 2\nA = 0.01\n".into())),
            "coupling[3]",
            &["given twice"],
        ),
        field(
            "coupling A wrong shape",
            known(c2("A = [[0.02, 0.0], [0.0, 0.02]]", "A = [[0.02, 0.0]]")),
            "coupling[2].A",
            &["2x2", "1x2"],
        ),
        field(
            "coupling B wrong shape",
            known(c2("B = [[0.0], [0.01]]", "B = [[0.0, 0.0], [0.01, 0.0]]")),
            "coupling[2].B",
            &["2x1", "2x2"],
        ),
        field(
            "coupling scalar A, blocks not square",
            known(|b| {
                b.subsystems[1] = S2_3D.into();
                b.couplings[1] =
                    "to = 2\nfrom = 1\nA = [[0.02, 0.0], [0.0, 0.02], [0.0, 0.0]]\n".into();
            }),
            "coupling[1].A",
            &["scalar", "2x3"],
        ),
        field(
            "coupling scalar B, block not square",
            known(c1("A = 0.05", "B = 0.05")),
            "coupling[1].B",
            &["scalar", "2x1"],
        ),
        field(
            "coupling A and B zero",
            known(c1("A = 0.05", "A = 0.0")),
            "coupling[1]",
            &["both zero"],
        ),
        field(
            "coupling without A and B",
            known(c1("A = 0.05\n", "")),
            "coupling[1]",
            &["both zero"],
        ),
        // ---- topologies (next topology known)
        field(
            "neighbour index out of range",
            known(tail("{ 1 = [2], 2 = [1] }", "{ 1 = [2], 2 = [3] }")),
            "topology[1].neighbors.2",
            &["out of range 1..=2", "3"],
        ),
        field(
            "neighbour index zero",
            known(tail("{ 1 = [2] }", "{ 1 = [0] }")),
            "topology[2].neighbors.1",
            &["out of range"],
        ),
        field(
            "neighbour key out of range",
            known(tail("{ 1 = [2] }", "{ 3 = [1] }")),
            "topology[2].neighbors.3",
            &["out of range 1..=2"],
        ),
        field(
            "self-neighbour",
            known(tail("{ 1 = [2], 2 = [1] }", "{ 1 = [2], 2 = [2] }")),
            "topology[1].neighbors.2",
            &["own neighbour"],
        ),
        field(
            "neighbour without coupling",
            known(|b| {
                b.couplings.remove(1);
            }),
            "topology[1].neighbors.2",
            &["no [[coupling]]", "to = 2, from = 1"],
        ),
        field(
            "duplicate topology name",
            known(tail("name = \"T2\"", "name = \"T1\"")),
            "topology[2].name",
            &["defined twice"],
        ),
        field(
            "bad topology name",
            known(tail("name = \"T2\"", "name = \"T 2\"")),
            "topology[2].name",
            &["not a valid name"],
        ),
        field(
            "missing topology name",
            known(tail("name = \"T2\"\n", "")),
            "topology[2].name",
            &["missing"],
        ),
        field(
            "missing neighbors",
            known(tail("neighbors = { 1 = [2] }\n", "")),
            "topology[2].neighbors",
            &["missing"],
        ),
        field(
            "duplicate neighbour",
            known(tail("{ 1 = [2] }", "{ 1 = [2, 2] }")),
            "topology[2].neighbors.1",
            &["listed twice"],
        ),
        field(
            "topology key not an integer",
            known(tail("{ 1 = [2] }", "{ first = [2] }")),
            "topology[2].neighbors.first",
            &["subsystem indices"],
        ),
        field(
            "topology key given twice",
            known(tail("{ 1 = [2] }", "{ 1 = [2], 01 = [2] }")),
            "topology[2].neighbors.1",
            &["twice"],
        ),
        field(
            "two topologies alike",
            known(tail("{ 1 = [2] }", "{ 1 = [2], 2 = [1] }")),
            "topology[2].neighbors",
            &["same neighbour sets", "\"T1\""],
        ),
        field(
            "no topology (known)",
            known(|b| b.tail.clear()),
            "topology",
            &["no [[topology]]"],
        ),
        // ---- transitions
        field(
            "transition to an unknown topology",
            known(head("[\"T2\", \"T1\"]", "[\"T2\", \"T9\"]")),
            "transitions[2]",
            &["unknown topology", "T9"],
        ),
        field(
            "transition self-loop",
            known(head("[\"T2\", \"T1\"]", "[\"T2\", \"T2\"]")),
            "transitions[2]",
            &["two different topologies"],
        ),
        field(
            "transition with 3 names",
            known(head("[\"T1\", \"T2\"]", "[\"T1\", \"T2\", \"T1\"]")),
            "transitions[1]",
            &["[from, to]", "3 names"],
        ),
        field(
            "transition with 1 name",
            known(head("[\"T1\", \"T2\"]", "[\"T1\"]")),
            "transitions[1]",
            &["1 names"],
        ),
        field(
            "transition given twice",
            known(head("[\"T2\", \"T1\"]", "[\"T1\", \"T2\"]")),
            "transitions[2]",
            &["twice"],
        ),
        field(
            "transitions bad keyword",
            known(head(
                "transitions = [[\"T1\", \"T2\"], [\"T2\", \"T1\"]]",
                "transitions = \"all\"",
            )),
            "transitions",
            &["\"all\"", "\"any\""],
        ),
        field(
            "missing transitions (known)",
            known(head(
                "transitions = [[\"T1\", \"T2\"], [\"T2\", \"T1\"]]\n",
                "",
            )),
            "transitions",
            &["missing"],
        ),
        // ---- unknown next topology
        field(
            "possible_neighbors missing (unknown)",
            unknown(|b| b.tail.clear()),
            "possible_neighbors",
            &["missing", "unknown"],
        ),
        field(
            "topologies listed (unknown)",
            unknown(|b| b.tail += &format!("\n{TOPOLOGIES}")),
            "topology",
            &["do not list them"],
        ),
        field(
            "possible_neighbors given (known)",
            known(|b| b.tail += "\n[possible_neighbors]\n1 = [2]\n2 = [1]\n"),
            "possible_neighbors",
            &["only for next_topology = \"unknown\""],
        ),
        field(
            "possible neighbour out of range",
            unknown(tail("2 = [1]", "2 = [1, 3]")),
            "possible_neighbors.2",
            &["out of range 1..=2"],
        ),
        field(
            "possible self-neighbour",
            unknown(tail("1 = [2]", "1 = [1, 2]")),
            "possible_neighbors.1",
            &["own neighbour"],
        ),
        field(
            "possible neighbour without coupling",
            unknown(|b| {
                b.couplings.remove(0);
            }),
            "possible_neighbors.1",
            &["no [[coupling]]"],
        ),
        field(
            "transition edges (unknown)",
            unknown(|b| b.header += "transitions = [[\"a\", \"b\"]]\n"),
            "transitions",
            &["\"any\""],
        ),
        field(
            "too many topologies",
            all_to_all(8),
            "possible_neighbors",
            &["too many"],
        ),
        // ---- design parameters
        field(
            "deviation_margin above 1",
            known(|b| b.tail += "\n[design]\ndeviation_margin = 1.5\n"),
            "design.deviation_margin",
            &["(0, 1)", "1.5"],
        ),
        field(
            "deviation_margin zero",
            known(|b| b.tail += "\n[design]\ndeviation_margin = 0.0\n"),
            "design.deviation_margin",
            &["(0, 1)"],
        ),
        field(
            "rpi_epsilon NaN",
            known(|b| b.tail += "\n[design]\nrpi_epsilon = nan\n"),
            "design.rpi_epsilon",
            &["(0, 1)", "NaN"],
        ),
        field(
            "rpi_max_terms zero",
            known(|b| b.tail += "\n[design]\nrpi_max_terms = 0\n"),
            "design.rpi_max_terms",
            &["1..=100000", "0"],
        ),
        field(
            "rci_max_iterations negative",
            known(|b| b.tail += "\n[design]\nrci_max_iterations = -1\n"),
            "design.rci_max_iterations",
            &["1..=100000"],
        ),
        field(
            "certify_max_regions negative",
            known(|b| b.tail += "\n[design]\ncertify_max_regions = -3\n"),
            "design.certify_max_regions",
            &["0..=10000000", "-3"],
        ),
        field(
            "lyapunov_slack negative",
            known(|b| b.tail += "\n[design]\nlyapunov_slack = -0.5\n"),
            "design.lyapunov_slack",
            &["[0, 100]", "-0.5"],
        ),
        field(
            "certify_dwell zero",
            known(|b| b.tail += "\n[design]\ncertify_dwell = 0\n"),
            "design.certify_dwell",
            &["1..=1000000000", "0"],
        ),
        // ---- the paper's Example 1 with one thing broken
        field(
            "example1: N < d",
            replaced(EXAMPLE1, "horizon = 5", "horizon = 2"),
            "horizon",
            &["N = 2 < d = 3"],
        ),
        field(
            "example1: x0 outside X",
            replaced(EXAMPLE1, "x0 = [-0.8, -0.9]", "x0 = [-1.8, -0.9]"),
            "subsystem[2].x0",
            &["outside X"],
        ),
        field(
            "example1: unstabilizable S4",
            replaced(EXAMPLE1, "B = [[0.0], [0.7787]]", "B = [[0.0], [0.0]]"),
            "subsystem[4].A",
            &["not stabilizable"],
        ),
        field(
            "example1: coupling to = 5",
            replaced(EXAMPLE1, "to = 4\nfrom = 3", "to = 5\nfrom = 3"),
            "coupling[12].to",
            &["out of range 1..=4", "5"],
        ),
        field(
            "example1: coupling removed",
            replaced(EXAMPLE1, "[[coupling]]\nto = 3\nfrom = 4\nA = 0.1\n", ""),
            "topology[1].neighbors.3",
            &["no [[coupling]] with to = 3, from = 4"],
        ),
        field(
            "example1: self-neighbour",
            replaced(EXAMPLE1, "3 = [4], 4 = [3] }", "3 = [3], 4 = [3] }"),
            "topology[1].neighbors.3",
            &["own neighbour"],
        ),
        field(
            "example1: Table 1 as printed (N3 = {3,4})",
            replaced(
                EXAMPLE1,
                "3 = [2, 4], 4 = [1, 3] }",
                "3 = [3, 4], 4 = [1, 3] }",
            ),
            "topology[2].neighbors.3",
            &["own neighbour"],
        ),
        field(
            "example1: duplicate topology name",
            replaced(EXAMPLE1, "name = \"T3\"", "name = \"T2\""),
            "topology[3].name",
            &["defined twice"],
        ),
        field(
            "example1: transition self-loop",
            replaced(EXAMPLE1, "[\"T3\", \"T1\"]", "[\"T3\", \"T3\"]"),
            "transitions[3]",
            &["two different"],
        ),
        field(
            "example1: transition to T4",
            replaced(EXAMPLE1, "[\"T3\", \"T1\"]", "[\"T3\", \"T4\"]"),
            "transitions[3]",
            &["unknown topology", "T4"],
        ),
        field(
            "example1: next topology unknown",
            replaced(
                EXAMPLE1,
                "next_topology = \"known\"",
                "next_topology = \"unknown\"",
            ),
            "topology",
            &["do not list them"],
        ),
        field(
            "example1: possible_neighbors too",
            format!("{EXAMPLE1}\n[possible_neighbors]\n1 = [2]\n"),
            "possible_neighbors",
            &["only for"],
        ),
        field(
            "example1: X wrong length",
            replaced(
                EXAMPLE1,
                "X = { min = [-1.3, -1.3], max = [1.3, 1.3] }",
                "X = { min = [-1.3], max = [1.3] }",
            ),
            "subsystem[3].X.min",
            &["2 entries"],
        ),
        field(
            "example1: NaN coupling",
            replaced(EXAMPLE1, "A = 0.1\n", "A = nan\n"),
            "coupling[9].A",
            &["NaN"],
        ),
        toml_at(
            "example1: syntax error",
            replaced(EXAMPLE1, "dwell_time = 3", "dwell_time = 3 3"),
            "dwell_time = 3 3",
            &[],
        ),
        // ---- the paper's Examples 2 and 3 with one thing broken
        field(
            "example2: no possible_neighbors",
            replaced(
                EXAMPLE2,
                "[possible_neighbors]\n1 = [2, 3]\n2 = [1, 3, 4]\n3 = [1, 2]\n4 = [1, 3]\n",
                "",
            ),
            "possible_neighbors",
            &["missing"],
        ),
        field(
            "example2: possible neighbour 5",
            replaced(EXAMPLE2, "3 = [1, 2]\n", "3 = [1, 5]\n"),
            "possible_neighbors.3",
            &["out of range 1..=4"],
        ),
        field(
            "example3: transitions edges",
            replaced(
                EXAMPLE3,
                "dwell_time = 3\n",
                "dwell_time = 3\ntransitions = [[\"a\", \"b\"]]\n",
            ),
            "transitions",
            &["\"any\""],
        ),
        // ---- the scripted switching signal `switching` (paper Eqs. 24-25)
        field(
            "switching not a list",
            known(switching("5")),
            "switching",
            &["list of [t, topology name] pairs", "an integer"],
        ),
        field(
            "switching a table",
            known(switching("{ t = 0, mode = \"T1\" }")),
            "switching",
            &["list of [t, topology name] pairs", "a table"],
        ),
        field(
            "switching empty",
            known(switching("[]")),
            "switching",
            &["is empty", "[0, topology name]"],
        ),
        field(
            "switching entry not a list",
            known(switching("[[0, \"T1\"], 3]")),
            "switching[2]",
            &["[t, topology name]", "an integer"],
        ),
        field(
            "switching entry of one item",
            known(switching("[[0, \"T1\"], [3]]")),
            "switching[2]",
            &["[t, topology name]", "has 1 item"],
        ),
        field(
            "switching entry of three items",
            known(switching("[[0, \"T1\", 5]]")),
            "switching[1]",
            &["[t, topology name]", "has 3 items"],
        ),
        field(
            "switching t a string",
            known(switching("[[\"0\", \"T1\"]]")),
            "switching[1]",
            &["must be an integer", "a string"],
        ),
        field(
            "switching t a float",
            known(switching("[[0, \"T1\"], [2.5, \"T2\"]]")),
            "switching[2]",
            &["must be an integer", "a float"],
        ),
        field(
            "switching t negative",
            known(switching("[[-1, \"T1\"]]")),
            "switching[1]",
            &["t = -1", "negative"],
        ),
        field(
            "switching topology a number",
            known(switching("[[0, 1]]")),
            "switching[1]",
            &["must be a name", "an integer"],
        ),
        field(
            "switching unknown topology",
            known(switching("[[0, \"T1\"], [2, \"T9\"]]")),
            "switching[2]",
            &["unknown topology `T9`; the spec has T1, T2"],
        ),
        field(
            "switching first entry after 0",
            known(switching("[[1, \"T1\"], [3, \"T2\"]]")),
            "switching[1]",
            &["first entry must be at t = 0", "at t = 1"],
        ),
        field(
            "switching t repeated",
            known(switching("[[0, \"T1\"], [2, \"T2\"], [2, \"T1\"]]")),
            "switching[3]",
            &["t = 2 does not come after t = 2", "increase strictly"],
        ),
        field(
            "switching t decreasing",
            known(switching("[[0, \"T1\"], [4, \"T2\"], [3, \"T1\"]]")),
            "switching[3]",
            &["t = 3 does not come after t = 4"],
        ),
        field(
            "switching same topology twice",
            known(switching("[[0, \"T1\"], [2, \"T2\"], [4, \"T2\"]]")),
            "switching[3]",
            &["topology `T2` again"],
        ),
        field(
            "switching first segment below dwell time",
            known(switching("[[0, \"T1\"], [1, \"T2\"]]")),
            "switching[1]",
            &[
                "topology `T1` holds for 1 step (t = 0 to 0)",
                "less than the dwell time 2",
                "at t = 2 at the earliest",
            ],
        ),
        field(
            "switching transition not in the base mode graph",
            known(|b| {
                edit(
                    &mut b.header,
                    "[\"T2\", \"T1\"]]",
                    "]\nswitching = [[0, \"T1\"], [2, \"T2\"], [4, \"T1\"]]",
                )
            }),
            "switching[3]",
            &[
                "no transition T2 -> T1 in the mode graph",
                "`T2` has no successor",
            ],
        ),
        field(
            "example1: switching skips T2",
            replaced(EXAMPLE1, "[5, \"T2\"], [10, \"T3\"]]", "[5, \"T3\"]]"),
            "switching[2]",
            &[
                "no transition T1 -> T3 in the mode graph",
                "from `T1` it allows T2",
            ],
        ),
        field(
            "example1: switching back to T1",
            replaced(EXAMPLE1, "[10, \"T3\"]]", "[10, \"T1\"]]"),
            "switching[3]",
            &["no transition T2 -> T1 in the mode graph"],
        ),
        field(
            "example1: switching T2 below dwell time",
            replaced(EXAMPLE1, "[10, \"T3\"]]", "[7, \"T3\"]]"),
            "switching[2]",
            &[
                "topology `T2` holds for 2 steps (t = 5 to 6)",
                "less than the dwell time 3",
            ],
        ),
        field(
            "example1: switching unknown topology",
            replaced(EXAMPLE1, "[10, \"T3\"]]", "[10, \"T4\"]]"),
            "switching[3]",
            &["unknown topology `T4`; the spec has T1, T2, T3"],
        ),
        field(
            "example1: switching at the dwell time is fine, then a repeat",
            replaced(
                EXAMPLE1,
                "[10, \"T3\"]]",
                "[8, \"T3\"], [11, \"T1\"], [14, \"T1\"]]",
            ),
            "switching[5]",
            &["topology `T1` again"],
        ),
        field(
            "example3: switching by a name of Example 1",
            replaced(EXAMPLE3, "[0, \"1:2/2:1/3:4/4:3\"]", "[0, \"T1\"]"),
            "switching[1]",
            &[
                "unknown topology `T1`",
                "2401 topologies",
                "from `1:2/2:1/3:1/4:1` to",
            ],
        ),
        field(
            "example3: switching below dwell time",
            replaced(EXAMPLE3, "[5, \"1:2+3/", "[2, \"1:2+3/"),
            "switching[1]",
            &[
                "topology `1:2/2:1/3:4/4:3` holds for 2 steps",
                "dwell time 3",
            ],
        ),
        field(
            "example3: switching to the same topology",
            replaced(
                EXAMPLE3,
                "[5, \"1:2+3/2:3+4/3:2+4/4:1+3\"]",
                "[5, \"1:2/2:1/3:4/4:3\"]",
            ),
            "switching[2]",
            &["topology `1:2/2:1/3:4/4:3` again"],
        ),
        field(
            "unknown next topology: switching to a topology not possible",
            unknown(switching("[[0, \"1:2/2:1\"], [3, \"1:-/2:1\"]]")),
            "switching[2]",
            &["unknown topology `1:-/2:1`; the spec has 1:2/2:1"],
        ),
    ]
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
