//! Generated large-scale plants for scale tests and benchmarks.

use std::fmt::Write;

/// A ring of `m` two-state, one-input subsystems. Subsystem i couples to its left
/// neighbour i-1 in topology "left" and to its right neighbour i+1 in topology
/// "right"; the mode graph is left <-> right, the next topology is known. The local
/// dynamics vary deterministically around an unstable oscillator so subsystems
/// differ. Returns the spec as TOML text.
pub fn ring_spec(m: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Generated: ring of {m} subsystems with two topology modes."
    );
    let _ = writeln!(s, "name = \"ring-{m}\"");
    let _ = writeln!(s, "horizon = 5\ndwell_time = 3\nnext_topology = \"known\"");
    let _ = writeln!(
        s,
        "transitions = [[\"left\", \"right\"], [\"right\", \"left\"]]\n"
    );
    for i in 0..m {
        let v = (i % 7) as f64 / 7.0;
        let _ = writeln!(s, "[[subsystem]]");
        let _ = writeln!(
            s,
            "A = [[1.0, {:.3}], [{:.3}, 1.0]]",
            0.4 + 0.3 * v,
            -0.1 + 0.05 * v
        );
        let _ = writeln!(s, "B = [[0.5], [1.0]]");
        let _ = writeln!(s, "X = {{ min = [-1.0, -1.0], max = [1.0, 1.0] }}");
        let _ = writeln!(s, "U = {{ min = [-0.8], max = [0.8] }}");
        let x0 = 0.3 * (((i * 37) % 11) as f64 / 11.0 - 0.5);
        let _ = writeln!(s, "x0 = [{:.3}, {:.3}]\n", x0, -x0);
    }
    for i in 0..m {
        for j in [(i + m - 1) % m, (i + 1) % m] {
            if j == i {
                continue;
            }
            let _ = writeln!(
                s,
                "[[coupling]]\nto = {}\nfrom = {}\nA = 0.04\n",
                i + 1,
                j + 1
            );
        }
    }
    for (name, step) in [("left", m - 1), ("right", 1)] {
        let _ = writeln!(s, "[[topology]]\nname = \"{name}\"");
        let entries: Vec<String> = (0..m)
            .map(|i| format!("{} = [{}]", i + 1, (i + step) % m + 1))
            .collect();
        let _ = writeln!(s, "neighbors = {{ {} }}\n", entries.join(", "));
    }
    s
}
