//! Terminal sets Xf_i^m (invariant for the coupled nominal system under K) and the
//! switch-RCI terminal sets T_i^m of Eq. 35g, by the algorithm of the paper's
//! Fig. 1 started from Omega^0 = Xf (Section 5).
//!
//! Xf_i = theta_i Z_i: since Z_i is RPI for F_ii and W_i, and W_i covers
//! (A_ij + B_ij K_j) Z_j (Z_j inside E_j, K_j Z_j inside E_j^u), the invariance
//! condition F_ii Xf_i + sum_j (A_ij + B_ij K_j) Xf_j inside Xf_i is linear in
//! theta: an LP, which also keeps Xf_i inside X^_i and K_i Xf_i inside U^_i.
//!
//! In the nominal model of subsystem i (Eq. 32) the neighbours' references enter
//! as known inputs. After N steps every reference is the terminal state of an
//! earlier plan, so it lies in the neighbour's terminal set; the predecessor
//! operator treats these terms as a bounded disturbance
//! D_i^m = sum_{j in N_i^m} (A_ij + B_ij K_j) conv(union of Xf_j).

use super::gains::Gains;
use super::modes::{mode_name, LocalModes};
use super::tube::{check_interior, Tube};
use super::{mt_a, ModeDesign, Progress, SubsystemDesign, Support};
use crate::error::DesignError;
use crate::lp::{maximize, LpStatus};
use crate::poly::{fourier_motzkin, Polytope};
use crate::spec::Spec;
use nalgebra::{DMatrix, DVector};

/// Tolerance of the switch-RCI fixed point: Omega^(k+1) (inside Omega^k by
/// construction) is taken as equal to Omega^k when Omega^k sticks out of it by
/// at most this (per unit row). The LPs' own error is about 1e-9, so a tighter
/// value can leave a converged iteration running (the ring of 4 with one tube
/// per subsystem sat at a margin of -1.05e-9 forever); `verify` checks the
/// result's invariance independently.
const RCI_TOL: f64 = 1e-8;

/// The tube index of each local mode of subsystem i.
fn tube_of_mode(spec: &Spec, local: &LocalModes, tubes: &[Tube], i: usize) -> Vec<usize> {
    local.sets[i]
        .iter()
        .map(|_| {
            let cover = super::modes::tube_cover(spec, i);
            tubes.iter().position(|t| t.cover == cover).unwrap_or(0)
        })
        .collect()
}

/// (A_ij + B_ij K_j): how neighbour j's nominal state enters i under the terminal law.
pub fn coupled_gain(spec: &Spec, g: &Gains, i: usize, j: usize) -> DMatrix<f64> {
    match spec.coupling(i, j) {
        Some(c) => &c.a + &c.b * &g.k[j],
        None => DMatrix::zeros(spec.subsystems[i].nx(), spec.subsystems[j].nx()),
    }
}

