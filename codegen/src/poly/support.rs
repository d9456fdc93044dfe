//! Support functions of fixed polytopes, evaluated many times: in closed form
//! for a box, by vertices for a small polytope in low dimension, by LP
//! otherwise. Every design step that sums supports (tubes, the deviation LP,
//! the reference bounds) goes through [`Support`].

use super::{vertices_of, Polytope};

/// Vertex enumeration visits every choice of `dim` rows: in the plane always,
/// above it while there are at most this many choices (60 rows in 3-D, 16 in
/// 6-D; a law set R of 4 states and 12 rows has 495).
const VERTEX_CHOICES: u64 = 40_000;

/// C(rows, dim), saturating.
fn choices(rows: usize, dim: usize) -> u64 {
    let mut c: u64 = 1;
    for k in 0..dim.min(rows) {
        c = c.saturating_mul((rows - k) as u64) / (k as u64 + 1);
        if c > VERTEX_CHOICES {
            return c;
        }
    }
    c
}

#[derive(Debug, Clone)]
enum Form {
    /// lo <= x <= hi: h(a) = sum_k max(a_k hi_k, a_k lo_k).
    Box {
        lo: Vec<f64>,
        hi: Vec<f64>,
    },
    Vertices(Vec<Vec<f64>>),
    Lp,
}

/// Support function h_P(a) = max a'x over a fixed polytope P.
#[derive(Debug, Clone)]
pub struct Support {
    poly: Polytope,
    form: Form,
}

impl Support {
    pub fn new(p: &Polytope) -> Self {
        // The plane keeps the vertex form even for a box: the designs of the
        // paper's 2-state examples stay bit for bit what they were.
        let vertices = || {
            let v = vertices_of(&p.minimal());
            if v.is_empty() {
                Form::Lp
            } else {
                Form::Vertices(v)
            }
        };
        let form = if p.dim() <= 2 {
            vertices()
        } else if let Some((lo, hi)) = as_box(p) {
            Form::Box { lo, hi }
        } else if choices(p.len(), p.dim()) <= VERTEX_CHOICES {
            vertices()
        } else {
            Form::Lp
        };
        Support {
            poly: p.clone(),
            form,
        }
    }

    pub fn eval(&self, a: &[f64]) -> f64 {
        match &self.form {
            Form::Box { lo, hi } => a
                .iter()
                .zip(lo.iter().zip(hi))
                .map(|(ak, (l, h))| (ak * h).max(ak * l))
                .sum(),
            Form::Vertices(v) => v
                .iter()
                .map(|x| x.iter().zip(a).map(|(p, q)| p * q).sum::<f64>())
                .fold(f64::NEG_INFINITY, f64::max),
            Form::Lp => self.poly.support(a),
        }
    }

    pub fn polytope(&self) -> &Polytope {
        &self.poly
    }
}

/// The bounds of P if P is a nonempty box given by axis rows (each row a
/// positive or negative multiple of a unit vector, one of each per axis).
fn as_box(p: &Polytope) -> Option<(Vec<f64>, Vec<f64>)> {
    let n = p.dim();
    let mut lo = vec![f64::NEG_INFINITY; n];
    let mut hi = vec![f64::INFINITY; n];
    for r in 0..p.len() {
        let row = p.row(r);
        let nz: Vec<usize> = (0..n).filter(|&k| row[k] != 0.0).collect();
        if nz.len() != 1 {
            return None;
        }
        let k = nz[0];
        let bound = p.h[r] / row[k];
        if row[k] > 0.0 {
            hi[k] = hi[k].min(bound);
        } else {
            lo[k] = lo[k].max(bound);
        }
    }
    let ok = (0..n).all(|k| lo[k].is_finite() && hi[k].is_finite() && lo[k] <= hi[k]);
    ok.then_some((lo, hi))
}
