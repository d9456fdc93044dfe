//! The exact worst-case iteration count of the kernel's QP algorithm over a
//! parameter polytope, by partitioning the parameter space along the
//! algorithm's decisions (the idea of Arnstrom and Axehill's complexity
//! certification of DAQP, applied to the kernel's own Goldfarb-Idnani method,
//! `dswmpc_kernel::qp::QpSolver::solve`, cold start).
//!
//! The multiparametric QP: minimize 0.5 z'Hz + f(th)'z subject to A z <= b(th),
//! th in Theta = {G th <= g}, with f and b affine in th. For a fixed sequence of
//! decisions every quantity of the method is affine in th: after a full step the
//! iterate is the minimizer on the active rows as equalities, the multipliers
//! are affine, and the step lengths are affine because the directions (zd, rr)
//! depend only on the active set. Each decision is a comparison of affine
//! functions:
//! - which row is added: the largest normalized violation
//!   (a_i'z - b_i) / |a_i| (or none: optimal);
//! - full step or partial step: t2 = (a_p'z - b_p) / (zd'n_p) against
//!   t1 = min u_k / rr_k over rr_k > 0, and which k attains t1.
//!
//! A decision splits the current region (a polytope) into the regions where each
//! outcome holds; empty ones are cut by an LP. The search visits every
//! realizable sequence, so the largest count at a leaf is the exact worst case
//! of the method in exact arithmetic over Theta (ties are resolved both ways,
//! which can only add sequences: the bound stays an upper bound). Each leaf
//! region's Chebyshev center is a witness the kernel can be run at.
//!
//! The cost is in the LPs, and two things keep them few and cheap:
//! - a row is a candidate for the scan only where it can be violated in the
//!   region; instead of an LP per row, the bound from the last scan is
//!   carried: regions only shrink and the iterate moves along constant
//!   directions zd times affine step lengths, so max v_i <= its max at the
//!   last scan + the steps' share (`Trail`); only rows this does not rule
//!   out get their own LP (on Example 1, 4 LPs per region against 60);
//! - the LPs go to a dense dual simplex ([`super::simplex`]) warm-started
//!   from the basis of the region above, whose every answer the search acts
//!   on is certified afterwards (a dual bound, a Farkas combination); where
//!   it has no certified answer Clarabel decides.
//!
//! `codegen/tests/certify.rs` checks the partition's completeness: every
//! sequence the kernel follows at draws of the small plant's Theta is one
//! of its leaves.
//!
//! What this is not: a statement about rounding. The kernel runs in f32/f64
//! with tolerances (a row counts as violated only above TOL); near region
//! boundaries rounding can take the other branch. The tests compare the
//! certified paths with the kernel's on the witnesses and on random points.

use super::simplex::{Answer, Polytope};
use crate::lp::{maximize, LpResult, LpStatus};
use dswmpc_kernel::qp::QpEvent;
use nalgebra::{DMatrix, DVector};
use std::rc::Rc;

/// minimize 0.5 z'Hz + f(th)'z s.t. A z <= b(th), th in {G th <= g}; f(th) =
/// F [th; 1], b(th) = S [th; 1] (the last column is the constant part).
#[derive(Debug, Clone)]
pub struct MpQp {
    pub h: DMatrix<f64>,
    pub f: DMatrix<f64>,
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub g: DMatrix<f64>,
    pub g0: Vec<f64>,
}

impl MpQp {
    pub fn n(&self) -> usize {
        self.h.nrows()
    }
    /// Parameter dimension.
    pub fn p(&self) -> usize {
        self.g.ncols()
    }
    pub fn m(&self) -> usize {
        self.a.nrows()
    }
}

/// Limits of the search (plain data with defaults).
#[derive(Debug, Clone, Copy)]
pub struct CertifySettings {
    /// Regions visited before the search gives up ([`CertifyError::Budget`]).
    pub max_nodes: usize,
    /// An iteration count above this ends the search ([`CertifyError::Cap`]).
    pub max_iterations: u16,
    /// Feasibility margin: a region counts as non-empty when an LP finds a
    /// point within this distance of all its half-spaces (so near-empty slivers
    /// are kept: that can only raise the bound).
    pub lp_tol: f64,
    /// A progress line on stderr every this many regions (0: none).
    pub report_every: usize,
    /// Keep every leaf's sequence in [`Certificate::paths`] (for tests).
    pub record_paths: bool,
}

