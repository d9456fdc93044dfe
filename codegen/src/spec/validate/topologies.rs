//! The topologies of a spec: listed (`[[topology]]`, next topology known) or every
//! combination of `possible_neighbors` (unknown), the mode graph, and the
//! scripted switching signal.

use super::{Checker, R};
use crate::spec::raw::*;
use crate::spec::*;

impl Checker<'_> {
    /// With an unknown next topology: every combination of
    /// `possible_neighbors` (at most a million), and the mode graph "any".
    pub(super) fn unknown_topologies(
        &self,
        raw: &RawSpec,
        subsystems: &[Subsystem],
        couplings: &[Coupling],
    ) -> R<(Vec<Topology>, Transitions)> {
        if !raw.topology.is_empty() {
            return self.err("topology", "with next_topology = \"unknown\" the topologies are every combination of `possible_neighbors`; do not list them");
        }
        let possible = match &raw.possible_neighbors {
            Some(p) => self.neighbour_map("possible_neighbors", p, subsystems, couplings)?,
            None => {
                return self.err(
                    "possible_neighbors",
                    "missing (needed for next_topology = \"unknown\")",
                )
            }
        };
        // count before listing: the count grows as a product of powers of 2
        let count = topology_count(&possible);
        if count > 1_000_000 {
            return self.err(
                "possible_neighbors",
                format!("{count} topologies: too many to design (at most 1000000)"),
            );
        }
        let tops = enumerate_topologies(&possible);
        let tr = match &raw.transitions {
            None => Transitions::Any,
            Some(RawTransitions::Keyword(k)) if k == "any" => Transitions::Any,
            Some(_) => {
                return self.err(
                    "transitions",
                    "with an unknown next topology the mode graph must be \"any\"",
                )
            }
        };
        Ok((tops, tr))
    }

    /// The scripted switching signal `switching = [[t, "name"], ...]`: its shape
    /// here, its admissibility by [`Spec::check_schedule`].
    pub(super) fn switching(&self, v: &toml::Value, spec: &Spec) -> R<Vec<(usize, usize)>> {
        let Some(entries) = v.as_array() else {
            return self.err(
                "switching",
                format!(
                    "must be a list of [t, topology name] pairs, is {}",
                    a_type(v)
                ),
            );
        };
        if entries.is_empty() {
            return self.err(
                "switching",
                "is empty: give at least [0, topology name], the topology in force from the start",
            );
        }
        let mut out = Vec::with_capacity(entries.len());
        for (k, e) in entries.iter().enumerate() {
            let f = format!("switching[{}]", k + 1);
            let pair = match e.as_array() {
                Some(p) if p.len() == 2 => p,
                Some(p) => {
                    return self.err(
                        f,
                        format!(
                            "an entry is [t, topology name], this one has {} item{}",
                            p.len(),
                            if p.len() == 1 { "" } else { "s" }
                        ),
                    )
                }
                None => {
                    return self.err(
                        f,
                        format!("an entry is [t, topology name], this one is {}", a_type(e)),
                    )
                }
            };
            let t = match &pair[0] {
                toml::Value::Integer(t) if *t >= 0 => *t as usize,
                toml::Value::Integer(t) => {
                    return self.err(f, format!("the step t = {t} is negative"))
                }
                other => {
                    return self.err(
                        f,
                        format!(
                            "the step t (first item) must be an integer, is {}",
                            a_type(other)
                        ),
                    )
                }
            };
            let name = match &pair[1] {
                toml::Value::String(n) => n,
                other => {
                    return self.err(
                        f,
                        format!(
                            "the topology (second item) must be a name (a string), is {}",
                            a_type(other)
                        ),
                    )
                }
            };
            let Some(top) = spec.topology_index(name) else {
                return self.err(
                    f,
                    format!("unknown topology `{name}`; {}", spec.topology_names_hint()),
                );
            };
            out.push((t, top));
        }
        if let Err(e) = spec.check_schedule(&out) {
            return self.err(format!("switching[{}]", e.index + 1), e.message);
        }
        Ok(out)
    }

    pub(super) fn known_topologies(
        &self,
        raw: &RawSpec,
        subs: &[Subsystem],
        couplings: &[Coupling],
    ) -> R<(Vec<Topology>, Transitions)> {
        if raw.topology.is_empty() {
            return self.err("topology", "no [[topology]] is given");
        }
        let mut tops: Vec<Topology> = Vec::new();
        for (k, t) in raw.topology.iter().enumerate() {
            let f = format!("topology[{}]", k + 1);
            let name = match &t.name {
                Some(n) if valid_name(n) => n.clone(),
                Some(n) => {
                    return self.err(
                        format!("{f}.name"),
                        format!("{n:?} is not a valid name (letters, digits, and _-.:+/ only)"),
                    )
                }
                None => return self.err(format!("{f}.name"), "missing"),
            };
            if tops.iter().any(|o| o.name == name) {
                return self.err(
                    format!("{f}.name"),
                    format!("topology {name:?} is defined twice"),
                );
            }
            let neighbors = match &t.neighbors {
                Some(map) => self.neighbour_map(&format!("{f}.neighbors"), map, subs, couplings)?,
                None => return self.err(format!("{f}.neighbors"), "missing"),
            };
            if let Some(o) = tops.iter().find(|o| o.neighbors == neighbors) {
                return self.err(
                    format!("{f}.neighbors"),
                    format!("same neighbour sets as topology {:?}", o.name),
                );
            }
            tops.push(Topology { name, neighbors });
        }
        let tr = match &raw.transitions {
            None => {
                return self.err(
                    "transitions",
                    "missing (a list of [from, to] topology names, or \"any\")",
                )
            }
            Some(RawTransitions::Keyword(k)) if k == "any" => Transitions::Any,
            Some(RawTransitions::Keyword(k)) => {
                return self.err("transitions", format!("{k:?}: the only keyword is \"any\""))
            }
            Some(RawTransitions::Edges(edges)) => {
                let mut out = Vec::new();
                for (k, e) in edges.iter().enumerate() {
                    let f = format!("transitions[{}]", k + 1);
                    if e.len() != 2 {
                        return self.err(
                            f,
                            format!("an edge is [from, to], this one has {} names", e.len()),
                        );
                    }
                    let idx = |n: &String| tops.iter().position(|t| &t.name == n);
                    let (Some(a), Some(b)) = (idx(&e[0]), idx(&e[1])) else {
                        let bad = if idx(&e[0]).is_none() { &e[0] } else { &e[1] };
                        return self.err(f, format!("unknown topology {bad:?}"));
                    };
                    if a == b {
                        return self.err(f, "an edge must join two different topologies");
                    }
                    if out.contains(&(a, b)) {
                        return self.err(f, "edge given twice");
                    }
                    out.push((a, b));
                }
                Transitions::Edges(out)
            }
        };
        Ok((tops, tr))
    }
}

