//! The blocks' steps against their layout, and the paired rows' scan against
//! the rows one by one.

extern crate std;
use super::*;
use proptest::prelude::*;
use std::vec::Vec;

/// Every row offered to the judge by [`rows_at`]: (row, excess bits), and
/// the verdict.
fn offered(s: &SetTable<'_, f32>, v: &[f32; 3], norms: &[f32]) -> (Vec<(usize, u32)>, Scan) {
    let mut judge = Judge::new();
    let mut seen = Vec::new();
    let mut hit = |r: usize, excess: f32| -> Result<f32, Scan> {
        seen.push((r, excess.to_bits()));
        let b = s.h.get(r).copied().unwrap_or(0.0);
        match norms.get(r) {
            Some(norm) => match judge.judge(r, excess, b, *norm) {
                Some(scan) => Err(scan),
                None => Ok(judge.worst()),
            },
            None => Ok(judge.worst()),
        }
    };
    let bar = Judge::<f32>::new().worst();
    let verdict = rows_at(s, norms, bar, &mut hit, |hr| {
        match <&[f32; 3]>::try_from(hr) {
            Ok(hr) => dot_fixed(hr, v),
            Err(_) => 0.0,
        }
    });
    (seen, verdict.unwrap_or(judge.verdict()))
}

/// [`Block::applies`] holds exactly at the steps of [`Block::steps`].
#[test]
fn applies_at_its_steps() {
    for n in 0..6 {
        for delta in 0..=n + 1 {
            for block in Block::ALL {
                let (first, count) = block.steps(n, delta);
                for k in 0..=n {
                    let inside = k >= first && k < first + count;
                    assert_eq!(
                        block.applies(k, n, delta),
                        inside,
                        "{block:?} k {k} n {n} delta {delta}"
                    );
                }
            }
        }
    }
}

proptest! {
    /// A set's pairs of opposite rows take one product each; every row
    /// is still offered with the excess of its own product, bit for bit,
    /// in the same order and to the same verdict as with no pairs
    /// declared (including points on a facet, where a row's excess is 0).
    #[test]
    fn paired_rows_are_judged_as_single_rows(
        half in prop::collection::vec(prop::array::uniform3(-2.0f32..2.0), 1..6),
        extra in prop::collection::vec(prop::array::uniform3(-2.0f32..2.0), 0..3),
        h in prop::collection::vec(-0.5f32..2.0, 16),
        v in prop::array::uniform3(-3.0f32..3.0),
        on_facet in any::<bool>(),
    ) {
        let mut h_mat = Vec::new();
        for row in &half {
            h_mat.extend_from_slice(row);
            h_mat.extend(row.iter().map(|x| -*x));
        }
        for row in &extra {
            h_mat.extend_from_slice(row);
        }
        let rows = h_mat.len() / 3;
        let mut h: Vec<f32> = h.into_iter().take(rows).collect();
        if on_facet {
            // row 1's excess exactly zero at v
            h[1] = dot_fixed(<&[f32; 3]>::try_from(&h_mat[3..6]).unwrap(), &v);
        }
        let norms: Vec<f32> = h_mat
            .chunks_exact(3)
            .map(|r| r.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-3))
            .collect();
        let set = |pairs| SetTable { rows, cols: 3, h_mat: &h_mat, h: &h, pairs };
        let paired = set(half.len());
        prop_assert!(paired.pairs_hold());
        prop_assert_eq!(offered(&paired, &v, &norms), offered(&set(0), &v, &norms));
        // a claim beyond the opposite rows is refused by the check (two
        // random rows are never exactly opposite), as is one beyond the rows
        if extra.len() >= 2 {
            prop_assert!(!set(half.len() + 1).pairs_hold());
        }
        prop_assert!(!set(rows / 2 + 1).pairs_hold());
    }
}
