//! The Fortran entry points as Clarabel calls them: by pointer, with a
//! workspace query first, and illegal arguments reported in `info`.

use dswmpc_lapack::abi::{dgemm_, dgesdd_, dpotrf_, dsyevr_, sgemm_};

#[test]
fn dgemm_by_pointer_with_a_padded_leading_dimension() {
    // A = [1 2; 3 4] stored with lda = 3 (padding NaN), B = I, C = 2 A
    let a = [1.0, 3.0, f64::NAN, 2.0, 4.0, f64::NAN];
    let b = [1.0, 0.0, 0.0, 1.0];
    let mut c = [0.0; 4];
    let (m, n, k, lda, ldb, ldc) = (2, 2, 2, 3, 2, 2);
    let (alpha, beta) = (2.0, 0.0);
    unsafe {
        dgemm_(
            &(b'N' as _),
            &(b'N' as _),
            &m,
            &n,
            &k,
            &alpha,
            a.as_ptr(),
            &lda,
            b.as_ptr(),
            &ldb,
            &beta,
            c.as_mut_ptr(),
            &ldc,
        );
    }
    assert_eq!(c, [2.0, 6.0, 4.0, 8.0]);
    // the f32 entry point, transposed A
    let af = [1.0f32, 3.0, 2.0, 4.0];
    let bf = [1.0f32, 0.0, 0.0, 1.0];
    let mut cf = [0.0f32; 4];
    let (lda2, one, zero) = (2, 1.0f32, 0.0f32);
    unsafe {
        sgemm_(
            &(b't' as _),
            &(b'N' as _),
            &m,
            &n,
            &k,
            &one,
            af.as_ptr(),
            &lda2,
            bf.as_ptr(),
            &ldb,
            &zero,
            cf.as_mut_ptr(),
            &ldc,
        );
    }
    assert_eq!(cf, [1.0, 2.0, 3.0, 4.0]);
}

/// dsyevr_ of the 3 x 3 matrix `a` (upper triangle, whole spectrum when
/// `range` is 'A', vectors) with workspaces `work`, `iwork` of lengths
/// `lwork`, `liwork` (-1: a query): (info, m, w, z).
fn dsyevr3(
    range: u8,
    a: &mut [f64; 9],
    (work, lwork): (&mut [f64], i32),
    (iwork, liwork): (&mut [i32], i32),
) -> (i32, i32, [f64; 3], [f64; 9]) {
    let (n, ldz) = (3, 3);
    let (mut m, mut info) = (0, 0);
    let (mut w, mut z, mut isuppz) = ([0.0; 3], [0.0; 9], [0; 6]);
    let (zero, izero, abstol) = (0.0, 0, -1.0);
    unsafe {
        dsyevr_(
            &(b'V' as _),
            &(range as _),
            &(b'U' as _),
            &n,
            a.as_mut_ptr(),
            &n,
            &zero,
            &zero,
            &izero,
            &izero,
            &abstol,
            &mut m,
            w.as_mut_ptr(),
            z.as_mut_ptr(),
            &ldz,
            isuppz.as_mut_ptr(),
            work.as_mut_ptr(),
            &lwork,
            iwork.as_mut_ptr(),
            &liwork,
            &mut info,
        );
    }
    (info, m, w, z)
}

#[test]
fn dsyevr_answers_the_workspace_query_then_decomposes() {
    // [2 1 0; 1 2 0; 0 0 5]: eigenvalues 1, 3, 5
    let mut a = [2.0, 1.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 5.0];
    let (mut work, mut iwork) = (vec![0.0; 1], vec![0; 1]);
    let (info, _, _, _) = dsyevr3(b'A', &mut a, (&mut work, -1), (&mut iwork, -1));
    assert_eq!(info, 0);
    let (lwork, liwork) = (work[0] as i32, iwork[0]);
    assert!(lwork >= 26 * 3 && liwork >= 10 * 3);
    work.resize(lwork as usize, 0.0);
    iwork.resize(liwork as usize, 0);
    let (info, m, w, z) = dsyevr3(b'A', &mut a, (&mut work, lwork), (&mut iwork, liwork));
    assert_eq!((info, m), (0, 3));
    for (got, want) in w.iter().zip([1.0, 3.0, 5.0]) {
        assert!((got - want).abs() < 1e-14, "{w:?}");
    }
    // the last eigenvector is +-e3
    assert!((z[8].abs() - 1.0).abs() < 1e-14);
    // an interval of eigenvalues is not offered: info names the argument
    let (info, _, _, _) = dsyevr3(b'I', &mut a, (&mut work, lwork), (&mut iwork, liwork));
    assert_eq!(info, -2);
}

#[test]
fn dpotrf_reports_the_failing_minor_and_dgesdd_a_bad_job() {
    let n = 2;
    let mut a = [1.0, 2.0, 2.0, 1.0]; // indefinite: minor of order 2 fails
    let mut info = 0;
    unsafe { dpotrf_(&(b'L' as _), &n, a.as_mut_ptr(), &n, &mut info) };
    assert_eq!(info, 2);
    let mut s = [0.0; 2];
    let (mut u, mut vt) = ([0.0; 4], [0.0; 4]);
    let mut work = [0.0; 64];
    let mut iwork = [0; 16];
    let lwork = 64;
    unsafe {
        dgesdd_(
            &(b'O' as _),
            &n,
            &n,
            a.as_mut_ptr(),
            &n,
            s.as_mut_ptr(),
            u.as_mut_ptr(),
            &n,
            vt.as_mut_ptr(),
            &n,
            work.as_mut_ptr(),
            &lwork,
            iwork.as_mut_ptr(),
            &mut info,
        );
    }
    assert_eq!(info, -1);
    let mut d = [3.0, 0.0, 0.0, 4.0];
    unsafe {
        dgesdd_(
            &(b'S' as _),
            &n,
            &n,
            d.as_mut_ptr(),
            &n,
            s.as_mut_ptr(),
            u.as_mut_ptr(),
            &n,
            vt.as_mut_ptr(),
            &n,
            work.as_mut_ptr(),
            &lwork,
            iwork.as_mut_ptr(),
            &mut info,
        );
    }
    assert_eq!(info, 0);
    assert!((s[0] - 4.0).abs() < 1e-14 && (s[1] - 3.0).abs() < 1e-14);
}
