//! Export of the QPs the kernel solved, one JSON object per solve (for
//! re-solving with other tools): minimize 0.5 z'Hz + f'z subject to A z <= b,
//! with the kernel's `z`, `status` and `iterations`.

use dswmpc_kernel::controller::LastQp;
use dswmpc_kernel::qp::Constraints;
use dswmpc_kernel::real::Real;
use serde_json::{json, Value};

/// The dense data of a QP: (H row-major, f, A row-major, b), all as f64.
pub fn dense<T: Real, const NX: usize, const NU: usize, const NZ: usize, const NK: usize>(
    qp: &LastQp<'_, T, NX, NU, NZ, NK>,
) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = qp.nz;
    let h: Vec<f64> = qp.hessian.iter().take(n * n).map(|v| v.to_f64()).collect();
    let f: Vec<f64> = qp.f.iter().take(n).map(|v| v.to_f64()).collect();
    let m = Constraints::<T, NZ>::count(qp);
    let mut a = Vec::with_capacity(m * n);
    let mut b = Vec::with_capacity(m);
    let mut row = [T::ZERO; NZ];
    for i in 0..m {
        let bi = qp.row(i, &mut row);
        a.extend(row.iter().take(n).map(|v| v.to_f64()));
        b.push(bi.to_f64());
    }
    (h, f, a, b)
}

/// One JSON-lines record of a solve.
pub fn record<T: Real, const NX: usize, const NU: usize, const NZ: usize, const NK: usize>(
    qp: &LastQp<'_, T, NX, NU, NZ, NK>,
    extra: Value,
) -> Value {
    let n = qp.nz;
    let (h, f, a, b) = dense(qp);
    let rows = |v: &[f64], cols: usize| -> Vec<Vec<f64>> {
        v.chunks(cols.max(1)).map(|c| c.to_vec()).collect()
    };
    json!({
        "H": rows(&h, n),
        "f": f,
        "A": rows(&a, n),
        "b": b,
        "z": qp.z.iter().take(n).map(|v| v.to_f64()).collect::<Vec<_>>(),
        "status": format!("{:?}", qp.result.status),
        "iterations": qp.result.iterations,
        "mode": qp.mode,
        "delta": qp.delta,
        "extra": extra,
    })
}
