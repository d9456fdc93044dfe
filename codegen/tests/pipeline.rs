//! The whole offline pipeline on the paper's examples and on generated plants:
//!
//! 1. Examples 1-3 design and verify, with the local-mode structure and the
//!    baseline outcomes of the paper (Section 6).
//! 2. Independent re-checks of every designed set, computed here from the spec
//!    (own collective matrices, nalgebra eigenvalues, `Polytope::support` and
//!    vertices, an exact per-vertex input search) without calling `verify`.
//! 3. Mutation tests: `verify` catches one corrupted set, weight or gain at a time.
//! 4. Determinism of the emitted tables and design.json.
//! 5. Infeasible plants fail with a `DesignError` naming the set at fault.
//! 6. Generated ring plants (4, 8 and 16 subsystems) and the CSwMPC size limit.

use dswmpc_codegen::design::{self, Design, NoProgress};
use dswmpc_codegen::emit;
use dswmpc_codegen::poly::Polytope;
use dswmpc_codegen::spec::generate::ring_spec;
use dswmpc_codegen::spec::{parse_spec, Spec};
use dswmpc_codegen::verify::{verify, Check};
use dswmpc_codegen::{design_and_verify, DesignError, Verified};
use nalgebra::{DMatrix, DVector};
use std::sync::OnceLock;

const EXAMPLES: [&str; 3] = [
    include_str!("../../examples/paper/example1.toml"),
    include_str!("../../examples/paper/example2.toml"),
    include_str!("../../examples/paper/example3.toml"),
];

/// Tolerance of the independent checks (on unit-norm facet rows), as in `verify`.
const TOL: f64 = 1e-7;

fn example_spec(n: usize) -> Spec {
    parse_spec(EXAMPLES[n - 1], &format!("example{n}.toml")).expect("paper spec parses")
}

/// Design and verify a spec, panicking with the error if it fails.
fn design_ok(spec: &Spec) -> Verified {
    match design_and_verify(spec, &NoProgress) {
        Ok(r) => r,
        Err(e) => panic!("{}: design failed: {e}", spec.name),
    }
}

/// Examples 1-3, designed once per test run and shared by the tests below.
fn example(n: usize) -> &'static Verified {
    static CACHE: [OnceLock<Verified>; 3] = [const { OnceLock::new() }; 3];
    CACHE[n - 1].get_or_init(|| design_ok(&example_spec(n)))
}

fn assert_all_passed(name: &str, checks: &[Check]) {
    assert!(!checks.is_empty(), "{name}: no checks were run");
    let failed: Vec<&Check> = checks.iter().filter(|c| !c.passed()).collect();
    assert!(failed.is_empty(), "{name}: failed checks: {failed:#?}");
}

fn mode_name(set: &[usize]) -> String {
    let v: Vec<String> = set.iter().map(|j| (j + 1).to_string()).collect();
    format!("{{{}}}", v.join(","))
}

/// Non-empty subsets of `of` (sorted lists), in no particular order.
fn nonempty_subsets(of: &[usize]) -> Vec<Vec<usize>> {
    (1..1u32 << of.len())
        .map(|mask| {
            of.iter()
                .enumerate()
                .filter(|(k, _)| mask & (1 << k) != 0)
                .map(|(_, &j)| j)
                .collect()
        })
        .collect()
}

/// The local modes are exactly the neighbour sets in `expected` (0-based, any
/// order), each in force in exactly the topologies that give that set, with the
/// given cover, and `mode_of_topology` agrees.
fn assert_modes(
    d: &Design,
    i: usize,
    expected: &[Vec<usize>],
    cover: impl Fn(&[usize]) -> Vec<usize>,
) {
    let sd = &d.subsystems[i];
    let mut got: Vec<Vec<usize>> = sd.modes.iter().map(|m| m.active.clone()).collect();
    let mut want = expected.to_vec();
    got.sort();
    want.sort();
    assert_eq!(got, want, "subsystem {}: local modes", i + 1);
    for (k, m) in sd.modes.iter().enumerate() {
        assert_eq!(
            m.name,
            mode_name(&m.active),
            "subsystem {}: mode name",
            i + 1
        );
        assert_eq!(
            m.cover,
            cover(&m.active),
            "subsystem {}, mode {}: cover",
            i + 1,
            m.name
        );
        let tops: Vec<usize> = (0..d.spec.topologies.len())
            .filter(|&t| d.spec.topologies[t].neighbors[i] == m.active)
            .collect();
        assert!(
            !tops.is_empty(),
            "subsystem {}, mode {}: in no topology",
            i + 1,
            m.name
        );
        assert_eq!(
            m.topologies,
            tops,
            "subsystem {}, mode {}: topologies",
            i + 1,
            m.name
        );
        for &t in &tops {
            assert_eq!(
                sd.mode_of_topology[t],
                k,
                "subsystem {}: mode of topology {t}",
                i + 1
            );
        }
    }
    assert_eq!(sd.mode_of_topology.len(), d.spec.topologies.len());
}

fn infeasible_parts(e: &DesignError) -> (Option<usize>, String) {
    match e {
        DesignError::Infeasible { subsystem, set, .. } => (*subsystem, set.to_string()),
        other => panic!("expected DesignError::Infeasible, got {other:?}"),
    }
}

// ---------------------------------------------------------------------------
// 1. The paper's examples
// ---------------------------------------------------------------------------

#[test]
fn example1_designs_with_one_mode_per_neighbour_set() {
    let Verified {
        design: d, checks, ..
    } = example(1);
    assert_all_passed("example 1", checks);
    assert_eq!(d.spec.topologies.len(), 3);
    // Table 1 (N3 of T2 read as {2,4}): subsystem -> its neighbour sets in T1, T2, T3
    let table: [[&[usize]; 3]; 4] = [
        [&[2], &[2, 3], &[4]],
        [&[1], &[3, 4], &[4]],
        [&[4], &[2, 4], &[2]],
        [&[3], &[1, 3], &[1]],
    ];
    for (i, sets) in table.iter().enumerate() {
        let expected: Vec<Vec<usize>> = sets
            .iter()
            .map(|s| s.iter().map(|j| j - 1).collect())
            .collect();
        // one tube per subsystem, covering every possible neighbour (the union
        // of its neighbour sets), so that it survives every switch
        let mut union: Vec<usize> = expected.iter().flatten().copied().collect();
        union.sort();
        union.dedup();
        assert_modes(d, i, &expected, |_| union.clone());
        // in the order of first appearance, as the design names them
        let names: Vec<&str> = d.subsystems[i]
            .modes
            .iter()
            .map(|m| m.name.as_str())
            .collect();
        let want: Vec<String> = expected.iter().map(|s| mode_name(s)).collect();
        assert_eq!(names, want, "subsystem {}", i + 1);
        // T1 -> T2 -> T3 -> T1 gives the local cycle 0 -> 1 -> 2 -> 0
        assert_eq!(d.subsystems[i].transitions, vec![(0, 1), (1, 2), (2, 0)]);
    }
    assert_eq!(d.subsystems[0].modes[1].name, "{2,3}");
    assert!(
        d.centralized.is_ok(),
        "CSwMPC: {:?}",
        d.centralized.as_ref().err()
    );
    assert!(
        d.decentralized.is_ok(),
        "DeSwMPC: {:?}",
        d.decentralized.as_ref().err()
    );
}