impl Default for CertifySettings {
    fn default() -> Self {
        CertifySettings {
            max_nodes: 200_000,
            max_iterations: 500,
            lp_tol: 1e-9,
            report_every: 0,
            record_paths: false,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum CertifyError {
    /// The parameter set itself is empty.
    EmptyParameterSet,
    /// More regions than `max_nodes`.
    Budget { nodes: usize },
    /// A sequence longer than `max_iterations`.
    Cap { iterations: u16 },
    /// A numerical step that should have succeeded did not (the Cholesky
    /// factor of H or of an active set's Gram matrix; an LP without an
    /// answer is taken conservatively instead, a candidate row or a kept
    /// region).
    Lp,
}

impl std::fmt::Display for CertifyError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CertifyError::EmptyParameterSet => f.write_str("the parameter set is empty"),
            CertifyError::Budget { nodes } => {
                write!(f, "the partition exceeded {nodes} regions")
            }
            CertifyError::Cap { iterations } => {
                write!(f, "a sequence of more than {iterations} iterations")
            }
            CertifyError::Lp => f.write_str("a factorization of the partition failed"),
        }
    }
}

/// How a sequence of the method ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ending {
    Optimal,
    Infeasible,
}

/// The outcome: the worst case and how it was found.
#[derive(Debug, Clone)]
pub struct Certificate {
    /// The largest iteration count (active-set changes) of any sequence.
    pub worst: u16,
    /// Its sequence of active-set changes.
    pub worst_path: Vec<QpEvent>,
    /// A parameter in its region (the region's Chebyshev center).
    pub witness: Vec<f64>,
    /// Radius of the largest ball in that region (0: a sliver or a tie).
    pub witness_radius: f64,
    /// Regions visited, sequences (leaves) and LPs solved.
    pub nodes: usize,
    pub leaves: usize,
    pub lps: usize,
    /// Leaves by ending.
    pub optimal_leaves: usize,
    pub infeasible_leaves: usize,
    /// LPs the simplex had no certified answer for, solved by Clarabel.
    pub fallbacks: usize,
    /// Every leaf's sequence, with `record_paths` (else empty).
    pub paths: Vec<Vec<QpEvent>>,
}

/// An affine function of th: coefficients (p) and the constant.
type Affine = DVector<f64>;

/// A half-space of a region: f(th) <= 0, or f(th) < 0 where the kernel's
/// comparison is strict (its ties go one way: the first of equal violations,
/// the first of equal step lengths, the full step when t2 = t1), so that the
/// leaves partition Theta instead of covering it with overlapping slivers.
#[derive(Debug, Clone)]
struct Cut {
    f: Affine,
    strict: bool,
}

impl Cut {
    fn closed(f: Affine) -> Self {
        Cut { f, strict: false }
    }
    fn open(f: Affine) -> Self {
        Cut { f, strict: true }
    }
}

/// What the last scan learned, carried to the next: per row, an upper bound
/// on the row's violation at that scan's iterate over its region (the LP's
/// maximum, or a bound carried in turn).
struct Anchor {
    max: Vec<f64>,
}

/// Which rows an LP of a region takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Rows {
    /// Theta's and the cuts as they are: the maxima (a row's candidacy).
    Exact,
    /// Theta's relaxed by `lp_tol`, the cuts by `lp_tol` |c|: a superset,
    /// the maxima where the exact region is empty by rounding (a sliver
    /// that `nonempty` admitted), so they stay upper bounds.
    Relaxed,
    /// As `Relaxed`, but the strict cuts tightened by `lp_tol` |c|: a point
    /// there is within the tolerance of the closed rows and at least
    /// `lp_tol` inside the strict ones (`nonempty`, as in
    /// `nonempty_clarabel`).
    Margined,
}

/// A child region: its cuts, the basis its feasibility test ended at, and
/// which child it is (None: the optimal leaf of a scan).
struct Kid {
    cuts: Vec<Cut>,
    basis: Option<super::simplex::Basis>,
    which: Option<usize>,
}

impl Kid {
    fn leaf() -> Kid {
        Kid {
            cuts: Vec::new(),
            basis: None,
            which: None,
        }
    }
}

/// The anchor and the steps taken since: each a direction zd (constant) and
/// its length t(th) (affine, >= 0).
#[derive(Clone)]
struct Trail {
    anchor: Rc<Anchor>,
    steps: Vec<(DVector<f64>, Affine)>,
}

impl Trail {
    fn step(&self, zd: &DVector<f64>, t: &Affine) -> Trail {
        let mut next = self.clone();
        next.steps.push((zd.clone(), t.clone()));
        next
    }
}

