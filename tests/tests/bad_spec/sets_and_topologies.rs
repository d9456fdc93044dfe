//! Cases: non-finite numbers, deviation sets, couplings, topologies and transitions.

use super::*;

/// The cases of non-finite numbers.
pub(super) fn non_finite() -> Vec<Case> {
    vec![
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
    ]
}

/// The cases of deviation sets.
pub(super) fn deviation_sets() -> Vec<Case> {
    vec![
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
    ]
}

/// The cases of couplings.
pub(super) fn couplings() -> Vec<Case> {
    vec![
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
    ]
}

/// The cases of topologies (next topology known).
pub(super) fn topologies() -> Vec<Case> {
    vec![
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
    ]
}

/// The cases of transitions.
pub(super) fn transitions() -> Vec<Case> {
    vec![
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
    ]
}

/// The cases of unknown next topology.
pub(super) fn unknown_next() -> Vec<Case> {
    vec![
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
    ]
}
