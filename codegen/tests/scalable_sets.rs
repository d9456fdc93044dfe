//! The set operations that scale with the dimension (`poly::template_rpi`,
//! `poly::ImageSum`, `poly::Support`, `Polytope::extreme_points`), the
//! design's time budget and the random plants, each checked by a method
//! independent of the code under test.

use dswmpc_codegen::design::{Budgeted, NoProgress};
use dswmpc_codegen::poly::{template_rpi, ImageSum, Polytope, Support};
use dswmpc_codegen::spec::generate::{random_spec, RandomPlant};
use dswmpc_codegen::spec::parse_spec;
use dswmpc_codegen::DesignError;
use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

/// A random Schur matrix of spectral radius `rho`.
fn schur(rng: &mut Pcg64, n: usize, rho: f64) -> DMatrix<f64> {
    let g = DMatrix::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
    let r = g
        .complex_eigenvalues()
        .iter()
        .map(|l| l.norm())
        .fold(0.0, f64::max);
    g * (rho / r)
}

fn unit_box(n: usize, r: f64) -> Polytope {
    Polytope::from_box(&vec![-r; n], &vec![r; n])
}

/// The vertices of the box [-r, r]^m, enumerated by hand.
fn box_vertices(m: usize, r: f64) -> Vec<Vec<f64>> {
    (0..1usize << m)
        .map(|bits| {
            (0..m)
                .map(|k| if bits >> k & 1 == 1 { r } else { -r })
                .collect()
        })
        .collect()
}