struct Search<'a> {
    qp: &'a MpQp,
    settings: CertifySettings,
    hinv: DMatrix<f64>,
    norms: Vec<f64>,
    /// Rows whose violation function equals an earlier row's (duplicates): the
    /// kernel's scan keeps the first of equal violations, so they never enter.
    shadowed: Vec<bool>,
    /// A box around Theta (widened), the simplex's start; None: Clarabel
    /// alone.
    bbox: Option<(Vec<f64>, Vec<f64>)>,
    /// The objective of the simplex's feasibility tests (any will do).
    feasibility_objective: Vec<f64>,
    /// LPs the simplex left to Clarabel.
    fallbacks: usize,
    /// LPs Clarabel had no answer for either (taken conservatively).
    lp_failures: usize,
    /// In a probe ([`estimate`]): its generator, the product of the
    /// children counts on its path so far, and the sums of the estimates.
    probe_rng: Option<rand_pcg::Pcg64>,
    weight: f64,
    est_regions: f64,
    est_leaves: f64,
    /// Where the search is: per scan on the path, the candidate being
    /// explored and how many there are (for the progress line).
    position: Vec<(usize, usize)>,
    /// The leaves' sequences (`record_paths`).
    paths: Vec<Vec<QpEvent>>,
    /// Warm starts: a basis per region on the path (pushed with its cuts),
    /// and the basis of the last feasibility test (the next region's).
    bases: Vec<super::simplex::Basis>,
    found: Option<super::simplex::Basis>,
    started: std::time::Instant,
    /// Region: Theta plus these half-spaces c'th + c0 <= 0 (or < 0).
    cuts: Vec<Cut>,
    path: Vec<QpEvent>,
    best: Option<Certificate>,
    nodes: usize,
    leaves: usize,
    lps: usize,
    optimal_leaves: usize,
    infeasible_leaves: usize,
}

/// The exact worst case of the kernel's method over the parameter set (see the
/// module doc), or why the search stopped.
pub fn certify(qp: &MpQp, settings: CertifySettings) -> Result<Certificate, CertifyError> {
    let (mut s, z0) = Search::new(qp, settings)?;
    s.select(&[], z0, Vec::new(), 0, None)?;
    let mut c = s.best.take().ok_or(CertifyError::Lp)?;
    c.nodes = s.nodes;
    c.leaves = s.leaves;
    c.lps = s.lps;
    c.optimal_leaves = s.optimal_leaves;
    c.infeasible_leaves = s.infeasible_leaves;
    c.fallbacks = s.fallbacks;
    c.paths = std::mem::take(&mut s.paths);
    Ok(c)
}

/// The size of the partition [`certify`] would make, estimated without
/// making it: Knuth's estimator of a search tree's size. A probe descends
/// from the root to a leaf, at each region into one of its non-empty
/// children drawn uniformly, and sums the products of the children counts
/// along its path: an unbiased estimate of the number of regions (and the
/// last product, of leaves). Each probe costs a path's LPs, not a tree's.
#[derive(Debug, Clone)]
pub struct Estimate {
    pub probes: usize,
    /// Mean and standard error of the probes' estimates.
    pub regions: f64,
    pub regions_stderr: f64,
    pub leaves: f64,
    pub leaves_stderr: f64,
    /// The longest sequence a probe followed.
    pub longest: u16,
    pub lps: usize,
}

/// [`Estimate`] from `probes` probes, the draws seeded by `seed`.
pub fn estimate(
    qp: &MpQp,
    settings: CertifySettings,
    probes: usize,
    seed: u64,
) -> Result<Estimate, CertifyError> {
    let (mut s, z0) = Search::new(qp, settings)?;
    use rand::{RngExt, SeedableRng};
    let mut seeds = rand_pcg::Pcg64::seed_from_u64(seed);
    let (mut regions, mut leaves) = (Vec::new(), Vec::new());
    for _ in 0..probes {
        s.probe_rng = Some(rand_pcg::Pcg64::seed_from_u64(
            seeds.random_range(0..u64::MAX),
        ));
        s.weight = 1.0;
        s.est_regions = 0.0;
        s.est_leaves = 0.0;
        s.select(&[], z0.clone(), Vec::new(), 0, None)?;
        regions.push(s.est_regions);
        leaves.push(s.est_leaves);
    }
    let stats = |v: &[f64]| {
        let n = v.len().max(1) as f64;
        let mean = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
        (mean, (var / n).sqrt())
    };
    let (r, rse) = stats(&regions);
    let (l, lse) = stats(&leaves);
    Ok(Estimate {
        probes,
        regions: r,
        regions_stderr: rse,
        leaves: l,
        leaves_stderr: lse,
        longest: s.best.as_ref().map_or(0, |b| b.worst),
        lps: s.lps,
    })
}