#[test]
fn example2_designs_with_every_subset_of_the_possible_neighbours() {
    let Verified {
        design: d, checks, ..
    } = example(2);
    assert_all_passed("example 2", checks);
    let possible = [vec![1, 2], vec![0, 2, 3], vec![0, 1], vec![0, 2]];
    assert_eq!(d.spec.possible_neighbors, possible);
    assert_eq!(d.spec.topologies.len(), 3 * 7 * 3 * 3);
    for (i, p) in possible.iter().enumerate() {
        assert_modes(d, i, &nonempty_subsets(p), |_| p.clone());
    }
    assert_eq!(d.subsystems[1].modes.len(), 7);
    let c = d
        .centralized
        .as_ref()
        .expect_err("CSwMPC needs the next topology known");
    assert!(c.to_string().contains("next topology"), "{c}");
    assert!(
        d.decentralized.is_ok(),
        "DeSwMPC: {:?}",
        d.decentralized.as_ref().err()
    );
}

#[test]
fn example3_designs_and_deswmpc_is_infeasible() {
    let Verified {
        design: d, checks, ..
    } = example(3);
    assert_all_passed("example 3", checks);
    assert_eq!(d.spec.topologies.len(), 7usize.pow(4));
    for i in 0..4 {
        let p: Vec<usize> = (0..4).filter(|&j| j != i).collect();
        assert_eq!(d.spec.possible_neighbors[i], p);
        assert_eq!(d.subsystems[i].modes.len(), 7);
        assert_modes(d, i, &nonempty_subsets(&p), |_| p.clone());
    }
    let c = d
        .centralized
        .as_ref()
        .expect_err("CSwMPC needs the next topology known");
    assert!(c.to_string().contains("next topology"), "{c}");
    // the paper: DeSwMPC "can not find any feasible control actions on Example 3"
    let e = d
        .decentralized
        .as_ref()
        .expect_err("DeSwMPC must be infeasible on Example 3");
    let (sub, set) = infeasible_parts(e);
    assert!(sub.is_some_and(|s| (1..=4).contains(&s)), "{e}");
    assert!(!set.is_empty(), "{e:?}");
    let text = e.to_string();
    assert!(
        text.contains(&format!("subsystem {}", sub.unwrap_or(0)))
            && text.contains(&format!("set {set}:")),
        "{text}"
    );
}

// ---------------------------------------------------------------------------
// 2. Independent re-checks
// ---------------------------------------------------------------------------

fn spectral_radius(m: &DMatrix<f64>) -> f64 {
    m.complex_eigenvalues()
        .iter()
        .map(|c| c.norm())
        .fold(0.0, f64::max)
}

fn block_diag(blocks: &[DMatrix<f64>]) -> DMatrix<f64> {
    let (r, c) = blocks
        .iter()
        .fold((0, 0), |(r, c), b| (r + b.nrows(), c + b.ncols()));
    let mut m = DMatrix::zeros(r, c);
    let (mut r0, mut c0) = (0, 0);
    for b in blocks {
        m.view_mut((r0, c0), b.shape()).copy_from(b);
        r0 += b.nrows();
        c0 += b.ncols();
    }
    m
}

/// Collective A^m, B^m of topology t, from the spec's local models, its couplings
/// and the topology's neighbour lists (paper Eq. 9).
fn collective(spec: &Spec, t: usize) -> (DMatrix<f64>, DMatrix<f64>) {
    let subs = &spec.subsystems;
    let xo: Vec<usize> = subs
        .iter()
        .scan(0, |o, s| {
            let v = *o;
            *o += s.nx();
            Some(v)
        })
        .collect();
    let uo: Vec<usize> = subs
        .iter()
        .scan(0, |o, s| {
            let v = *o;
            *o += s.nu();
            Some(v)
        })
        .collect();
    let nx: usize = subs.iter().map(|s| s.nx()).sum();
    let nu: usize = subs.iter().map(|s| s.nu()).sum();
    let mut a = DMatrix::zeros(nx, nx);
    let mut b = DMatrix::zeros(nx, nu);
    for (i, s) in subs.iter().enumerate() {
        a.view_mut((xo[i], xo[i]), (s.nx(), s.nx())).copy_from(&s.a);
        b.view_mut((xo[i], uo[i]), (s.nx(), s.nu())).copy_from(&s.b);
        for &j in &spec.topologies[t].neighbors[i] {
            for c in spec.couplings.iter().filter(|c| c.to == i && c.from == j) {
                a.view_mut((xo[i], xo[j]), c.a.shape()).copy_from(&c.a);
                b.view_mut((xo[i], uo[j]), c.b.shape()).copy_from(&c.b);
            }
        }
    }
    (a, b)
}

/// h_{M P}(a) = h_P(M' a).
fn mta(m: &DMatrix<f64>, a: &[f64]) -> Vec<f64> {
    (m.transpose() * DVector::from_column_slice(a))
        .iter()
        .copied()
        .collect()
}

/// (unit row, offset) of every facet.
fn facets(p: &Polytope) -> Vec<(Vec<f64>, f64)> {
    (0..p.len())
        .filter_map(|r| {
            let n = p.hm.row(r).norm();
            (n > 1e-14).then(|| (p.hm.row(r).iter().map(|v| v / n).collect(), p.h[r] / n))
        })
        .collect()
}

/// Records every failed condition with its margin, and counts the conditions.
struct Failures(Vec<String>, usize);