/// h_{M B}(a) for a box B = [-r, r]^m, by its vertices (not by `Support`).
fn image_box_support(m: &DMatrix<f64>, r: f64, a: &[f64]) -> f64 {
    box_vertices(m.ncols(), r)
        .iter()
        .map(|v| {
            let mv = m * nalgebra::DVector::from_column_slice(v);
            mv.iter().zip(a).map(|(x, y)| x * y).sum::<f64>()
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

fn axes(n: usize) -> (Vec<Vec<f64>>, Vec<f64>) {
    let mut d = Vec::new();
    for k in 0..n {
        for s in [1.0, -1.0] {
            let mut v = vec![0.0; n];
            v[k] = s;
            d.push(v);
        }
    }
    let scales = vec![1.0; d.len()];
    (d, scales)
}

#[test]
fn template_tubes_are_robust_invariant_by_an_independent_check() {
    let mut rng = Pcg64::seed_from_u64(7);
    for n in 3..=6 {
        for trial in 0..3 {
            let f = schur(&mut rng, n, 0.6 + 0.1 * trial as f64);
            // W = M1 B1 + M2 B2, two images of boxes of other dimensions
            let m1 = DMatrix::from_fn(n, 2, |_, _| rng.random_range(-0.05..0.05));
            let m2 = DMatrix::from_fn(n, n, |_, _| rng.random_range(-0.02..0.02));
            let mut w = ImageSum::zero(n);
            w.add(&m1, &unit_box(2, 1.0));
            w.add(&m2, &unit_box(n, 1.0));
            let (d0, scales) = axes(n);
            let t = template_rpi(&f, &w, &d0, &scales, 1e-3, 200).expect("a template RPI set");
            let z = t.set.normalized();
            assert!(z.len() <= 200, "{} rows", z.len());
            // F Z + W inside Z: h_Z by LP on the emitted rows, h_W by vertices
            for r in 0..z.len() {
                let a = z.row(r);
                let fa: Vec<f64> = (0..n)
                    .map(|c| (0..n).map(|k| f[(k, c)] * a[k]).sum())
                    .collect();
                let lhs = z.support(&fa)
                    + image_box_support(&m1, 1.0, &a)
                    + image_box_support(&m2, 1.0, &a);
                assert!(
                    lhs <= z.h[r] + 1e-7,
                    "n = {n}, trial {trial}, row {r}: F Z + W reaches {lhs} > {}",
                    z.h[r]
                );
            }
            // Z contains the states a disturbance sequence reaches from 0
            let mut x = nalgebra::DVector::zeros(n);
            for _ in 0..200 {
                let w1: Vec<f64> = (0..2)
                    .map(|_| if rng.random_bool(0.5) { 1.0 } else { -1.0 })
                    .collect();
                let w2: Vec<f64> = (0..n)
                    .map(|_| if rng.random_bool(0.5) { 1.0 } else { -1.0 })
                    .collect();
                x = &f * x
                    + &m1 * nalgebra::DVector::from_vec(w1)
                    + &m2 * nalgebra::DVector::from_vec(w2);
                assert!(
                    z.contains_point(x.as_slice(), 1e-9),
                    "n = {n}: a reached state is outside Z"
                );
            }
            assert!(
                t.excess >= -1e-9,
                "the template cannot be below the minimal RPI set"
            );
        }
    }
}

#[test]
fn a_larger_row_cap_never_gives_a_coarser_tube() {
    let mut rng = Pcg64::seed_from_u64(11);
    let n = 4;
    let f = schur(&mut rng, n, 0.9);
    let m = DMatrix::from_fn(n, n, |_, _| rng.random_range(-0.05..0.05));
    let mut w = ImageSum::zero(n);
    w.add(&m, &unit_box(n, 1.0));
    let (d0, scales) = axes(n);
    // one block (the box alone): F is not contractive on it, a clear error
    let err = template_rpi(&f, &w, &d0, &scales, 1e-6, 8).expect_err("no set in 8 rows");
    assert!(err.contains("max_tube_rows"), "{err}");
    let mut last = f64::INFINITY;
    let mut capped = Vec::new();
    for cap in [16, 32, 64, 128, 256] {
        let t = template_rpi(&f, &w, &d0, &scales, 1e-6, cap).expect("a set");
        assert!(t.set.len() <= cap, "cap {cap}: {} rows", t.set.len());
        assert!(
            t.excess <= last + 1e-12,
            "cap {cap}: excess {} after {last}",
            t.excess
        );
        last = t.excess;
        capped.push(t.capped);
    }
    // the small caps bite, and say so
    assert!(capped[0], "the 16-row cap should bite on a slow F");
}

#[test]
fn box_supports_in_closed_form_equal_the_lp() {
    let mut rng = Pcg64::seed_from_u64(3);
    for n in 4..=6 {
        let lo: Vec<f64> = (0..n).map(|_| -rng.random_range(0.1..2.0)).collect();
        let hi: Vec<f64> = (0..n).map(|_| rng.random_range(0.1..2.0)).collect();
        let b = Polytope::from_box(&lo, &hi);
        let s = Support::new(&b);
        for _ in 0..20 {
            let a: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let lp = b.support(&a);
            assert!(
                (s.eval(&a) - lp).abs() < 1e-6 * (1.0 + lp.abs()),
                "{} vs {lp}",
                s.eval(&a)
            );
        }
    }
}

#[test]
fn extreme_points_lie_in_the_set_and_touch_every_facet() {
    let mut rng = Pcg64::seed_from_u64(5);
    for n in 4..=6 {
        // a random polytope: a box cut by random half-spaces around the origin
        let mut p = unit_box(n, 1.0);
        for _ in 0..2 * n {
            let a: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let hm = DMatrix::from_row_slice(1, n, &a);
            p = p.intersect(&Polytope::new(hm, nalgebra::DVector::from_vec(vec![0.5])));
        }
        let p = p.minimal();
        let pts = p.extreme_points();
        assert!(pts.len() > n, "{} points", pts.len());
        for x in &pts {
            assert!(p.contains_point(x, 1e-7));
        }
        for r in 0..p.len() {
            let a = p.row(r);
            let best = pts
                .iter()
                .map(|x| x.iter().zip(&a).map(|(u, v)| u * v).sum::<f64>())
                .fold(f64::NEG_INFINITY, f64::max);
            assert!(
                (best - p.h[r]).abs() < 1e-6,
                "facet {r} not touched: {best} < {}",
                p.h[r]
            );
        }
    }
}

#[test]
fn a_spent_budget_stops_the_design_and_names_the_phase() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../examples/paper/example1.toml"
    ))
    .unwrap();
    let spec = parse_spec(&text, "example1.toml").unwrap();
    let budget = Budgeted::new(&NoProgress, std::time::Duration::from_millis(1));
    let err = dswmpc_codegen::design_and_verify(&spec, &budget).expect_err("over budget");
    match &err {
        DesignError::Budget { phase, hint, .. } => {
            assert!(!phase.is_empty());
            assert!(hint.contains("design."), "the hint names a setting: {hint}");
        }
        other => panic!("expected a budget error, got {other}"),
    }
    assert_eq!(err.exit_code(), 5);
}