impl<'a> Search<'a> {
    /// The search's state at Theta, and the unconstrained minimizer z0(th).
    fn new(
        qp: &'a MpQp,
        settings: CertifySettings,
    ) -> Result<(Search<'a>, DMatrix<f64>), CertifyError> {
        let hinv =
            qp.h.clone()
                .cholesky()
                .map(|c| c.inverse())
                .ok_or(CertifyError::Lp)?;
        // the kernel's metric (`qp::RowMetric`): |a|_M = sqrt(a' H^-1 a)
        let norms: Vec<f64> = (0..qp.m())
            .map(|i| {
                let a = qp.a.row(i);
                (a * &hinv * a.transpose())[(0, 0)].max(0.0).sqrt()
            })
            .collect();
        let mut s = Search {
            qp,
            settings,
            hinv,
            norms,
            shadowed: vec![false; qp.m()],
            bbox: None,
            feasibility_objective: (0..qp.p())
                .map(|j| 1.0 + 0.1 * ((j * 7) % 5) as f64)
                .collect(),
            fallbacks: 0,
            lp_failures: 0,
            position: Vec::new(),
            probe_rng: None,
            weight: 1.0,
            est_regions: 0.0,
            est_leaves: 0.0,
            paths: Vec::new(),
            bases: Vec::new(),
            found: None,
            started: std::time::Instant::now(),
            cuts: Vec::new(),
            path: Vec::new(),
            best: None,
            nodes: 0,
            leaves: 0,
            lps: 0,
            optimal_leaves: 0,
            infeasible_leaves: 0,
        };
        if !s.nonempty(&[]) {
            return Err(CertifyError::EmptyParameterSet);
        }
        s.bbox = s.theta_box();
        s.bases.push(Vec::new());
        s.mark_duplicates();
        // z0(th) = -H^-1 f(th)
        let z0 = -(&s.hinv * &qp.f);
        Ok((s, z0))
    }
}

