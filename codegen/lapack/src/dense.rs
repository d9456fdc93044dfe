//! The routines over column-major slices with leading dimensions, as the
//! Fortran interface lays them out: element (i, j) of a matrix with leading
//! dimension `ld` is `a[i + j * ld]`. Every loop runs in a fixed order, so the
//! results depend on nothing but the inputs.
//!
//! The callers ([`crate::abi`]) have checked the dimensions, so the slices are
//! long enough; an index out of range here is a bug and panics.

use nalgebra::{DMatrix, RealField};

/// The element types: f64 (what Clarabel's f64 solver uses) and f32.
pub trait Real: RealField + Copy {}
impl Real for f32 {}
impl Real for f64 {}

/// `op(A)` of a BLAS routine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trans {
    No,
    Yes,
}

/// Which triangle of a symmetric matrix is stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Uplo {
    Upper,
    Lower,
}

/// A vector in a slice with a BLAS increment (negative: stored backwards).
#[derive(Debug, Clone, Copy)]
pub struct Stride {
    pub len: usize,
    pub inc: isize,
}

impl Stride {
    /// Slice index of element `e`.
    pub fn at(&self, e: usize) -> usize {
        if self.inc > 0 {
            e * self.inc as usize
        } else {
            (self.len - 1 - e) * self.inc.unsigned_abs()
        }
    }

    /// The slice length the vector spans.
    pub fn span(&self) -> usize {
        if self.len == 0 {
            0
        } else {
            (self.len - 1) * self.inc.unsigned_abs() + 1
        }
    }
}

/// Slice length of a `rows` x `cols` matrix with leading dimension `ld`.
pub fn span(rows: usize, cols: usize, ld: usize) -> usize {
    if rows == 0 || cols == 0 {
        0
    } else {
        ld * (cols - 1) + rows
    }
}

/// `beta * c + alpha * s`, with BLAS's rule that `beta = 0` ignores `c` (NaN included).
fn update<T: Real>(c: T, beta: T, alpha: T, s: T) -> T {
    if beta == T::zero() {
        alpha * s
    } else {
        beta * c + alpha * s
    }
}

/// Element (i, j) of op(A).
fn op<T: Real>(a: &[T], lda: usize, t: Trans, i: usize, j: usize) -> T {
    match t {
        Trans::No => a[i + j * lda],
        Trans::Yes => a[j + i * lda],
    }
}

/// Element (i, j) of a symmetric matrix from its stored triangle.
fn sym<T: Real>(a: &[T], lda: usize, uplo: Uplo, i: usize, j: usize) -> T {
    let (r, c) = match uplo {
        Uplo::Upper if i > j => (j, i),
        Uplo::Lower if i < j => (j, i),
        _ => (i, j),
    };
    a[r + c * lda]
}

/// Whether (i, j) lies in the stored triangle.
fn in_triangle(uplo: Uplo, i: usize, j: usize) -> bool {
    match uplo {
        Uplo::Upper => i <= j,
        Uplo::Lower => i >= j,
    }
}

/// The shape of a matrix product: op(A) is m x k, op(B) k x n, C m x n.
#[derive(Debug, Clone, Copy)]
pub struct Shape {
    pub m: usize,
    pub n: usize,
    pub k: usize,
}

/// A matrix operand: data, leading dimension and op.
#[derive(Debug, Clone, Copy)]
pub struct Operand<'a, T> {
    pub data: &'a [T],
    pub ld: usize,
    pub trans: Trans,
}

/// ?gemm: C = alpha op(A) op(B) + beta C.
pub fn gemm<T: Real>(
    s: Shape,
    alpha: T,
    a: Operand<T>,
    b: Operand<T>,
    beta: T,
    c: &mut [T],
    ldc: usize,
) {
    for j in 0..s.n {
        for i in 0..s.m {
            let mut acc = T::zero();
            if alpha != T::zero() {
                for l in 0..s.k {
                    acc += op(a.data, a.ld, a.trans, i, l) * op(b.data, b.ld, b.trans, l, j);
                }
            }
            let e = &mut c[i + j * ldc];
            *e = update(*e, beta, alpha, acc);
        }
    }
}

