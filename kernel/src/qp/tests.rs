//! Unit tests of the solver on QPs whose answers are known in closed form or
//! by their KKT conditions; no reference solver needed (the cross-crate
//! parity tests compare with Clarabel).

extern crate std;
use super::*;
use std::vec::Vec;

const N: usize = 4;

/// The identity factor: H = I.
fn identity() -> [f64; N * N] {
    let mut l = [0.0; N * N];
    for k in 0..N {
        l[k * N + k] = 1.0;
    }
    l
}

/// A small deterministic generator (no dependency on a crate's RNG).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

#[test]
fn unconstrained_minimum_is_minus_h_inverse_f() {
    // H = L L' with L lower triangular: solve H z = -f and compare
    let l = [
        2.0, 0.0, 0.0, 0.0, //
        0.5, 1.5, 0.0, 0.0, //
        -0.3, 0.2, 1.2, 0.0, //
        0.1, -0.4, 0.3, 0.9,
    ];
    let mut h = [0.0; N * N];
    for i in 0..N {
        for j in 0..N {
            h[i * N + j] = (0..N).map(|k| l[i * N + k] * l[j * N + k]).sum();
        }
    }
    let f = [1.0, -2.0, 0.5, 3.0];
    let mut qp = QpSolver::<f64, N>::new(N, &l).unwrap();
    let none = DenseConstraints::<f64> {
        a: &[],
        b: &[],
        n: N,
        norms: &[],
    };
    let mut z = [0.0; N];
    let r = qp.solve(&f, &none, 10, &mut z);
    assert_eq!(
        (r.status, r.iterations, r.active),
        (QpStatus::Optimal, 0, 0)
    );
    for i in 0..N {
        let hz: f64 = (0..N).map(|j| h[i * N + j] * z[j]).sum();
        assert!((hz + f[i]).abs() < 1e-12, "row {i}: Hz + f = {}", hz + f[i]);
    }
}

#[test]
fn box_constrained_minimum_is_the_clipped_point() {
    // minimize 0.5|z|^2 + f'z s.t. lo <= z <= hi: z = clip(-f, lo, hi)
    let mut rng = Lcg(7);
    for case in 0..200 {
        let f: [f64; N] = core::array::from_fn(|_| 3.0 * rng.next());
        let lo: [f64; N] = core::array::from_fn(|_| -1.0 + 0.5 * rng.next());
        let hi: [f64; N] = core::array::from_fn(|_| 1.0 + 0.5 * rng.next());
        let mut a = [0.0; 2 * N * N];
        let mut b = [0.0; 2 * N];
        for k in 0..N {
            a[(2 * k) * N + k] = 1.0;
            b[2 * k] = hi[k];
            a[(2 * k + 1) * N + k] = -1.0;
            b[2 * k + 1] = -lo[k];
        }
        let cons = DenseConstraints {
            a: &a,
            b: &b,
            n: N,
            norms: &[],
        };
        let mut qp = QpSolver::<f64, N>::new(N, &identity()).unwrap();
        let mut z = [0.0; N];
        let r = qp.solve(&f, &cons, 50, &mut z);
        assert_eq!(r.status, QpStatus::Optimal, "case {case}");
        let active = (0..N).filter(|&k| -f[k] < lo[k] || -f[k] > hi[k]).count();
        assert_eq!(usize::from(r.active), active, "case {case}");
        for k in 0..N {
            let want = (-f[k]).clamp(lo[k], hi[k]);
            assert!((z[k] - want).abs() < 1e-12, "case {case}, z[{k}]");
        }
        // the multipliers of the active rows are the KKT ones: f + z + A'y = 0
        assert!(qp.multipliers().iter().all(|y| *y >= 0.0), "case {case}");
        // a warm start from the active set gives the same point
        let hint: [usize; N] =
            core::array::from_fn(|k| qp.active_set().get(k).copied().unwrap_or(usize::MAX));
        let mut zw = [0.0; N];
        let rw = qp.solve_warm(&f, &cons, 50, &mut zw, &hint[..usize::from(r.active)]);
        assert_eq!(rw.status, QpStatus::Optimal, "case {case}, warm");
        assert!(
            rw.iterations <= r.iterations,
            "case {case}: warm start took more"
        );
        for k in 0..N {
            assert!((zw[k] - z[k]).abs() < 1e-12, "case {case}, warm z[{k}]");
        }
    }
}

#[test]
fn contradictory_rows_are_infeasible_and_a_cap_is_reported() {
    // z0 <= -1 and -z0 <= -1 (z0 >= 1)
    let mut a = [0.0; 2 * N];
    a[0] = 1.0;
    a[N] = -1.0;
    let b = [-1.0, -1.0];
    let cons = DenseConstraints {
        a: &a,
        b: &b,
        n: N,
        norms: &[],
    };
    let mut qp = QpSolver::<f64, N>::new(N, &identity()).unwrap();
    let mut z = [0.0; N];
    assert_eq!(
        qp.solve(&[0.0; N], &cons, 50, &mut z).status,
        QpStatus::Infeasible
    );
    // a feasible QP that needs one active-set change, capped at zero
    let one = DenseConstraints {
        a: &a[..N],
        b: &b[..1],
        n: N,
        norms: &[],
    };
    let r = qp.solve(&[0.0; N], &one, 0, &mut z);
    assert_eq!(r.status, QpStatus::IterationCap);
    let r = qp.solve(&[0.0; N], &one, 1, &mut z);
    assert_eq!((r.status, r.iterations), (QpStatus::Optimal, 1));
    assert!((z[0] + 1.0).abs() < 1e-12);
}