impl Search<'_> {
    fn p(&self) -> usize {
        self.qp.p()
    }

    /// Theta's bounding box by Clarabel, widened by 1% of its width (plus
    /// 1e-6) so that it holds Theta relaxed by the tolerances too; None if
    /// Theta is unbounded or an LP fails.
    fn theta_box(&mut self) -> Option<(Vec<f64>, Vec<f64>)> {
        let p = self.p();
        let (mut lo, mut hi) = (vec![0.0; p], vec![0.0; p]);
        for j in 0..p {
            let mut e = Affine::zeros(p + 1);
            e[j] = 1.0;
            hi[j] = self.max_over_clarabel(&e);
            lo[j] = -self.max_over_clarabel(&-e);
            if !(hi[j].is_finite() && lo[j].is_finite()) {
                return None;
            }
            let pad = 0.01 * (hi[j] - lo[j]) + 1e-6;
            lo[j] -= pad;
            hi[j] += pad;
        }
        Some((lo, hi))
    }

    /// Rows i > j with the same normalized row and right-hand side as row j:
    /// equal violation for every z and th.
    fn mark_duplicates(&mut self) {
        let m = self.qp.m();
        for i in 0..m {
            for j in 0..i {
                if self.shadowed[j] || self.norms[i] == 0.0 || self.norms[j] == 0.0 {
                    continue;
                }
                let same_a = (0..self.qp.n()).all(|c| {
                    (self.qp.a[(i, c)] / self.norms[i] - self.qp.a[(j, c)] / self.norms[j]).abs()
                        <= 1e-12
                });
                let same_b = (0..self.p() + 1).all(|c| {
                    (self.qp.b[(i, c)] / self.norms[i] - self.qp.b[(j, c)] / self.norms[j]).abs()
                        <= 1e-12
                });
                if same_a && same_b {
                    self.shadowed[i] = true;
                    break;
                }
            }
        }
    }

    /// The LP over (th, s) on Theta cut by `self.cuts` plus `extra`:
    /// maximize s <= 1, where s is the margin of the rows that `margined`
    /// picks (c'th + |c| s <= -c0: a ball of radius s inside them); the
    /// other rows are relaxed by `lp_tol` (Theta's by lp_tol, a cut's by its
    /// norm times lp_tol). `margined(None)` decides for Theta's rows,
    /// `margined(Some(cut))` for a cut.
    fn margin_lp(&mut self, extra: &[Cut], margined: &dyn Fn(Option<&Cut>) -> bool) -> LpResult {
        let p = self.p();
        let tol = self.settings.lp_tol;
        let theta = &self.qp.g;
        let rows = theta.nrows() + self.cuts.len() + extra.len() + 1;
        let mut a = DMatrix::zeros(rows, p + 1);
        let mut b = vec![0.0; rows];
        let theta_margin = margined(None);
        for i in 0..theta.nrows() {
            for c in 0..p {
                a[(i, c)] = theta[(i, c)];
            }
            if theta_margin {
                a[(i, p)] = theta.row(i).norm();
                b[i] = self.qp.g0[i];
            } else {
                b[i] = self.qp.g0[i] + tol;
            }
        }
        for (k, cut) in self.cuts.iter().chain(extra).enumerate() {
            let (r, f) = (theta.nrows() + k, &cut.f);
            let norm = f.rows(0, p).norm();
            for c in 0..p {
                a[(r, c)] = f[c];
            }
            if margined(Some(cut)) {
                a[(r, p)] = norm;
                b[r] = -f[p];
            } else {
                b[r] = -f[p] + tol * norm;
            }
        }
        // s is capped (an unbounded parameter set still has a center)
        a[(rows - 1, p)] = 1.0;
        b[rows - 1] = 1.0;
        let mut c = vec![0.0; p + 1];
        c[p] = 1.0;
        self.lps += 1;
        maximize(&c, &a, &b, None)
    }

    /// True if Theta cut by `self.cuts` plus `extra` has a point: one within
    /// `lp_tol` of the closed half-spaces and at least `lp_tol` inside the
    /// strict ones (s is the margin of the strict rows).
    fn nonempty(&mut self, extra: &[Cut]) -> bool {
        self.found = None;
        let Some(bbox) = self.bbox.clone() else {
            return self.nonempty_clarabel(extra);
        };
        let (g, h) = self.rows(extra, Rows::Margined);
        let poly = Polytope {
            g: &g,
            h: &h,
            lo: &bbox.0,
            hi: &bbox.1,
        };
        self.lps += 1;
        let (answer, basis) = poly.feasible(
            &self.feasibility_objective,
            self.bases.last().map(|b| &b[..]),
        );
        self.found = basis;
        match answer {
            Answer::Max { .. } => true,
            Answer::Empty => false,
            Answer::Unknown => {
                self.fallbacks += 1;
                self.nonempty_clarabel(extra)
            }
        }
    }

    /// The region's rows plus `extra`, as [`Rows`] says.
    fn rows(&self, extra: &[Cut], kind: Rows) -> (DMatrix<f64>, Vec<f64>) {
        let p = self.p();
        let tol = match kind {
            Rows::Exact => 0.0,
            Rows::Relaxed | Rows::Margined => self.settings.lp_tol,
        };
        let theta = &self.qp.g;
        let rows = theta.nrows() + self.cuts.len() + extra.len();
        let mut a = DMatrix::zeros(rows, p);
        let mut b = vec![0.0; rows];
        a.rows_mut(0, theta.nrows()).copy_from(theta);
        for i in 0..theta.nrows() {
            b[i] = self.qp.g0[i] + tol;
        }
        for (k, cut) in self.cuts.iter().chain(extra).enumerate() {
            let (r, f) = (theta.nrows() + k, &cut.f);
            let norm = f.rows(0, p).norm();
            for c in 0..p {
                a[(r, c)] = f[c];
            }
            b[r] = -f[p]
                + if cut.strict && kind == Rows::Margined {
                    -tol * norm
                } else {
                    tol * norm
                };
        }
        (a, b)
    }

    fn nonempty_clarabel(&mut self, extra: &[Cut]) -> bool {
        let any_strict = self.cuts.iter().chain(extra).any(|c| c.strict);
        let res = self.margin_lp(extra, &|cut| cut.is_some_and(|c| c.strict));
        match res.status {
            LpStatus::Optimal => !any_strict || res.value > self.settings.lp_tol,
            LpStatus::Infeasible => false,
            // no answer: kept (conservative: a region too many can only
            // raise the bound)
            _ => {
                self.lp_failures += 1;
                true
            }
        }
    }

    /// The Chebyshev center and radius of the current region (its cuts
    /// strict or not; None: empty within the tolerance): the witness of a leaf.
    fn center(&mut self) -> Option<(Vec<f64>, f64)> {
        let p = self.p();
        let res = self.margin_lp(&[], &|_| true);
        match res.status {
            LpStatus::Optimal if res.value >= -self.settings.lp_tol => {
                Some((res.x[..p].to_vec(), res.value.max(0.0)))
            }
            _ => None,
        }
    }

    /// An upper bound on the max of `fun` over the current region, tight up
    /// to rounding: the simplex's certified dual bound over the exact region,
    /// else over the relaxed one (where the exact one is empty by rounding),
    /// else Clarabel's ([`Search::max_over_clarabel`]: +inf without an
    /// answer).
    fn max_over(&mut self, fun: &Affine) -> f64 {
        let Some(bbox) = self.bbox.clone() else {
            return self.max_over_clarabel(fun);
        };
        let p = self.p();
        let c: Vec<f64> = (0..p).map(|i| fun[i]).collect();
        for kind in [Rows::Exact, Rows::Relaxed] {
            let (a, b) = self.rows(&[], kind);
            let poly = Polytope {
                g: &a,
                h: &b,
                lo: &bbox.0,
                hi: &bbox.1,
            };
            self.lps += 1;
            let (answer, basis) = poly.maximize(&c, self.bases.last().map(|b| &b[..]));
            if let Answer::Max { bound, .. } = answer {
                if let (Some(basis), Some(top)) = (basis, self.bases.last_mut()) {
                    // the same region: the next LP starts from this basis
                    *top = basis;
                }
                return bound + fun[p];
            }
        }
        // no certified answer: Clarabel decides
        self.fallbacks += 1;
        self.max_over_clarabel(fun)
    }

    /// Clarabel's maximum over the relaxed region; +inf where it has none
    /// (the row stays a candidate: conservative).
    fn max_over_clarabel(&mut self, fun: &Affine) -> f64 {
        let p = self.p();
        let (a, b) = self.rows(&[], Rows::Relaxed);
        let c: Vec<f64> = (0..p).map(|i| fun[i]).collect();
        self.lps += 1;
        let res = maximize(&c, &a, &b, None);
        match res.status {
            LpStatus::Optimal => res.value + fun[p],
            _ => {
                self.lp_failures += 1;
                f64::INFINITY
            }
        }
    }

    /// Into a subregion: its cuts, and the basis of the feasibility test
    /// that admitted it as the start of its LPs. Returns the depth to
    /// [`Search::leave`] at.
    fn enter(&mut self, cuts: Vec<Cut>, basis: Option<super::simplex::Basis>) -> usize {
        let depth = self.cuts.len();
        self.cuts.extend(cuts);
        self.bases.push(basis.unwrap_or_default());
        depth
    }

    /// A child region that passed `nonempty` just now (its basis kept).
    fn kid(&mut self, cuts: Vec<Cut>, which: usize) -> Kid {
        Kid {
            cuts,
            basis: self.found.take(),
            which: Some(which),
        }
    }

    /// The children to descend into: all of them, or in a probe
    /// ([`estimate`]) one drawn uniformly, the probe's weight multiplied by
    /// their number (Knuth's estimator of a tree's size).
    fn explore(&mut self, mut kids: Vec<Kid>) -> Vec<Kid> {
        let Some(rng) = self.probe_rng.as_mut() else {
            return kids;
        };
        if kids.is_empty() {
            return kids;
        }
        let n = kids.len();
        let pick = rand::RngExt::random_range(rng, 0..n);
        self.weight *= n as f64;
        vec![kids.swap_remove(pick)]
    }

    fn leave(&mut self, depth: usize) {
        self.cuts.truncate(depth);
        self.bases.pop();
    }

    fn visit(&mut self) -> Result<(), CertifyError> {
        self.nodes += 1;
        self.est_regions += self.weight;
        let every = self.settings.report_every;
        if every > 0 && self.nodes.is_multiple_of(every) {
            eprintln!(
                "certify: {} regions, {} sequences, worst so far {}, {} LPs ({} left to Clarabel, {} without an answer), {:.0} s; at {}",
                self.nodes,
                self.leaves,
                self.best.as_ref().map_or(0, |b| b.worst),
                self.lps,
                self.fallbacks,
                self.lp_failures,
                self.started.elapsed().as_secs_f64(),
                self.position
                    .iter()
                    .take(4)
                    .map(|(k, n)| format!("{k}/{n}"))
                    .collect::<Vec<_>>()
                    .join(" > ")
            );
        }
        if self.nodes > self.settings.max_nodes {
            return Err(CertifyError::Budget {
                nodes: self.settings.max_nodes,
            });
        }
        Ok(())
    }

    fn leaf(&mut self, iterations: u16, ending: Ending) {
        self.leaves += 1;
        self.est_leaves += self.weight;
        if self.settings.record_paths {
            self.paths.push(self.path.clone());
        }
        match ending {
            Ending::Optimal => self.optimal_leaves += 1,
            Ending::Infeasible => self.infeasible_leaves += 1,
        }
        // a new worst case, or the same count in a region with room where
        // the witness so far is a sliver (radius 0: a tie or rounding, which
        // the kernel may step around)
        if self.best.as_ref().is_some_and(|b| {
            b.worst > iterations || (b.worst == iterations && b.witness_radius > 0.0)
        }) {
            return;
        }
        let (witness, witness_radius) = self.center().unwrap_or_default();
        if self
            .best
            .as_ref()
            .is_some_and(|b| b.worst == iterations && witness_radius <= b.witness_radius)
        {
            return;
        }
        self.best = Some(Certificate {
            worst: iterations,
            worst_path: self.path.clone(),
            witness,
            witness_radius,
            nodes: 0,
            leaves: 0,
            lps: 0,
            optimal_leaves: 0,
            infeasible_leaves: 0,
            fallbacks: 0,
            paths: Vec::new(),
        });
    }

    /// Upper bounds on every row's violation at the current iterate over the
    /// current region, from the last scan's (the trail's anchor). The region
    /// lies inside the anchor's (regions only shrink), and since that scan
    /// the iterate has moved by steps zd_s t_s(th), each a constant direction
    /// times an affine step length; so v_i = v_i(anchor) + sum_s (a_i'zd_s /
    /// |a_i|) t_s and max v_i <= max v_i(anchor) + sum_s max over the region
    /// of (a_i'zd_s / |a_i|) t_s: two LPs per step (t_s's range) instead of
    /// one per row. A row whose bound is within the tolerance is not a
    /// candidate; the others get their own LP.
    fn shifted_bounds(&mut self, trail: &Trail) -> Result<Vec<f64>, CertifyError> {
        let mut ranges = Vec::with_capacity(trail.steps.len());
        for (_, t) in &trail.steps {
            let hi = self.max_over(t);
            let lo = -self.max_over(&-t);
            ranges.push((lo, hi));
        }
        Ok((0..self.qp.m())
            .map(|i| {
                let mut bound = trail.anchor.max[i];
                for ((zd, _), &(lo, hi)) in trail.steps.iter().zip(&ranges) {
                    let c = self.qp.a.row(i).dot(&zd.transpose()) / self.norms[i];
                    bound += if c > 0.0 {
                        c * hi
                    } else if c < 0.0 {
                        c * lo
                    } else {
                        0.0
                    };
                }
                bound
            })
            .collect())
    }

    /// Normalized violation (a_i'z - b_i) / |a_i| as an affine function.
    fn violation(&self, i: usize, z: &DMatrix<f64>) -> Affine {
        let ai = self.qp.a.row(i).transpose();
        let v = z.transpose() * ai - self.qp.b.row(i).transpose();
        v / self.norms[i]
    }

    /// The scan at the iterate z (active rows `act`, multipliers `u`):
    /// optimal, or the most violated row, each outcome in its region.
    fn select(
        &mut self,
        act: &[usize],
        z: DMatrix<f64>,
        u: Vec<Affine>,
        iterations: u16,
        trail: Option<&Trail>,
    ) -> Result<(), CertifyError> {
        self.visit()?;
        // rows that can be violated somewhere in the region: an LP per row,
        // unless the bound carried from the last scan already rules it out
        let shifted = match trail {
            Some(t) => Some(self.shifted_bounds(t)?),
            None => None,
        };
        let mut max = vec![f64::INFINITY; self.qp.m()];
        let mut cand: Vec<(usize, Affine)> = Vec::new();
        for i in 0..self.qp.m() {
            if act.contains(&i) {
                // a_i'z = b_i on the whole region
                max[i] = 0.0;
                continue;
            }
            if self.shadowed[i] || self.norms[i] == 0.0 {
                continue;
            }
            let v = self.violation(i, &z);
            max[i] = match shifted.as_ref().map(|b| b[i]) {
                Some(bound) if bound <= self.settings.lp_tol => bound,
                _ => self.max_over(&v),
            };
            if max[i] > self.settings.lp_tol {
                cand.push((i, v));
            }
        }
        let trail = Trail {
            anchor: Rc::new(Anchor { max }),
            steps: Vec::new(),
        };
        // the children: optimal where no candidate is violated, and each
        // candidate where it is the most violated row
        let mut kids: Vec<Kid> = Vec::new();
        let none: Vec<Cut> = cand.iter().map(|(_, v)| Cut::closed(v.clone())).collect();
        if self.nonempty(&none) {
            kids.push(Kid::leaf());
        }
        for (k, (_, vi)) in cand.iter().enumerate() {
            // v_i > 0, v_i > v_j for rows j before i (the kernel's scan keeps
            // the first of equal violations) and v_i >= v_j after it
            let mut cuts: Vec<Cut> = vec![Cut::open(-vi.clone())];
            for (l, (_, vj)) in cand.iter().enumerate() {
                if l < k {
                    cuts.push(Cut::open(vj - vi));
                } else if l > k {
                    cuts.push(Cut::closed(vj - vi));
                }
            }
            if self.nonempty(&cuts) {
                kids.push(self.kid(cuts, k));
            }
        }
        let level = self.position.len();
        self.position.push((0, kids.len()));
        for (n, kid) in self.explore(kids).into_iter().enumerate() {
            self.position[level].0 = n + 1;
            let Some(k) = kid.which else {
                self.leaf(iterations, Ending::Optimal);
                continue;
            };
            let depth = self.enter(kid.cuts, kid.basis);
            let r = self.add(
                act,
                z.clone(),
                u.clone(),
                cand[k].0,
                Affine::zeros(self.p() + 1),
                iterations,
                &trail,
            );
            self.leave(depth);
            r?;
        }
        self.position.pop();
        Ok(())
    }

    /// The inner loop of the method for the violated row p: partial steps
    /// (drops) until p is added, or the QP is found infeasible.
    #[allow(clippy::too_many_arguments)]
    fn add(
        &mut self,
        act: &[usize],
        z: DMatrix<f64>,
        u: Vec<Affine>,
        p_row: usize,
        u_plus: Affine,
        iterations: u16,
        trail: &Trail,
    ) -> Result<(), CertifyError> {
        self.visit()?;
        if iterations >= self.settings.max_iterations {
            return Err(CertifyError::Cap {
                iterations: self.settings.max_iterations,
            });
        }
        let n = self.qp.n();
        let q = act.len();
        // >= normals n_i = -a_i of the active rows and of p
        let np: DVector<f64> = -self.qp.a.row(p_row).transpose();
        let mut nmat = DMatrix::zeros(n, q);
        for (c, &i) in act.iter().enumerate() {
            nmat.set_column(c, &(-self.qp.a.row(i).transpose()));
        }
        let hn = &self.hinv * &nmat;
        let rr: DVector<f64> = if q > 0 {
            let m = nmat.transpose() * &hn;
            let rhs = hn.transpose() * &np;
            m.cholesky().ok_or(CertifyError::Lp)?.solve(&rhs)
        } else {
            DVector::zeros(0)
        };
        let zd: DVector<f64> = &self.hinv * &np - &hn * &rr;
        let zn = zd.dot(&np);
        let scale = np.norm_squared() * self.hinv.norm();
        let primal = zd.norm() > 1e-12 * np.norm() && zn > 1e-12 * scale;
        let drops: Vec<usize> = (0..q).filter(|&k| rr[k] > 1e-12).collect();
        // t_k = u_k / rr_k, affine
        let t: Vec<Affine> = drops.iter().map(|&k| &u[k] / rr[k]).collect();
        let it1 = iterations.saturating_add(1);
        let t2 = primal.then(|| self.violation(p_row, &z) * (self.norms[p_row] / zn));
        if t2.is_none() && drops.is_empty() {
            // no primal step and nothing to drop: infeasible
            self.leaf(iterations, Ending::Infeasible);
            return Ok(());
        }
        // the children: the full step where t2 <= every t_k (the kernel: t2
        // <= t1), kid `drops.len()`; the partial step of drop a where t_a is
        // the smallest step (and below t2 if primal), kid a
        let mut kids: Vec<Kid> = Vec::new();
        if let Some(t2) = &t2 {
            let cuts: Vec<Cut> = t.iter().map(|tk| Cut::closed(t2 - tk)).collect();
            if self.nonempty(&cuts) {
                kids.push(self.kid(cuts, drops.len()));
            }
        }
        for a in 0..drops.len() {
            // t_a < t2, t_a < t_b for drops b before a (the kernel keeps the
            // first of equal step lengths), t_a <= t_b after it
            let mut cuts: Vec<Cut> = Vec::new();
            if let Some(t2) = &t2 {
                cuts.push(Cut::open(&t[a] - t2));
            }
            for b in 0..drops.len() {
                if b < a {
                    cuts.push(Cut::open(&t[a] - &t[b]));
                } else if b > a {
                    cuts.push(Cut::closed(&t[a] - &t[b]));
                }
            }
            // a step of zero length is still a step (t_k >= 0 holds: u >= 0)
            if self.nonempty(&cuts) {
                kids.push(self.kid(cuts, a));
            }
        }
        for kid in self.explore(kids) {
            let Some(a) = kid.which else { continue };
            let depth = self.enter(kid.cuts, kid.basis);
            let r = match (&t2, a == drops.len()) {
                (Some(t2), true) => {
                    let z2 = &z + &zd * t2.transpose();
                    let mut u2: Vec<Affine> = (0..q).map(|k| &u[k] - t2 * rr[k]).collect();
                    u2.push(&u_plus + t2);
                    let mut act2 = act.to_vec();
                    act2.push(p_row);
                    self.path.push(QpEvent::Add(p_row));
                    let r = self.select(&act2, z2, u2, it1, Some(&trail.step(&zd, t2)));
                    self.path.pop();
                    r
                }
                _ => {
                    let k = drops[a];
                    let tk = &t[a];
                    let z2 = if primal {
                        &z + &zd * tk.transpose()
                    } else {
                        z.clone()
                    };
                    let mut u2: Vec<Affine> = (0..q).map(|j| &u[j] - tk * rr[j]).collect();
                    u2.remove(k);
                    let mut act2 = act.to_vec();
                    let dropped = act2.remove(k);
                    self.path.push(QpEvent::Drop(dropped));
                    let next = if primal {
                        trail.step(&zd, tk)
                    } else {
                        trail.clone()
                    };
                    let r = self.add(&act2, z2, u2, p_row, &u_plus + tk, it1, &next);
                    self.path.pop();
                    r
                }
            };
            self.leave(depth);
            r?;
        }
        Ok(())
    }
}
