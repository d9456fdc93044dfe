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

use crate::dense::{Stride, Trans, Uplo};
use core::ffi::{c_char, c_int};

mod blas;
mod lapack;

use blas::{gemm, gemv, symv, syr2k};
use lapack::{finish, gesv, potrf, potrs, svd, syevr, EigOut, Rhs, SvdOut, Work};

/// The reference XERBLA: report the illegal argument and stop.
pub(crate) fn xerbla(routine: &str, arg: usize) -> ! {
    eprintln!("dswmpc-lapack: parameter {arg} of {routine} had an illegal value");
    std::process::abort()
}

/// A scalar argument.
pub(crate) unsafe fn get<T: Copy>(p: *const T) -> T {
    // SAFETY: the caller passes a valid pointer to each scalar (Fortran ABI).
    unsafe { *p }
}

/// A character argument, upper case.
pub(crate) unsafe fn chr(p: *const c_char) -> u8 {
    // SAFETY: as `get`.
    (unsafe { *p } as u8).to_ascii_uppercase()
}

/// `len` elements at `p` (none: any pointer, even null).
pub(crate) unsafe fn view<'a, T>(p: *const T, len: usize) -> &'a [T] {
    if len == 0 {
        &[]
    } else {
        // SAFETY: the routine's interface makes `p` valid for the extent its
        // dimensions give, which is `len`.
        unsafe { core::slice::from_raw_parts(p, len) }
    }
}

/// As [`view`], writable.
pub(crate) unsafe fn view_mut<'a, T>(p: *mut T, len: usize) -> &'a mut [T] {
    if len == 0 {
        &mut []
    } else {
        // SAFETY: as `view`; the routine's outputs do not alias its inputs.
        unsafe { core::slice::from_raw_parts_mut(p, len) }
    }
}

pub(crate) fn trans(c: u8) -> Option<Trans> {
    match c {
        b'N' => Some(Trans::No),
        b'T' | b'C' => Some(Trans::Yes),
        _ => None,
    }
}

pub(crate) fn uplo(c: u8) -> Option<Uplo> {
    match c {
        b'U' => Some(Uplo::Upper),
        b'L' => Some(Uplo::Lower),
        _ => None,
    }
}

/// A dimension: non-negative.
pub(crate) fn dim(v: c_int) -> Option<usize> {
    usize::try_from(v).ok()
}

/// A leading dimension for `rows` rows: at least max(1, rows).
pub(crate) fn lead(v: c_int, rows: usize) -> Option<usize> {
    dim(v).filter(|&ld| ld >= rows.max(1))
}

/// A vector increment: non-zero.
pub(crate) fn stride(len: usize, inc: c_int) -> Option<Stride> {
    (inc != 0).then_some(Stride {
        len,
        inc: inc as isize,
    })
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
            unsafe { finish(info, potrf(uplo, n, a, lda)) }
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
            unsafe { finish(info, potrs(uplo, n, a, lda, Rhs { nrhs, b, ldb })) }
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
            unsafe { finish(info, gesv(n, a, lda, ipiv, Rhs { nrhs, b, ldb })) }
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
                let code = syevr(
                    (jobz, range, uplo),
                    (n, a, lda),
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
                );
                finish(info, code)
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
                let code = svd(
                    ((j, j), [1, 1, 2, 3, 5, 8, 10]),
                    (m, n, a, lda),
                    SvdOut {
                        s,
                        u,
                        ldu,
                        vt,
                        ldvt,
                    },
                    (work, lwork),
                );
                finish(info, code)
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
                let code = svd(
                    ((chr(jobu), chr(jobvt)), [1, 2, 3, 4, 6, 9, 11]),
                    (m, n, a, lda),
                    SvdOut {
                        s,
                        u,
                        ldu,
                        vt,
                        ldvt,
                    },
                    (work, lwork),
                );
                finish(info, code)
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