/// ?gemv: y = alpha op(A) x + beta y, A m x n.
#[allow(clippy::too_many_arguments)] // the BLAS argument list
pub fn gemv<T: Real>(
    trans: Trans,
    m: usize,
    n: usize,
    alpha: T,
    a: &[T],
    lda: usize,
    x: (&[T], Stride),
    beta: T,
    y: (&mut [T], Stride),
) {
    let (rows, cols) = match trans {
        Trans::No => (m, n),
        Trans::Yes => (n, m),
    };
    matvec(
        (rows, cols),
        |r, c| op(a, lda, trans, r, c),
        alpha,
        x,
        beta,
        y,
    );
}

/// ?symv: y = alpha A x + beta y, A symmetric n x n from its `uplo` triangle.
#[allow(clippy::too_many_arguments)] // the BLAS argument list
pub fn symv<T: Real>(
    uplo: Uplo,
    n: usize,
    alpha: T,
    a: &[T],
    lda: usize,
    x: (&[T], Stride),
    beta: T,
    y: (&mut [T], Stride),
) {
    matvec((n, n), |r, c| sym(a, lda, uplo, r, c), alpha, x, beta, y);
}

/// y = alpha M x + beta y for the rows x cols matrix whose (r, c) is
/// `elem(r, c)`: the loop of ?gemv and ?symv.
fn matvec<T: Real>(
    (rows, cols): (usize, usize),
    elem: impl Fn(usize, usize) -> T,
    alpha: T,
    (xs, xi): (&[T], Stride),
    beta: T,
    (ys, yi): (&mut [T], Stride),
) {
    for r in 0..rows {
        let mut acc = T::zero();
        if alpha != T::zero() {
            for c in 0..cols {
                acc += elem(r, c) * xs[xi.at(c)];
            }
        }
        let e = &mut ys[yi.at(r)];
        *e = update(*e, beta, alpha, acc);
    }
}

/// ?syrk: C = alpha op(A) op(A)' + beta C on C's `uplo` triangle; op(A) is
/// n x k (`Trans::No`: A is n x k; `Trans::Yes`: A is k x n).
#[allow(clippy::too_many_arguments)] // the BLAS argument list
pub fn syrk<T: Real>(
    uplo: Uplo,
    trans: Trans,
    n: usize,
    k: usize,
    alpha: T,
    a: &[T],
    lda: usize,
    beta: T,
    c: &mut [T],
    ldc: usize,
) {
    let t = |i: usize, l: usize| op(a, lda, trans, i, l);
    triangle(uplo, (n, k), alpha, beta, (c, ldc), |i, j, l| {
        t(i, l) * t(j, l)
    });
}

/// ?syr2k: C = alpha (op(A) op(B)' + op(B) op(A)') + beta C on C's `uplo`
/// triangle; op(A), op(B) are n x k.
#[allow(clippy::too_many_arguments)] // the BLAS argument list
pub fn syr2k<T: Real>(
    uplo: Uplo,
    n: usize,
    k: usize,
    alpha: T,
    a: Operand<T>,
    b: Operand<T>,
    beta: T,
    c: &mut [T],
    ldc: usize,
) {
    let ta = |i: usize, l: usize| op(a.data, a.ld, a.trans, i, l);
    let tb = |i: usize, l: usize| op(b.data, b.ld, b.trans, i, l);
    triangle(uplo, (n, k), alpha, beta, (c, ldc), |i, j, l| {
        ta(i, l) * tb(j, l) + tb(i, l) * ta(j, l)
    });
}

