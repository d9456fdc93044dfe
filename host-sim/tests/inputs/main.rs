//! The simulator's inputs: switching signals (scripted, from CSV, random) and
//! initial states. Good files read back what they say; each bad file is refused
//! with an error naming the file, the line and the field; random signals are
//! admissible by `Spec::check_schedule` and the same for the same seed.

use dswmpc_codegen::spec::generate::ring_spec;
use dswmpc_codegen::spec::{parse_spec, Spec};
use dswmpc_sim::inputs::{parse_x0, read_x0, InputError};
use dswmpc_sim::signal::Signal;
use proptest::prelude::*;
use proptest::test_runner::{Config as ProptestConfig, RngSeed};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

mod initial_states;
mod random_signals;
mod signals;

use signals::*;

const EXAMPLES: [&str; 3] = [
    include_str!("../../../examples/paper/example1.toml"),
    include_str!("../../../examples/paper/example2.toml"),
    include_str!("../../../examples/paper/example3.toml"),
];

/// The paper's examples, parsed once.
fn example(n: usize) -> &'static Spec {
    static CACHE: [OnceLock<Spec>; 3] = [const { OnceLock::new() }; 3];
    CACHE[n - 1].get_or_init(|| {
        parse_spec(EXAMPLES[n - 1], &format!("example{n}.toml")).expect("paper spec parses")
    })
}

/// Ring plants of 3..=12 subsystems, parsed once.
fn ring(m: usize) -> &'static Spec {
    static CACHE: OnceLock<Vec<Spec>> = OnceLock::new();
    &CACHE.get_or_init(|| {
        (3..=12)
            .map(|m| parse_spec(&ring_spec(m), &format!("ring-{m}.toml")).expect("ring parses"))
            .collect()
    })[m - 3]
}

/// A plant of a 2-state and a 3-state subsystem, three topologies in a line
/// A <-> B <-> C (C has no successor but B), dwell time 2; subsystem 2 has a
/// general (non-box) X.
const MIXED: &str = r#"
name = "mixed"
next_topology = "known"
horizon = 3
dwell_time = 2
transitions = [["A", "B"], ["B", "A"], ["B", "C"], ["C", "B"]]

[[subsystem]]
name = "left"
A = [[1.0, 1.0], [0.0, 1.0]]
B = [[0.5], [1.0]]
X = { min = [-1.0, -2.0], max = [1.0, 2.0] }
U = { min = [-1.0], max = [1.0] }

[[subsystem]]
name = "right"
A = [[0.5, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 0.5]]
B = [[1.0], [0.0], [0.0]]
X = { H = [[1.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]], h = [1.0, 1.0, 1.0, 1.0, 3.0, 3.0] }
U = { min = [-1.0], max = [1.0] }

[[coupling]]
to = 1
from = 2
A = [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0]]

[[coupling]]
to = 2
from = 1
A = [[0.01, 0.0], [0.0, 0.01], [0.0, 0.0]]

[[topology]]
name = "A"
neighbors = { 1 = [2], 2 = [1] }

[[topology]]
name = "B"
neighbors = { 1 = [2] }

[[topology]]
name = "C"
neighbors = { 2 = [1] }
"#;

fn mixed() -> &'static Spec {
    static S: OnceLock<Spec> = OnceLock::new();
    S.get_or_init(|| parse_spec(MIXED, "mixed.toml").expect("mixed spec parses"))
}

/// A fresh directory for one test's files.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("inputs")
        .join(name);
    if dir.exists() {
        std::fs::remove_dir_all(&dir).unwrap();
    }
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}
