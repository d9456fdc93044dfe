//! The kernel's QP of one (subsystem, mode, remaining dwell) as a
//! multiparametric QP over Theta, read from the controller itself: its rows
//! at theta = 0 and at each unit vector (module doc of `certify`).

use super::{support, Layout, MpQp};
use crate::lower::HostController;
use crate::qpdump::dense;
use dswmpc_kernel::controller::QpAt;
use dswmpc_kernel::controller::Settings;
use dswmpc_kernel::tables::{ModeTable, PlantTable, SetTable, SubsystemTable};
use nalgebra::DMatrix;

/// (f, A row-major, b) of the QP at one parameter.
type Probe = (Vec<f64>, Vec<f64>, Vec<f64>);

/// The QP of subsystem `i` in its local mode `mode` at remaining dwell
/// `delta`, as a multiparametric QP over Theta (module doc).
pub fn mpqp_of(
    plant: &PlantTable<'_, f64>,
    i: usize,
    mode: usize,
    delta: usize,
) -> Result<(MpQp, Layout), String> {
    let sub = plant.subsystems.get(i).ok_or("no such subsystem")?;
    let m = sub.modes.get(mode).ok_or("no such mode")?;
    let (nx, nu, n) = (sub.nx, sub.nu, plant.horizon);
    let ctl: HostController<'_, f64> =
        HostController::new(plant, i, Settings::default()).map_err(|e| e.to_string())?;
    let (lo, hi) = coupling_box(plant, m, nx)?;
    let coupling: Vec<(usize, usize)> = (0..n)
        .flat_map(|k| (0..nx).map(move |r| (k, r)))
        .filter(|&(_, r)| hi[r] - lo[r] > 1e-12)
        .collect();
    let layout = Layout {
        nx,
        nu,
        horizon: n,
        coupling,
    };
    let probe = |th: &[f64]| -> Result<Probe, String> {
        let (xa, ca, xr, ur) = layout.kernel_params::<f64>(sub.a, sub.b, th)?;
        let (_, f, a, b) = ctl
            .with_qp_at(
                QpAt {
                    mode,
                    delta,
                    x: &xa,
                    coupling: &ca,
                    xref: &xr,
                    uref: &ur,
                },
                dense,
            )
            .ok_or("no such mode")?;
        Ok((f, a, b))
    };
    let AffineTerms {
        f: fm,
        b: bm,
        a: a0,
    } = affine_terms(&probe, layout.dim(), sub.nz)?;
    let (g, g0) = theta(sub, m, &layout, (&lo, &hi));
    let nz = sub.nz;
    let h = DMatrix::from_row_slice(nz, nz, &sub.hessian[..nz * nz]);
    let a = DMatrix::from_row_slice(bm.nrows(), nz, &a0);
    Ok((
        MpQp {
            h,
            f: fm,
            a,
            b: bm,
            g,
            g0,
        },
        layout,
    ))
}

/// The coupling box (lo, hi): the support of sum_j A_ij X_j + B_ij U_j in
/// -e_r and +e_r, over the neighbours of mode `m`.
fn coupling_box(
    plant: &PlantTable<'_, f64>,
    m: &ModeTable<'_, f64>,
    nx: usize,
) -> Result<(Vec<f64>, Vec<f64>), String> {
    let mut lo = vec![0.0; nx];
    let mut hi = vec![0.0; nx];
    for nb in m.neighbors {
        let other = plant
            .subsystems
            .get(nb.index)
            .ok_or("a neighbour outside the plant")?;
        for r in 0..nx {
            for (sign, out) in [(1.0, &mut hi), (-1.0, &mut lo)] {
                let dir_x: Vec<f64> = (0..nb.nx).map(|s| sign * nb.a[r * nb.nx + s]).collect();
                let dir_u: Vec<f64> = (0..nb.nu).map(|s| sign * nb.b[r * nb.nu + s]).collect();
                let h = support(&other.x_set, &dir_x)? + support(&other.u_set, &dir_u)?;
                out[r] += sign * h;
            }
        }
    }
    Ok((lo, hi))
}

/// What of the QP depends on theta, affinely, and its rows.
struct AffineTerms {
    /// [F | f0]: f(theta) = F theta + f0.
    f: DMatrix<f64>,
    /// [B | b0]: b(theta) = B theta + b0.
    b: DMatrix<f64>,
    /// The rows A, row-major (the same at every theta).
    a: Vec<f64>,
}

