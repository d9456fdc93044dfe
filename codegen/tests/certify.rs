//! The exact iteration-count certificate (`lower::certify::tree`) against the
//! kernel's own solver on small random multiparametric QPs: the certified
//! worst case is never below a count the kernel takes on a dense grid of the
//! parameter set, the kernel at the worst region's witness takes exactly the
//! certified path, and on grids fine enough the worst case is attained.

use dswmpc_codegen::lower::certify::{certify, CertifySettings, DenseKernel, MpQp};
use dswmpc_kernel::qp::{QpEvent, QpStatus};
use nalgebra::DMatrix;

/// A deterministic generator (no dependency on a crate's stream).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// n variables, m rows, 2 parameters in the box [-1, 1]^2.
fn random_mpqp(seed: u64, n: usize, m: usize) -> MpQp {
    let mut g = Lcg(seed);
    let l = DMatrix::from_fn(n, n, |r, c| {
        if r == c {
            1.0 + g.next().abs()
        } else if r > c {
            0.5 * g.next()
        } else {
            0.0
        }
    });
    let h = &l * l.transpose();
    let p = 2;
    let f = DMatrix::from_fn(n, p + 1, |_, _| 2.0 * g.next());
    let a = DMatrix::from_fn(m, n, |_, _| g.next());
    // b = b0 + S th with b0 > 0: the origin z = 0 is feasible at th = 0
    let b = DMatrix::from_fn(m, p + 1, |_, c| {
        if c == p {
            0.3 + g.next().abs()
        } else {
            0.4 * g.next()
        }
    });
    let gm = DMatrix::from_row_slice(4, 2, &[1.0, 0.0, -1.0, 0.0, 0.0, 1.0, 0.0, -1.0]);
    MpQp {
        h,
        f,
        a,
        b,
        g: gm,
        g0: vec![1.0; 4],
    }
}

/// The design of `examples/<name>`, verified.
fn designed(name: &str) -> dswmpc_codegen::Verified {
    use dswmpc_codegen::design::NoProgress;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../examples")
        .join(name);
    let spec = dswmpc_codegen::spec::read_spec(&path).unwrap();
    dswmpc_codegen::design_and_verify(&spec, &NoProgress).unwrap()
}

/// The kernel's cold solve at th: (status, iterations, path).
fn kernel_at_dense(qp: &MpQp, th: &[f64]) -> (QpStatus, u16, Vec<QpEvent>) {
    DenseKernel::new(qp).unwrap().solve(qp, th, 500)
}

#[test]
fn certified_worst_case_bounds_the_kernel_and_is_attained() {
    let mut attained = 0;
    let mut nontrivial = 0;
    for seed in 1..=12u64 {
        let qp = random_mpqp(seed, 4, 9);
        let cert = certify(&qp, CertifySettings::default()).expect("certificate");
        // the kernel on a 41 x 41 grid never exceeds the certificate
        let mut seen = 0;
        for i in 0..=40 {
            for j in 0..=40 {
                let th = [-1.0 + i as f64 / 20.0, -1.0 + j as f64 / 20.0];
                let (_, it, _) = kernel_at_dense(&qp, &th);
                assert!(
                    it <= cert.worst,
                    "seed {seed}: the kernel took {it} > certified {} at {th:?}",
                    cert.worst
                );
                seen = seen.max(it);
            }
        }
        if cert.worst > 2 {
            nontrivial += 1;
        }
        // at the witness (an interior point of the worst region) the kernel
        // takes the certified path itself
        if cert.witness_radius > 1e-7 {
            let (_, it, path) = kernel_at_dense(&qp, &cert.witness);
            assert_eq!(it, cert.worst, "seed {seed}: witness count");
            assert_eq!(path, cert.worst_path, "seed {seed}: witness path");
        }
        if seen == cert.worst {
            attained += 1;
        }
        assert!(cert.leaves >= 1 && cert.nodes >= cert.leaves);
    }
    // not a vacuous test: most instances need drops or several additions, and
    // the grid finds the certified worst case on most of them
    assert!(
        nontrivial >= 6,
        "only {nontrivial} instances with more than 2 iterations"
    );
    assert!(
        attained >= 8,
        "the grid attained the certified worst case on {attained} of 12"
    );
}