#[test]
fn random_plants_are_deterministic_and_valid() {
    for (nx, nu, known) in [
        ((2, 6), (1, 3), true),
        ((3, 3), (2, 2), false),
        ((6, 6), (3, 3), true),
    ] {
        let shape = RandomPlant {
            seed: 42,
            subsystems: 4,
            nx,
            nu,
            next_known: known,
            ..Default::default()
        };
        let a = random_spec(&shape);
        assert_eq!(a, random_spec(&shape), "same shape, same text");
        let other = random_spec(&RandomPlant {
            seed: 43,
            ..shape.clone()
        });
        assert_ne!(a, other, "another seed, another plant");
        let spec = parse_spec(&a, "random").unwrap_or_else(|e| panic!("{e}\n{a}"));
        assert_eq!(spec.subsystems.len(), 4);
        for s in &spec.subsystems {
            assert!(
                (nx.0..=nx.1).contains(&s.nx()) && s.nu() >= nu.0.min(s.nx()) && s.nu() <= nu.1
            );
        }
        assert_eq!(spec.next_known, known);
        assert!(
            spec.couplings.iter().any(|c| c.b.iter().any(|v| *v != 0.0)),
            "input couplings"
        );
    }
}

#[test]
fn the_capped_terminal_set_is_invariant_and_inside_its_shape() {
    use dswmpc_codegen::poly::template_invariant_inner;
    let mut rng = Pcg64::seed_from_u64(13);
    let mut found = 0;
    for n in 3..=5 {
        let f = schur(&mut rng, n, 0.7);
        let r = unit_box(n, 1.0);
        let dm = DMatrix::from_fn(n, n, |_, _| rng.random_range(-0.02..0.02));
        let hd = |a: &[f64]| image_box_support(&dm, 1.0, a);
        // two steps of the exact recursion Omega <- Omega & Pre(Omega): not yet
        // invariant, the shape whose rows the template keeps
        let mut shape = r.clone();
        for _ in 0..2 {
            let pre = shape.normalized().tighten(hd).preimage(&f);
            shape = shape.intersect(&pre).minimal();
        }
        let Some(p) = template_invariant_inner(&f, &hd, &shape) else {
            continue;
        };
        found += 1;
        let p = p.normalized();
        assert!(p.len() <= shape.len(), "no more rows than the shape");
        // F P + D inside P: supports by LP and by the disturbance's vertices
        for i in 0..p.len() {
            let a = p.row(i);
            let fa: Vec<f64> = (0..n)
                .map(|c| (0..n).map(|k| f[(k, c)] * a[k]).sum())
                .collect();
            assert!(p.support(&fa) + hd(&a) <= p.h[i] + 1e-7, "n = {n}, row {i}");
        }
        assert!(shape.contains(&p), "inside its shape");
        assert!(p.chebyshev().is_some_and(|(_, rad)| rad > 1e-3), "not flat");
    }
    assert!(
        found >= 2,
        "the template set exists on most of these contractive cases ({found} of 3)"
    );
}