/// "an integer", "a string", ...: the kind of a TOML value, for messages.
pub(super) fn a_type(v: &toml::Value) -> String {
    let t = v.type_str();
    let article = if t.starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an"
    } else {
        "a"
    };
    format!("{article} {t}")
}

pub(super) fn valid_name(n: &str) -> bool {
    !n.is_empty()
        && n.chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-.:+/".contains(c))
}

/// How many topologies [`enumerate_topologies`] gives (saturating), without listing them.
pub fn topology_count(possible: &[Vec<usize>]) -> u128 {
    possible
        .iter()
        .map(|p| (1u128 << p.len().min(127)) - 1)
        .fold(1, |acc, k| acc.saturating_mul(k.max(1)))
}

/// Every topology that the possible neighbour sets allow: for each subsystem with
/// possible neighbours, any non-empty subset of them (Examples 2 and 3). Names are
/// systematic: `1:2+3/2:1/3:1+2/4:3` lists each subsystem's neighbours (1-based);
/// a subsystem without neighbours is written `i:-`.
pub fn enumerate_topologies(possible: &[Vec<usize>]) -> Vec<Topology> {
    let mut choices: Vec<Vec<Vec<usize>>> = Vec::new();
    for p in possible {
        if p.is_empty() {
            choices.push(vec![Vec::new()]);
            continue;
        }
        let mut subsets = Vec::new();
        for mask in 1u64..(1u64 << p.len()) {
            subsets.push(
                (0..p.len())
                    .filter(|k| mask >> k & 1 == 1)
                    .map(|k| p[k])
                    .collect(),
            );
        }
        choices.push(subsets);
    }
    let mut out = Vec::new();
    let mut idx = vec![0usize; possible.len()];
    loop {
        let neighbors: Vec<Vec<usize>> = idx
            .iter()
            .enumerate()
            .map(|(i, &k)| choices[i][k].clone())
            .collect();
        out.push(Topology {
            name: topology_name(&neighbors),
            neighbors,
        });
        // odometer over the choices, last subsystem fastest
        let mut i = possible.len();
        loop {
            if i == 0 {
                return out;
            }
            i -= 1;
            idx[i] += 1;
            if idx[i] < choices[i].len() {
                break;
            }
            idx[i] = 0;
        }
    }
}

/// The systematic name of a topology (see [`enumerate_topologies`]).
pub fn topology_name(neighbors: &[Vec<usize>]) -> String {
    neighbors
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let list = if n.is_empty() {
                "-".to_string()
            } else {
                n.iter()
                    .map(|j| (j + 1).to_string())
                    .collect::<Vec<_>>()
                    .join("+")
            };
            format!("{}:{}", i + 1, list)
        })
        .collect::<Vec<_>>()
        .join("/")
}