#[test]
fn an_empty_parameter_set_is_an_error() {
    let mut qp = random_mpqp(3, 3, 5);
    qp.g0 = vec![-1.0; 4]; // th_1 <= -1 and -th_1 <= -1: empty
    assert!(certify(&qp, CertifySettings::default()).is_err());
}

/// The multiparametric QP that `mpqp_of` reads off the controller is the
/// controller's own QP: on Example 1, at parameters drawn from Theta, the
/// kernel's solve of the mp-QP's dense rows takes as many active-set changes,
/// with the same status, as the controller's rows and scan (`kernel_at`), on
/// every (subsystem, mode) at delta 0 and d. Ties between rows can order a
/// solve differently in the two, so a few draws may differ; most must not.
#[test]
fn the_mpqp_of_a_mode_is_the_controllers_qp() {
    use dswmpc_codegen::lower::certify::{kernel_at, mpqp_of, ThetaSampler};
    let v = designed("paper/example1.toml");
    let arena = bumpalo::Bump::new();
    let plant = v.lowered.plant.tables_in::<f64>(&arena);
    let (mut same, mut total, mut nontrivial) = (0, 0, 0);
    for (i, s) in plant.subsystems.iter().enumerate() {
        for mode in 0..s.modes.len() {
            for delta in [0, plant.dwell_time] {
                let (qp, layout) = mpqp_of(plant, i, mode, delta).unwrap();
                assert_eq!(qp.p(), layout.dim());
                assert!(qp.n() <= 8, "nz {}", qp.n());
                let mut draws = ThetaSampler::new(&qp, 7 + i as u64).unwrap();
                for _ in 0..60 {
                    let th = draws.draw().to_vec();
                    assert!(draws.contains(&th));
                    let (st, it, _) = kernel_at_dense(&qp, &th);
                    let (st_c, it_c) = kernel_at(plant, i, mode, delta, &layout, &th, 500).unwrap();
                    assert_eq!(
                        st,
                        st_c,
                        "subsystem {} mode {mode} delta {delta}: status",
                        i + 1
                    );
                    total += 1;
                    nontrivial += usize::from(it > 2);
                    same += usize::from(it == it_c);
                }
            }
        }
    }
    assert!(
        nontrivial * 2 > total,
        "{nontrivial} of {total} draws need more than 2 changes"
    );
    assert!(
        same * 100 >= total * 95,
        "{same} of {total} draws agree on the count"
    );
}