/// C = alpha S + beta C on C's `uplo` triangle, S(i, j) = sum over l < k of
/// `term(i, j, l)`: the loop of ?syrk and ?syr2k.
fn triangle<T: Real>(
    uplo: Uplo,
    (n, k): (usize, usize),
    alpha: T,
    beta: T,
    (c, ldc): (&mut [T], usize),
    term: impl Fn(usize, usize, usize) -> T,
) {
    for j in 0..n {
        for i in (0..n).filter(|&i| in_triangle(uplo, i, j)) {
            let mut acc = T::zero();
            if alpha != T::zero() {
                for l in 0..k {
                    acc += term(i, j, l);
                }
            }
            let e = &mut c[i + j * ldc];
            *e = update(*e, beta, alpha, acc);
        }
    }
}

/// Index of factor element L(i, j), i >= j, of a Cholesky factor stored in
/// `uplo` (Upper: U = L', so L(i, j) = U(j, i)).
fn chol_at(uplo: Uplo, lda: usize, i: usize, j: usize) -> usize {
    match uplo {
        Uplo::Lower => i + j * lda,
        Uplo::Upper => j + i * lda,
    }
}

/// ?potrf: the Cholesky factor of the symmetric A in place (A = L L' or
/// U'U); the other triangle untouched. Ok, or Err(j) (1-based) when the
/// leading minor of order j is not positive definite.
pub fn potrf<T: Real>(uplo: Uplo, n: usize, a: &mut [T], lda: usize) -> Result<(), usize> {
    for j in 0..n {
        let mut d = a[chol_at(uplo, lda, j, j)];
        for l in 0..j {
            let v = a[chol_at(uplo, lda, j, l)];
            d -= v * v;
        }
        // not `d <= 0` alone: a NaN fails too
        if d.partial_cmp(&T::zero()) != Some(core::cmp::Ordering::Greater) {
            a[chol_at(uplo, lda, j, j)] = d;
            return Err(j + 1);
        }
        let djj = d.sqrt();
        a[chol_at(uplo, lda, j, j)] = djj;
        for i in j + 1..n {
            let mut s = a[chol_at(uplo, lda, i, j)];
            for l in 0..j {
                s -= a[chol_at(uplo, lda, i, l)] * a[chol_at(uplo, lda, j, l)];
            }
            a[chol_at(uplo, lda, i, j)] = s / djj;
        }
    }
    Ok(())
}

/// ?potrs: solve A X = B with the factor of [`potrf`]; B is n x nrhs.
#[allow(clippy::too_many_arguments)] // the LAPACK argument list
pub fn potrs<T: Real>(
    uplo: Uplo,
    n: usize,
    nrhs: usize,
    a: &[T],
    lda: usize,
    b: &mut [T],
    ldb: usize,
) {
    for c in 0..nrhs {
        let col = &mut b[c * ldb..];
        // L y = b
        for i in 0..n {
            let mut s = col[i];
            for l in 0..i {
                s -= a[chol_at(uplo, lda, i, l)] * col[l];
            }
            col[i] = s / a[chol_at(uplo, lda, i, i)];
        }
        // L' x = y
        for i in (0..n).rev() {
            let mut s = col[i];
            for l in i + 1..n {
                s -= a[chol_at(uplo, lda, l, i)] * col[l];
            }
            col[i] = s / a[chol_at(uplo, lda, i, i)];
        }
    }
}

