//! The QPs the simulator dumped (`dswmpc-sim run --dump-qp`), and the
//! Cholesky factor of H the kernel's solver takes.

use super::*;

/// One dumped QP.
pub(crate) struct Qp {
    pub(crate) t: i64,
    pub(crate) node: i64,
    pub(crate) key: usize,
    pub(crate) m: usize,
    pub(crate) h: Vec<f64>,
    pub(crate) f: Vec<f64>,
    pub(crate) a: Vec<f64>,
    pub(crate) b: Vec<f64>,
    pub(crate) z: Vec<f64>,
    pub(crate) status: String,
    pub(crate) iterations: u64,
}

pub(crate) fn floats(v: &Value, what: &str) -> Result<Vec<f64>, String> {
    let mut out = Vec::new();
    let mut push = |x: &Value| {
        x.as_f64()
            .map(|x| out.push(x))
            .ok_or(format!("{what}: not a number"))
    };
    match v {
        Value::Array(items) => {
            for it in items {
                match it {
                    Value::Array(row) => row.iter().try_for_each(&mut push)?,
                    x => push(x)?,
                }
            }
        }
        _ => return Err(format!("{what}: not an array")),
    }
    Ok(out)
}

/// The QPs of a dump and the number of distinct (subsystem, mode, delta).
pub(crate) fn load(path: &str) -> Result<(Vec<Qp>, usize), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let mut keys: HashMap<(i64, i64, i64), (usize, Vec<f64>)> = HashMap::new();
    let mut qps = Vec::new();
    for (i, line) in text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
    {
        let at = |e: String| format!("{path}:{}: {e}", i + 1);
        let v: Value = serde_json::from_str(line).map_err(|e| at(e.to_string()))?;
        let int = |k: &str, v: &Value| {
            v.get(k)
                .and_then(Value::as_i64)
                .ok_or(at(format!("no integer {k}")))
        };
        let extra = v.get("extra").ok_or(at("no extra".into()))?;
        let (t, node) = (int("t", extra)?, int("subsystem", extra)?);
        let (mode, delta) = (int("mode", &v)?, int("delta", &v)?);
        let get = |k: &str| floats(v.get(k).unwrap_or(&Value::Null), k).map_err(at);
        let (h, f, a, b, z) = (get("H")?, get("f")?, get("A")?, get("b")?, get("z")?);
        let n = f.len();
        if n == 0 || n > NZ || h.len() != n * n || a.len() != b.len() * n || z.len() != n {
            return Err(at(format!(
                "sizes: n {n} (at most {NZ}), H {}, A {}, b {}",
                h.len(),
                a.len(),
                b.len()
            )));
        }
        let next = keys.len();
        let entry = keys
            .entry((node, mode, delta))
            .or_insert_with(|| (next, a.clone()));
        if entry.1 != a {
            return Err(at(format!(
                "A differs within (subsystem, mode, delta) = ({node}, {mode}, {delta})"
            )));
        }
        qps.push(Qp {
            t,
            node,
            key: entry.0,
            m: b.len(),
            h,
            f,
            a,
            b,
            z,
            status: v
                .get("status")
                .and_then(Value::as_str)
                .unwrap_or("?")
                .to_string(),
            iterations: v.get("iterations").and_then(Value::as_u64).unwrap_or(0),
        });
    }
    Ok((qps, keys.len()))
}

/// Lower Cholesky factor of H (n x n, row-major), in f64.
pub(crate) fn cholesky(h: &[f64], n: usize) -> Option<Vec<f64>> {
    let mut l = vec![0.0; n * n];
    for r in 0..n {
        for c in 0..=r {
            let mut s = h[r * n + c];
            for k in 0..c {
                s -= l[r * n + k] * l[c * n + k];
            }
            if r == c {
                if s <= 0.0 {
                    return None;
                }
                l[r * n + c] = s.sqrt();
            } else {
                l[r * n + c] = s / l[c * n + c];
            }
        }
    }
    Some(l)
}