/// The design certifies a small plant's bound: examples/small/scalar-pair.toml
/// at horizon 2 (its partition is a few hundred regions per mode and dwell
/// time). Every subsystem's outcome is `Certified`, the tables' cap is the
/// certified worst case (or a larger count seen), and the controller, at
/// draws of Theta for every (mode, delta), never exceeds the certificate on a
/// QP it solves (an infeasible QP may take more in f32: its detection at a
/// degenerate vertex is where rounding adds a change, and it falls back
/// either way). Example 1, by contrast, is screened out (its partition is
/// far beyond the budget) and keeps the sampled cap.
#[test]
fn the_design_certifies_a_small_plant_and_screens_out_a_large_one() {
    use dswmpc_codegen::design::NoProgress;
    use dswmpc_codegen::lower::certify::{mpqp_of, KernelAt, Outcome, ThetaSampler};
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples");
    let text = std::fs::read_to_string(dir.join("small/scalar-pair.toml")).unwrap();
    let text = text.replace("horizon = 3", "horizon = 2");
    let spec = dswmpc_codegen::spec::parse_spec(&text, "scalar-pair.toml").unwrap();
    let v = dswmpc_codegen::design_and_verify(&spec, &NoProgress).unwrap();
    let arena = bumpalo::Bump::new();
    let plant = v.lowered.plant.tables_in::<f64>(&arena);
    let mut optimal = 0;
    for (i, b) in v.lowered.iteration_bounds.iter().enumerate() {
        let Outcome::Certified {
            worst,
            leaves,
            attained,
            ..
        } = b.certificate
        else {
            panic!("subsystem {}: {}", i + 1, b.certificate.describe());
        };
        assert!(
            worst >= 2 && leaves > 10,
            "a trivial certificate: {worst}, {leaves} leaves"
        );
        // tight, not only an upper bound: the controller takes the certified
        // count at the worst region's center (a sliver of rounding there would
        // inflate the bound without a parameter to attain it)
        assert!(
            attained,
            "subsystem {}: the worst case is not attained",
            i + 1
        );
        assert_eq!(b.bound, worst.max(b.max_seen).max(b.theta_max_seen));
        assert_eq!(plant.subsystems[i].max_iterations, b.bound);
        let s = &plant.subsystems[i];
        for mode in 0..s.modes.len() {
            for delta in 0..=plant.dwell_time {
                let (qp, layout) = mpqp_of(plant, i, mode, delta).unwrap();
                let mut k = KernelAt::new(plant, i, mode, delta, layout).unwrap();
                let mut theta = ThetaSampler::new(&qp, 11 + delta as u64).unwrap();
                for _ in 0..2000 {
                    let (status, it) = k.solve(theta.draw(), 1000).unwrap();
                    if status == dswmpc_kernel::qp::QpStatus::Optimal {
                        optimal += 1;
                        assert!(
                            it <= worst,
                            "subsystem {}, mode {mode}, delta {delta}: {it} > certified {worst}",
                            i + 1
                        );
                    }
                }
            }
        }
    }
    assert!(optimal > 10_000, "only {optimal} optimal draws");
    let spec = dswmpc_codegen::spec::read_spec(&dir.join("paper/example1.toml")).unwrap();
    let v = dswmpc_codegen::design_and_verify(&spec, &NoProgress).unwrap();
    for b in &v.lowered.iteration_bounds {
        assert!(
            matches!(b.certificate, Outcome::OutOfReach { .. }),
            "{}",
            b.certificate.describe()
        );
        assert_eq!(b.bound, 2 * b.max_seen.max(b.theta_max_seen) + 5);
    }
}

/// The partition is complete: on the small plant's QPs (every mode and
/// remaining dwell time), the sequence the kernel follows at each of 3,000
/// draws of Theta is one of the partition's leaves. A region pruned by a
/// wrong LP answer or a wrong carried bound (`tree`'s candidate rows are
/// bounded from the last scan's LPs; its LPs are a warm-started simplex)
/// would lose the sequences through it.
#[test]
fn every_drawn_sequence_is_a_leaf_of_the_partition() {
    use dswmpc_codegen::lower::certify::{mpqp_of, ThetaSampler};
    use std::collections::HashSet;
    let v = designed("small/scalar-pair.toml");
    let arena = bumpalo::Bump::new();
    let plant = v.lowered.plant.tables_in::<f64>(&arena);
    let (mut draws_total, mut distinct_total, mut infeasible_extra) = (0, 0, 0);
    for (i, s) in plant.subsystems.iter().enumerate() {
        for mode in 0..s.modes.len() {
            for delta in 0..=plant.dwell_time {
                let (qp, _) = mpqp_of(plant, i, mode, delta).unwrap();
                let settings = CertifySettings {
                    record_paths: true,
                    ..CertifySettings::default()
                };
                let cert = certify(&qp, settings).expect("certificate");
                // duplicate rows (the same half-space) are one row: the
                // partition keeps the first, the kernel's rounding may pick
                // either
                let canon = duplicates(&qp);
                let name = |path: &[QpEvent]| -> Vec<QpEvent> {
                    path.iter()
                        .map(|e| match *e {
                            QpEvent::Add(r) => QpEvent::Add(canon[r]),
                            QpEvent::Drop(r) => QpEvent::Drop(canon[r]),
                        })
                        .collect()
                };
                let leaves: HashSet<Vec<QpEvent>> = cert.paths.iter().map(|p| name(p)).collect();
                assert_eq!(cert.paths.len(), cert.leaves);
                let mut sampler = ThetaSampler::new(&qp, 11 + i as u64).unwrap();
                let mut distinct = HashSet::new();
                for _ in 0..3_000 {
                    let th = sampler.draw().to_vec();
                    let (status, _, path) = kernel_at_dense(&qp, &th);
                    let path = name(&path);
                    // On an infeasible QP the kernel may take dual steps the
                    // partition does not: it drops a row whose multiplier
                    // direction is above its TOL^2 (1e-20) and below the
                    // partition's 1e-12 before it reports infeasible. Such a
                    // path must be a leaf followed by drops only; the
                    // certificate counts Optimal solves (an infeasible QP
                    // ends in the fallback), whose paths must be leaves.
                    let mut stem = path.clone();
                    while matches!(stem.last(), Some(QpEvent::Drop(_))) && !leaves.contains(&stem) {
                        stem.pop();
                    }
                    let extra_drops = status == QpStatus::Infeasible && stem.len() < path.len();
                    assert!(
                        leaves.contains(&path) || (extra_drops && leaves.contains(&stem)),
                        "subsystem {} mode {mode} delta {delta}: {path:?} ({status:?}) at {th:?} is no leaf",
                        i + 1
                    );
                    if !leaves.contains(&path) {
                        infeasible_extra += 1;
                    }
                    distinct.insert(path);
                    draws_total += 1;
                }
                distinct_total += distinct.len();
            }
        }
    }
    // not vacuous: the draws follow many sequences
    assert!(
        distinct_total > 200,
        "{draws_total} draws followed {distinct_total} sequences"
    );
    // how many: the kernel's drop test is absolute (rr > TOL^2), so on an
    // infeasible QP it can drop along a multiplier direction that is
    // rounding noise (539 of 24,000 draws of this plant); the exact
    // partition has no such step. Optimal draws never show it (above).
    eprintln!("{infeasible_extra} of {draws_total} infeasible draws took dual steps the partition has not");
}

