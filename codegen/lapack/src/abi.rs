//! The Fortran ABI of the routines (`dgemm_`, `ssyevr_`, ...), as the
//! `blas-sys` and `lapack-sys` crates declare them: every argument by pointer,
//! matrices column-major. Each entry point reads its scalars, checks the
//! arguments as the reference routines do, makes slices of exactly the
//! extent the dimensions give, and calls [`crate::dense`].
//!
//! An illegal argument to a BLAS routine stops the process with a message,
//! as the reference XERBLA does; a LAPACK routine returns it as `info = -i`,
//! its documented interface.
#![allow(clippy::missing_safety_doc)] // each entry point's contract is the routine's Fortran interface

use crate::dense::{self, Operand, Real, Shape, Stride, Trans, Uplo};
use core::ffi::{c_char, c_int};

/// The reference XERBLA: report the illegal argument and stop.
fn xerbla(routine: &str, arg: usize) -> ! {
    eprintln!("dswmpc-lapack: parameter {arg} of {routine} had an illegal value");
    std::process::abort()
}

/// A scalar argument.
unsafe fn get<T: Copy>(p: *const T) -> T {
    // SAFETY: the caller passes a valid pointer to each scalar (Fortran ABI).
    unsafe { *p }
}

/// A character argument, upper case.
unsafe fn chr(p: *const c_char) -> u8 {
    // SAFETY: as `get`.
    (unsafe { *p } as u8).to_ascii_uppercase()
}

/// `len` elements at `p` (none: any pointer, even null).
unsafe fn view<'a, T>(p: *const T, len: usize) -> &'a [T] {
    if len == 0 {
        &[]
    } else {
        // SAFETY: the routine's interface makes `p` valid for the extent its
        // dimensions give, which is `len`.
        unsafe { core::slice::from_raw_parts(p, len) }
    }
}

/// As [`view`], writable.
unsafe fn view_mut<'a, T>(p: *mut T, len: usize) -> &'a mut [T] {
    if len == 0 {
        &mut []
    } else {
        // SAFETY: as `view`; the routine's outputs do not alias its inputs.
        unsafe { core::slice::from_raw_parts_mut(p, len) }
    }
}

fn trans(c: u8) -> Option<Trans> {
    match c {
        b'N' => Some(Trans::No),
        b'T' | b'C' => Some(Trans::Yes),
        _ => None,
    }
}

fn uplo(c: u8) -> Option<Uplo> {
    match c {
        b'U' => Some(Uplo::Upper),
        b'L' => Some(Uplo::Lower),
        _ => None,
    }
}

/// A dimension: non-negative.
fn dim(v: c_int) -> Option<usize> {
    usize::try_from(v).ok()
}

/// A leading dimension for `rows` rows: at least max(1, rows).
fn lead(v: c_int, rows: usize) -> Option<usize> {
    dim(v).filter(|&ld| ld >= rows.max(1))
}

/// A vector increment: non-zero.
fn stride(len: usize, inc: c_int) -> Option<Stride> {
    (inc != 0).then_some(Stride {
        len,
        inc: inc as isize,
    })
}