impl Failures {
    fn require(&mut self, what: impl FnOnce() -> String, margin: f64) {
        self.1 += 1;
        // NaN (a failed LP) counts as a failure
        if margin.is_nan() || margin < -TOL {
            self.0.push(format!("{} (margin {margin:.3e})", what()));
        }
    }
    /// sum_k M_k P_k inside outer, by supports over outer's facets.
    fn sum_inside(&mut self, what: &str, outer: &Polytope, parts: &[(&DMatrix<f64>, &Polytope)]) {
        if facets(outer).len() <= outer.dim() {
            // no (or too few) facets: the outer set is unbounded, not a polytope
            self.1 += 1;
            self.0
                .push(format!("{what}: the outer set has {} facets", outer.len()));
            return;
        }
        let margin = facets(outer)
            .iter()
            .map(|(a, b)| {
                b - parts
                    .iter()
                    .map(|(m, p)| p.support(&mta(m, a)))
                    .sum::<f64>()
            })
            // f64::min drops a NaN: keep it, a failed LP must fail the check
            .fold(f64::INFINITY, |x, y| {
                if x.is_nan() || y.is_nan() {
                    f64::NAN
                } else {
                    x.min(y)
                }
            });
        self.require(|| what.to_string(), margin);
    }
}

fn id(n: usize) -> DMatrix<f64> {
    DMatrix::identity(n, n)
}

/// Every condition of the design, re-derived here; returns the failures.
fn independent_checks(d: &Design) -> Vec<String> {
    let spec = &d.spec;
    let m = spec.subsystems.len();
    let mut f = Failures(Vec::new(), 0);
    let k: Vec<DMatrix<f64>> = d.subsystems.iter().map(|s| s.k.clone()).collect();
    // Assumption 1 (i), P_i > 0
    for (i, s) in spec.subsystems.iter().enumerate() {
        let rho = spectral_radius(&(&s.a + &s.b * &k[i]));
        f.require(
            || format!("F_{} Schur (rho {rho})", i + 1),
            1.0 - 1e-9 - rho,
        );
        let p = &d.subsystems[i].p;
        f.require(
            || format!("P_{} symmetric", i + 1),
            1e-9 - (p - p.transpose()).abs().max(),
        );
        let pmin = p.clone().symmetric_eigen().eigenvalues.min();
        f.require(
            || format!("P_{} positive definite (min eig {pmin})", i + 1),
            pmin - 1e-12,
        );
    }
    // Assumption 1 (ii) and the Lyapunov inequality in every topology
    let kbig = block_diag(&k);
    let pbig = block_diag(&d.subsystems.iter().map(|s| s.p.clone()).collect::<Vec<_>>());
    let qbar = block_diag(
        &spec
            .subsystems
            .iter()
            .zip(&k)
            .map(|(s, ki)| &s.q + ki.transpose() * &s.r * ki)
            .collect::<Vec<_>>(),
    );
    for t in 0..spec.topologies.len() {
        let (a, b) = collective(spec, t);
        let fm = &a + &b * &kbig;
        let rho = spectral_radius(&fm);
        f.require(
            || {
                format!(
                    "collective F of topology {} Schur (rho {rho})",
                    spec.topologies[t].name
                )
            },
            1.0 - 1e-9 - rho,
        );
        let l = fm.transpose() * &pbig * &fm - &pbig + &qbar;
        let lmax = ((&l + l.transpose()) * 0.5)
            .symmetric_eigen()
            .eigenvalues
            .max();
        f.require(
            || {
                format!(
                    "F'PF - P + Q + K'RK <= 0 in topology {} (max eig {lmax})",
                    spec.topologies[t].name
                )
            },
            -lmax,
        );
    }
    // deviation sets inside the constraint sets
    for i in 0..m {
        let (s, sd) = (&spec.subsystems[i], &d.subsystems[i]);
        f.sum_inside(
            &format!("E_{} inside X", i + 1),
            &s.x,
            &[(&id(s.nx()), &sd.e)],
        );
        f.sum_inside(
            &format!("Eu_{} inside U", i + 1),
            &s.u,
            &[(&id(s.nu()), &sd.eu)],
        );
    }
    // vertices of every terminal set and of every reference bound R
    let xf_verts: Vec<Vec<Vec<Vec<f64>>>> = d
        .subsystems
        .iter()
        .map(|sd| sd.modes.iter().map(|md| md.xf.vertices()).collect())
        .collect();
    let r_verts: Vec<Vec<Vec<Vec<f64>>>> = d
        .subsystems
        .iter()
        .map(|sd| sd.modes.iter().map(|md| md.law.vertices()).collect())
        .collect();
    for (i, sd) in d.subsystems.iter().enumerate() {
        for (mi, v) in xf_verts[i].iter().enumerate() {
            if v.is_empty() || r_verts[i][mi].is_empty() {
                f.0.push(format!(
                    "subsystem {}, mode {}: Xf or R has no vertices",
                    i + 1,
                    sd.modes[mi].name
                ));
            }
        }
    }
    let h_verts = |verts: &[Vec<f64>], a: &[f64]| -> f64 {
        verts
            .iter()
            .map(|v| v.iter().zip(a).map(|(p, q)| p * q).sum::<f64>())
            .fold(f64::NEG_INFINITY, f64::max)
    };
    // the reference bound of j in a direction: the union over its modes' R
    let h_union_r = |j: usize, a: &[f64]| -> f64 {
        r_verts[j]
            .iter()
            .map(|v| h_verts(v, a))
            .fold(f64::NEG_INFINITY, f64::max)
    };
    // (A_ij + B_ij K_j): how j's nominal state enters i under the terminal law
    let gain = |i: usize, j: usize| -> DMatrix<f64> {
        match spec.couplings.iter().find(|c| c.to == i && c.from == j) {
            Some(c) => &c.a + &c.b * &k[j],
            None => DMatrix::zeros(spec.subsystems[i].nx(), spec.subsystems[j].nx()),
        }
    };
    for i in 0..m {
        let (s, sd) = (&spec.subsystems[i], &d.subsystems[i]);
        let (n, nu) = (s.nx(), s.nu());
        let fi = &s.a + &s.b * &k[i];
        for (mi, md) in sd.modes.iter().enumerate() {
            let at = |what: &str| format!("subsystem {}, mode {}: {what}", i + 1, md.name);
            // the vertex supports of Xf used below are exact: every vertex is in Xf
            // and every facet of Xf is touched by a vertex
            let xfv = &xf_verts[i][mi];
            let vmargin = facets(&md.xf)
                .iter()
                .map(|(a, b)| {
                    let hv = h_verts(xfv, a);
                    // hv <= b (inside) and hv >= b (touching): -|b - hv|
                    -(b - hv).abs()
                })
                .fold(f64::INFINITY, f64::min);
            f.require(|| at("the vertices of Xf span its facets"), vmargin);
            // W covers the coupling over the cover set
            let mut parts: Vec<(DMatrix<f64>, &Polytope)> = Vec::new();
            for c in spec
                .couplings
                .iter()
                .filter(|c| c.to == i && md.cover.contains(&c.from))
            {
                parts.push((c.a.clone(), &d.subsystems[c.from].e));
                parts.push((c.b.clone(), &d.subsystems[c.from].eu));
            }
            let pr: Vec<(&DMatrix<f64>, &Polytope)> = parts.iter().map(|(m, p)| (m, *p)).collect();
            f.sum_inside(&at("sum_j A_ij E_j + B_ij Eu_j inside W"), &md.w, &pr);
            f.sum_inside(
                &at("Z RPI: F Z + W inside Z"),
                &md.z,
                &[(&fi, &md.z), (&id(n), &md.w)],
            );
            f.sum_inside(
                &at("Z + dE inside E"),
                &sd.e,
                &[(&id(n), &md.z), (&id(n), &md.de)],
            );
            f.sum_inside(
                &at("K Z + dU inside Eu"),
                &sd.eu,
                &[(&k[i], &md.z), (&id(nu), &md.du)],
            );
            f.sum_inside(
                &at("X^ + Z inside X"),
                &s.x,
                &[(&id(n), &md.xhat), (&id(n), &md.z)],
            );
            f.sum_inside(
                &at("U^ + K Z inside U"),
                &s.u,
                &[(&id(nu), &md.uhat), (&k[i], &md.z)],
            );
            f.sum_inside(&at("Xf inside X^"), &md.xhat, &[(&id(n), &md.xf)]);
            f.sum_inside(&at("K Xf inside U^"), &md.uhat, &[(&k[i], &md.xf)]);
            f.sum_inside(&at("T inside Xf"), &md.xf, &[(&id(n), &md.t)]);
            f.sum_inside(&at("R inside X^"), &md.xhat, &[(&id(n), &md.law)]);
            f.sum_inside(&at("K R inside U^"), &md.uhat, &[(&k[i], &md.law)]);
            f.sum_inside(&at("Xf inside R"), &md.law, &[(&id(n), &md.xf)]);
            // D_R^m in a direction: sum over the active neighbours of h_Rj(C_ij' a)
            let hd = |active: &[usize], a: &[f64]| -> f64 {
                active
                    .iter()
                    .map(|&j| h_union_r(j, &mta(&gain(i, j), a)))
                    .sum()
            };
            // Xf and T invariant under the terminal law with the reference terms in D_R
            let t_verts = md.t.vertices();
            if t_verts.len() < n + 1 {
                f.0.push(at(&format!("T has only {} vertices", t_verts.len())));
            }
            for (verts, set, name) in [
                (xfv, &md.xf, "Xf invariant under the terminal law"),
                (&t_verts, &md.t, "T invariant under the terminal law"),
            ] {
                let inv = facets(set)
                    .iter()
                    .map(|(a, b)| b - h_verts(verts, &mta(&fi, a)) - hd(&md.active, a))
                    .fold(f64::INFINITY, f64::min);
                f.require(|| at(name), inv);
            }
            let origin = facets(&md.t)
                .iter()
                .map(|(_, b)| *b)
                .fold(f64::INFINITY, f64::min);
            f.require(|| at("origin interior of T"), origin - 1e-9 - TOL);
            // from T of this mode, the terminal law of each successor mode stays in
            // its R for l < d and is in its T at l = d (simulated on the vertices:
            // the reachable set at step l is F^l T + sum_{l'<l} F^(l-1-l') D)
            for &(from, to) in &sd.transitions {
                if from != mi {
                    continue;
                }
                let mt = &sd.modes[to];
                let mut margin = f64::INFINITY;
                let mut pw = vec![id(n)];
                for l in 1..=spec.dwell_time {
                    let next = &fi * &pw[l - 1];
                    pw.push(next);
                    let target = if l < spec.dwell_time { &mt.law } else { &mt.t };
                    for (a, b) in facets(target) {
                        let mut lhs = h_verts(&t_verts, &mta(&pw[l], &a));
                        for lp in 0..l {
                            lhs += hd(&mt.active, &mta(&pw[l - 1 - lp], &a));
                        }
                        margin = margin.min(b - lhs);
                    }
                }
                f.require(
                    || at(&format!("T reaches T of mode {} in d steps", mt.name)),
                    margin,
                );
            }
        }
    }
    // every condition was evaluated: 5 per subsystem, 2 per topology, 16 per
    // mode, 1 per local transition
    let modes: usize = d.subsystems.iter().map(|s| s.modes.len()).sum();
    let transitions: usize = d.subsystems.iter().map(|s| s.transitions.len()).sum();
    assert_eq!(
        f.1,
        5 * m + 2 * spec.topologies.len() + 16 * modes + transitions,
        "conditions evaluated"
    );
    f.0
}

