//! The kernel's small linear algebra on the tables' row-major slices, in one
//! place: the controller, the coordinator's plant step and the firmware use
//! these. Nothing panics: an entry out of range reads as 0.

use crate::real::Real;

/// y = M v: M is `rows` x `cols` row-major; the first `rows` entries of y.
#[inline]
pub fn matvec<T: Real>(m: &[T], rows: usize, cols: usize, v: &[T], y: &mut [T]) {
    // each entry written once (a loop of zeros first costs a memset call)
    let mut chunks = m.chunks_exact(cols.max(1));
    for yr in y.iter_mut().take(rows) {
        let mut s = T::ZERO;
        if let Some(mr) = chunks.next().filter(|_| cols > 0) {
            for (a, vc) in mr.iter().zip(v) {
                s += *a * *vc;
            }
        }
        *yr = s;
    }
}

/// y += M v: M is `rows` x `cols` row-major, each product added into y in
/// column order. Rows of M beyond its length add nothing (a table shorter
/// than its dimensions is refused at load; this only keeps the step total).
#[inline]
pub fn mul_add<T: Real>(m: &[T], rows: usize, cols: usize, v: &[T], y: &mut [T]) {
    if cols == 0 {
        return;
    }
    // whole rows of M as chunks: no index to check in the products
    for (yr, mr) in y.iter_mut().zip(m.chunks_exact(cols)).take(rows) {
        // a local accumulator (the same sums as adding into y term by term)
        let mut s = *yr;
        for (a, vc) in mr.iter().zip(v) {
            s += *a * *vc;
        }
        *yr = s;
    }
}

/// A vector as the f32 of the frames.
pub fn to_f32<T: Real, const N: usize>(v: &[T; N]) -> [f32; N] {
    let mut out = [0f32; N];
    for (d, x) in out.iter_mut().zip(v) {
        *d = x.to_f64() as f32;
    }
    out
}