/// The linear term f(theta) and right-hand side b(theta) as affine maps
/// [F | f0] and [B | b0] over the `p` parameters, read from the kernel's QP
/// at theta = 0 and at each unit vector (`probe`), and checked at a point
/// with every parameter nonzero; the rows A, which must not depend on theta.
fn affine_terms(
    probe: &dyn Fn(&[f64]) -> Result<Probe, String>,
    p: usize,
    nz: usize,
) -> Result<AffineTerms, String> {
    let (f0, a0, b0) = probe(&vec![0.0; p])?;
    let rows = b0.len();
    let mut fm = DMatrix::zeros(nz, p + 1);
    let mut bm = DMatrix::zeros(rows, p + 1);
    for r in 0..nz {
        fm[(r, p)] = f0[r];
    }
    for r in 0..rows {
        bm[(r, p)] = b0[r];
    }
    for j in 0..p {
        let mut th = vec![0.0; p];
        th[j] = 1.0;
        let (f, a, b) = probe(&th)?;
        if a != a0 {
            return Err(format!("the rows of the QP depend on parameter {j}"));
        }
        for r in 0..nz {
            fm[(r, j)] = f[r] - f0[r];
        }
        for r in 0..rows {
            bm[(r, j)] = b[r] - b0[r];
        }
    }
    // affine, checked at a point with every parameter nonzero
    let th: Vec<f64> = (0..p).map(|j| 0.3 + 0.1 * (j % 7) as f64).collect();
    let (f, _, b) = probe(&th)?;
    let eval = |mat: &DMatrix<f64>, r: usize| -> f64 {
        (0..p).map(|j| mat[(r, j)] * th[j]).sum::<f64>() + mat[(r, p)]
    };
    for r in 0..nz {
        if (eval(&fm, r) - f[r]).abs() > 1e-9 * (1.0 + f[r].abs()) {
            return Err(format!(
                "the linear term is not affine in the parameters (row {r})"
            ));
        }
    }
    for r in 0..rows {
        if (eval(&bm, r) - b[r]).abs() > 1e-9 * (1.0 + b[r].abs()) {
            return Err(format!(
                "a right-hand side is not affine in the parameters (row {r})"
            ));
        }
    }
    Ok(AffineTerms {
        f: fm,
        b: bm,
        a: a0,
    })
}

/// Theta as G theta <= g0: the tube row's set Z on e - x~(t), X and U on
/// the references at every step, and the coupling box `(lo, hi)` on the
/// free couplings.
fn theta(
    sub: &SubsystemTable<'_, f64>,
    m: &ModeTable<'_, f64>,
    layout: &Layout,
    (lo, hi): (&[f64], &[f64]),
) -> (DMatrix<f64>, Vec<f64>) {
    let (nx, nu, n, p) = (layout.nx, layout.nu, layout.horizon, layout.dim());
    let lin = |th: &[f64]| layout.expand(sub.a, sub.b, th);
    let basis: Vec<_> = (0..p)
        .map(|j| {
            let mut th = vec![0.0; p];
            th[j] = 1.0;
            lin(&th)
        })
        .collect();
    let mut g_rows: Vec<Vec<f64>> = Vec::new();
    let mut g0: Vec<f64> = Vec::new();
    // a set row h_r' v <= h_r with v linear in th: v = sum_j th_j v(e_j)
    let mut push_set = |set: &SetTable<'_, f64>, pick: &dyn Fn(usize) -> Vec<f64>| {
        for r in 0..set.rows {
            let row: Vec<f64> = (0..p).map(|j| set.row_dot(r, &pick(j))).collect();
            g_rows.push(row);
            g0.push(set.h[r]);
        }
    };
    push_set(&m.z, &|j| {
        basis[j]
            .0
            .iter()
            .zip(&basis[j].1[0])
            .map(|(x, r)| x - r)
            .collect()
    });
    for k in 0..n {
        push_set(&sub.x_set, &|j| basis[j].1[k].clone());
        push_set(&sub.u_set, &|j| basis[j].2[k].clone());
    }
    for (idx, &(_, r)) in layout.coupling.iter().enumerate() {
        let col = 2 * nx + n * nu + idx;
        let mut up = vec![0.0; p];
        up[col] = 1.0;
        g_rows.push(up.clone());
        g0.push(hi[r]);
        let down: Vec<f64> = up.iter().map(|v| -v).collect();
        g_rows.push(down);
        g0.push(-lo[r]);
    }
    (DMatrix::from_fn(g_rows.len(), p, |r, c| g_rows[r][c]), g0)
}