fn assert_independent(n: usize) {
    let d = &example(n).design;
    let fails = independent_checks(d);
    assert!(
        fails.is_empty(),
        "example {n}: {} independent checks failed:\n{}",
        fails.len(),
        fails.join("\n")
    );
}

#[test]
fn example1_sets_pass_independent_checks() {
    assert_independent(1);
}

#[test]
fn example2_sets_pass_independent_checks() {
    assert_independent(2);
}

#[test]
fn example3_sets_pass_independent_checks() {
    assert_independent(3);
}

/// The independent checks themselves catch a corrupted set (so they can fail).
#[test]
fn independent_checks_catch_corruptions() {
    let d = &example(1).design;
    let mut bad = d.clone();
    bad.subsystems[0].modes[0].z = bad.subsystems[0].modes[0].z.scale(0.8);
    let fails = independent_checks(&bad);
    assert!(fails.iter().any(|s| s.contains("Z RPI")), "{fails:?}");
    let mut bad = d.clone();
    bad.subsystems[2].modes[1].t = bad.subsystems[2].modes[1].t.scale(1.5);
    let fails = independent_checks(&bad);
    assert!(
        fails
            .iter()
            .any(|s| s.contains("subsystem 3") && s.contains("T ")),
        "{fails:?}"
    );
    let mut bad = d.clone();
    bad.subsystems[1].p *= 0.3;
    let fails = independent_checks(&bad);
    assert!(fails.iter().any(|s| s.contains("F'PF")), "{fails:?}");
    // almost no input left: the terminal law leaves U^ on the reference bound
    let mut bad = d.clone();
    let m = &mut bad.subsystems[0].modes[2];
    m.uhat = m.uhat.scale(0.01);
    let fails = independent_checks(&bad);
    assert!(
        fails
            .iter()
            .any(|s| s.contains("mode {4}") && s.contains("K R inside U^")),
        "{fails:?}"
    );
    // a successor's T shrunk: the old mode's T no longer reaches it in d steps
    let mut bad = d.clone();
    let m = &mut bad.subsystems[0].modes[1];
    m.t = m.t.scale(0.3);
    let fails = independent_checks(&bad);
    assert!(
        fails.iter().any(
            |s| s.contains("subsystem 1, mode {2}:") && s.contains("T reaches T of mode {2,3}")
        ),
        "{fails:?}"
    );
    // a terminal set shrunk far below the neighbours' terms: no longer invariant for
    // the coupled system (T shrunk with it, to stay inside)
    let mut bad = d.clone();
    let m = &mut bad.subsystems[2].modes[0];
    m.xf = m.xf.scale(0.05);
    m.t = m.t.scale(0.05);
    let fails = independent_checks(&bad);
    assert!(
        fails
            .iter()
            .any(|s| s.contains("subsystem 3, mode {4}: Xf invariant under the terminal law")),
        "{fails:?}"
    );
    // a shrunk disturbance set no longer covers the coupling
    let mut bad = d.clone();
    let m = &mut bad.subsystems[3].modes[1];
    m.w = m.w.scale(0.7);
    let fails = independent_checks(&bad);
    assert!(
        fails
            .iter()
            .any(|s| s.contains("subsystem 4, mode {1,3}") && s.contains("inside W")),
        "{fails:?}"
    );
}