#[allow(clippy::too_many_arguments)] // the BLAS argument list
unsafe fn gemm<T: Real>(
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
unsafe fn gemv<T: Real>(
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
unsafe fn symv<T: Real>(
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
unsafe fn syr2k<T: Real>(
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

/// Store a LAPACK result code.
unsafe fn set_info(info: *mut c_int, v: i64) {
    // SAFETY: the interface's output scalar.
    unsafe { *info = v as c_int };
}

unsafe fn potrf<T: Real>(
    ul: *const c_char,
    n: *const c_int,
    a: *mut T,
    lda: *const c_int,
    info: *mut c_int,
) {
    let Some(u) = uplo(unsafe { chr(ul) }) else {
        return unsafe { set_info(info, -1) };
    };
    let Some(n) = dim(unsafe { get(n) }) else {
        return unsafe { set_info(info, -2) };
    };
    let Some(lda) = lead(unsafe { get(lda) }, n) else {
        return unsafe { set_info(info, -4) };
    };
    let a = unsafe { view_mut(a, dense::span(n, n, lda)) };
    let code = match dense::potrf(u, n, a, lda) {
        Ok(()) => 0,
        Err(j) => j as i64,
    };
    unsafe { set_info(info, code) };
}

#[allow(clippy::too_many_arguments)] // the LAPACK argument list
unsafe fn potrs<T: Real>(
    ul: *const c_char,
    n: *const c_int,
    nrhs: *const c_int,
    a: *const T,
    lda: *const c_int,
    b: *mut T,
    ldb: *const c_int,
    info: *mut c_int,
) {
    let Some(u) = uplo(unsafe { chr(ul) }) else {
        return unsafe { set_info(info, -1) };
    };
    let Some(n) = dim(unsafe { get(n) }) else {
        return unsafe { set_info(info, -2) };
    };
    let Some(nrhs) = dim(unsafe { get(nrhs) }) else {
        return unsafe { set_info(info, -3) };
    };
    let Some(lda) = lead(unsafe { get(lda) }, n) else {
        return unsafe { set_info(info, -5) };
    };
    let Some(ldb) = lead(unsafe { get(ldb) }, n) else {
        return unsafe { set_info(info, -7) };
    };
    let a = unsafe { view(a, dense::span(n, n, lda)) };
    let b = unsafe { view_mut(b, dense::span(n, nrhs, ldb)) };
    dense::potrs(u, n, nrhs, a, lda, b, ldb);
    unsafe { set_info(info, 0) };
}

#[allow(clippy::too_many_arguments)] // the LAPACK argument list
unsafe fn gesv<T: Real>(
    n: *const c_int,
    nrhs: *const c_int,
    a: *mut T,
    lda: *const c_int,
    ipiv: *mut c_int,
    b: *mut T,
    ldb: *const c_int,
    info: *mut c_int,
) {
    let Some(n) = dim(unsafe { get(n) }) else {
        return unsafe { set_info(info, -1) };
    };
    let Some(nrhs) = dim(unsafe { get(nrhs) }) else {
        return unsafe { set_info(info, -2) };
    };
    let Some(lda) = lead(unsafe { get(lda) }, n) else {
        return unsafe { set_info(info, -4) };
    };
    let Some(ldb) = lead(unsafe { get(ldb) }, n) else {
        return unsafe { set_info(info, -7) };
    };
    let a = unsafe { view_mut(a, dense::span(n, n, lda)) };
    let ipiv = unsafe { view_mut(ipiv, n) };
    let b = unsafe { view_mut(b, dense::span(n, nrhs, ldb)) };
    let code = match dense::gesv(n, nrhs, a, lda, ipiv, b, ldb) {
        Ok(()) => 0,
        Err(j) => j as i64,
    };
    unsafe { set_info(info, code) };
}

/// The workspace sizes a query returns: the reference routines' minimums
/// (the routines here allocate their own and read none of it).
fn workspace(n: usize, per: usize) -> usize {
    (per * n).max(1)
}

/// The eigen decomposition's outputs: W, and Z with its leading dimension.
struct EigOut<T> {
    m: *mut c_int,
    w: *mut T,
    z: *mut T,
    ldz: *const c_int,
    isuppz: *mut c_int,
}

/// The workspace arguments of a LAPACK routine.
struct Work<T> {
    work: *mut T,
    lwork: *const c_int,
    iwork: *mut c_int,
    liwork: *const c_int,
}

#[allow(clippy::too_many_arguments)] // the LAPACK argument list
unsafe fn syevr<T: Real>(
    (jobz, range, ul): (*const c_char, *const c_char, *const c_char),
    n: *const c_int,
    a: *mut T,
    lda: *const c_int,
    out: EigOut<T>,
    ws: Work<T>,
    info: *mut c_int,
) {
    let vectors = match unsafe { chr(jobz) } {
        b'V' => true,
        b'N' => false,
        _ => return unsafe { set_info(info, -1) },
    };
    // only the whole spectrum, which is what Clarabel asks for
    if unsafe { chr(range) } != b'A' {
        return unsafe { set_info(info, -2) };
    }
    let Some(u) = uplo(unsafe { chr(ul) }) else {
        return unsafe { set_info(info, -3) };
    };
    let Some(n) = dim(unsafe { get(n) }) else {
        return unsafe { set_info(info, -4) };
    };
    let Some(lda) = lead(unsafe { get(lda) }, n) else {
        return unsafe { set_info(info, -6) };
    };
    let ldz_rows = if vectors { n } else { 1 };
    let Some(ldz) = lead(unsafe { get(out.ldz) }, ldz_rows) else {
        return unsafe { set_info(info, -15) };
    };
    let (lwork, liwork) = unsafe { (get(ws.lwork), get(ws.liwork)) };
    if lwork == -1 || liwork == -1 {
        // a workspace query
        unsafe {
            *ws.work = nalgebra::convert(workspace(n, 26) as f64);
            *ws.iwork = workspace(n, 10) as c_int;
            set_info(info, 0);
        }
        return;
    }
    let a = unsafe { view(a.cast_const(), dense::span(n, n, lda)) };
    let Some((w, z)) = dense::syevr(u, n, a, lda, vectors) else {
        return unsafe { set_info(info, 1) };
    };
    unsafe {
        *out.m = n as c_int;
        view_mut(out.w, n).copy_from_slice(&w);
    }
    if let Some(z) = z {
        let zs = unsafe { view_mut(out.z, dense::span(n, n, ldz)) };
        for c in 0..n {
            for r in 0..n {
                zs[r + c * ldz] = z[(r, c)];
            }
        }
        // every eigenvector's support is taken as all of 1..n
        let sup = unsafe { view_mut(out.isuppz, 2 * n) };
        for c in 0..n {
            sup[2 * c] = 1;
            sup[2 * c + 1] = n as c_int;
        }
    }
    unsafe { set_info(info, 0) };
}

/// What an SVD routine is asked for, from its job characters.
#[derive(Clone, Copy, PartialEq)]
enum Job {
    None,
    Thin,
}

fn job(c: u8, square: bool) -> Option<Job> {
    match c {
        b'N' => Some(Job::None),
        b'S' => Some(Job::Thin),
        // all columns: the thin factor when the matrix is square
        b'A' if square => Some(Job::Thin),
        _ => None,
    }
}

/// The SVD's outputs: S, U and V' with their leading dimensions.
struct SvdOut<T> {
    s: *mut T,
    u: *mut T,
    ldu: *const c_int,
    vt: *mut T,
    ldvt: *const c_int,
}

/// ?gesdd and ?gesvd: `jobs` is (U's job, V's job); `argno` the argument
/// numbers of U's job, V's job, m, n, lda, ldu and ldvt.
#[allow(clippy::too_many_arguments)] // the LAPACK argument list
unsafe fn svd<T: Real>(
    jobs: (u8, u8),
    argno: [i64; 7],
    m: *const c_int,
    n: *const c_int,
    a: *mut T,
    lda: *const c_int,
    out: SvdOut<T>,
    (work, lwork): (*mut T, *const c_int),
    info: *mut c_int,
) {
    let Some(m) = dim(unsafe { get(m) }) else {
        return unsafe { set_info(info, -argno[2]) };
    };
    let Some(n) = dim(unsafe { get(n) }) else {
        return unsafe { set_info(info, -argno[3]) };
    };
    let square = m == n;
    let Some(ju) = job(jobs.0, square) else {
        return unsafe { set_info(info, -argno[0]) };
    };
    let Some(jv) = job(jobs.1, square) else {
        return unsafe { set_info(info, -argno[1]) };
    };
    let k = m.min(n);
    let Some(lda) = lead(unsafe { get(lda) }, m) else {
        return unsafe { set_info(info, -argno[4]) };
    };
    let ldu_rows = if ju == Job::Thin { m } else { 1 };
    let Some(ldu) = lead(unsafe { get(out.ldu) }, ldu_rows) else {
        return unsafe { set_info(info, -argno[5]) };
    };
    let ldvt_rows = if jv == Job::Thin { k } else { 1 };
    let Some(ldvt) = lead(unsafe { get(out.ldvt) }, ldvt_rows) else {
        return unsafe { set_info(info, -argno[6]) };
    };
    if unsafe { get(lwork) } == -1 {
        unsafe {
            *work = nalgebra::convert(workspace(k * k + 4 * k + m.max(n), 4) as f64);
            set_info(info, 0);
        }
        return;
    }
    let a = unsafe { view(a.cast_const(), dense::span(m, n, lda)) };
    let Some((s, u, vt)) = dense::svd(m, n, a, lda, ju == Job::Thin, jv == Job::Thin) else {
        return unsafe { set_info(info, 1) };
    };
    unsafe { view_mut(out.s, k) }.copy_from_slice(&s);
    if let Some(u) = u {
        let us = unsafe { view_mut(out.u, dense::span(m, k, ldu)) };
        for c in 0..k {
            for r in 0..m {
                us[r + c * ldu] = u[(r, c)];
            }
        }
    }
    if let Some(vt) = vt {
        let vs = unsafe { view_mut(out.vt, dense::span(k, n, ldvt)) };
        for c in 0..n {
            for r in 0..k {
                vs[r + c * ldvt] = vt[(r, c)];
            }
        }
    }
    unsafe { set_info(info, 0) };
}

/// The exported entry points of one element type.
macro_rules! entry_points {
    ($T:ty, $gemm:ident, $gemv:ident, $symv:ident, $syrk:ident, $syr2k:ident,
     $potrf:ident, $potrs:ident, $gesv:ident, $syevr:ident, $gesdd:ident, $gesvd:ident) => {
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $gemm(
            transa: *const c_char,
            transb: *const c_char,
            m: *const c_int,
            n: *const c_int,
            k: *const c_int,
            alpha: *const $T,
            a: *const $T,
            lda: *const c_int,
            b: *const $T,
            ldb: *const c_int,
            beta: *const $T,
            c: *mut $T,
            ldc: *const c_int,
        ) {
            unsafe {
                gemm(
                    stringify!($gemm),
                    (transa, transb),
                    (m, n, k),
                    alpha,
                    (a, lda),
                    (b, ldb),
                    beta,
                    (c, ldc),
                )
            }
        }

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $gemv(
            trans: *const c_char,
            m: *const c_int,
            n: *const c_int,
            alpha: *const $T,
            a: *const $T,
            lda: *const c_int,
            x: *const $T,
            incx: *const c_int,
            beta: *const $T,
            y: *mut $T,
            incy: *const c_int,
        ) {
            unsafe {
                gemv(
                    stringify!($gemv),
                    trans,
                    m,
                    n,
                    alpha,
                    (a, lda),
                    (x, incx),
                    beta,
                    (y, incy),
                )
            }
        }

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $symv(
            uplo: *const c_char,
            n: *const c_int,
            alpha: *const $T,
            a: *const $T,
            lda: *const c_int,
            x: *const $T,
            incx: *const c_int,
            beta: *const $T,
            y: *mut $T,
            incy: *const c_int,
        ) {
            unsafe {
                symv(
                    stringify!($symv),
                    uplo,
                    n,
                    alpha,
                    (a, lda),
                    (x, incx),
                    beta,
                    (y, incy),
                )
            }
        }

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $syrk(
            uplo: *const c_char,
            trans: *const c_char,
            n: *const c_int,
            k: *const c_int,
            alpha: *const $T,
            a: *const $T,
            lda: *const c_int,
            beta: *const $T,
            c: *mut $T,
            ldc: *const c_int,
        ) {
            unsafe {
                syr2k(
                    stringify!($syrk),
                    (uplo, trans),
                    (n, k),
                    alpha,
                    (a, lda),
                    None,
                    beta,
                    (c, ldc),
                )
            }
        }

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $syr2k(
            uplo: *const c_char,
            trans: *const c_char,
            n: *const c_int,
            k: *const c_int,
            alpha: *const $T,
            a: *const $T,
            lda: *const c_int,
            b: *const $T,
            ldb: *const c_int,
            beta: *const $T,
            c: *mut $T,
            ldc: *const c_int,
        ) {
            unsafe {
                syr2k(
                    stringify!($syr2k),
                    (uplo, trans),
                    (n, k),
                    alpha,
                    (a, lda),
                    Some((b, ldb)),
                    beta,
                    (c, ldc),
                )
            }
        }

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $potrf(
            uplo: *const c_char,
            n: *const c_int,
            a: *mut $T,
            lda: *const c_int,
            info: *mut c_int,
        ) {
            unsafe { potrf(uplo, n, a, lda, info) }
        }

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $potrs(
            uplo: *const c_char,
            n: *const c_int,
            nrhs: *const c_int,
            a: *const $T,
            lda: *const c_int,
            b: *mut $T,
            ldb: *const c_int,
            info: *mut c_int,
        ) {
            unsafe { potrs(uplo, n, nrhs, a, lda, b, ldb, info) }
        }

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $gesv(
            n: *const c_int,
            nrhs: *const c_int,
            a: *mut $T,
            lda: *const c_int,
            ipiv: *mut c_int,
            b: *mut $T,
            ldb: *const c_int,
            info: *mut c_int,
        ) {
            unsafe { gesv(n, nrhs, a, lda, ipiv, b, ldb, info) }
        }

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $syevr(
            jobz: *const c_char,
            range: *const c_char,
            uplo: *const c_char,
            n: *const c_int,
            a: *mut $T,
            lda: *const c_int,
            _vl: *const $T,
            _vu: *const $T,
            _il: *const c_int,
            _iu: *const c_int,
            _abstol: *const $T,
            m: *mut c_int,
            w: *mut $T,
            z: *mut $T,
            ldz: *const c_int,
            isuppz: *mut c_int,
            work: *mut $T,
            lwork: *const c_int,
            iwork: *mut c_int,
            liwork: *const c_int,
            info: *mut c_int,
        ) {
            unsafe {
                syevr(
                    (jobz, range, uplo),
                    n,
                    a,
                    lda,
                    EigOut {
                        m,
                        w,
                        z,
                        ldz,
                        isuppz,
                    },
                    Work {
                        work,
                        lwork,
                        iwork,
                        liwork,
                    },
                    info,
                )
            }
        }

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $gesdd(
            jobz: *const c_char,
            m: *const c_int,
            n: *const c_int,
            a: *mut $T,
            lda: *const c_int,
            s: *mut $T,
            u: *mut $T,
            ldu: *const c_int,
            vt: *mut $T,
            ldvt: *const c_int,
            work: *mut $T,
            lwork: *const c_int,
            _iwork: *mut c_int,
            info: *mut c_int,
        ) {
            unsafe {
                let j = chr(jobz);
                svd(
                    (j, j),
                    [1, 1, 2, 3, 5, 8, 10],
                    m,
                    n,
                    a,
                    lda,
                    SvdOut {
                        s,
                        u,
                        ldu,
                        vt,
                        ldvt,
                    },
                    (work, lwork),
                    info,
                )
            }
        }

        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $gesvd(
            jobu: *const c_char,
            jobvt: *const c_char,
            m: *const c_int,
            n: *const c_int,
            a: *mut $T,
            lda: *const c_int,
            s: *mut $T,
            u: *mut $T,
            ldu: *const c_int,
            vt: *mut $T,
            ldvt: *const c_int,
            work: *mut $T,
            lwork: *const c_int,
            info: *mut c_int,
        ) {
            unsafe {
                svd(
                    (chr(jobu), chr(jobvt)),
                    [1, 2, 3, 4, 6, 9, 11],
                    m,
                    n,
                    a,
                    lda,
                    SvdOut {
                        s,
                        u,
                        ldu,
                        vt,
                        ldvt,
                    },
                    (work, lwork),
                    info,
                )
            }
        }
    };
}

entry_points!(
    f64, dgemm_, dgemv_, dsymv_, dsyrk_, dsyr2k_, dpotrf_, dpotrs_, dgesv_, dsyevr_, dgesdd_,
    dgesvd_
);
entry_points!(
    f32, sgemm_, sgemv_, ssymv_, ssyrk_, ssyr2k_, spotrf_, spotrs_, sgesv_, ssyevr_, sgesdd_,
    sgesvd_
);
