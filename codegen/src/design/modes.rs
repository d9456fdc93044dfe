//! Local modes: the distinct neighbour sets each subsystem takes over the
//! topologies, and the local mode graph induced by the topology graph.

use crate::spec::{Spec, Transitions};

#[derive(Debug, Clone)]
pub struct LocalModes {
    /// Per subsystem: the distinct neighbour sets, in order of first appearance.
    pub sets: Vec<Vec<Vec<usize>>>,
    /// Per subsystem: the local mode of each topology.
    pub of_topology: Vec<Vec<usize>>,
    /// Per subsystem: local transitions (from, to), from != to.
    pub transitions: Vec<Vec<(usize, usize)>>,
}

/// Name of a local mode: its neighbour set, 1-based, as `{2,3}`.
pub fn mode_name(set: &[usize]) -> String {
    format!(
        "{{{}}}",
        set.iter()
            .map(|j| (j + 1).to_string())
            .collect::<Vec<_>>()
            .join(",")
    )
}

/// The neighbours whose deviations the DSwMPC tube of subsystem i covers, in
/// every local mode: all its possible neighbours. One tube per subsystem makes
/// the tube constraint (35c) survive a topology switch: the error x - x^ of the
/// old mode m lies in F Z + W^m, inside F Z + W = Z, the tube of the new mode.
/// Per-mode tubes (each covering only its own neighbours, the paper's
/// Z_i^sigma of Example 1) break this on Example 1: F Z^m + W^m is not inside
/// Z^m' on 6 of its 12 local transitions (by up to 0.59 in support), and
/// `verify` checks the condition on every transition.
pub fn tube_cover(spec: &Spec, i: usize) -> Vec<usize> {
    spec.possible_neighbors[i].clone()
}

/// The neighbours whose whole constraint sets the DeSwMPC baseline's
/// disturbance covers in a local mode: the mode's own neighbours if the next
/// topology is known, every possible neighbour otherwise (the baseline as the
/// paper runs it; its tubes are per mode, and not switch-safe in general).
pub fn baseline_cover(spec: &Spec, i: usize, set: &[usize]) -> Vec<usize> {
    if spec.next_known {
        set.to_vec()
    } else {
        spec.possible_neighbors[i].clone()
    }
}

pub fn local_modes(spec: &Spec) -> LocalModes {
    let m = spec.subsystems.len();
    let mut sets = vec![Vec::<Vec<usize>>::new(); m];
    let mut of_topology = vec![Vec::new(); m];
    for t in &spec.topologies {
        for i in 0..m {
            let n = &t.neighbors[i];
            let k = match sets[i].iter().position(|s| s == n) {
                Some(k) => k,
                None => {
                    sets[i].push(n.clone());
                    sets[i].len() - 1
                }
            };
            of_topology[i].push(k);
        }
    }
    let mut transitions = vec![Vec::new(); m];
    for i in 0..m {
        let nm = sets[i].len();
        match &spec.transitions {
            // any topology may follow any other: every pair of local modes is reachable
            // when the topology set is a full product (unknown next topology)
            Transitions::Any => {
                for a in 0..nm {
                    for b in 0..nm {
                        if a != b {
                            transitions[i].push((a, b));
                        }
                    }
                }
            }
            Transitions::Edges(edges) => {
                for &(s, t) in edges {
                    let (a, b) = (of_topology[i][s], of_topology[i][t]);
                    if a != b && !transitions[i].contains(&(a, b)) {
                        transitions[i].push((a, b));
                    }
                }
            }
        }
        transitions[i].sort();
    }
    LocalModes {
        sets,
        of_topology,
        transitions,
    }
}