// ---------------------------------------------------------------------------
// 3. Mutations: verify() must catch each corruption
// ---------------------------------------------------------------------------

/// Corrupt a clone of the verified Example 1 design and require a failed check of
/// `verify` on the given subsystem (0-based; `None`: a plant-wide check) and mode
/// whose name contains every word.
fn assert_caught(
    what: &str,
    sub: Option<usize>,
    mode: Option<&str>,
    words: &[&str],
    corrupt: impl FnOnce(&mut Design),
) {
    let d = &example(1).design;
    let mut bad = d.clone();
    corrupt(&mut bad);
    let checks = verify(&bad);
    let failed: Vec<&Check> = checks.iter().filter(|c| !c.passed()).collect();
    let hits: Vec<&&Check> = failed
        .iter()
        .filter(|c| {
            c.subsystem == sub
                && (mode.is_none() || c.mode.as_deref() == mode)
                && words.iter().all(|w| c.name.contains(w))
        })
        .collect();
    eprintln!(
        "{what}: caught by {:?}",
        hits.iter().map(|c| (&c.name, c.margin)).collect::<Vec<_>>()
    );
    let hit = !hits.is_empty();
    assert!(
        hit,
        "{what}: expected a failed check on subsystem {sub:?}, mode {mode:?} naming {words:?}; failed checks: {failed:#?}"
    );
}

#[test]
fn verify_catches_a_shrunk_tube() {
    assert_caught("Z * 0.8", Some(0), Some("{2}"), &["Z is RPI"], |d| {
        let m = &mut d.subsystems[0].modes[0];
        m.z = m.z.scale(0.8);
    });
}

#[test]
fn verify_catches_a_grown_tightened_state_set() {
    assert_caught(
        "X^ * 1.2",
        Some(1),
        Some("{3,4}"),
        &["X^ + Z inside X"],
        |d| {
            let m = &mut d.subsystems[1].modes[1];
            m.xhat = m.xhat.scale(1.2);
        },
    );
}

#[test]
fn verify_catches_a_grown_switch_rci_set() {
    let d = &example(1).design;
    assert_eq!(d.subsystems[2].modes[1].name, "{2,4}");
    // "T inside Xf", "T control invariant ..." or "T reaches ..."
    assert_caught("T * 1.5", Some(2), Some("{2,4}"), &["T "], |d| {
        let m = &mut d.subsystems[2].modes[1];
        m.t = m.t.scale(1.5);
    });
}

#[test]
fn verify_catches_a_grown_terminal_set() {
    assert_caught("Xf * 1.5", Some(3), Some("{3}"), &["Xf"], |d| {
        let m = &mut d.subsystems[3].modes[0];
        m.xf = m.xf.scale(1.5);
    });
    // and not only because T inside Xf: growing Xf keeps T inside it
    let d = &example(1).design;
    let mut bad = d.clone();
    let m = &mut bad.subsystems[3].modes[0];
    m.xf = m.xf.scale(1.5);
    let failed: Vec<Check> = verify(&bad).into_iter().filter(|c| !c.passed()).collect();
    assert!(
        failed
            .iter()
            .any(|c| c.name.contains("Xf") && !c.name.starts_with("T inside")),
        "{failed:#?}"
    );
}

#[test]
fn verify_catches_a_shrunk_terminal_weight() {
    assert_caught(
        "P_1 * 0.3",
        None,
        None,
        &["F'PF - P + Q + K'RK <= 0"],
        |d| {
            d.subsystems[0].p *= 0.3;
        },
    );
}

#[test]
fn verify_catches_a_cost_weight_that_is_not_positive_definite() {
    // the convergence theorem needs Q_i > 0 and R_i > 0 (docs/notes.md)
    assert_caught(
        "Q_2 = diag(1, 0)",
        Some(1),
        None,
        &["Q_i is positive definite"],
        |d| {
            d.spec.subsystems[1].q[(1, 1)] = 0.0;
        },
    );
    assert_caught(
        "R_3 = 0",
        Some(2),
        None,
        &["R_i is positive definite"],
        |d| {
            d.spec.subsystems[2].r *= 0.0;
        },
    );
}

#[test]
fn verify_catches_a_terminal_law_that_does_not_contract() {
    // |F^m x|_P <= lambda_F |x|_P with lambda_F < 1 in every topology: what
    // makes the true state converge once the plans' first stages vanish
    assert_caught("P_1 * 50", None, None, &["contracts in the P-norm"], |d| {
        d.subsystems[0].p *= 50.0;
    });
}

#[test]
fn verify_catches_a_shrunk_disturbance_set() {
    assert_caught("W * 0.7", Some(0), Some("{2,3}"), &["W covers"], |d| {
        let m = &mut d.subsystems[0].modes[1];
        m.w = m.w.scale(0.7);
    });
}

#[test]
fn verify_catches_a_grown_consistency_set() {
    assert_caught(
        "dE * 1.5",
        Some(3),
        Some("{1,3}"),
        &["dE + Z inside E"],
        |d| {
            let m = &mut d.subsystems[3].modes[1];
            m.de = m.de.scale(1.5);
        },
    );
}

