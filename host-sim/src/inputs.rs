//! The simulator's input files and their errors: initial states ([`read_x0`]) here,
//! switching signals in [`crate::signal`]. Every error names the file, and where
//! there is one the line (1-based, the header is line 1) and the field (the
//! column), as the spec's errors do.

use dswmpc_codegen::spec::Spec;
use nalgebra::DVector;
use std::path::Path;

/// An error in an input file: `FILE:LINE: field `x`: message`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InputError {
    pub file: String,
    /// 1-based; the header is line 1. None when no one line is at fault (a file
    /// that cannot be read, a subsystem without a row).
    pub line: Option<usize>,
    /// The column at fault, by its header name (`t`, `mode`, `subsystem`, `x2`),
    /// `header` for the header as a whole, `column k` for a cell past the header.
    pub field: Option<String>,
    pub message: String,
}

impl InputError {
    pub(crate) fn new(
        file: &str,
        line: Option<usize>,
        field: Option<&str>,
        message: impl Into<String>,
    ) -> InputError {
        InputError {
            file: file.to_string(),
            line,
            field: field.map(str::to_string),
            message: message.into(),
        }
    }
}

impl std::fmt::Display for InputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        if let Some(field) = &self.field {
            write!(f, ": field `{field}`")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for InputError {}

/// The records of a CSV input file with its header checked, each with its line.
/// Cells are trimmed; blank lines and lines starting with `#` (comments) are
/// skipped. One record per line (a quoted cell cannot span lines), so that every
/// record knows its line.
pub(crate) struct Table {
    pub rows: Vec<(usize, csv::StringRecord)>,
}

/// The records of CSV text whose header must be exactly `header` (after trimming).
pub(crate) fn parse_table(text: &[u8], file: &str, header: &[&str]) -> Result<Table, InputError> {
    let want = header.join(",");
    let text = match std::str::from_utf8(text) {
        Ok(t) => t,
        Err(e) => {
            let line = text[..e.valid_up_to()]
                .iter()
                .filter(|&&b| b == b'\n')
                .count()
                + 1;
            return Err(InputError::new(
                file,
                Some(line),
                None,
                "not valid UTF-8 text",
            ));
        }
    };
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut records = Vec::new();
    for (k, l) in text.lines().enumerate() {
        let trimmed = l.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            continue;
        }
        let mut rd = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(l.as_bytes());
        match rd.records().next() {
            Some(Ok(r)) => records.push((k + 1, r)),
            Some(Err(e)) => {
                return Err(InputError::new(
                    file,
                    Some(k + 1),
                    None,
                    format!("not valid CSV: {e}"),
                ))
            }
            None => continue,
        }
    }
    let mut records = records.into_iter();
    let Some((head_line, head)) = records.next() else {
        return Err(InputError::new(
            file,
            Some(1),
            Some("header"),
            format!("the file is empty: expected the header `{want}`"),
        ));
    };
    let got: Vec<&str> = head.iter().collect();
    if got != header {
        // name the first column that differs
        let k = (0..got.len().max(header.len()))
            .find(|&k| got.get(k) != header.get(k))
            .unwrap_or(0);
        let field = match header.get(k) {
            Some(h) => (*h).to_string(),
            None => format!("column {}", k + 1),
        };
        let detail = match (got.get(k), header.get(k)) {
            (Some(g), Some(h)) => format!("column {} is `{g}`, expected `{h}`", k + 1),
            (None, Some(h)) => format!("column {} (`{h}`) is missing", k + 1),
            (Some(g), None) => format!("column {} (`{g}`) is one too many", k + 1),
            (None, None) => unreachable!("k is below the longer length"),
        };
        return Err(InputError::new(
            file,
            Some(head_line),
            Some(&field),
            format!(
                "expected the header `{want}`, found `{}`: {detail}",
                got.join(",")
            ),
        ));
    }
    let mut rows = Vec::new();
    for (line, r) in records {
        if let Some(k) = (header.len()..r.len()).find(|&k| !r[k].is_empty()) {
            return Err(InputError::new(
                file,
                Some(line),
                Some(&format!("column {}", k + 1)),
                format!("`{}` is past the header's {} columns", &r[k], header.len()),
            ));
        }
        rows.push((line, r));
    }
    Ok(Table { rows })
}

/// The initial states x_i(0) of every subsystem, from a CSV file with the header
/// `subsystem,x1,...,xn`, n the largest state dimension of the spec. One row per
/// subsystem, each exactly once, in any order: `subsystem` is its 1-based index
/// or its name (a cell that is an integer is an index); a subsystem with fewer
/// than n states leaves the cells past its dimension empty (or omits them). Every
/// value must be finite and every x_i(0) inside the subsystem's X_i.
pub fn read_x0(path: &Path, spec: &Spec) -> Result<Vec<DVector<f64>>, InputError> {
    let file = path.display().to_string();
    let text = std::fs::read(path)
        .map_err(|e| InputError::new(&file, None, None, format!("cannot read the file: {e}")))?;
    parse_x0(&text, &file, spec)
}

