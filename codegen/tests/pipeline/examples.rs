use super::*;

// ---------------------------------------------------------------------------
// 1. The paper's examples
// ---------------------------------------------------------------------------

#[test]
fn example1_designs_with_one_mode_per_neighbour_set() {
    let Verified {
        design: d, checks, ..
    } = example(1);
    assert_all_passed("example 1", checks);
    assert_eq!(d.spec.topologies.len(), 3);
    // Table 1 (N3 of T2 read as {2,4}): subsystem -> its neighbour sets in T1, T2, T3
    let table: [[&[usize]; 3]; 4] = [
        [&[2], &[2, 3], &[4]],
        [&[1], &[3, 4], &[4]],
        [&[4], &[2, 4], &[2]],
        [&[3], &[1, 3], &[1]],
    ];
    for (i, sets) in table.iter().enumerate() {
        let expected: Vec<Vec<usize>> = sets
            .iter()
            .map(|s| s.iter().map(|j| j - 1).collect())
            .collect();
        // one tube per subsystem, covering every possible neighbour (the union
        // of its neighbour sets), so that it survives every switch
        let mut union: Vec<usize> = expected.iter().flatten().copied().collect();
        union.sort();
        union.dedup();
        assert_modes(d, i, &expected, |_| union.clone());
        // in the order of first appearance, as the design names them
        let names: Vec<&str> = d.subsystems[i]
            .modes
            .iter()
            .map(|m| m.name.as_str())
            .collect();
        let want: Vec<String> = expected.iter().map(|s| mode_name(s)).collect();
        assert_eq!(names, want, "subsystem {}", i + 1);
        // T1 -> T2 -> T3 -> T1 gives the local cycle 0 -> 1 -> 2 -> 0
        assert_eq!(d.subsystems[i].transitions, vec![(0, 1), (1, 2), (2, 0)]);
    }
    assert_eq!(d.subsystems[0].modes[1].name, "{2,3}");
    assert!(
        d.centralized.is_ok(),
        "CSwMPC: {:?}",
        d.centralized.as_ref().err()
    );
    assert!(
        d.decentralized.is_ok(),
        "DeSwMPC: {:?}",
        d.decentralized.as_ref().err()
    );
}

#[test]
fn example2_designs_with_every_subset_of_the_possible_neighbours() {
    let Verified {
        design: d, checks, ..
    } = example(2);
    assert_all_passed("example 2", checks);
    let possible = [vec![1, 2], vec![0, 2, 3], vec![0, 1], vec![0, 2]];
    assert_eq!(d.spec.possible_neighbors, possible);
    assert_eq!(d.spec.topologies.len(), 3 * 7 * 3 * 3);
    for (i, p) in possible.iter().enumerate() {
        assert_modes(d, i, &nonempty_subsets(p), |_| p.clone());
    }
    assert_eq!(d.subsystems[1].modes.len(), 7);
    let c = d
        .centralized
        .as_ref()
        .expect_err("CSwMPC needs the next topology known");
    assert!(c.to_string().contains("next topology"), "{c}");
    assert!(
        d.decentralized.is_ok(),
        "DeSwMPC: {:?}",
        d.decentralized.as_ref().err()
    );
}

#[test]
fn example3_designs_and_deswmpc_is_infeasible() {
    let Verified {
        design: d, checks, ..
    } = example(3);
    assert_all_passed("example 3", checks);
    assert_eq!(d.spec.topologies.len(), 7usize.pow(4));
    for i in 0..4 {
        let p: Vec<usize> = (0..4).filter(|&j| j != i).collect();
        assert_eq!(d.spec.possible_neighbors[i], p);
        assert_eq!(d.subsystems[i].modes.len(), 7);
        assert_modes(d, i, &nonempty_subsets(&p), |_| p.clone());
    }
    let c = d
        .centralized
        .as_ref()
        .expect_err("CSwMPC needs the next topology known");
    assert!(c.to_string().contains("next topology"), "{c}");
    // the paper: DeSwMPC "can not find any feasible control actions on Example 3"
    let e = d
        .decentralized
        .as_ref()
        .expect_err("DeSwMPC must be infeasible on Example 3");
    let (sub, set) = infeasible_parts(e);
    assert!(sub.is_some_and(|s| (1..=4).contains(&s)), "{e}");
    assert!(!set.is_empty(), "{e:?}");
    let text = e.to_string();
    assert!(
        text.contains(&format!("subsystem {}", sub.unwrap_or(0)))
            && text.contains(&format!("set {set}:")),
        "{text}"
    );
}
