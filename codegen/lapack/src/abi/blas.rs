//! The BLAS entry points' argument checks (an illegal argument stops the
//! process, as the reference XERBLA does) over [`crate::dense`].

use super::{chr, dim, get, lead, stride, trans, uplo, view, view_mut, xerbla};
use crate::dense::{self, Operand, Real, Shape, Trans};
use core::ffi::{c_char, c_int};

#[allow(clippy::too_many_arguments)] // the BLAS argument list
pub(super) unsafe fn gemm<T: Real>(
    name: &str,
    (ta, tb): (*const c_char, *const c_char),
    (m, n, k): (*const c_int, *const c_int, *const c_int),
    alpha: *const T,
    (a, lda): (*const T, *const c_int),
    (b, ldb): (*const T, *const c_int),
    beta: *const T,
    (c, ldc): (*mut T, *const c_int),
) {
    // SAFETY (this block and the ones below): the Fortran interface.
    let (ta, tb) = unsafe { (chr(ta), chr(tb)) };
    let Some(opa) = trans(ta) else {
        xerbla(name, 1)
    };
    let Some(opb) = trans(tb) else {
        xerbla(name, 2)
    };
    let Some(m) = dim(unsafe { get(m) }) else {
        xerbla(name, 3)
    };
    let Some(n) = dim(unsafe { get(n) }) else {
        xerbla(name, 4)
    };
    let Some(k) = dim(unsafe { get(k) }) else {
        xerbla(name, 5)
    };
    let (ar, ac) = if opa == Trans::No { (m, k) } else { (k, m) };
    let (br, bc) = if opb == Trans::No { (k, n) } else { (n, k) };
    let Some(lda) = lead(unsafe { get(lda) }, ar) else {
        xerbla(name, 8)
    };
    let Some(ldb) = lead(unsafe { get(ldb) }, br) else {
        xerbla(name, 10)
    };
    let Some(ldc) = lead(unsafe { get(ldc) }, m) else {
        xerbla(name, 13)
    };
    let (alpha, beta) = unsafe { (get(alpha), get(beta)) };
    let a = Operand {
        data: unsafe { view(a, dense::span(ar, ac, lda)) },
        ld: lda,
        trans: opa,
    };
    let b = Operand {
        data: unsafe { view(b, dense::span(br, bc, ldb)) },
        ld: ldb,
        trans: opb,
    };
    let c = unsafe { view_mut(c, dense::span(m, n, ldc)) };
    dense::gemm(Shape { m, n, k }, alpha, a, b, beta, c, ldc);
}

#[allow(clippy::too_many_arguments)] // the BLAS argument list
pub(super) unsafe fn gemv<T: Real>(
    name: &str,
    tr: *const c_char,
    m: *const c_int,
    n: *const c_int,
    alpha: *const T,
    (a, lda): (*const T, *const c_int),
    (x, incx): (*const T, *const c_int),
    beta: *const T,
    (y, incy): (*mut T, *const c_int),
) {
    let Some(t) = trans(unsafe { chr(tr) }) else {
        xerbla(name, 1)
    };
    let Some(m) = dim(unsafe { get(m) }) else {
        xerbla(name, 2)
    };
    let Some(n) = dim(unsafe { get(n) }) else {
        xerbla(name, 3)
    };
    let Some(lda) = lead(unsafe { get(lda) }, m) else {
        xerbla(name, 6)
    };
    let (lx, ly) = if t == Trans::No { (n, m) } else { (m, n) };
    let Some(sx) = stride(lx, unsafe { get(incx) }) else {
        xerbla(name, 8)
    };
    let Some(sy) = stride(ly, unsafe { get(incy) }) else {
        xerbla(name, 11)
    };
    let (alpha, beta) = unsafe { (get(alpha), get(beta)) };
    let a = unsafe { view(a, dense::span(m, n, lda)) };
    let x = unsafe { view(x, sx.span()) };
    let y = unsafe { view_mut(y, sy.span()) };
    dense::gemv(t, m, n, alpha, a, lda, (x, sx), beta, (y, sy));
}

#[allow(clippy::too_many_arguments)] // the BLAS argument list
pub(super) unsafe fn symv<T: Real>(
    name: &str,
    ul: *const c_char,
    n: *const c_int,
    alpha: *const T,
    (a, lda): (*const T, *const c_int),
    (x, incx): (*const T, *const c_int),
    beta: *const T,
    (y, incy): (*mut T, *const c_int),
) {
    let Some(u) = uplo(unsafe { chr(ul) }) else {
        xerbla(name, 1)
    };
    let Some(n) = dim(unsafe { get(n) }) else {
        xerbla(name, 2)
    };
    let Some(lda) = lead(unsafe { get(lda) }, n) else {
        xerbla(name, 5)
    };
    let Some(sx) = stride(n, unsafe { get(incx) }) else {
        xerbla(name, 7)
    };
    let Some(sy) = stride(n, unsafe { get(incy) }) else {
        xerbla(name, 10)
    };
    let (alpha, beta) = unsafe { (get(alpha), get(beta)) };
    let a = unsafe { view(a, dense::span(n, n, lda)) };
    let x = unsafe { view(x, sx.span()) };
    let y = unsafe { view_mut(y, sy.span()) };
    dense::symv(u, n, alpha, a, lda, (x, sx), beta, (y, sy));
}

#[allow(clippy::too_many_arguments)] // the BLAS argument list
pub(super) unsafe fn syr2k<T: Real>(
    name: &str,
    (ul, tr): (*const c_char, *const c_char),
    (n, k): (*const c_int, *const c_int),
    alpha: *const T,
    (a, lda): (*const T, *const c_int),
    b: Option<(*const T, *const c_int)>,
    beta: *const T,
    (c, ldc): (*mut T, *const c_int),
) {
    // syrk is syr2k without B: its argument numbers after A shift by two
    let shift = if b.is_some() { 2 } else { 0 };
    let Some(u) = uplo(unsafe { chr(ul) }) else {
        xerbla(name, 1)
    };
    let Some(t) = trans(unsafe { chr(tr) }) else {
        xerbla(name, 2)
    };
    let Some(n) = dim(unsafe { get(n) }) else {
        xerbla(name, 3)
    };
    let Some(k) = dim(unsafe { get(k) }) else {
        xerbla(name, 4)
    };
    let (rows, cols) = if t == Trans::No { (n, k) } else { (k, n) };
    let Some(lda) = lead(unsafe { get(lda) }, rows) else {
        xerbla(name, 7)
    };
    let Some(ldc) = lead(unsafe { get(ldc) }, n) else {
        xerbla(name, 10 + shift)
    };
    let (alpha, beta) = unsafe { (get(alpha), get(beta)) };
    let a = Operand {
        data: unsafe { view(a, dense::span(rows, cols, lda)) },
        ld: lda,
        trans: t,
    };
    let cm = unsafe { view_mut(c, dense::span(n, n, ldc)) };
    match b {
        None => dense::syrk(u, t, n, k, alpha, a.data, lda, beta, cm, ldc),
        Some((b, ldb)) => {
            let Some(ldb) = lead(unsafe { get(ldb) }, rows) else {
                xerbla(name, 9)
            };
            let b = Operand {
                data: unsafe { view(b, dense::span(rows, cols, ldb)) },
                ld: ldb,
                trans: t,
            };
            dense::syr2k(u, n, k, alpha, a, b, beta, cm, ldc);
        }
    }
}