/// Each row's first duplicate: the lowest row with the same half-space
/// (normalized row and right-hand side equal within 1e-9).
fn duplicates(qp: &MpQp) -> Vec<usize> {
    let m = qp.m();
    let normalized = |i: usize| -> Vec<f64> {
        let n = qp.a.row(i).norm().max(1e-300);
        qp.a.row(i)
            .iter()
            .chain(qp.b.row(i).iter())
            .map(|v| v / n)
            .collect()
    };
    let rows: Vec<Vec<f64>> = (0..m).map(normalized).collect();
    (0..m)
        .map(|i| {
            (0..i)
                .find(|&j| {
                    rows[i]
                        .iter()
                        .zip(&rows[j])
                        .all(|(a, b)| (a - b).abs() <= 1e-9)
                })
                .unwrap_or(i)
        })
        .collect()
}

/// Knuth's estimate of the partition's size (`certify::estimate`) is
/// unbiased: on the small plant's QPs, the mean of 400 probes is within four
/// standard errors of the exact partition's region and leaf counts, and the
/// standard error is not vacuous (below half the count).
#[test]
fn the_probe_estimate_of_the_partition_size_is_unbiased() {
    use dswmpc_codegen::lower::certify::{estimate, mpqp_of};
    let v = designed("small/scalar-pair.toml");
    let arena = bumpalo::Bump::new();
    let plant = v.lowered.plant.tables_in::<f64>(&arena);
    for (i, mode, delta) in [(0, 0, 0), (1, 1, 1)] {
        let (qp, _) = mpqp_of(plant, i, mode, delta).unwrap();
        let exact = certify(&qp, CertifySettings::default()).unwrap();
        let est = estimate(&qp, CertifySettings::default(), 400, 5).unwrap();
        let close = |mean: f64, se: f64, truth: usize| {
            (mean - truth as f64).abs() <= 4.0 * se && se < 0.5 * truth as f64
        };
        assert!(
            close(est.regions, est.regions_stderr, exact.nodes),
            "subsystem {} mode {mode} delta {delta}: regions {:.0} +- {:.0} against {}",
            i + 1,
            est.regions,
            est.regions_stderr,
            exact.nodes
        );
        assert!(
            close(est.leaves, est.leaves_stderr, exact.leaves),
            "subsystem {} mode {mode} delta {delta}: leaves {:.0} +- {:.0} against {}",
            i + 1,
            est.leaves,
            est.leaves_stderr,
            exact.leaves
        );
        assert!(est.longest <= exact.worst);
    }
}