/// ?gesv: solve A X = B by LU with partial pivoting (A = P L U in place,
/// `ipiv` 1-based as LAPACK's); B is n x nrhs. Err(j) (1-based) when U(j, j)
/// is exactly zero: the factor is complete, the solve is not done.
#[allow(clippy::too_many_arguments)] // the LAPACK argument list
pub fn gesv<T: Real>(
    n: usize,
    nrhs: usize,
    a: &mut [T],
    lda: usize,
    ipiv: &mut [i32],
    b: &mut [T],
    ldb: usize,
) -> Result<(), usize> {
    let mut singular = None;
    for j in 0..n {
        // the first row of largest magnitude, as LAPACK's i?amax
        let mut p = j;
        for i in j + 1..n {
            if a[i + j * lda].abs() > a[p + j * lda].abs() {
                p = i;
            }
        }
        ipiv[j] = (p + 1) as i32;
        if p != j {
            for c in 0..n {
                a.swap(j + c * lda, p + c * lda);
            }
        }
        let d = a[j + j * lda];
        if d == T::zero() {
            singular.get_or_insert(j + 1);
            continue;
        }
        for i in j + 1..n {
            a[i + j * lda] /= d;
        }
        for c in j + 1..n {
            let u = a[j + c * lda];
            for i in j + 1..n {
                let l = a[i + j * lda];
                a[i + c * lda] -= l * u;
            }
        }
    }
    if let Some(j) = singular {
        return Err(j);
    }
    for c in 0..nrhs {
        let col = &mut b[c * ldb..];
        for (j, &p) in ipiv.iter().enumerate().take(n) {
            col.swap(j, p as usize - 1);
        }
        for i in 0..n {
            let mut s = col[i];
            for l in 0..i {
                s -= a[i + l * lda] * col[l];
            }
            col[i] = s;
        }
        for i in (0..n).rev() {
            let mut s = col[i];
            for l in i + 1..n {
                s -= a[i + l * lda] * col[l];
            }
            col[i] = s / a[i + i * lda];
        }
    }
    Ok(())
}

/// Iterations the eigen decomposition and the SVD may take, per dimension,
/// before they report no convergence (LAPACK's info > 0).
const ITERATIONS_PER_DIM: usize = 1000;

/// ?syevr with range 'A': every eigenvalue of the symmetric A (from its
/// `uplo` triangle) in ascending order, and with `vectors` the orthonormal
/// eigenvectors as the columns of an n x n matrix. None if the iteration
/// does not converge.
pub fn syevr<T: Real>(
    uplo: Uplo,
    n: usize,
    a: &[T],
    lda: usize,
    vectors: bool,
) -> Option<(Vec<T>, Option<DMatrix<T>>)> {
    let m = DMatrix::from_fn(n, n, |i, j| sym(a, lda, uplo, i, j));
    let eig =
        nalgebra::SymmetricEigen::try_new(m, T::default_epsilon(), ITERATIONS_PER_DIM * n.max(1))?;
    let mut order: Vec<usize> = (0..n).collect();
    // ties keep their index order: the same order on every run
    order.sort_by(|&p, &q| {
        eig.eigenvalues[p]
            .partial_cmp(&eig.eigenvalues[q])
            .unwrap_or(core::cmp::Ordering::Equal)
            .then(p.cmp(&q))
    });
    let w: Vec<T> = order.iter().map(|&p| eig.eigenvalues[p]).collect();
    let z = vectors.then(|| DMatrix::from_fn(n, n, |i, c| eig.eigenvectors[(i, order[c])]));
    Some((w, z))
}

/// The thin SVD of the m x n A: singular values in descending order, U
/// (m x min(m, n)) and V' (min(m, n) x n) when asked. None if the iteration
/// does not converge.
pub type Svd<T> = (Vec<T>, Option<DMatrix<T>>, Option<DMatrix<T>>);

/// ?gesdd / ?gesvd: see [`Svd`].
pub fn svd<T: Real>(
    m: usize,
    n: usize,
    a: &[T],
    lda: usize,
    want_u: bool,
    want_vt: bool,
) -> Option<Svd<T>> {
    let mat = DMatrix::from_fn(m, n, |i, j| a[i + j * lda]);
    let s = nalgebra::SVD::try_new(
        mat,
        want_u,
        want_vt,
        T::default_epsilon(),
        ITERATIONS_PER_DIM * m.max(n).max(1),
    )?;
    Some((s.singular_values.iter().copied().collect(), s.u, s.v_t))
}

#[cfg(test)]
mod tests;
