//! DAQP (C, built by build.rs) in f64 and f32 behind one trait, and its
//! timing on the dumped QPs: one workspace per (subsystem, mode, delta).

use super::*;

pub(crate) mod ffi {
    use std::os::raw::c_int;

    /// The shim's handle (shim.c): a DAQP problem, workspace and settings.
    #[repr(C)]
    pub struct Bq {
        _private: [u8; 0],
    }

    extern "C" {
        pub fn bq_new(
            n: c_int,
            m: c_int,
            h: *const f64,
            a: *const f64,
            f: *const f64,
            b: *const f64,
            primal_tol: f64,
            flag: *mut c_int,
        ) -> *mut Bq;
        pub fn bq_cold(h: *mut Bq);
        pub fn bq_free(h: *mut Bq);
        pub fn bq_solve(
            h: *mut Bq,
            f: *const f64,
            b: *const f64,
            x: *mut f64,
            iter: *mut c_int,
        ) -> c_int;
    }

    #[cfg(daqp_f32)]
    extern "C" {
        #[link_name = "daqp32_bq_new"]
        pub fn bq32_new(
            n: c_int,
            m: c_int,
            h: *const f32,
            a: *const f32,
            f: *const f32,
            b: *const f32,
            primal_tol: f64,
            flag: *mut c_int,
        ) -> *mut Bq;
        #[link_name = "daqp32_bq_cold"]
        pub fn bq32_cold(h: *mut Bq);
        #[link_name = "daqp32_bq_free"]
        pub fn bq32_free(h: *mut Bq);
        #[link_name = "daqp32_bq_solve"]
        pub fn bq32_solve(
            h: *mut Bq,
            f: *const f32,
            b: *const f32,
            x: *mut f32,
            iter: *mut c_int,
        ) -> c_int;
    }
}

/// DAQP in one precision.
pub(crate) trait Daqp {
    type F: Real;
    const PRIMAL_TOL: f64;
    /// # Safety
    /// The slices have the sizes n x n, m x n, n and m.
    unsafe fn setup(
        n: usize,
        m: usize,
        h: &[Self::F],
        a: &[Self::F],
        f: &[Self::F],
        b: &[Self::F],
    ) -> Result<*mut ffi::Bq, c_int>;
    /// # Safety
    /// `h` comes from `setup`.
    unsafe fn cold(h: *mut ffi::Bq);
    /// # Safety
    /// `h` comes from `setup` and is not used afterwards.
    unsafe fn free(h: *mut ffi::Bq);
    /// # Safety
    /// `h` comes from `setup`; f, b and x have the sizes of its QP.
    unsafe fn solve(
        h: *mut ffi::Bq,
        f: &[Self::F],
        b: &[Self::F],
        x: &mut [Self::F],
        iter: &mut c_int,
    ) -> c_int;
}

