//! From the TOML layer to a checked [`Spec`]: every rule a spec must obey, each
//! failure named by file and field.

use super::raw::*;
use super::*;
use std::collections::BTreeSet;

/// Read and validate a spec file.
pub fn read_spec(path: &std::path::Path) -> Result<Spec, SpecError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| SpecError {
        file: file.clone(),
        field: String::new(),
        message: format!("cannot read the file: {e}"),
    })?;
    parse_spec(&text, &file)
}

/// Validate spec text; `file` names it in messages.
pub fn parse_spec(text: &str, file: &str) -> Result<Spec, SpecError> {
    let raw: RawSpec = toml::from_str(text).map_err(|e| SpecError {
        file: file.to_string(),
        field: String::new(),
        message: format!("not a valid spec: {}", e.to_string().trim_end()),
    })?;
    Checker { file }.spec(raw)
}

struct Checker<'a> {
    file: &'a str,
}

type R<T> = Result<T, SpecError>;

impl Checker<'_> {
    fn err<T>(&self, field: impl Into<String>, message: impl Into<String>) -> R<T> {
        Err(SpecError {
            file: self.file.to_string(),
            field: field.into(),
            message: message.into(),
        })
    }

    fn finite(&self, field: &str, v: &[f64]) -> R<()> {
        if let Some(k) = v.iter().position(|x| !x.is_finite()) {
            // a scalar (Q = nan, E.scale = inf) has no "entry 1"
            let which = if v.len() == 1 {
                String::new()
            } else {
                format!("entry {} ", k + 1)
            };
            return self.err(
                field,
                format!("{which}is {} (numbers must be finite)", v[k]),
            );
        }
        Ok(())
    }

    fn matrix(&self, field: &str, rows: &[Vec<f64>]) -> R<DMatrix<f64>> {
        if rows.is_empty() || rows[0].is_empty() {
            return self.err(field, "matrix is empty");
        }
        let n = rows[0].len();
        for (i, r) in rows.iter().enumerate() {
            if r.len() != n {
                return self.err(
                    field,
                    format!("row {} has {} entries, row 1 has {}", i + 1, r.len(), n),
                );
            }
            self.finite(&format!("{field}[{}]", i + 1), r)?;
        }
        Ok(DMatrix::from_fn(rows.len(), n, |i, j| rows[i][j]))
    }

    fn matrix_or_scalar(
        &self,
        field: &str,
        v: &MatrixOrScalar,
        rows: usize,
        cols: usize,
    ) -> R<DMatrix<f64>> {
        match v {
            MatrixOrScalar::Scalar(s) => {
                self.finite(field, &[*s])?;
                if rows != cols {
                    return self.err(
                        field,
                        format!("a scalar means scalar times identity, but this matrix must be {rows}x{cols}"),
                    );
                }
                Ok(DMatrix::identity(rows, cols) * *s)
            }
            MatrixOrScalar::Matrix(m) => {
                let m = self.matrix(field, m)?;
                if m.nrows() != rows || m.ncols() != cols {
                    return self.err(
                        field,
                        format!("must be {rows}x{cols}, is {}x{}", m.nrows(), m.ncols()),
                    );
                }
                Ok(m)
            }
        }
    }

    fn vector(&self, field: &str, v: &[f64], n: usize) -> R<DVector<f64>> {
        if v.len() != n {
            return self.err(field, format!("must have {n} entries, has {}", v.len()));
        }
        self.finite(field, v)?;
        Ok(DVector::from_column_slice(v))
    }

    /// A constraint set: bounded, with the origin in its interior (the paper's
    /// sets are convex neighbourhoods of the origin).
    fn set(&self, field: &str, raw: &RawSet, n: usize, allow_scale: bool) -> R<Polytope> {
        let p = match (raw, allow_scale) {
            (
                RawSet {
                    min: Some(lo),
                    max: Some(hi),
                    h_mat: None,
                    h: None,
                    scale: None,
                },
                _,
            ) => {
                let lo = self.vector(&format!("{field}.min"), lo, n)?;
                let hi = self.vector(&format!("{field}.max"), hi, n)?;
                for k in 0..n {
                    if lo[k] >= hi[k] {
                        return self.err(
                            field,
                            format!("min[{0}] = {1} is not below max[{0}] = {2}: the set is empty or flat", k + 1, lo[k], hi[k]),
                        );
                    }
                    if !(lo[k] < 0.0 && 0.0 < hi[k]) {
                        return self.err(
                            field,
                            format!("the origin must be in the interior of the set, but min[{0}] = {1}, max[{0}] = {2}", k + 1, lo[k] + 0.0, hi[k] + 0.0),
                        );
                    }
                }
                Polytope::from_box(lo.as_slice(), hi.as_slice())
            }
            (
                RawSet {
                    min: None,
                    max: None,
                    h_mat: Some(hm),
                    h: Some(h),
                    scale: None,
                },
                _,
            ) => {
                let hm = self.matrix(&format!("{field}.H"), hm)?;
                if hm.ncols() != n {
                    return self.err(
                        format!("{field}.H"),
                        format!("must have {n} columns (the dimension), has {}", hm.ncols()),
                    );
                }
                let h = self.vector(&format!("{field}.h"), h, hm.nrows())?;
                Polytope::new(hm, h)
            }
            _ => {
                let forms = if allow_scale {
                    "`{min, max}`, `{H, h}` or `{scale}`"
                } else {
                    "`{min, max}` or `{H, h}`"
                };
                return self.err(field, format!("give the set as exactly one of {forms}"));
            }
        };
        if p.is_empty() {
            return self.err(field, "the set is empty");
        }
        if !p.is_bounded() {
            return self.err(field, "the set is unbounded");
        }
        if let Some(k) = p.h.iter().position(|&v| v <= 0.0) {
            return self.err(
                field,
                format!(
                    "the origin must be in the interior of the set, but row {} has h = {}",
                    k + 1,
                    p.h[k] + 0.0
                ),
            );
        }
        Ok(p)
    }

    fn deviation(&self, field: &str, raw: &Option<RawSet>, n: usize) -> R<DeviationChoice> {
        match raw {
            None => Ok(DeviationChoice::Auto),
            Some(RawSet {
                scale: Some(s),
                min: None,
                max: None,
                h_mat: None,
                h: None,
            }) => {
                self.finite(&format!("{field}.scale"), &[*s])?;
                if !(*s > 0.0 && *s <= 1.0) {
                    return self.err(
                        format!("{field}.scale"),
                        format!("must be in (0, 1], is {s}"),
                    );
                }
                Ok(DeviationChoice::Scale(*s))
            }
            Some(r) => Ok(DeviationChoice::Set(self.set(field, r, n, true)?)),
        }
    }

    fn weight(
        &self,
        field: &str,
        v: &Option<MatrixOrScalar>,
        n: usize,
        definite: bool,
    ) -> R<DMatrix<f64>> {
        let m = match v {
            None => DMatrix::identity(n, n),
            Some(v) => self.matrix_or_scalar(field, v, n, n)?,
        };
        if (&m - m.transpose()).abs().max() > 1e-12 * (1.0 + m.abs().max()) {
            return self.err(field, "must be symmetric");
        }
        let min_eig = m.clone().symmetric_eigen().eigenvalues.min();
        if definite && min_eig <= 0.0 {
            return self.err(
                field,
                format!("must be positive definite (smallest eigenvalue {min_eig:.3e})"),
            );
        }
        if !definite && min_eig < -1e-12 {
            return self.err(
                field,
                format!("must be positive semidefinite (smallest eigenvalue {min_eig:.3e})"),
            );
        }
        Ok(m)
    }

    fn subsystem(&self, k: usize, s: &RawSubsystem) -> R<Subsystem> {
        let f = format!("subsystem[{}]", k + 1);
        let a = match &s.a {
            Some(a) => self.matrix(&format!("{f}.A"), a)?,
            None => return self.err(format!("{f}.A"), "missing"),
        };
        if a.nrows() != a.ncols() {
            return self.err(
                format!("{f}.A"),
                format!("must be square, is {}x{}", a.nrows(), a.ncols()),
            );
        }
        let n = a.nrows();
        let b = match &s.b {
            Some(b) => self.matrix(&format!("{f}.B"), b)?,
            None => return self.err(format!("{f}.B"), "missing"),
        };
        if b.nrows() != n {
            return self.err(
                format!("{f}.B"),
                format!("must have {n} rows (as A), has {}", b.nrows()),
            );
        }
        let m = b.ncols();
        let x = match &s.x {
            Some(x) => self.set(&format!("{f}.X"), x, n, false)?,
            None => return self.err(format!("{f}.X"), "missing (the state constraint set)"),
        };
        let u = match &s.u {
            Some(u) => self.set(&format!("{f}.U"), u, m, false)?,
            None => return self.err(format!("{f}.U"), "missing (the input constraint set)"),
        };
        let q = self.weight(&format!("{f}.Q"), &s.q, n, false)?;
        let r = self.weight(&format!("{f}.R"), &s.r, m, true)?;
        let x0 = match &s.x0 {
            None => None,
            Some(v) => {
                let x0 = self.vector(&format!("{f}.x0"), v, n)?;
                if !x.contains_point(x0.as_slice(), 0.0) {
                    return self.err(format!("{f}.x0"), "the initial state is outside X");
                }
                Some(x0)
            }
        };
        if !crate::linalg::is_stabilizable(&a, &b) {
            return self.err(
                format!("{f}.A"),
                "the pair (A, B) is not stabilizable: no gain K makes A + B K Schur",
            );
        }
        Ok(Subsystem {
            name: s.name.clone().unwrap_or_else(|| format!("S{}", k + 1)),
            e: self.deviation(&format!("{f}.E"), &s.e, n)?,
            eu: self.deviation(&format!("{f}.Eu"), &s.eu, m)?,
            a,
            b,
            x,
            u,
            q,
            r,
            x0,
        })
    }

    fn index(&self, field: &str, v: i64, m: usize) -> R<usize> {
        if v < 1 || v as usize > m {
            return self.err(
                field,
                format!("subsystem index {v} is out of range 1..={m}"),
            );
        }
        Ok(v as usize - 1)
    }

    fn neighbour_map(
        &self,
        field: &str,
        map: &std::collections::BTreeMap<String, Vec<i64>>,
        subs: &[Subsystem],
        couplings: &[Coupling],
    ) -> R<Vec<Vec<usize>>> {
        let m = subs.len();
        let mut out = vec![Vec::new(); m];
        let mut keys: Vec<Option<&str>> = vec![None; m];
        for (key, list) in map {
            let i = match key.trim().parse::<i64>() {
                Ok(i) => self.index(&format!("{field}.{key}"), i, m)?,
                Err(_) => {
                    return self.err(
                        format!("{field}.{key}"),
                        "keys must be subsystem indices (1, 2, ...)",
                    )
                }
            };
            if let Some(other) = keys[i].replace(key) {
                return self.err(
                    format!("{field}.{key}"),
                    format!(
                        "subsystem {} is given twice (keys {other:?} and {key:?})",
                        i + 1
                    ),
                );
            }
            let mut set = BTreeSet::new();
            for &j in list {
                let fj = format!("{field}.{key}");
                let j = self.index(&fj, j, m)?;
                if j == i {
                    return self.err(
                        fj,
                        format!("subsystem {} cannot be its own neighbour", i + 1),
                    );
                }
                if !couplings.iter().any(|c| c.to == i && c.from == j) {
                    return self.err(
                        fj,
                        format!("neighbour {} of subsystem {} has no [[coupling]] with to = {}, from = {}", j + 1, i + 1, i + 1, j + 1),
                    );
                }
                if !set.insert(j) {
                    return self.err(fj, format!("neighbour {} is listed twice", j + 1));
                }
            }
            out[i] = set.into_iter().collect();
        }
        Ok(out)
    }

    fn spec(&self, raw: RawSpec) -> R<Spec> {
        let horizon = match raw.horizon {
            Some(n) if (1..=100).contains(&n) => n as usize,
            Some(n) => return self.err("horizon", format!("must be in 1..=100, is {n}")),
            None => return self.err("horizon", "missing (the prediction horizon N)"),
        };
        let dwell_time = match raw.dwell_time {
            Some(d) if d >= 1 => d as usize,
            Some(d) => return self.err("dwell_time", format!("must be at least 1, is {d}")),
            None => return self.err("dwell_time", "missing (the minimum dwell time d)"),
        };
        if horizon < dwell_time {
            return self.err(
                "horizon",
                format!(
                    "the long-horizon SwMPC needs N >= d, but N = {horizon} < d = {dwell_time}"
                ),
            );
        }
        let next_known = match raw.next_topology.as_deref() {
            Some("known") => true,
            Some("unknown") => false,
            Some(other) => {
                return self.err(
                    "next_topology",
                    format!("must be \"known\" or \"unknown\", is {other:?}"),
                )
            }
            None => return self.err("next_topology", "missing (\"known\" or \"unknown\")"),
        };
        if raw.subsystem.is_empty() {
            return self.err("subsystem", "no [[subsystem]] is given");
        }
        let subsystems = raw
            .subsystem
            .iter()
            .enumerate()
            .map(|(k, s)| self.subsystem(k, s))
            .collect::<R<Vec<_>>>()?;
        let m = subsystems.len();

        let mut couplings: Vec<Coupling> = Vec::new();
        for (k, c) in raw.coupling.iter().enumerate() {
            let f = format!("coupling[{}]", k + 1);
            let to = match c.to {
                Some(v) => self.index(&format!("{f}.to"), v, m)?,
                None => return self.err(format!("{f}.to"), "missing"),
            };
            let from = match c.from {
                Some(v) => self.index(&format!("{f}.from"), v, m)?,
                None => return self.err(format!("{f}.from"), "missing"),
            };
            if to == from {
                return self.err(f, "a coupling joins two different subsystems (to != from)");
            }
            if couplings.iter().any(|d| d.to == to && d.from == from) {
                return self.err(
                    f,
                    format!(
                        "coupling to = {}, from = {} is given twice",
                        to + 1,
                        from + 1
                    ),
                );
            }
            let (ni, nj, mj) = (
                subsystems[to].nx(),
                subsystems[from].nx(),
                subsystems[from].nu(),
            );
            let a = match &c.a {
                Some(a) => self.matrix_or_scalar(&format!("{f}.A"), a, ni, nj)?,
                None => DMatrix::zeros(ni, nj),
            };
            let b = match &c.b {
                Some(b) => self.matrix_or_scalar(&format!("{f}.B"), b, ni, mj)?,
                None => DMatrix::zeros(ni, mj),
            };
            if a.iter().all(|v| *v == 0.0) && b.iter().all(|v| *v == 0.0) {
                return self.err(f, "A and B are both zero: no coupling (the paper's neighbours have A_ij or B_ij nonzero)");
            }
            couplings.push(Coupling { to, from, a, b });
        }

        let (topologies, transitions) = if next_known {
            if raw.possible_neighbors.is_some() {
                return self.err(
                    "possible_neighbors",
                    "only for next_topology = \"unknown\"; list [[topology]] instead",
                );
            }
            self.known_topologies(&raw, &subsystems, &couplings)?
        } else {
            if !raw.topology.is_empty() {
                return self.err("topology", "with next_topology = \"unknown\" the topologies are every combination of `possible_neighbors`; do not list them");
            }
            let possible = match &raw.possible_neighbors {
                Some(p) => self.neighbour_map("possible_neighbors", p, &subsystems, &couplings)?,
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
            (tops, tr)
        };
        let mut possible_neighbors = vec![BTreeSet::new(); m];
        for t in &topologies {
            for (i, n) in t.neighbors.iter().enumerate() {
                possible_neighbors[i].extend(n.iter().copied());
            }
        }
        let mut spec = Spec {
            file: self.file.to_string(),
            name: raw.name.unwrap_or_else(|| "plant".into()),
            horizon,
            dwell_time,
            next_known,
            subsystems,
            couplings,
            topologies,
            possible_neighbors: possible_neighbors
                .into_iter()
                .map(|s| s.into_iter().collect())
                .collect(),
            transitions,
            switching: None,
            design: self.design(raw.design.unwrap_or_default())?,
        };
        if let Some(v) = &raw.switching {
            spec.switching = Some(self.switching(v, &spec)?);
        }
        Ok(spec)
    }

    /// The scripted switching signal `switching = [[t, "name"], ...]`: its shape
    /// here, its admissibility by [`Spec::check_schedule`].
    fn switching(&self, v: &toml::Value, spec: &Spec) -> R<Vec<(usize, usize)>> {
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

    fn known_topologies(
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

    fn design(&self, d: RawDesign) -> R<DesignParams> {
        let def = DesignParams::default();
        let frac = |field: &str, v: Option<f64>, dflt: f64| -> R<f64> {
            match v {
                None => Ok(dflt),
                Some(x) if x.is_finite() && x > 0.0 && x < 1.0 => Ok(x),
                Some(x) => self.err(
                    format!("design.{field}"),
                    format!("must be in (0, 1), is {x}"),
                ),
            }
        };
        let count = |field: &str, v: Option<i64>, dflt: usize| -> R<usize> {
            match v {
                None => Ok(dflt),
                Some(x) if (1..=100_000).contains(&x) => Ok(x as usize),
                Some(x) => self.err(
                    format!("design.{field}"),
                    format!("must be in 1..=100000, is {x}"),
                ),
            }
        };
        let deviation_scale = match d.deviation_scale {
            None => None,
            Some(x) if x.is_finite() && x > 0.0 && x <= 1.0 => Some(x),
            Some(x) => {
                return self.err(
                    "design.deviation_scale",
                    format!("must be in (0, 1] (leave it out to let the design choose), is {x}"),
                )
            }
        };
        Ok(DesignParams {
            deviation_margin: frac("deviation_margin", d.deviation_margin, def.deviation_margin)?,
            deviation_scale,
            max_state_tightening: frac(
                "max_state_tightening",
                d.max_state_tightening,
                def.max_state_tightening,
            )?,
            max_input_tightening: frac(
                "max_input_tightening",
                d.max_input_tightening,
                def.max_input_tightening,
            )?,
            rpi_epsilon: frac("rpi_epsilon", d.rpi_epsilon, def.rpi_epsilon)?,
            rpi_max_terms: count("rpi_max_terms", d.rpi_max_terms, def.rpi_max_terms)?,
            rci_max_iterations: count(
                "rci_max_iterations",
                d.rci_max_iterations,
                def.rci_max_iterations,
            )?,
            max_tube_rows: count("max_tube_rows", d.max_tube_rows, def.max_tube_rows)?,
            max_set_rows: count("max_set_rows", d.max_set_rows, def.max_set_rows)?,
            centralized_max_iterations: count(
                "centralized_max_iterations",
                d.centralized_max_iterations,
                def.centralized_max_iterations,
            )?,
            centralized_max_states: count(
                "centralized_max_states",
                d.centralized_max_states,
                def.centralized_max_states,
            )?,
            certify_max_regions: match d.certify_max_regions {
                None => def.certify_max_regions,
                Some(x) if (0..=10_000_000).contains(&x) => x as usize,
                Some(x) => {
                    return self.err(
                        "design.certify_max_regions",
                        format!("must be in 0..=10000000, is {x}"),
                    )
                }
            },
            lyapunov_slack: match d.lyapunov_slack {
                None => def.lyapunov_slack,
                Some(x) if x.is_finite() && (0.0..=100.0).contains(&x) => x,
                Some(x) => {
                    return self.err(
                        "design.lyapunov_slack",
                        format!("must be in [0, 100], is {x}"),
                    )
                }
            },
            certify_dwell: match d.certify_dwell {
                None => None,
                Some(x) if (1..=1_000_000_000).contains(&x) => Some(x as usize),
                Some(x) => {
                    return self.err(
                        "design.certify_dwell",
                        format!("must be in 1..=1000000000, is {x}"),
                    )
                }
            },
        })
    }
}

/// "an integer", "a string", ...: the kind of a TOML value, for messages.
fn a_type(v: &toml::Value) -> String {
    let t = v.type_str();
    let article = if t.starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an"
    } else {
        "a"
    };
    format!("{article} {t}")
}

fn valid_name(n: &str) -> bool {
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
