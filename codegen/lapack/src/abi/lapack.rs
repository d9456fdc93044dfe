//! The LAPACK entry points' argument checks over [`crate::dense`]. Each
//! routine is a function returning its `info`: `Err(-i)` for an illegal
//! argument i (the documented interface), `Ok(0)` on success, `Ok(j > 0)`
//! for the routine's own failure; [`finish`] stores it.

use super::{chr, dim, get, lead, uplo, view, view_mut};
use crate::dense::{self, Real};
use core::ffi::{c_char, c_int};
use nalgebra::DMatrix;

/// Store a LAPACK result code.
pub(super) unsafe fn finish(info: *mut c_int, code: Result<i64, i64>) {
    let v = code.unwrap_or_else(|e| e);
    // SAFETY: the interface's output scalar.
    unsafe { *info = v as c_int };
}

/// `m` into the column-major slice `out` with leading dimension `ld`.
fn store<T: Real>(m: &DMatrix<T>, out: &mut [T], ld: usize) {
    for c in 0..m.ncols() {
        for r in 0..m.nrows() {
            out[r + c * ld] = m[(r, c)];
        }
    }
}

/// A dense routine's failure index as LAPACK's positive info.
fn code(r: Result<(), usize>) -> i64 {
    match r {
        Ok(()) => 0,
        Err(j) => j as i64,
    }
}

/// The workspace sizes a query returns: the reference routines' minimums
/// (the routines here allocate their own and read none of it).
fn workspace(n: usize, per: usize) -> usize {
    (per * n).max(1)
}

pub(super) unsafe fn potrf<T: Real>(
    ul: *const c_char,
    n: *const c_int,
    a: *mut T,
    lda: *const c_int,
) -> Result<i64, i64> {
    let u = uplo(unsafe { chr(ul) }).ok_or(-1)?;
    let n = dim(unsafe { get(n) }).ok_or(-2)?;
    let lda = lead(unsafe { get(lda) }, n).ok_or(-4)?;
    let a = unsafe { view_mut(a, dense::span(n, n, lda)) };
    Ok(code(dense::potrf(u, n, a, lda)))
}

/// A right-hand side B of a solve, n x nrhs, by pointers.
pub(super) struct Rhs<T> {
    pub nrhs: *const c_int,
    pub b: *mut T,
    pub ldb: *const c_int,
}

impl<T> Rhs<T> {
    /// (nrhs, B, ldb), with the argument numbers of nrhs and ldb.
    unsafe fn get<'a>(
        &self,
        n: usize,
        argno: (i64, i64),
    ) -> Result<(usize, &'a mut [T], usize), i64> {
        let nrhs = dim(unsafe { get(self.nrhs) }).ok_or(-argno.0)?;
        let ldb = lead(unsafe { get(self.ldb) }, n).ok_or(-argno.1)?;
        Ok((
            nrhs,
            unsafe { view_mut(self.b, dense::span(n, nrhs, ldb)) },
            ldb,
        ))
    }
}

pub(super) unsafe fn potrs<T: Real>(
    ul: *const c_char,
    n: *const c_int,
    a: *const T,
    lda: *const c_int,
    rhs: Rhs<T>,
) -> Result<i64, i64> {
    let u = uplo(unsafe { chr(ul) }).ok_or(-1)?;
    let n = dim(unsafe { get(n) }).ok_or(-2)?;
    let lda = lead(unsafe { get(lda) }, n).ok_or(-5)?;
    let (nrhs, b, ldb) = unsafe { rhs.get(n, (3, 7)) }?;
    let a = unsafe { view(a, dense::span(n, n, lda)) };
    dense::potrs(u, n, nrhs, a, lda, b, ldb);
    Ok(0)
}

pub(super) unsafe fn gesv<T: Real>(
    n: *const c_int,
    a: *mut T,
    lda: *const c_int,
    ipiv: *mut c_int,
    rhs: Rhs<T>,
) -> Result<i64, i64> {
    let n = dim(unsafe { get(n) }).ok_or(-1)?;
    let lda = lead(unsafe { get(lda) }, n).ok_or(-4)?;
    let (nrhs, b, ldb) = unsafe { rhs.get(n, (2, 7)) }?;
    let a = unsafe { view_mut(a, dense::span(n, n, lda)) };
    let ipiv = unsafe { view_mut(ipiv, n) };
    Ok(code(dense::gesv(n, nrhs, a, lda, ipiv, b, ldb)))
}

/// The eigen decomposition's outputs: W, and Z with its leading dimension.
pub(super) struct EigOut<T> {
    pub m: *mut c_int,
    pub w: *mut T,
    pub z: *mut T,
    pub ldz: *const c_int,
    pub isuppz: *mut c_int,
}

