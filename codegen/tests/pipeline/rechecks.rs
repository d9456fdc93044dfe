use super::*;

// ---------------------------------------------------------------------------
// 2. Independent re-checks
// ---------------------------------------------------------------------------

pub(crate) fn spectral_radius(m: &DMatrix<f64>) -> f64 {
    m.complex_eigenvalues()
        .iter()
        .map(|c| c.norm())
        .fold(0.0, f64::max)
}

pub(crate) fn block_diag(blocks: &[DMatrix<f64>]) -> DMatrix<f64> {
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
pub(crate) fn collective(spec: &Spec, t: usize) -> (DMatrix<f64>, DMatrix<f64>) {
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
pub(crate) fn mta(m: &DMatrix<f64>, a: &[f64]) -> Vec<f64> {
    (m.transpose() * DVector::from_column_slice(a))
        .iter()
        .copied()
        .collect()
}

/// (unit row, offset) of every facet.
pub(crate) fn facets(p: &Polytope) -> Vec<(Vec<f64>, f64)> {
    (0..p.len())
        .filter_map(|r| {
            let n = p.hm.row(r).norm();
            (n > 1e-14).then(|| (p.hm.row(r).iter().map(|v| v / n).collect(), p.h[r] / n))
        })
        .collect()
}

/// Records every failed condition with its margin, and counts the conditions.
pub(crate) struct Failures(Vec<String>, usize);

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

pub(crate) fn id(n: usize) -> DMatrix<f64> {
    DMatrix::identity(n, n)
}

/// Every condition of the design, re-derived here; returns the failures.
pub(crate) fn independent_checks(d: &Design) -> Vec<String> {
    let spec = &d.spec;
    let m = spec.subsystems.len();
    let mut f = Failures(Vec::new(), 0);
    let k: Vec<DMatrix<f64>> = d.subsystems.iter().map(|s| s.k.clone()).collect();
    check_terminal_weights(d, &k, &mut f);
    check_topologies(d, &k, &mut f);
    check_deviation_sets(d, &mut f);
    let cx = Recheck::new(d, &k, &mut f);
    for i in 0..m {
        for mi in 0..d.subsystems[i].modes.len() {
            cx.check_mode_inclusions(i, mi, &mut f);
            cx.check_mode_invariance(i, mi, &mut f);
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

/// Assumption 1 (i): F_i = A_i + B_i K_i Schur, P_i symmetric and > 0.
fn check_terminal_weights(d: &Design, k: &[DMatrix<f64>], f: &mut Failures) {
    for (i, s) in d.spec.subsystems.iter().enumerate() {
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
}

/// Assumption 1 (ii) and the Lyapunov inequality in every topology.
fn check_topologies(d: &Design, k: &[DMatrix<f64>], f: &mut Failures) {
    let spec = &d.spec;
    let kbig = block_diag(k);
    let pbig = block_diag(&d.subsystems.iter().map(|s| s.p.clone()).collect::<Vec<_>>());
    let qbar = block_diag(
        &spec
            .subsystems
            .iter()
            .zip(k)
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
}

/// The deviation sets inside the constraint sets.
fn check_deviation_sets(d: &Design, f: &mut Failures) {
    for (i, (s, sd)) in d.spec.subsystems.iter().zip(&d.subsystems).enumerate() {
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
}

/// The support of the convex hull of `verts` in direction `a`.
fn h_verts(verts: &[Vec<f64>], a: &[f64]) -> f64 {
    verts
        .iter()
        .map(|v| v.iter().zip(a).map(|(p, q)| p * q).sum::<f64>())
        .fold(f64::NEG_INFINITY, f64::max)
}

/// What the per-mode checks read: the design, the terminal gains, and the
/// vertices of every terminal set Xf and reference bound R.
struct Recheck<'a> {
    d: &'a Design,
    k: &'a [DMatrix<f64>],
    xf_verts: Vec<Vec<Vec<Vec<f64>>>>,
    r_verts: Vec<Vec<Vec<Vec<f64>>>>,
}

impl<'a> Recheck<'a> {
    /// The vertices; a mode whose Xf or R has none is a failure.
    fn new(d: &'a Design, k: &'a [DMatrix<f64>], f: &mut Failures) -> Self {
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
        Recheck {
            d,
            k,
            xf_verts,
            r_verts,
        }
    }

    /// The reference bound of j in a direction: the union over its modes' R.
    fn h_union_r(&self, j: usize, a: &[f64]) -> f64 {
        self.r_verts[j]
            .iter()
            .map(|v| h_verts(v, a))
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// (A_ij + B_ij K_j): how j's nominal state enters i under the terminal law.
    fn gain(&self, i: usize, j: usize) -> DMatrix<f64> {
        let spec = &self.d.spec;
        match spec.couplings.iter().find(|c| c.to == i && c.from == j) {
            Some(c) => &c.a + &c.b * &self.k[j],
            None => DMatrix::zeros(spec.subsystems[i].nx(), spec.subsystems[j].nx()),
        }
    }

    /// D_R^m of subsystem i in a direction: the sum over the active
    /// neighbours of h_Rj(C_ij' a).
    fn hd(&self, i: usize, active: &[usize], a: &[f64]) -> f64 {
        active
            .iter()
            .map(|&j| self.h_union_r(j, &mta(&self.gain(i, j), a)))
            .sum()
    }

    /// Mode mi of subsystem i: the vertices of Xf span its facets, then
    /// every set inclusion of the construction (W, Z, the tightened sets,
    /// Xf, T, R).
    fn check_mode_inclusions(&self, i: usize, mi: usize, f: &mut Failures) {
        let (s, sd) = (&self.d.spec.subsystems[i], &self.d.subsystems[i]);
        let md = &sd.modes[mi];
        let (n, nu, ki) = (s.nx(), s.nu(), &self.k[i]);
        let fi = &s.a + &s.b * ki;
        let at = |what: &str| format!("subsystem {}, mode {}: {what}", i + 1, md.name);
        // the vertex supports of Xf used below are exact: every vertex is in Xf
        // and every facet of Xf is touched by a vertex
        let xfv = &self.xf_verts[i][mi];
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
        for c in self
            .d
            .spec
            .couplings
            .iter()
            .filter(|c| c.to == i && md.cover.contains(&c.from))
        {
            parts.push((c.a.clone(), &self.d.subsystems[c.from].e));
            parts.push((c.b.clone(), &self.d.subsystems[c.from].eu));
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
            &[(ki, &md.z), (&id(nu), &md.du)],
        );
        f.sum_inside(
            &at("X^ + Z inside X"),
            &s.x,
            &[(&id(n), &md.xhat), (&id(n), &md.z)],
        );
        f.sum_inside(
            &at("U^ + K Z inside U"),
            &s.u,
            &[(&id(nu), &md.uhat), (ki, &md.z)],
        );
        f.sum_inside(&at("Xf inside X^"), &md.xhat, &[(&id(n), &md.xf)]);
        f.sum_inside(&at("K Xf inside U^"), &md.uhat, &[(ki, &md.xf)]);
        f.sum_inside(&at("T inside Xf"), &md.xf, &[(&id(n), &md.t)]);
        f.sum_inside(&at("R inside X^"), &md.xhat, &[(&id(n), &md.law)]);
        f.sum_inside(&at("K R inside U^"), &md.uhat, &[(ki, &md.law)]);
        f.sum_inside(&at("Xf inside R"), &md.law, &[(&id(n), &md.xf)]);
    }

    /// Mode mi of subsystem i: Xf and T invariant under the terminal law
    /// with the reference terms in D_R, the origin inside T, and from T the
    /// terminal law of each successor mode in its R for l < d and in its T
    /// at l = d.
    fn check_mode_invariance(&self, i: usize, mi: usize, f: &mut Failures) {
        let spec = &self.d.spec;
        let (s, sd) = (&spec.subsystems[i], &self.d.subsystems[i]);
        let md = &sd.modes[mi];
        let n = s.nx();
        let fi = &s.a + &s.b * &self.k[i];
        let at = |what: &str| format!("subsystem {}, mode {}: {what}", i + 1, md.name);
        let xfv = &self.xf_verts[i][mi];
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
                .map(|(a, b)| b - h_verts(verts, &mta(&fi, a)) - self.hd(i, &md.active, a))
                .fold(f64::INFINITY, f64::min);
            f.require(|| at(name), inv);
        }
        let origin = facets(&md.t)
            .iter()
            .map(|(_, b)| *b)
            .fold(f64::INFINITY, f64::min);
        f.require(|| at("origin interior of T"), origin - 1e-9 - TOL);
        // simulated on the vertices: the reachable set at step l is
        // F^l T + sum_{l'<l} F^(l-1-l') D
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
                        lhs += self.hd(i, &mt.active, &mta(&pw[l - 1 - lp], &a));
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

pub(crate) fn assert_independent(n: usize) {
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
