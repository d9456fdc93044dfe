//! Each routine against nalgebra's own products and factorizations on
//! random matrices stored with a padded leading dimension (so a wrong stride
//! reads the padding, which holds NaN).

use super::*;
use nalgebra::DMatrix;

/// A deterministic generator of values in [-1, 1].
struct Draw(u64);
impl Draw {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
    fn matrix(&mut self, r: usize, c: usize) -> DMatrix<f64> {
        DMatrix::from_fn(r, c, |_, _| self.next())
    }
}

/// Column-major storage of `m` with leading dimension rows + 2, NaN padding.
fn store(m: &DMatrix<f64>) -> (Vec<f64>, usize) {
    let ld = m.nrows() + 2;
    let mut v = vec![f64::NAN; ld * m.ncols().max(1)];
    for c in 0..m.ncols() {
        for r in 0..m.nrows() {
            v[r + c * ld] = m[(r, c)];
        }
    }
    (v, ld)
}

fn load(v: &[f64], ld: usize, r: usize, c: usize) -> DMatrix<f64> {
    DMatrix::from_fn(r, c, |i, j| v[i + j * ld])
}

fn close(a: &DMatrix<f64>, b: &DMatrix<f64>, tol: f64) -> bool {
    a.shape() == b.shape() && (a - b).abs().max() <= tol * (1.0 + b.abs().max())
}

fn t(m: &DMatrix<f64>, tr: Trans) -> DMatrix<f64> {
    match tr {
        Trans::No => m.clone(),
        Trans::Yes => m.transpose(),
    }
}

#[test]
fn gemm_matches_the_product_for_every_op() {
    let mut d = Draw(1);
    for (ta, tb) in [
        (Trans::No, Trans::No),
        (Trans::Yes, Trans::No),
        (Trans::No, Trans::Yes),
        (Trans::Yes, Trans::Yes),
    ] {
        let (m, n, k) = (4, 3, 5);
        let a = d.matrix(
            if ta == Trans::No { m } else { k },
            if ta == Trans::No { k } else { m },
        );
        let b = d.matrix(
            if tb == Trans::No { k } else { n },
            if tb == Trans::No { n } else { k },
        );
        let c0 = d.matrix(m, n);
        let (av, lda) = store(&a);
        let (bv, ldb) = store(&b);
        let (mut cv, ldc) = store(&c0);
        gemm(
            Shape { m, n, k },
            0.7,
            Operand {
                data: &av,
                ld: lda,
                trans: ta,
            },
            Operand {
                data: &bv,
                ld: ldb,
                trans: tb,
            },
            -0.3,
            &mut cv,
            ldc,
        );
        let want = t(&a, ta) * t(&b, tb) * 0.7 + &c0 * -0.3;
        assert!(close(&load(&cv, ldc, m, n), &want, 1e-14));
        // beta = 0 ignores C, NaN included
        let mut nan = vec![f64::NAN; ldc * n];
        gemm(
            Shape { m, n, k },
            1.0,
            Operand {
                data: &av,
                ld: lda,
                trans: ta,
            },
            Operand {
                data: &bv,
                ld: ldb,
                trans: tb,
            },
            0.0,
            &mut nan,
            ldc,
        );
        assert!(close(
            &load(&nan, ldc, m, n),
            &(t(&a, ta) * t(&b, tb)),
            1e-14
        ));
    }
}

