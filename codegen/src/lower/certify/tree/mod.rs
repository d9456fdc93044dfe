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

mod region;
mod walk;