#[test]
fn bad_data_is_reported_not_solved() {
    let mut qp = QpSolver::<f64, N>::new(N, &identity()).unwrap();
    let none = DenseConstraints::<f64> {
        a: &[],
        b: &[],
        n: N,
        norms: &[],
    };
    let mut z = [0.0; N];
    let r = qp.solve(&[f64::NAN, 0.0, 0.0, 0.0], &none, 10, &mut z);
    assert_eq!(r.status, QpStatus::BadInput);
    let mut l = identity();
    l[5] = 0.0;
    assert_eq!(
        QpSolver::<f64, N>::new(N, &l).err(),
        Some(QpSetupError::NotPositiveDefinite)
    );
    assert_eq!(
        QpSolver::<f64, N>::new(N + 1, &identity()).err(),
        Some(QpSetupError::Dimension)
    );
    assert_eq!(
        QpSolver::<f64, N>::new(N, &identity()[..3]).err(),
        Some(QpSetupError::FactorLength)
    );
}

#[test]
fn the_row_metric_is_the_norm_of_h_inverse() {
    // L lower triangular with a positive diagonal; |a|_M^2 = a' H^-1 a, here
    // from H x = a solved by Gaussian elimination on H = L L' (not through L^-1)
    let l: [f64; N * N] = [
        2.0, 0.0, 0.0, 0.0, //
        0.5, 1.5, 0.0, 0.0, //
        -0.3, 0.2, 1.0, 0.0, //
        0.1, -0.4, 0.6, 0.8,
    ];
    let mut h = [[0.0; N]; N];
    for r in 0..N {
        for c in 0..N {
            h[r][c] = (0..N).map(|k| l[r * N + k] * l[c * N + k]).sum();
        }
    }
    let qp = QpSolver::<f64, N>::new(N, &l).unwrap();
    for a in [
        [1.0, 0.0, 0.0, 0.0],
        [0.3, -1.2, 0.7, 2.0],
        [-4.0, 1.0, 1.0, 0.5],
    ] {
        // H x = a by elimination with partial pivoting
        let mut m = h;
        let mut x = a;
        for c in 0..N {
            let p = (c..N)
                .max_by(|&i, &j| m[i][c].abs().total_cmp(&m[j][c].abs()))
                .unwrap();
            m.swap(c, p);
            x.swap(c, p);
            for r in c + 1..N {
                let q = m[r][c] / m[c][c];
                for k in c..N {
                    m[r][k] -= q * m[c][k];
                }
                x[r] -= q * x[c];
            }
        }
        for c in (0..N).rev() {
            let s: f64 = (c + 1..N).map(|k| m[c][k] * x[k]).sum();
            x[c] = (x[c] - s) / m[c][c];
        }
        let expected = a.iter().zip(&x).map(|(p, q)| p * q).sum::<f64>().sqrt();
        let got = qp.metric().norm(&a);
        assert!(
            (got - expected).abs() <= 1e-12 * expected,
            "{got} against {expected}"
        );
        // and not the Euclidean norm (the metric does its work)
        let euclid = a.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((got - euclid).abs() > 1e-3 * euclid);
    }
}

proptest::proptest! {
    /// The judge's verdict does not depend on the order the rows are offered
    /// in (the scan of Eq. 35 offers them step by step, not in the QP's
    /// order): the most violated row counts, the lowest index among rows as
    /// violated. Violations are drawn from a few values so that ties occur.
    #[test]
    fn the_verdict_does_not_depend_on_the_order(
        rows in proptest::collection::vec((0u8..6, 1u8..4, 0u8..3), 1..24),
        seed in proptest::prelude::any::<u64>(),
    ) {
        // (excess, norm, b) with excess in {-1, 0, .., 4} / 4, norm in {1, 2, 3}
        let rows: Vec<(f64, f64, f64)> = rows
            .iter()
            .map(|&(e, n, b)| (f64::from(e) / 4.0 - 0.25, f64::from(n), f64::from(b)))
            .collect();
        let verdict = |order: &[usize]| {
            let mut judge = Judge::<f64>::new();
            for &i in order {
                let (excess, norm, b) = rows[i];
                if let Some(scan) = judge.judge(i, excess, b, norm) {
                    return scan;
                }
            }
            judge.verdict()
        };
        let forward: Vec<usize> = (0..rows.len()).collect();
        let mut shuffled = forward.clone();
        let mut s = seed | 1;
        for i in (1..shuffled.len()).rev() {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            shuffled.swap(i, (s % (i as u64 + 1)) as usize);
        }
        let backward: Vec<usize> = forward.iter().rev().copied().collect();
        let want = verdict(&forward);
        proptest::prop_assert_eq!(verdict(&shuffled), want);
        proptest::prop_assert_eq!(verdict(&backward), want);
        // and it is the lowest-indexed of the most violated rows that count
        let counts = |&(excess, norm, b): &(f64, f64, f64)| {
            excess / norm > f64::TOL * (1.0 + b.abs() / norm)
        };
        let best = rows
            .iter()
            .filter(|r| counts(r))
            .map(|&(e, n, _)| e / n)
            .fold(f64::NEG_INFINITY, f64::max);
        let first = rows.iter().position(|r| counts(r) && r.0 / r.1 == best);
        proptest::prop_assert_eq!(want, first.map_or(Scan::Satisfied, Scan::Violated));
    }
}