#[test]
fn verify_catches_a_reference_bound_without_inputs() {
    // U^ shrunk to 1 %: the terminal law on R leaves U^
    assert_caught("U^ * 0.01", Some(0), Some("{4}"), &["K R inside U^"], |d| {
        let m = &mut d.subsystems[0].modes[2];
        m.uhat = m.uhat.scale(0.01);
    });
}

#[test]
fn verify_catches_a_switch_set_that_cannot_reach_its_successor() {
    // T of mode {2,3} of S1 shrunk: from T of {2} (its predecessor in the mode
    // graph) the terminal law of {2,3} no longer gets there within d steps
    assert_caught(
        "T_{2,3} * 0.3",
        Some(0),
        Some("{2}"),
        &["T reaches T of mode {2,3}"],
        |d| {
            let m = &mut d.subsystems[0].modes[1];
            m.t = m.t.scale(0.3);
        },
    );
}

#[test]
fn verify_catches_a_grown_reference_bound() {
    // a neighbour's R grown: its reference terms push S1's sets out of invariance,
    // or R itself leaves X^
    let d = &example(1).design;
    let mut bad = d.clone();
    for md in &mut bad.subsystems[1].modes {
        md.law = md.law.scale(3.0);
    }
    let failed: Vec<Check> = verify(&bad).into_iter().filter(|c| !c.passed()).collect();
    assert!(
        failed
            .iter()
            .any(|c| c.subsystem == Some(1) && c.name.starts_with("R (reference bound) inside X^")),
        "{failed:#?}"
    );
    assert!(
        failed
            .iter()
            .any(|c| c.subsystem == Some(0) && c.name.contains("invariant under the terminal law")),
        "{failed:#?}"
    );
}

#[test]
fn fig1_iterates_and_depends_on_the_dwell_time() {
    // Example 1: Fig. 1 shrinks some mode's set below its Xf, and the sets differ
    // between modes; a different dwell time gives different T
    let d = &example(1).design;
    assert!(d.subsystems.iter().any(|s| s.rci_iterations > 1));
    assert!(d
        .subsystems
        .iter()
        .flat_map(|s| &s.modes)
        .any(|m| m.t_shrunk_until > 0 && !m.t.contains(&m.xf)));
    let differs = |s: &dswmpc_codegen::design::SubsystemDesign| {
        s.modes.iter().any(|a| {
            s.modes
                .iter()
                .any(|b| !a.t.contains(&b.t) || !b.t.contains(&a.t))
        })
    };
    assert!(
        d.subsystems.iter().any(differs),
        "every mode has the same T"
    );
    let mut spec = example_spec(1);
    spec.dwell_time = 1;
    let d1 = design_ok(&spec).design;
    let changed = d.subsystems.iter().zip(&d1.subsystems).any(|(a, b)| {
        a.modes
            .iter()
            .zip(&b.modes)
            .any(|(x, y)| !x.t.contains(&y.t) || !y.t.contains(&x.t))
    });
    assert!(changed, "the dwell time shaped no set");
}

#[test]
fn verify_catches_a_terminal_set_that_is_not_invariant() {
    // Xf (and T with it) shrunk far below the neighbours' terms
    assert_caught(
        "Xf, T * 0.05",
        Some(2),
        Some("{4}"),
        &["Xf invariant"],
        |d| {
            let m = &mut d.subsystems[2].modes[0];
            m.xf = m.xf.scale(0.05);
            m.t = m.t.scale(0.05);
        },
    );
}

#[test]
fn verify_catches_an_unstable_local_gain() {
    let d = &example(1).design;
    // K_2 = 0 leaves F_22 = A_22, which has the eigenvalue 1.2
    assert!(spectral_radius(&d.spec.subsystems[1].a) > 1.1);
    assert_caught("K_2 = 0", Some(1), None, &["F_ii", "Schur"], |d| {
        d.subsystems[1].k.fill(0.0);
    });
}

// ---------------------------------------------------------------------------
// 4. Determinism
// ---------------------------------------------------------------------------

#[test]
fn example1_outputs_are_deterministic() {
    let v1 = example(1);
    let v2 = design_ok(&example_spec(1));
    let t1 = emit::tables::tables_rs(&v1.design, &v1.lowered).expect("tables");
    let t2 = emit::tables::tables_rs(&v2.design, &v2.lowered).expect("tables");
    assert!(
        t1.len() > 1000 && t1.contains("f32") && t1.contains("f64"),
        "tables.rs too short"
    );
    assert!(
        t1 == t2,
        "tables.rs differs between two designs of Example 1"
    );
    let j1 = serde_json::to_string(
        &emit::json::design_json(&v1.design, &v1.lowered, &v1.checks, &v1.dwell).expect("json"),
    )
    .unwrap();
    let j2 = serde_json::to_string(
        &emit::json::design_json(&v2.design, &v2.lowered, &v2.checks, &v2.dwell).expect("json"),
    )
    .unwrap();
    assert!(j1.contains("\"subsystems\""));
    assert!(
        j1 == j2,
        "design.json differs between two designs of Example 1"
    );
}

// ---------------------------------------------------------------------------
// 5. Infeasible designs name the set at fault
// ---------------------------------------------------------------------------

