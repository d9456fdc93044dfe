//! Cases: the TOML layer, the header, and the subsystems (dynamics, sets, weights, x0).

use super::*;

/// The cases of the TOML layer: no field, the line or the key in the message.
pub(super) fn toml_layer() -> Vec<Case> {
    vec![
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
    ]
}

/// The cases of header.
pub(super) fn header() -> Vec<Case> {
    vec![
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
    ]
}

/// The cases of subsystems: dynamics.
pub(super) fn dynamics() -> Vec<Case> {
    vec![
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
    ]
}

/// The cases of subsystems: constraint sets (1 of 2).
pub(super) fn constraint_sets_1() -> Vec<Case> {
    vec![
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
    ]
}

/// The cases of subsystems: constraint sets (2 of 2).
pub(super) fn constraint_sets_2() -> Vec<Case> {
    vec![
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
    ]
}

/// The cases of subsystems: weights and initial state.
pub(super) fn weights_and_x0() -> Vec<Case> {
    vec![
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
    ]
}
