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

/// init + a[0] b[0] + a[1] b[1] + ... over the shorter of a and b, added in
/// that order (the same sum as the plain loop), four products per round
/// (written when the firmware was built at opt-level "s", which unrolls no
/// loop; at a length known at compile time opt-level 2 unrolls it whole).
#[inline]
pub fn dot_from<T: Real>(init: T, a: &[T], b: &[T]) -> T {
    let len = a.len().min(b.len());
    let (a, b) = (a.get(..len).unwrap_or(&[]), b.get(..len).unwrap_or(&[]));
    let mut acc = init;
    let (a4, b4) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (a4.remainder(), b4.remainder());
    for (x, y) in a4.zip(b4) {
        if let ([x0, x1, x2, x3], [y0, y1, y2, y3]) = (x, y) {
            acc += *x0 * *y0;
            acc += *x1 * *y1;
            acc += *x2 * *y2;
            acc += *x3 * *y3;
        }
    }
    for (x, y) in ra.iter().zip(rb) {
        acc += *x * *y;
    }
    acc
}

/// a[0] b[0] + a[1] b[1] + ... over the shorter of a and b, written out for
/// lengths 1-4 (at these lengths a loop's set-up costs more than its
/// products, and a runtime length is not unrolled), else
/// [`dot_from`] from 0: the same products added in the same order as the
/// loop from zero, so the same value (a zero result may differ in its sign,
/// 0 + (-0) being +0; host and firmware run this same code, so the replay
/// still compares bit for bit). Inlined always, so that a length known at
/// compile time (an array's) folds the choice away.
#[inline(always)]
pub fn dot_short<T: Real>(a: &[T], b: &[T]) -> T {
    let len = a.len().min(b.len());
    match (a.get(..len).unwrap_or(&[]), b.get(..len).unwrap_or(&[])) {
        ([a0], [b0]) => *a0 * *b0,
        ([a0, a1], [b0, b1]) => *a0 * *b0 + *a1 * *b1,
        ([a0, a1, a2], [b0, b1, b2]) => *a0 * *b0 + *a1 * *b1 + *a2 * *b2,
        ([a0, a1, a2, a3], [b0, b1, b2, b3]) => *a0 * *b0 + *a1 * *b1 + *a2 * *b2 + *a3 * *b3,
        (a, b) => dot_from(T::ZERO, a, b),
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

/// The first `n` floats of a frame in a station's float type, the rest zero.
pub fn widen<T: Real, const N: usize>(src: &[f32; N], n: usize) -> [T; N] {
    let mut out = [T::ZERO; N];
    for (d, v) in out.iter_mut().zip(src.iter()).take(n) {
        *d = T::from_f64(f64::from(*v));
    }
    out
}