/// Example 1 with every coupling `A = a` replaced by `A = value`.
fn example1_with_couplings(value: &str) -> String {
    let mut count = 0;
    let text: String = EXAMPLES[0]
        .lines()
        .map(|l| {
            if l.starts_with("A = 0.") {
                count += 1;
                format!("A = {value}\n")
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    assert_eq!(count, 12, "the twelve couplings of Example 1");
    text
}

fn design_err(text: &str, file: &str) -> DesignError {
    let spec = parse_spec(text, file).unwrap_or_else(|e| panic!("{file}: {e}"));
    match design_and_verify(&spec, &NoProgress) {
        Ok(_) => panic!("{file}: the design must fail"),
        Err(e) => e,
    }
}

fn assert_names_set(e: &DesignError) -> (Option<usize>, String) {
    let (sub, set) = infeasible_parts(e);
    assert!(!set.is_empty(), "{e:?}");
    let text = e.to_string();
    assert!(
        text.starts_with("design infeasible:") && text.contains(&format!("set {set}: ")),
        "{text}"
    );
    if let Some(s) = sub {
        assert!(text.contains(&format!("subsystem {s},")), "{text}");
    }
    (sub, set)
}

#[test]
fn strong_couplings_break_assumption_1() {
    let text = example1_with_couplings("0.6");
    let spec = parse_spec(&text, "strong.toml").unwrap();
    // our own collective matrices say Assumption 1 (ii) fails for some topology
    let kbig = block_diag(
        &example(1)
            .design
            .subsystems
            .iter()
            .map(|s| s.k.clone())
            .collect::<Vec<_>>(),
    );
    let worst = (0..spec.topologies.len())
        .map(|t| {
            let (a, b) = collective(&spec, t);
            spectral_radius(&(&a + &b * &kbig))
        })
        .fold(0.0, f64::max);
    assert!(worst > 1.0, "{worst}");
    let e = design_err(&text, "strong.toml");
    let (_, set) = assert_names_set(&e);
    assert_eq!(set, "F", "{e}");
    assert!(e.to_string().contains("Schur"), "{e}");
}

#[test]
fn moderate_couplings_fail_a_later_design_step() {
    // still Schur, but no common P (0.3) or no deviation sets (0.2)
    for (value, want) in [("0.3", "P"), ("0.2", "E")] {
        let e = design_err(
            &example1_with_couplings(value),
            &format!("couplings-{value}.toml"),
        );
        let (_, set) = assert_names_set(&e);
        assert_eq!(set, want, "couplings {value}: {e}");
    }
}

#[test]
fn one_rpi_term_is_not_enough() {
    let text = format!("{}\n[design]\nrpi_max_terms = 1\n", EXAMPLES[0]);
    let spec = parse_spec(&text, "rpi1.toml").unwrap();
    assert_eq!(spec.design.rpi_max_terms, 1);
    let e = design_err(&text, "rpi1.toml");
    let (sub, set) = assert_names_set(&e);
    assert_eq!(set, "Z", "{e}");
    assert!(sub.is_some(), "{e}");
    assert!(e.to_string().contains("rpi_max_terms"), "{e}");
}

#[test]
fn a_tube_larger_than_the_inputs_fails_the_tightening() {
    // deviation sets fixed to the whole constraint sets (so Z_1 covers the
    // neighbours' X_j), and subsystem 1's inputs far narrower than K_1 Z_1
    let fixed = EXAMPLES[0].replace(
        "Q = 1.0\nR = 1.0\n",
        "Q = 1.0\nR = 1.0\nE = { scale = 1.0 }\nEu = { scale = 1.0 }\n",
    );
    assert_eq!(fixed.matches("E = { scale = 1.0 }").count(), 4);
    let old = "U = { min = [-0.5], max = [0.5] }";
    assert_eq!(fixed.matches(old).count(), 1);
    let text = fixed.replace(old, "U = { min = [-0.02], max = [0.02] }");
    let e = design_err(&text, "narrow-u.toml");
    let (sub, set) = assert_names_set(&e);
    assert_eq!(sub, Some(1), "{e}");
    assert!(["dE", "dU", "Xhat", "Uhat"].contains(&set.as_str()), "{e}");
    assert!(e.to_string().contains("origin"), "{e}");
}

// ---------------------------------------------------------------------------
// 6. Generated ring plants
// ---------------------------------------------------------------------------

fn ring(m: usize) -> Spec {
    parse_spec(&ring_spec(m), &format!("ring-{m}.toml")).expect("ring spec parses")
}

#[test]
fn ring4_designs_and_verifies() {
    let spec = ring(4);
    let Verified {
        design: d, checks, ..
    } = design_ok(&spec);
    assert_all_passed("ring 4", &checks);
    assert!(d.subsystems.iter().all(|s| s.modes.len() == 2));
    let fails = independent_checks(&d);
    assert!(fails.is_empty(), "ring 4:\n{}", fails.join("\n"));
    assert!(d.centralized.is_ok(), "{:?}", d.centralized.as_ref().err());
}

#[test]
fn ring8_designs_and_verifies_with_cswmpc() {
    let spec = ring(8);
    assert_eq!(spec.subsystems.iter().map(|s| s.nx()).sum::<usize>(), 16);
    let Verified {
        design: d, checks, ..
    } = design_ok(&spec);
    assert_all_passed("ring 8", &checks);
    assert_eq!(d.subsystems.len(), 8);
    let c = d.centralized.as_ref().expect("CSwMPC for 16 states");
    assert_eq!(c.terminal.dim(), 16);
    // verify() checked the CSwMPC terminal set too
    assert!(checks.iter().any(|c| c.mode.as_deref() == Some("CSwMPC")));
}

#[test]
fn ring16_has_no_cswmpc() {
    let spec = ring(16);
    assert_eq!(spec.subsystems.iter().map(|s| s.nx()).sum::<usize>(), 32);
    // the size limit comes before any set is computed: the gains suffice
    let g = design::gains::design_gains(&spec, &NoProgress).expect("ring 16 gains");
    let e = design::baselines::centralized(&spec, &g, &NoProgress)
        .expect_err("CSwMPC above the size limit");
    assert!(
        e.to_string()
            .contains("above design.centralized_max_states"),
        "{e}"
    );
}

#[test]
fn verify_catches_a_tube_that_does_not_survive_a_switch() {
    let d = &example(1).design;
    let sd = &d.subsystems[0];
    let &(from, to) = sd.transitions.first().expect("a local transition");
    let (from_name, to_name) = (sd.modes[from].name.clone(), sd.modes[to].name.clone());
    assert_caught(
        "Z of the next mode * 0.9",
        Some(0),
        Some(&from_name),
        &["survives the switch to", &to_name],
        |d| {
            let m = &mut d.subsystems[0].modes[to];
            m.z = m.z.scale(0.9);
        },
    );
}

/// The deviation scale is chosen for the start set: the scales tried give
/// growing start sets, the one kept is within the tolerance of the best, the
/// start set lies inside the N-step admissible set of the same points (it
/// must: a start plan is an admissible input sequence), and on the paper's
/// examples it covers at least 90% of it. A fixed `design.deviation_scale`
/// is taken as given.
#[test]
fn the_deviation_scale_is_chosen_for_the_start_set() {
    use dswmpc_codegen::pipeline::{DEVIATION_SCALES, SCALE_MIN_GAIN};
    for n in 1..=3 {
        let d = &example(n).design;
        let sc = &d.deviation_scale;
        assert_eq!(sc.candidates.len(), DEVIATION_SCALES.len(), "example {n}");
        let shares: Vec<f64> = sc
            .candidates
            .iter()
            .map(|(_, r)| *r.as_ref().expect("every scale designs"))
            .collect();
        let best = shares.iter().copied().fold(0.0, f64::max);
        let kept = sc
            .candidates
            .iter()
            .find(|(c, _)| *c == sc.chosen)
            .and_then(|(_, r)| r.as_ref().ok().copied())
            .unwrap();
        assert!(
            kept + SCALE_MIN_GAIN + 1e-12 >= best,
            "example {n}: {shares:?}"
        );
        assert!(
            shares[0] < kept,
            "example {n}: the LP's scale is best? {shares:?}"
        );
        let adm = sc.admissible.unwrap();
        assert!(
            best <= adm + 1e-12,
            "example {n}: start {best} outside admissible {adm}"
        );
        assert!(
            kept >= 0.9 * adm,
            "example {n}: start {kept} < 90% of {adm}"
        );
    }
    let mut spec = example_spec(1);
    spec.design.deviation_scale = Some(1.0);
    let d = design_ok(&spec).design;
    assert_eq!(d.deviation_scale.chosen, 1.0);
    assert!(d.deviation_scale.candidates.is_empty());
}

/// The tables' map of the couplings to the linear term is checked by
/// simulation (`verify::verify_tables`): it passes on the design, and an
/// entry moved by 1e-4 fails it, on the subsystem moved.
#[test]
fn verify_tables_checks_the_linear_term_map() {
    let v = example(2);
    let checks = dswmpc_codegen::verify::verify_tables(&v.design, &v.lowered.plant);
    assert_eq!(checks.len(), v.design.subsystems.len());
    assert_all_passed("example 2 tables", &checks);
    let mut plant = v.lowered.plant.clone();
    plant.subsystems[1].f_map[5] += 1e-4;
    let failed: Vec<_> = dswmpc_codegen::verify::verify_tables(&v.design, &plant)
        .into_iter()
        .filter(|c| !c.passed())
        .collect();
    assert_eq!(failed.len(), 1, "{failed:#?}");
    assert_eq!(failed[0].subsystem, Some(1));
    assert!(failed[0].name.contains("f_map"));
}

// ---------------------------------------------------------------------------
// The dwell-time certificate (verify::dwell, docs/notes.md Theorem 2)

fn scalar_pair(design: &str) -> Spec {
    let text = include_str!("../../examples/small/scalar-pair.toml").to_string() + design;
    parse_spec(&text, "scalar-pair.toml").expect("scalar-pair parses")
}

/// On the paper's examples the certificate exists but fails at their dwell
/// time, and the floor shows that no P can make this Lyapunov function
/// certify d = 3 with the design's gains.
#[test]
fn the_dwell_certificate_of_example1_fails_at_its_dwell_time_above_its_floor() {
    let v = example(1);
    let c = v.dwell.as_ref().expect("the certificate is computed");
    println!("{c:?}");
    assert!(c.lyapunov_slack > 0.0 && c.rate > 0.0 && c.growth.is_finite());
    assert!(!c.holds(), "{c:?}");
    assert!(c.margin < 0.0);
    let ds = c.certified_dwell.expect("a finite d*");
    // the condition holds at d* and fails just below it
    assert!(c.margin_at(ds as usize) > 0.0 && c.margin_at(ds as usize - 1) <= 0.0);
    // mu >= its floor for any P (the design's P is one), and the floor
    // alone excludes d = 3
    assert!(c.jump_floor <= c.jump + 1e-9, "{c:?}");
    assert!(c.dwell_floor > 3.0, "{c:?}");
    // the growth bound sits above the unconstrained value's quadratic part
    assert!(c
        .per_subsystem
        .iter()
        .all(|g| g.constant >= g.quadratic && g.radius > 0.0));
}

/// With Lyapunov slack (design.lyapunov_slack) the certificate covers a
/// finite dwell time on a small plant, verify's check passes where the spec
/// asks for a dwell time at or above d*, and fails just below it.
#[test]
fn verify_certifies_a_dwell_time_with_slack_and_refuses_one_below_it() {
    let v = design_ok(&scalar_pair("\n[design]\nlyapunov_slack = 1.0\n"));
    let c = v.dwell.as_ref().expect("the certificate is computed");
    println!("{c:?}");
    let base = design_ok(&scalar_pair(""));
    let c0 = base.dwell.as_ref().unwrap();
    // the slack is the rate's source: 1e5 times more of it, d* 1e3 times shorter
    assert!(c.lyapunov_slack > 1e5 * c0.lyapunov_slack, "{c:?} {c0:?}");
    assert!(c.certified_dwell.unwrap() * 1e3 < c0.certified_dwell.unwrap());
    // ... at the price of a larger P, so a larger jump
    assert!(c.jump > c0.jump);
    let ds = c.certified_dwell.unwrap() as usize;
    assert!(ds < 2_000, "d* = {ds}");
    let at = |d: usize| {
        scalar_pair(&format!(
            "\n[design]\nlyapunov_slack = 1.0\ncertify_dwell = {d}\n"
        ))
    };
    let ok = design_ok(&at(ds));
    let check = ok
        .checks
        .iter()
        .find(|c| c.name.contains("certify_dwell"))
        .expect("the check is run when the spec asks");
    assert!(check.passed() && check.margin > 0.0);
    match design_and_verify(&at(ds - 1), &NoProgress) {
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.contains("dwell-time stability certificate covers dwell"),
                "{msg}"
            );
        }
        Ok(_) => panic!("dwell {} below d* = {ds} was certified", ds - 1),
    }
}

/// The tables' identity: design.json's `tables_digest` is the SHA-256 of the
/// tables file's body, the file carries it after its magic, and the
/// generated tables.rs and the arena's tables carry its first three bytes.
#[test]
fn the_tables_digest_is_the_same_in_design_json_the_file_and_tables_rs() {
    use dswmpc_codegen::lower::file;
    let v = example(1);
    let json = emit::json::design_json(&v.design, &v.lowered, &v.checks, &v.dwell).expect("json");
    let d = file::digest(&v.lowered.plant);
    assert_eq!(json["tables_digest"], file::hex(&d));
    let bytes = file::to_bytes(&v.lowered.plant);
    assert_eq!(&bytes[16..48], &d[..]);
    let back = file::from_bytes(&bytes).expect("the file reads back");
    assert_eq!(file::digest(&back), d);
    let rs = emit::tables::tables_rs(&v.design, &v.lowered).expect("tables.rs");
    let want = format!(
        "digest: TablesDigest([{:#04x}, {:#04x}, {:#04x}])",
        d[0], d[1], d[2]
    );
    assert!(rs.contains(&want), "tables.rs lacks {want}");
    let arena = bumpalo::Bump::new();
    assert_eq!(
        v.lowered.plant.tables_in::<f64>(&arena).digest.0,
        [d[0], d[1], d[2]]
    );
    // another design, another digest
    let other = example(2);
    assert_ne!(file::digest(&other.lowered.plant), d);
}