/// The [`Daqp`] of one precision: the shim's four functions of that
/// precision behind the trait (one body for both, so that f64 and f32 are
/// called alike).
macro_rules! precision {
    ($(#[$attr:meta])* $name:ident, $f:ty, $tol:expr, $new:ident, $cold:ident, $free:ident, $solve:ident) => {
        $(#[$attr])*
        pub(crate) struct $name;
        $(#[$attr])*
        impl Daqp for $name {
            type F = $f;
            const PRIMAL_TOL: f64 = $tol;
            unsafe fn setup(
                n: usize,
                m: usize,
                h: &[$f],
                a: &[$f],
                f: &[$f],
                b: &[$f],
            ) -> Result<*mut ffi::Bq, c_int> {
                let mut flag = 0;
                let p = ffi::$new(
                    n as c_int,
                    m as c_int,
                    h.as_ptr(),
                    a.as_ptr(),
                    f.as_ptr(),
                    b.as_ptr(),
                    Self::PRIMAL_TOL,
                    &mut flag,
                );
                if p.is_null() {
                    Err(flag)
                } else {
                    Ok(p)
                }
            }
            unsafe fn cold(h: *mut ffi::Bq) {
                ffi::$cold(h)
            }
            unsafe fn free(h: *mut ffi::Bq) {
                ffi::$free(h)
            }
            unsafe fn solve(
                h: *mut ffi::Bq,
                f: &[$f],
                b: &[$f],
                x: &mut [$f],
                iter: &mut c_int,
            ) -> c_int {
                ffi::$solve(h, f.as_ptr(), b.as_ptr(), x.as_mut_ptr(), iter)
            }
        }
    };
}

precision!(
    D64,
    f64,
    DAQP_PRIMAL_TOL_F64,
    bq_new,
    bq_cold,
    bq_free,
    bq_solve
);
// DAQP's default primal tolerance (1e-6) in f32
precision!(
    #[cfg(daqp_f32)]
    D32,
    f32,
    0.0,
    bq32_new,
    bq32_cold,
    bq32_free,
    bq32_solve
);

/// A QP's f and b in one precision.
pub(crate) type FB<F> = (Vec<F>, Vec<F>);

/// DAQP in precision D per QP: "warm" (the working set the dump's sequence
/// leaves in the workspace) and "cold".
pub(crate) fn daqp<D: Daqp>(qps: &[Qp], nkeys: usize, reps: usize) -> Result<Timed, String> {
    let mut out = Timed::default();
    let mut handles: Vec<Option<*mut ffi::Bq>> = vec![None; nkeys];
    let mut prev: Vec<Option<usize>> = vec![None; qps.len()];
    let mut last: Vec<Option<usize>> = vec![None; nkeys];
    let data: Vec<FB<D::F>> = qps.iter().map(|q| (cast(&q.f), cast(&q.b))).collect();
    for (j, qp) in qps.iter().enumerate() {
        prev[j] = last[qp.key];
        last[qp.key] = Some(j);
        if handles[qp.key].is_none() {
            // the setup timed SETUP_REPS times (median), the last one kept
            let n = qp.f.len();
            let (h, a) = (cast::<D::F>(&qp.h), cast::<D::F>(&qp.a));
            let mut times = Vec::with_capacity(SETUP_REPS);
            for rep in 0..SETUP_REPS {
                let t0 = Instant::now();
                // SAFETY: sizes n x n, m x n, n, m as the QP's
                let p = unsafe { D::setup(n, qp.m, &h, &a, &data[j].0, &data[j].1) };
                times.push(t0.elapsed().as_nanos() as f64);
                let p = p.map_err(|flag| {
                    format!("t={} node={}: DAQP setup flag {flag}", qp.t, qp.node)
                })?;
                if rep + 1 < SETUP_REPS {
                    // SAFETY: from D::setup, not used again
                    unsafe { D::free(p) };
                } else {
                    handles[qp.key] = Some(p);
                }
            }
            out.setup_ns.push(median(&mut times));
        }
    }
    for (j, qp) in qps.iter().enumerate() {
        let h = handles[qp.key].expect("set up above");
        let n = qp.f.len();
        let mut x = vec![D::F::ZERO; n];
        let mut xp = vec![D::F::ZERO; n];
        let (mut it_c, mut it_w, mut it_p) = (0, 0, 0);
        let (mut flag_c, mut flag_w) = (0, 0);
        let (mut tc, mut tw) = (Vec::with_capacity(reps), Vec::with_capacity(reps));
        let (f, b) = (&data[j].0, &data[j].1);
        for _ in 0..reps.max(1) {
            // SAFETY: h from D::setup for this key; f, b, x sized as its QP
            unsafe {
                D::cold(h);
                let t0 = Instant::now();
                flag_c = D::solve(h, black_box(f), black_box(b), &mut x, &mut it_c);
                tc.push(t0.elapsed().as_nanos() as f64);
                D::cold(h);
                if let Some(p) = prev[j] {
                    D::solve(h, &data[p].0, &data[p].1, &mut xp, &mut it_p);
                }
                let t0 = Instant::now();
                flag_w = D::solve(h, black_box(f), black_box(b), &mut x, &mut it_w);
                tw.push(t0.elapsed().as_nanos() as f64);
            }
        }
        out.cold_ns.push(median(&mut tc));
        out.warm_ns.push(median(&mut tw));
        out.cold_iter.push(it_c as u64);
        out.warm_iter.push(it_w as u64);
        let optimal = |fl: c_int| fl == 1 || fl == 2;
        out.ok.push(match qp.status.as_str() {
            "Optimal" => optimal(flag_c) && optimal(flag_w),
            "Infeasible" => flag_c == -1 && flag_w == -1,
            _ => true,
        });
        out.z.push(x.iter().map(|v| v.to_f64()).collect());
    }
    for h in handles.into_iter().flatten() {
        // SAFETY: from D::setup, not used again
        unsafe { D::free(h) };
    }
    Ok(out)
}