fn terminal_scalings(
    spec: &Spec,
    g: &Gains,
    local: &LocalModes,
    tubes: &[Vec<Tube>],
) -> Result<Vec<Vec<f64>>, DesignError> {
    let m = spec.subsystems.len();
    let mut var = Vec::new();
    let mut nv = 0;
    for t in tubes {
        var.push((nv..nv + t.len()).collect::<Vec<_>>());
        nv += t.len();
    }
    let sz: Vec<Vec<Support>> = tubes
        .iter()
        .map(|t| t.iter().map(|x| Support::new(&x.z)).collect())
        .collect();
    let tom: Vec<Vec<usize>> = (0..m)
        .map(|i| tube_of_mode(spec, local, &tubes[i], i))
        .collect();
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut rhs = Vec::new();
    // each "configuration" gives, per subsystem, its tube and the neighbours in force
    let configs: Vec<Vec<(usize, Vec<usize>)>> = if spec.next_known {
        (0..spec.topologies.len())
            .map(|t| {
                (0..m)
                    .map(|i| {
                        (
                            tom[i][local.of_topology[i][t]],
                            spec.topologies[t].neighbors[i].clone(),
                        )
                    })
                    .collect()
            })
            .collect()
    } else {
        // one tube per subsystem; supports are >= 0, so all possible neighbours dominate
        vec![(0..m)
            .map(|i| (0, spec.possible_neighbors[i].clone()))
            .collect()]
    };
    for cfg in &configs {
        for i in 0..m {
            let (ti, ref nbrs) = cfg[i];
            let s = &spec.subsystems[i];
            let f = &s.a + &s.b * &g.k[i];
            let z = tubes[i][ti].z.normalized();
            for r in 0..z.len() {
                let a = z.row(r);
                let mut row = vec![0.0; nv];
                row[var[i][ti]] += sz[i][ti].eval(&mt_a(&f, &a)) - z.h[r];
                for &j in nbrs {
                    let tj = cfg[j].0;
                    row[var[j][tj]] += sz[j][tj].eval(&mt_a(&coupled_gain(spec, g, i, j), &a));
                }
                rows.push(row);
                rhs.push(0.0);
            }
        }
    }
    for i in 0..m {
        for (ti, t) in tubes[i].iter().enumerate() {
            let v = var[i][ti];
            for (set, dir) in [(&t.xhat, None), (&t.uhat, Some(&g.k[i]))] {
                let sn = set.normalized();
                for r in 0..sn.len() {
                    let a = match dir {
                        None => sn.row(r),
                        Some(k) => mt_a(k, &sn.row(r)),
                    };
                    let mut row = vec![0.0; nv];
                    row[v] = sz[i][ti].eval(&a);
                    rows.push(row);
                    rhs.push(sn.h[r]);
                }
            }
            let mut row = vec![0.0; nv];
            row[v] = -1.0;
            rows.push(row);
            rhs.push(0.0);
            let mut row = vec![0.0; nv];
            row[v] = 1.0;
            rows.push(row);
            rhs.push(1e3);
        }
    }
    let a = DMatrix::from_fn(rows.len(), nv, |r, c| rows[r][c]);
    let res = maximize(&vec![1.0; nv], &a, &rhs, None);
    if res.status != LpStatus::Optimal {
        return Err(DesignError::at(
            None,
            None,
            "Xf",
            format!("the terminal-set LP failed ({:?})", res.status),
        ));
    }
    let mut out = Vec::new();
    for i in 0..m {
        let th: Vec<f64> = var[i].iter().map(|&v| res.x[v]).collect();
        if let Some(k) = th.iter().position(|&t| t <= 1e-6) {
            return Err(DesignError::at(
                Some(i),
                Some(&format!("covering neighbours {}", mode_name(&tubes[i][k].cover))),
                "Xf",
                "no positive scaling of Z is invariant for the coupled nominal system inside X^, U^",
            ));
        }
        out.push(th);
    }
    Ok(out)
}

/// Pre_m(S) = {x in X^ : exists u in U^, A x + B u + D inside S} (D by its support).
pub fn pre(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    s: &Polytope,
    hd: &dyn Fn(&[f64]) -> f64,
    xhat: &Polytope,
    uhat: &Polytope,
) -> Polytope {
    let (n, m) = (a.nrows(), b.ncols());
    let s = s.normalized();
    let rows = s.len() + xhat.len() + uhat.len();
    let mut hm = DMatrix::zeros(rows, n + m);
    let mut h = DVector::zeros(rows);
    hm.view_mut((0, 0), (s.len(), n)).copy_from(&(&s.hm * a));
    hm.view_mut((0, n), (s.len(), m)).copy_from(&(&s.hm * b));
    for r in 0..s.len() {
        h[r] = s.h[r] - hd(&s.row(r));
    }
    hm.view_mut((s.len(), 0), (xhat.len(), n))
        .copy_from(&xhat.hm);
    h.rows_mut(s.len(), xhat.len()).copy_from(&xhat.h);
    hm.view_mut((s.len() + xhat.len(), n), (uhat.len(), m))
        .copy_from(&uhat.hm);
    h.rows_mut(s.len() + xhat.len(), uhat.len())
        .copy_from(&uhat.h);
    fourier_motzkin(&Polytope::new(hm, h), n)
}

