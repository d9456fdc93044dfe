//! How much of X a design can start from: the share of points with a
//! coordinated start plan ([`dswmpc_host::startup::plan`]) and, for
//! comparison, the N-step admissible share, estimated on a Halton grid.

pub use dswmpc_host::startup::{plan, StartPlan, MARGIN};
use nalgebra::DVector;

/// The bounding boxes of the subsystems' state sets X_i, where initial
/// states are drawn (the share estimates' grid, the campaigns' draws).
pub struct StateBoxes(Vec<(Vec<f64>, Vec<f64>)>);

impl StateBoxes {
    pub fn of(spec: &crate::spec::Spec) -> Self {
        StateBoxes(spec.subsystems.iter().map(|s| s.x.bounding_box()).collect())
    }

    /// The states of the whole plant.
    pub fn dim(&self) -> usize {
        self.0.iter().map(|b| b.0.len()).sum()
    }

    /// The point lo + (hi - lo) c of every box, the unit coordinates c from
    /// `coord`, taken box by box and state by state.
    pub fn point(&self, mut coord: impl FnMut() -> f64) -> Vec<DVector<f64>> {
        self.0
            .iter()
            .map(|(lo, hi)| {
                DVector::from_iterator(
                    lo.len(),
                    lo.iter().zip(hi).map(|(l, h)| l + (h - l) * coord()),
                )
            })
            .collect()
    }
}

/// The points of the share estimates: `points` points of a Halton sequence
/// in the product of the boxes around the X_i, those that lie in X.
fn share_points(spec: &crate::spec::Spec, points: usize) -> Vec<Vec<DVector<f64>>> {
    let boxes = StateBoxes::of(spec);
    let primes = first_primes(boxes.dim());
    (1..=points)
        .map(|k| {
            let mut coord = primes.iter().map(|&p| halton(k, p));
            boxes.point(|| coord.next().unwrap_or(0.5))
        })
        .filter(|x0| {
            spec.subsystems
                .iter()
                .zip(x0)
                .all(|(s, x)| s.x.contains_point(x.as_slice(), 1e-12))
        })
        .collect()
}

/// The topologies the share estimates use: the first three.
fn share_topologies(spec: &crate::spec::Spec) -> std::ops::Range<usize> {
    0..spec.topologies.len().min(3)
}

/// The share of X from which the coordinated start plan exists on the
/// lowered tables `data` of a design of `spec`: the fraction of the
/// [`share_points`] (per topology, at most three topologies: the first ones)
/// that have a plan (delta = d). Deterministic: the same design gives the same
/// figure. An estimate, used to choose among designs (the Monte Carlo command
/// measures the share on random draws).
pub fn start_share(spec: &crate::spec::Spec, data: &crate::lower::PlantData, points: usize) -> f64 {
    let pts = share_points(spec, points);
    let jobs: Vec<(usize, &Vec<DVector<f64>>)> = share_topologies(spec)
        .flat_map(|t| pts.iter().map(move |x0| (t, x0)))
        .collect();
    // one plan per job, independent: split over the cores (a count, so the
    // figure is the same on any number of threads)
    let arena = bumpalo::Bump::new();
    let tables = data.tables_in::<f64>(&arena);
    let feasible = parallel_count(&jobs, &|(t, x0): &(usize, &Vec<DVector<f64>>)| {
        plan(tables, *t, x0, tables.dwell_time).is_ok()
    });
    feasible as f64 / jobs.len().max(1) as f64
}

/// How many of `items` satisfy `test`, over the cores
/// ([`crate::parallel::map_ordered`]; a count, the same on any thread count).
fn parallel_count<I: Sync>(items: &[I], test: &(dyn Fn(&I) -> bool + Sync)) -> usize {
    crate::parallel::map_ordered(items, test)
        .into_iter()
        .filter(|ok| *ok)
        .count()
}