#[test]
fn gemv_and_symv_match_the_product_with_strides() {
    let mut d = Draw(2);
    let a = d.matrix(4, 3);
    let (av, lda) = store(&a);
    for tr in [Trans::No, Trans::Yes] {
        let (lx, ly) = if tr == Trans::No { (3, 4) } else { (4, 3) };
        let x = d.matrix(lx, 1);
        let y0 = d.matrix(ly, 1);
        for (incx, incy) in [(1isize, 1isize), (2, -3), (-1, 2)] {
            let sx = Stride { len: lx, inc: incx };
            let sy = Stride { len: ly, inc: incy };
            let mut xs = vec![f64::NAN; sx.span()];
            let mut ys = vec![f64::NAN; sy.span()];
            for e in 0..lx {
                xs[sx.at(e)] = x[e];
            }
            for e in 0..ly {
                ys[sy.at(e)] = y0[e];
            }
            gemv(tr, 4, 3, 1.5, &av, lda, (&xs, sx), 0.5, (&mut ys, sy));
            let want = t(&a, tr) * &x * 1.5 + &y0 * 0.5;
            let got = DMatrix::from_fn(ly, 1, |e, _| ys[sy.at(e)]);
            assert!(close(&got, &want, 1e-14));
        }
    }
    let s = {
        let m = d.matrix(4, 4);
        &m + m.transpose()
    };
    for uplo in [Uplo::Upper, Uplo::Lower] {
        // only the stored triangle is read: poison the other
        let (mut sv, lds) = store(&s);
        for j in 0..4 {
            for i in 0..4 {
                if !in_triangle(uplo, i, j) {
                    sv[i + j * lds] = f64::NAN;
                }
            }
        }
        let x = d.matrix(4, 1);
        let st = Stride { len: 4, inc: 1 };
        let mut y = vec![0.0; 4];
        symv(
            uplo,
            4,
            2.0,
            &sv,
            lds,
            (x.as_slice(), st),
            0.0,
            (&mut y, st),
        );
        assert!(close(
            &DMatrix::from_column_slice(4, 1, &y),
            &(&s * &x * 2.0),
            1e-14
        ));
    }
}

#[test]
fn syrk_and_syr2k_update_only_their_triangle() {
    let mut d = Draw(3);
    let (n, k) = (4, 3);
    for tr in [Trans::No, Trans::Yes] {
        for uplo in [Uplo::Upper, Uplo::Lower] {
            let shape = if tr == Trans::No { (n, k) } else { (k, n) };
            let a = d.matrix(shape.0, shape.1);
            let b = d.matrix(shape.0, shape.1);
            let c0 = d.matrix(n, n);
            let (av, lda) = store(&a);
            let (bv, ldb) = store(&b);
            let oa = t(&a, tr);
            let ob = t(&b, tr);
            let (mut cv, ldc) = store(&c0);
            syrk(uplo, tr, n, k, 0.5, &av, lda, 2.0, &mut cv, ldc);
            let want = &oa * oa.transpose() * 0.5 + &c0 * 2.0;
            let (mut c2, _) = store(&c0);
            syr2k(
                uplo,
                n,
                k,
                -1.0,
                Operand {
                    data: &av,
                    ld: lda,
                    trans: tr,
                },
                Operand {
                    data: &bv,
                    ld: ldb,
                    trans: tr,
                },
                1.0,
                &mut c2,
                ldc,
            );
            let want2 = (&oa * ob.transpose() + &ob * oa.transpose()) * -1.0 + &c0;
            for j in 0..n {
                for i in 0..n {
                    let (g, g2) = (cv[i + j * ldc], c2[i + j * ldc]);
                    if in_triangle(uplo, i, j) {
                        assert!((g - want[(i, j)]).abs() < 1e-14);
                        assert!((g2 - want2[(i, j)]).abs() < 1e-14);
                    } else {
                        assert_eq!(g, c0[(i, j)]);
                        assert_eq!(g2, c0[(i, j)]);
                    }
                }
            }
        }
    }
}

fn spd(d: &mut Draw, n: usize) -> DMatrix<f64> {
    let m = d.matrix(n, n);
    &m * m.transpose() + DMatrix::identity(n, n) * 0.1
}

#[test]
fn cholesky_factors_and_solves_in_both_triangles() {
    let mut d = Draw(4);
    let n = 5;
    let a = spd(&mut d, n);
    let b = d.matrix(n, 2);
    for uplo in [Uplo::Upper, Uplo::Lower] {
        let (mut av, lda) = store(&a);
        assert_eq!(potrf(uplo, n, &mut av, lda), Ok(()));
        let l = DMatrix::from_fn(n, n, |i, j| {
            if i >= j {
                av[chol_at(uplo, lda, i, j)]
            } else {
                0.0
            }
        });
        assert!(close(&(&l * l.transpose()), &a, 1e-13));
        let (mut bv, ldb) = store(&b);
        potrs(uplo, n, 2, &av, lda, &mut bv, ldb);
        assert!(close(&(&a * load(&bv, ldb, n, 2)), &b, 1e-12));
    }
    // not positive definite at order 3
    let mut bad = DMatrix::<f64>::identity(4, 4);
    bad[(2, 2)] = -1.0;
    let (mut bv, ld) = store(&bad);
    assert_eq!(potrf(Uplo::Lower, 4, &mut bv, ld), Err(3));
    let mut nan = DMatrix::<f64>::identity(2, 2);
    nan[(0, 0)] = f64::NAN;
    let (mut nv, ld) = store(&nan);
    assert_eq!(potrf(Uplo::Upper, 2, &mut nv, ld), Err(1));
}