/// [`read_x0`] on the text of a file; `file` names it in messages.
pub fn parse_x0(text: &[u8], file: &str, spec: &Spec) -> Result<Vec<DVector<f64>>, InputError> {
    let n = spec.subsystems.iter().map(|s| s.nx()).max().unwrap_or(0);
    let names: Vec<String> = (1..=n).map(|k| format!("x{k}")).collect();
    let mut header = vec!["subsystem"];
    header.extend(names.iter().map(String::as_str));
    let table = parse_table(text, file, &header)?;
    let m = spec.subsystems.len();
    let mut x0: Vec<Option<(usize, DVector<f64>)>> = vec![None; m];
    for (line, r) in &table.rows {
        let err = |field: &str, message: String| {
            Err(InputError::new(file, Some(*line), Some(field), message))
        };
        let cell = r.get(0).unwrap_or("");
        if cell.is_empty() {
            return err(
                "subsystem",
                "missing (a subsystem index 1.. or name)".into(),
            );
        }
        let i = match cell.parse::<i64>() {
            Ok(k) if (1..=m as i64).contains(&k) => k as usize - 1,
            Ok(k) => {
                return err(
                    "subsystem",
                    format!("subsystem index {k} is out of range 1..={m}"),
                )
            }
            Err(_) => match spec.subsystems.iter().position(|s| s.name == cell) {
                Some(i) => i,
                None => {
                    let known: Vec<&str> =
                        spec.subsystems.iter().map(|s| s.name.as_str()).collect();
                    return err(
                        "subsystem",
                        format!(
                            "unknown subsystem `{cell}`; give an index 1..={m} or a name ({})",
                            known.join(", ")
                        ),
                    );
                }
            },
        };
        let sub = &spec.subsystems[i];
        let label = format!("subsystem {} ({})", i + 1, sub.name);
        if let Some((first, _)) = &x0[i] {
            return err(
                "subsystem",
                format!("{label} is given twice (first on line {first})"),
            );
        }
        let nx = sub.nx();
        let mut x = DVector::zeros(nx);
        for (k, name) in names.iter().enumerate() {
            let v = r.get(k + 1).unwrap_or("");
            if k >= nx {
                if !v.is_empty() {
                    return err(
                        name,
                        format!("{label} has {nx} states: leave {name} empty, it is `{v}`"),
                    );
                }
                continue;
            }
            if v.is_empty() {
                return err(name, format!("missing ({label} has {nx} states)"));
            }
            let Ok(val) = v.parse::<f64>() else {
                return err(name, format!("`{v}` is not a number"));
            };
            if !val.is_finite() {
                return err(name, format!("is {val} (numbers must be finite)"));
            }
            x[k] = val;
        }
        if let Some((field, message)) = outside(&sub.x, &x) {
            return err(
                &field,
                format!("the initial state of {label} is outside X: {message}"),
            );
        }
        x0[i] = Some((*line, x));
    }
    let mut out = Vec::with_capacity(m);
    for (i, x) in x0.into_iter().enumerate() {
        match x {
            Some((_, x)) => out.push(x),
            None => {
                return Err(InputError::new(
                    file,
                    None,
                    Some("subsystem"),
                    format!(
                        "subsystem {} ({}) has no row: give one row per subsystem",
                        i + 1,
                        spec.subsystems[i].name
                    ),
                ))
            }
        }
    }
    Ok(out)
}

/// The first half-space of X that x violates, as (field, message), if any. Exact
/// (no tolerance), as the spec's own check of `x0`.
fn outside(x_set: &dswmpc_codegen::poly::Polytope, x: &DVector<f64>) -> Option<(String, String)> {
    for row in 0..x_set.len() {
        let hrow = x_set.hm.row(row);
        let value: f64 = hrow.iter().zip(x.iter()).map(|(a, b)| a * b).sum();
        let bound = x_set.h[row];
        if value <= bound {
            continue;
        }
        let vars: Vec<usize> = (0..hrow.len()).filter(|&j| hrow[j] != 0.0).collect();
        if let [j] = vars[..] {
            // a bound on one state: say it in that state's units
            let (a, name) = (hrow[j], format!("x{}", j + 1));
            let limit = bound / a;
            let side = if a > 0.0 {
                format!("above its upper bound {limit}")
            } else {
                format!("below its lower bound {limit}")
            };
            return Some((name.clone(), format!("{name} = {} is {side}", x[j])));
        }
        let terms: Vec<String> = vars
            .iter()
            .map(|&j| format!("{} x{}", hrow[j], j + 1))
            .collect();
        let field: Vec<String> = vars.iter().map(|&j| format!("x{}", j + 1)).collect();
        return Some((
            field.join(","),
            format!(
                "half-space {} of X, {} <= {bound}, is violated ({value} > {bound})",
                row + 1,
                terms.join(" + ")
            ),
        ));
    }
    None
}

/// Initial states as the text of an x0 file ([`read_x0`] reads it back): the
/// header `subsystem,x1..xn` (n the largest dimension) and one row per
/// subsystem, values in `{:e}` (shortest round-trip) form.
pub fn x0_csv(x0: &[DVector<f64>]) -> String {
    let n = x0.iter().map(|x| x.len()).max().unwrap_or(0);
    let mut s = String::from("subsystem");
    for k in 1..=n {
        s.push_str(&format!(",x{k}"));
    }
    s.push('\n');
    for (i, x) in x0.iter().enumerate() {
        s.push_str(&(i + 1).to_string());
        for k in 0..n {
            s.push(',');
            if let Some(v) = x.get(k) {
                s.push_str(&format!("{v:e}"));
            }
        }
        s.push('\n');
    }
    s
}
