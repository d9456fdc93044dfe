//! Minkowski sums of linear images of polytopes, kept by their support
//! function: W_i = sum_j (A_ij E_j + B_ij E_j^u) (Eq. 31) without forming its
//! half-space form, which has exponentially many facets in the dimension.

use super::{Polytope, Support};
use nalgebra::{DMatrix, DVector, RowDVector};

/// sum_t M_t P_t in dimension `dim` (the rows of every M_t).
#[derive(Debug, Clone)]
pub struct ImageSum {
    dim: usize,
    terms: Vec<(DMatrix<f64>, Support)>,
}

impl ImageSum {
    /// The set {0} in dimension `dim`, to add terms to.
    pub fn zero(dim: usize) -> Self {
        ImageSum {
            dim,
            terms: Vec::new(),
        }
    }

    /// Adds M P (an M of zeros adds nothing).
    pub fn add(&mut self, m: &DMatrix<f64>, p: &Polytope) {
        assert_eq!(
            m.nrows(),
            self.dim,
            "ImageSum::add: M has the wrong number of rows"
        );
        if m.iter().all(|v| *v == 0.0) {
            return;
        }
        self.terms.push((m.clone(), Support::new(p)));
    }

    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The terms (M_t, P_t), for checks that recompute the support their own way.
    pub fn terms(&self) -> impl Iterator<Item = (&DMatrix<f64>, &Polytope)> {
        self.terms.iter().map(|(m, s)| (m, s.polytope()))
    }

    /// True if the sum is {0} (no terms).
    pub fn is_zero(&self) -> bool {
        self.terms.is_empty()
    }

    /// h(a) = sum_t h_{P_t}(M_t' a).
    pub fn support(&self, a: &[f64]) -> f64 {
        self.terms
            .iter()
            .map(|(m, s)| s.eval(&super::super::design::mt_a(m, a)))
            .sum()
    }

    /// The outer approximation {x : d'x <= h(d)} over the given unit directions
    /// (it contains the sum; exact in those directions).
    pub fn outer(&self, dirs: &[Vec<f64>]) -> Polytope {
        if dirs.is_empty() {
            return Polytope::new(DMatrix::zeros(0, self.dim), DVector::zeros(0));
        }
        let rows: Vec<RowDVector<f64>> =
            dirs.iter().map(|d| RowDVector::from_row_slice(d)).collect();
        let h: Vec<f64> = dirs.iter().map(|d| self.support(d)).collect();
        Polytope::new(DMatrix::from_rows(&rows), DVector::from_vec(h))
    }
}