/// The share of X from which any controller with the horizon N can keep the
/// constraints for N steps, on the same points and topologies as
/// [`start_share`]: there are u(0..N-1) in U with x(1..N) in X under the
/// topology held (the N-step admissible set, what limits a centralized MPC of
/// horizon N; an LP per point). The start set lies inside it.
pub fn admissible_share(spec: &crate::spec::Spec, points: usize) -> f64 {
    use crate::design::gains::{collective, offsets};
    use nalgebra::DMatrix;
    let (xo, uo) = offsets(spec);
    let nx: usize = spec.subsystems.iter().map(|s| s.nx()).sum();
    let nu: usize = spec.subsystems.iter().map(|s| s.nu()).sum();
    let n = spec.horizon;
    let pts = share_points(spec, points);
    let (mut tried, mut feasible) = (0usize, 0usize);
    for topology in share_topologies(spec) {
        let (a, b) = collective(spec, topology);
        // x(k) = A^k x0 + sum_l A^(k-1-l) B u(l): the blocks G_k (nx x N nu)
        let mut powers = vec![DMatrix::<f64>::identity(nx, nx)];
        for k in 1..=n {
            let next = &a * &powers[k - 1];
            powers.push(next);
        }
        // A^l B, l = 0..N-1
        let ab: Vec<DMatrix<f64>> = powers.iter().take(n).map(|p| p * &b).collect();
        let rows_x: usize = spec.subsystems.iter().map(|s| s.x.len()).sum::<usize>() * n;
        let rows_u: usize = spec.subsystems.iter().map(|s| s.u.len()).sum::<usize>() * n;
        let mut m = DMatrix::<f64>::zeros(rows_x + rows_u, n * nu);
        // the state rows' dependence on u, and their coefficient on x0
        let mut on_x0 = DMatrix::<f64>::zeros(rows_x, nx);
        let mut h = Vec::with_capacity(rows_x + rows_u);
        let mut r = 0;
        for k in 1..=n {
            for (i, s) in spec.subsystems.iter().enumerate() {
                for f in 0..s.x.len() {
                    for c in 0..s.nx() {
                        let w = s.x.hm[(f, c)];
                        for l in 0..k {
                            let g = &ab[k - 1 - l];
                            for j in 0..nu {
                                m[(r, l * nu + j)] += w * g[(xo[i] + c, j)];
                            }
                        }
                        for j in 0..nx {
                            on_x0[(r, j)] += w * powers[k][(xo[i] + c, j)];
                        }
                    }
                    h.push(s.x.h[f]);
                    r += 1;
                }
            }
        }
        for l in 0..n {
            for (i, s) in spec.subsystems.iter().enumerate() {
                for f in 0..s.u.len() {
                    for c in 0..s.nu() {
                        m[(r, l * nu + uo[i] + c)] = s.u.hm[(f, c)];
                    }
                    h.push(s.u.h[f]);
                    r += 1;
                }
            }
        }
        // one feasibility LP per point, independent: over the cores (a count)
        let admissible = |x0: &Vec<DVector<f64>>| {
            let x: Vec<f64> = x0.iter().flat_map(|v| v.iter().copied()).collect();
            let mut rhs = h.clone();
            for (row, v) in rhs.iter_mut().enumerate().take(rows_x) {
                *v -= (0..nx).map(|j| on_x0[(row, j)] * x[j]).sum::<f64>();
            }
            let res = crate::lp::maximize(&vec![0.0; n * nu], &m, &rhs, None);
            res.status == crate::lp::LpStatus::Optimal
        };
        tried += pts.len();
        feasible += parallel_count(&pts, &admissible);
    }
    feasible as f64 / tried.max(1) as f64
}

/// The k-th element of the van der Corput sequence in base b (the Halton
/// sequence's coordinate of that base).
fn halton(mut k: usize, b: usize) -> f64 {
    let (mut f, mut r) = (1.0, 0.0);
    while k > 0 {
        f /= b as f64;
        r += f * (k % b) as f64;
        k /= b;
    }
    r
}

fn first_primes(n: usize) -> Vec<usize> {
    let mut out = Vec::with_capacity(n);
    let mut c = 2;
    while out.len() < n {
        if out.iter().all(|p| c % p != 0) {
            out.push(c);
        }
        c += 1;
    }
    out
}
