//! Cases: design parameters, the paper's examples broken, the scripted switching signal.

use super::*;

/// The cases of design parameters.
pub(super) fn design_parameters() -> Vec<Case> {
    vec![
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
    ]
}

/// The cases of the paper's Example 1 with one thing broken.
pub(super) fn example1_broken() -> Vec<Case> {
    vec![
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
    ]
}

/// The cases of the paper's Examples 2 and 3 with one thing broken.
pub(super) fn examples23_broken() -> Vec<Case> {
    vec![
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
    ]
}

/// The cases of the scripted switching signal `switching` (paper Eqs. 24-25) (1 of 2).
pub(super) fn switching_signal_1() -> Vec<Case> {
    vec![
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
    ]
}

/// The cases of the scripted switching signal `switching` (paper Eqs. 24-25) (2 of 2).
pub(super) fn switching_signal_2() -> Vec<Case> {
    vec![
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
