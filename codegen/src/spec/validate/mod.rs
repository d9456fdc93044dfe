//! From the TOML layer to a checked [`Spec`]: every rule a spec must obey, each
//! failure named by file and field.

use super::raw::*;
use super::*;
use std::collections::BTreeSet;

mod design;
mod topologies;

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
        let (horizon, dwell_time, next_known) = self.timing(&raw)?;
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
        let couplings =
            raw.coupling
                .iter()
                .enumerate()
                .try_fold(Vec::new(), |mut done, (k, c)| {
                    let c = self.coupling(k, c, &subsystems, &done)?;
                    done.push(c);
                    Ok(done)
                })?;
        let (topologies, transitions) = if next_known {
            if raw.possible_neighbors.is_some() {
                return self.err(
                    "possible_neighbors",
                    "only for next_topology = \"unknown\"; list [[topology]] instead",
                );
            }
            self.known_topologies(&raw, &subsystems, &couplings)?
        } else {
            self.unknown_topologies(&raw, &subsystems, &couplings)?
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

    /// The horizon N, the dwell time d (N >= d) and whether the next
    /// topology is known.
    fn timing(&self, raw: &RawSpec) -> R<(usize, usize, bool)> {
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
        Ok((horizon, dwell_time, next_known))
    }

    /// The `k`-th `[[coupling]]` (0-based), given the subsystems and the
    /// couplings before it.
    fn coupling(
        &self,
        k: usize,
        c: &RawCoupling,
        subsystems: &[Subsystem],
        before: &[Coupling],
    ) -> R<Coupling> {
        let m = subsystems.len();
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
        if before.iter().any(|d| d.to == to && d.from == from) {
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
        Ok(Coupling { to, from, a, b })
    }
}