pub fn design_terminal(
    spec: &Spec,
    g: &Gains,
    local: &LocalModes,
    e: &[Polytope],
    eu: &[Polytope],
    tubes: Vec<Vec<Tube>>,
    progress: &dyn Progress,
) -> Result<Vec<SubsystemDesign>, DesignError> {
    let m = spec.subsystems.len();
    let theta = terminal_scalings(spec, g, local, &tubes)?;
    let xf: Vec<Vec<Polytope>> = (0..m)
        .map(|i| {
            tubes[i]
                .iter()
                .zip(&theta[i])
                .map(|(t, th)| t.z.scale(*th).minimal())
                .collect()
        })
        .collect();
    // supports of every terminal set of every subsystem, for the reference bound D
    let sxf: Vec<Vec<Support>> = xf
        .iter()
        .map(|v| v.iter().map(Support::new).collect())
        .collect();
    let d = spec.dwell_time;
    progress.step("switch-RCI terminal sets (Fig. 1)", m as u64);
    let mut out = Vec::new();
    for i in 0..m {
        let s = &spec.subsystems[i];
        let tom = tube_of_mode(spec, local, &tubes[i], i);
        let nmodes = local.sets[i].len();
        let names: Vec<String> = local.sets[i].iter().map(|n| mode_name(n)).collect();
        let gains_to: Vec<Vec<DMatrix<f64>>> = local.sets[i]
            .iter()
            .map(|n| n.iter().map(|&j| coupled_gain(spec, g, i, j)).collect())
            .collect();
        let hd = |mode: usize, a: &[f64]| -> f64 {
            local.sets[i][mode]
                .iter()
                .zip(&gains_to[mode])
                .map(|(&j, mj)| {
                    let aj = mt_a(mj, a);
                    sxf[j]
                        .iter()
                        .map(|sp| sp.eval(&aj))
                        .fold(f64::NEG_INFINITY, f64::max)
                })
                .sum()
        };
        let pre_mode = |mode: usize, set: &Polytope| -> Polytope {
            let t = &tubes[i][tom[mode]];
            pre(&s.a, &s.b, set, &|a: &[f64]| hd(mode, a), &t.xhat, &t.uhat)
        };
        let mut omega: Vec<Polytope> = (0..nmodes).map(|k| xf[i][tom[k]].clone()).collect();
        let mut iterations = 0;
        let mut converged = false;
        while iterations < spec.design.rci_max_iterations {
            iterations += 1;
            let reach: Vec<Polytope> = (0..nmodes)
                .map(|j| {
                    let mut r = omega[j].clone();
                    for _ in 0..d {
                        r = pre_mode(j, &r);
                    }
                    r
                })
                .collect();
            let mut next = Vec::new();
            for k in 0..nmodes {
                let mut set = omega[k].intersect(&pre_mode(k, &omega[k]));
                for &(from, to) in &local.transitions[i] {
                    if from == k {
                        set = set.intersect(&reach[to]);
                    }
                }
                let set = set.minimal();
                check_interior(&set, i, &names[k], "T").map_err(|e| match e {
                    DesignError::Infeasible {
                        subsystem,
                        mode,
                        set,
                        message,
                    } => DesignError::Infeasible {
                        subsystem,
                        mode,
                        set,
                        message: format!("switch-RCI iteration {iterations}: {message}"),
                    },
                    other => other,
                })?;
                next.push(set);
            }
            let same = (0..nmodes).all(|k| next[k].containment_margin(&omega[k]) >= -RCI_TOL);
            omega = next;
            if same {
                converged = true;
                break;
            }
        }
        if !converged {
            return Err(DesignError::at(
                Some(i),
                None,
                "T",
                format!("the switch-RCI algorithm did not converge in {} iterations (design.rci_max_iterations)", spec.design.rci_max_iterations),
            ));
        }
        // the chains that certify T_k inside Pre_j^d(T_j) for each transition (k, j)
        // (one chain per target mode, shared by every transition into it)
        let mut by_target: Vec<Option<Vec<Polytope>>> = vec![None; nmodes];
        let mut reach_chains = Vec::new();
        for &(from, to) in &local.transitions[i] {
            let chain = by_target[to].get_or_insert_with(|| {
                let mut chain = vec![omega[to].clone()];
                for _ in 0..d {
                    let next = pre_mode(to, chain.last().unwrap_or(&omega[to]));
                    chain.push(next);
                }
                chain
            });
            reach_chains.push(((from, to), chain.clone()));
        }
        let modes = (0..nmodes)
            .map(|k| {
                let t = &tubes[i][tom[k]];
                ModeDesign {
                    name: names[k].clone(),
                    topologies: (0..spec.topologies.len())
                        .filter(|&tp| local.of_topology[i][tp] == k)
                        .collect(),
                    active: local.sets[i][k].clone(),
                    cover: t.cover.clone(),
                    w: t.w.clone(),
                    z: t.z.clone(),
                    z_terms: t.terms,
                    z_alpha: t.alpha,
                    de: t.de.clone(),
                    du: t.du.clone(),
                    xhat: t.xhat.clone(),
                    uhat: t.uhat.clone(),
                    xf: xf[i][tom[k]].clone(),
                    t: omega[k].clone(),
                }
            })
            .collect();
        out.push(SubsystemDesign {
            k: g.k[i].clone(),
            p: g.p[i].clone(),
            e: e[i].clone(),
            eu: eu[i].clone(),
            modes,
            mode_of_topology: local.of_topology[i].clone(),
            transitions: local.transitions[i].clone(),
            rci_iterations: iterations,
            reach_chains,
        });
        progress.tick();
    }
    progress.done();
    Ok(out)
}