/// The workspace arguments of a LAPACK routine.
pub(super) struct Work<T> {
    pub work: *mut T,
    pub lwork: *const c_int,
    pub iwork: *mut c_int,
    pub liwork: *const c_int,
}

pub(super) unsafe fn syevr<T: Real>(
    (jobz, range, ul): (*const c_char, *const c_char, *const c_char),
    (n, a, lda): (*const c_int, *mut T, *const c_int),
    out: EigOut<T>,
    ws: Work<T>,
) -> Result<i64, i64> {
    let vectors = match unsafe { chr(jobz) } {
        b'V' => true,
        b'N' => false,
        _ => return Err(-1),
    };
    // only the whole spectrum, which is what Clarabel asks for
    if unsafe { chr(range) } != b'A' {
        return Err(-2);
    }
    let u = uplo(unsafe { chr(ul) }).ok_or(-3)?;
    let n = dim(unsafe { get(n) }).ok_or(-4)?;
    let lda = lead(unsafe { get(lda) }, n).ok_or(-6)?;
    let ldz = lead(unsafe { get(out.ldz) }, if vectors { n } else { 1 }).ok_or(-15)?;
    if unsafe { get(ws.lwork) } == -1 || unsafe { get(ws.liwork) } == -1 {
        // a workspace query
        unsafe {
            *ws.work = nalgebra::convert(workspace(n, 26) as f64);
            *ws.iwork = workspace(n, 10) as c_int;
        }
        return Ok(0);
    }
    let a = unsafe { view(a.cast_const(), dense::span(n, n, lda)) };
    let Some((w, z)) = dense::syevr(u, n, a, lda, vectors) else {
        return Ok(1);
    };
    unsafe {
        *out.m = n as c_int;
        view_mut(out.w, n).copy_from_slice(&w);
    }
    if let Some(z) = z {
        store(&z, unsafe { view_mut(out.z, dense::span(n, n, ldz)) }, ldz);
        // every eigenvector's support is taken as all of 1..n
        let sup = unsafe { view_mut(out.isuppz, 2 * n) };
        for c in 0..n {
            sup[2 * c] = 1;
            sup[2 * c + 1] = n as c_int;
        }
    }
    Ok(0)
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
pub(super) struct SvdOut<T> {
    pub s: *mut T,
    pub u: *mut T,
    pub ldu: *const c_int,
    pub vt: *mut T,
    pub ldvt: *const c_int,
}

/// ?gesdd and ?gesvd: `jobs` is (U's job, V's job); `argno` the argument
/// numbers of U's job, V's job, m, n, lda, ldu and ldvt.
pub(super) unsafe fn svd<T: Real>(
    (jobs, argno): ((u8, u8), [i64; 7]),
    (m, n, a, lda): (*const c_int, *const c_int, *mut T, *const c_int),
    out: SvdOut<T>,
    (work, lwork): (*mut T, *const c_int),
) -> Result<i64, i64> {
    let m = dim(unsafe { get(m) }).ok_or(-argno[2])?;
    let n = dim(unsafe { get(n) }).ok_or(-argno[3])?;
    let ju = job(jobs.0, m == n).ok_or(-argno[0])?;
    let jv = job(jobs.1, m == n).ok_or(-argno[1])?;
    let k = m.min(n);
    let lda = lead(unsafe { get(lda) }, m).ok_or(-argno[4])?;
    let ldu =
        lead(unsafe { get(out.ldu) }, if ju == Job::Thin { m } else { 1 }).ok_or(-argno[5])?;
    let ldvt = lead(
        unsafe { get(out.ldvt) },
        if jv == Job::Thin { k } else { 1 },
    )
    .ok_or(-argno[6])?;
    if unsafe { get(lwork) } == -1 {
        unsafe { *work = nalgebra::convert(workspace(k * k + 4 * k + m.max(n), 4) as f64) };
        return Ok(0);
    }
    let a = unsafe { view(a.cast_const(), dense::span(m, n, lda)) };
    let Some((s, u, vt)) = dense::svd(m, n, a, lda, ju == Job::Thin, jv == Job::Thin) else {
        return Ok(1);
    };
    unsafe { view_mut(out.s, k) }.copy_from_slice(&s);
    if let Some(u) = u {
        store(&u, unsafe { view_mut(out.u, dense::span(m, k, ldu)) }, ldu);
    }
    if let Some(vt) = vt {
        store(
            &vt,
            unsafe { view_mut(out.vt, dense::span(k, n, ldvt)) },
            ldvt,
        );
    }
    Ok(0)
}
