//! A plant that exceeds the host capacities of the controller that samples the
//! QP iteration bound (`lower::HOST_CAPACITY`) is a hard error naming the
//! subsystem, the capacity and its limit, not a silent default bound.

use dswmpc_codegen::design::NoProgress;
use dswmpc_codegen::error::Capacity;
use dswmpc_codegen::lower::HOST_CAPACITY;
use dswmpc_codegen::spec::parse_spec;
use dswmpc_codegen::{design_and_verify, DesignError};
use std::fmt::Write;

/// A star of `leaves` + 1 scalar subsystems: subsystem 1 (the hub) has every
/// leaf as a neighbour in the one topology, the leaves have none. Scalar
/// states keep every set one-dimensional, so the design is quick; the CSwMPC
/// is left out by its size limit.
fn star_spec(leaves: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "name = \"star-{leaves}\"");
    let _ = writeln!(
        s,
        "horizon = 3\ndwell_time = 1\nnext_topology = \"known\"\ntransitions = \"any\"\n"
    );
    let _ = writeln!(s, "[design]\ncentralized_max_states = 1\n");
    for i in 0..=leaves {
        let _ = writeln!(s, "[[subsystem]]");
        let _ = writeln!(s, "A = [[{:.2}]]", 0.9 + 0.01 * i as f64);
        let _ = writeln!(s, "B = [[1.0]]");
        let _ = writeln!(s, "X = {{ min = [-1.0], max = [1.0] }}");
        let _ = writeln!(s, "U = {{ min = [-1.0], max = [1.0] }}\n");
    }
    for j in 2..=leaves + 1 {
        let _ = writeln!(s, "[[coupling]]\nto = 1\nfrom = {j}\nA = 0.001\n");
    }
    let leaf_list: Vec<String> = (2..=leaves + 1).map(|j| j.to_string()).collect();
    let mut entries = vec![format!("1 = [{}]", leaf_list.join(", "))];
    entries.extend((2..=leaves + 1).map(|j| format!("{j} = []")));
    let _ = writeln!(
        s,
        "[[topology]]\nname = \"star\"\nneighbors = {{ {} }}",
        entries.join(", ")
    );
    s
}

#[test]
fn more_potential_neighbours_than_the_host_capacity_is_an_error() {
    let leaves = HOST_CAPACITY.nb + 1;
    let spec = parse_spec(&star_spec(leaves), "star.toml").expect("the star spec parses");
    let err = design_and_verify(&spec, &NoProgress)
        .expect_err("a plant over the host capacity must not get a bound");
    match &err {
        DesignError::Capacity {
            subsystem,
            tables,
            capacity,
            need,
            limit,
        } => {
            assert_eq!(*subsystem, Some(1), "{err}");
            assert_eq!(*tables, None, "{err}");
            assert_eq!(*capacity, Capacity::Neighbours, "{err}");
            assert_eq!((*need, *limit), (leaves, HOST_CAPACITY.nb), "{err}");
        }
        other => panic!("expected a capacity error, got {other}"),
    }
    let text = err.to_string();
    for part in ["subsystem 1", "neighbours", "= 13", "limit 12"] {
        assert!(text.contains(part), "{text:?} lacks {part:?}");
    }
    assert_eq!(err.exit_code(), 3);
}