#[test]
fn lu_solves_and_reports_a_singular_matrix() {
    let mut d = Draw(5);
    let n = 5;
    let a = d.matrix(n, n);
    let b = d.matrix(n, 3);
    let (mut av, lda) = store(&a);
    let (mut bv, ldb) = store(&b);
    let mut ipiv = vec![0; n];
    assert_eq!(gesv(n, 3, &mut av, lda, &mut ipiv, &mut bv, ldb), Ok(()));
    assert!(close(&(&a * load(&bv, ldb, n, 3)), &b, 1e-11));
    assert!(ipiv
        .iter()
        .enumerate()
        .all(|(j, &p)| p as usize > j && p as usize <= n));
    let mut s = d.matrix(3, 3);
    let r0 = s.row(0).into_owned();
    s.row_mut(2).copy_from(&(r0 * 2.0));
    s.row_mut(1).fill(0.0);
    let (mut sv, lds) = store(&s);
    let mut bb = vec![1.0; 3];
    assert!(gesv(3, 1, &mut sv, lds, &mut [0; 3], &mut bb, 3).is_err());
}

#[test]
fn eigen_decomposition_is_ascending_orthonormal_and_exact() {
    let mut d = Draw(6);
    for n in [1, 2, 4, 7, 9] {
        let m = d.matrix(n, n);
        let s = &m + m.transpose();
        for uplo in [Uplo::Upper, Uplo::Lower] {
            let (mut sv, lds) = store(&s);
            for j in 0..n {
                for i in 0..n {
                    if !in_triangle(uplo, i, j) {
                        sv[i + j * lds] = f64::NAN;
                    }
                }
            }
            let (w, z) = syevr(uplo, n, &sv, lds, true).expect("converges");
            let z = z.expect("vectors");
            assert!(w.windows(2).all(|p| p[0] <= p[1]));
            assert!(close(
                &(z.transpose() * &z),
                &DMatrix::identity(n, n),
                1e-13
            ));
            let rebuilt = &z
                * DMatrix::from_diagonal(&nalgebra::DVector::from_vec(w.clone()))
                * z.transpose();
            assert!(close(&rebuilt, &s, 1e-13));
            let (w2, none) = syevr(uplo, n, &sv, lds, false).expect("converges");
            assert!(none.is_none());
            assert_eq!(w, w2);
        }
    }
}

#[test]
fn svd_is_descending_and_exact() {
    let mut d = Draw(7);
    for (m, n) in [(3, 3), (6, 6), (5, 3), (3, 5)] {
        let a = d.matrix(m, n);
        let (av, lda) = store(&a);
        let (s, u, vt) = svd(m, n, &av, lda, true, true).expect("converges");
        let (u, vt) = (u.expect("U"), vt.expect("V'"));
        let k = m.min(n);
        assert_eq!((s.len(), u.shape(), vt.shape()), (k, (m, k), (k, n)));
        assert!(s.windows(2).all(|p| p[0] >= p[1]) && s.iter().all(|&v| v >= 0.0));
        let rebuilt = &u * DMatrix::from_diagonal(&nalgebra::DVector::from_vec(s.clone())) * &vt;
        assert!(close(&rebuilt, &a, 1e-13));
    }
}

/// The point of the crate: the same inputs give the same bits, run after run.
#[test]
fn results_are_bit_for_bit_repeatable() {
    let mut d = Draw(8);
    let m = d.matrix(8, 8);
    let s = &m + m.transpose();
    let (sv, ld) = store(&s);
    let first = syevr(Uplo::Upper, 8, &sv, ld, true).expect("converges");
    for _ in 0..3 {
        let again = syevr(Uplo::Upper, 8, &sv, ld, true).expect("converges");
        assert!(first
            .0
            .iter()
            .zip(&again.0)
            .all(|(a, b)| a.to_bits() == b.to_bits()));
    }
}
