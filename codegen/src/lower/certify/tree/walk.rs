//! The walk over the decisions of the kernel's method: into a subregion and
//! out, each visit's scan for the row to add and its step, the leaves.

use super::*;

impl Search<'_> {
    /// Into a subregion: its cuts, and the basis of the feasibility test
    /// that admitted it as the start of its LPs. Returns the depth to
    /// [`Search::leave`] at.
    pub(super) fn enter(
        &mut self,
        cuts: Vec<Cut>,
        basis: Option<crate::lower::certify::simplex::Basis>,
    ) -> usize {
        let depth = self.cuts.len();
        self.cuts.extend(cuts);
        self.bases.push(basis.unwrap_or_default());
        depth
    }

    /// A child region that passed `nonempty` just now (its basis kept).
    pub(super) fn kid(&mut self, cuts: Vec<Cut>, which: usize) -> Kid {
        Kid {
            cuts,
            basis: self.found.take(),
            which: Some(which),
        }
    }

    /// The children to descend into: all of them, or in a probe
    /// ([`estimate`]) one drawn uniformly, the probe's weight multiplied by
    /// their number (Knuth's estimator of a tree's size).
    pub(super) fn explore(&mut self, mut kids: Vec<Kid>) -> Vec<Kid> {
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

    pub(super) fn leave(&mut self, depth: usize) {
        self.cuts.truncate(depth);
        self.bases.pop();
    }

    pub(super) fn visit(&mut self) -> Result<(), CertifyError> {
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

    pub(super) fn leaf(&mut self, iterations: u16, ending: Ending) {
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
    pub(super) fn shifted_bounds(&mut self, trail: &Trail) -> Result<Vec<f64>, CertifyError> {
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
    pub(super) fn violation(&self, i: usize, z: &DMatrix<f64>) -> Affine {
        let ai = self.qp.a.row(i).transpose();
        let v = z.transpose() * ai - self.qp.b.row(i).transpose();
        v / self.norms[i]
    }

    /// The scan at the iterate z (active rows `act`, multipliers `u`):
    /// optimal, or the most violated row, each outcome in its region.
    pub(super) fn select(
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
            let adding = Adding {
                row: cand[k].0,
                u: Affine::zeros(self.p() + 1),
            };
            let r = self.add(act, z.clone(), u.clone(), adding, iterations, &trail);
            self.leave(depth);
            r?;
        }
        self.position.pop();
        Ok(())
    }

    /// The inner loop of the method for the violated row p: partial steps
    /// (drops) until p is added, or the QP is found infeasible.
    pub(super) fn add(
        &mut self,
        act: &[usize],
        z: DMatrix<f64>,
        u: Vec<Affine>,
        adding: Adding,
        iterations: u16,
        trail: &Trail,
    ) -> Result<(), CertifyError> {
        let Adding {
            row: p_row,
            u: u_plus,
        } = adding;
        self.visit()?;
        if iterations >= self.settings.max_iterations {
            return Err(CertifyError::Cap {
                iterations: self.settings.max_iterations,
            });
        }
        let q = act.len();
        let Direction {
            zd,
            zn,
            rr,
            primal,
            drops,
        } = self.direction(act, p_row)?;
        // t_k = u_k / rr_k, affine
        let t: Vec<Affine> = drops.iter().map(|&k| &u[k] / rr[k]).collect();
        let it1 = iterations.saturating_add(1);
        let t2 = primal.then(|| self.violation(p_row, &z) * (self.norms[p_row] / zn));
        if t2.is_none() && drops.is_empty() {
            // no primal step and nothing to drop: infeasible
            self.leaf(iterations, Ending::Infeasible);
            return Ok(());
        }
        let kids = self.step_kids(t2.as_ref(), &t);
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
                    let adding = Adding {
                        row: p_row,
                        u: &u_plus + tk,
                    };
                    let r = self.add(&act2, z2, u2, adding, it1, &next);
                    self.path.pop();
                    r
                }
            };
            self.leave(depth);
            r?;
        }
        Ok(())
    }
    /// The step direction of the method for the violated row p with the
    /// active rows `act`: z moves along zd (zn = zd'np), the active
    /// multipliers by -rr per unit of step; the rows that may drop.
    fn direction(&self, act: &[usize], p_row: usize) -> Result<Direction, CertifyError> {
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
        Ok(Direction {
            zd,
            zn,
            rr,
            primal,
            drops,
        })
    }

    /// The children of a step: the full step where t2 <= every t_k (the
    /// kernel: t2 <= t1), kid `t.len()`; the partial step of drop a where
    /// t_a is the smallest step (and below t2 if primal), kid a.
    fn step_kids(&mut self, t2: Option<&Affine>, t: &[Affine]) -> Vec<Kid> {
        let mut kids: Vec<Kid> = Vec::new();
        if let Some(t2) = t2 {
            let cuts: Vec<Cut> = t.iter().map(|tk| Cut::closed(t2 - tk)).collect();
            if self.nonempty(&cuts) {
                kids.push(self.kid(cuts, t.len()));
            }
        }
        for a in 0..t.len() {
            // t_a < t2, t_a < t_b for drops b before a (the kernel keeps the
            // first of equal step lengths), t_a <= t_b after it
            let mut cuts: Vec<Cut> = Vec::new();
            if let Some(t2) = t2 {
                cuts.push(Cut::open(&t[a] - t2));
            }
            for b in 0..t.len() {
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
        kids
    }
}

/// A step's direction ([`Search::direction`]).
struct Direction {
    zd: DVector<f64>,
    zn: f64,
    rr: DVector<f64>,
    primal: bool,
    drops: Vec<usize>,
}

/// The violated row p that [`Search::add`] adds, and its multiplier u+ so
/// far (affine in the parameter; it grows with every partial step).
pub(super) struct Adding {
    row: usize,
    u: Affine,
}
