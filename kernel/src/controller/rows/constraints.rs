//! Eq. 35's rows as the QP sees them ([`Constraints`]): the count, the scan
//! for the most violated row, and one row on demand.

use super::*;

impl<T: Real, const NX: usize, const NU: usize, const NK: usize, const NZ: usize> Constraints<T, NZ>
    for Eq35<'_, T, NX, NU, NK>
{
    fn count(&self) -> usize {
        Block::ALL.iter().map(|b| self.block_rows(*b)).sum()
    }

    /// The scan of the QP, on whole predicted states: x^(k) = Phi_k z + psi_k
    /// once per scan, then each row of Eq. 35c-g is one dot product of length nx
    /// or nu (instead of building H_r Phi_k, nx nz products, for every row).
    /// Out of line: the one copy the worst-case analysis times
    /// (docs/wcet.md).
    #[inline(never)]
    fn most_violated(
        &self,
        z: &[T; NZ],
        _n: usize,
        row: &mut [T; NZ],
        metric: &RowMetric<'_, T, NZ>,
    ) -> Scan {
        let sub = self.sub;
        let (nx, nu, nz) = (sub.nx.min(NX), sub.nu.min(NU), sub.nz.min(NZ));
        let horizon = self.horizon.min(NK.saturating_sub(1));
        let mut xk = [[T::ZERO; NX]; NK];
        if nx == NX && nz == NZ && sub.nx == NX && sub.nz == NZ {
            // the tables' own capacities (a node built for them): Phi's
            // rows, stacked over k, as whole arrays of NZ entries, one flat
            // loop over the (N + 1) nx states (the same products and sums)
            let (rows, _) = sub.prediction.as_chunks::<NZ>();
            for ((x, p), phi_r) in xk
                .as_flattened_mut()
                .iter_mut()
                .zip(self.psi.as_flattened())
                .zip(rows)
                .take((horizon + 1) * NX)
            {
                *x = dot_from(*p, phi_r, z);
            }
        } else {
            // x^(k) = Phi_k z + psi_k: Phi_k's rows are consecutive chunks of nz
            for ((xr, ps), phi) in xk
                .iter_mut()
                .zip(self.psi)
                .zip(sub.prediction.chunks_exact((sub.nx * sub.nz).max(1)))
                .take(horizon + 1)
            {
                for ((x, p), phi_r) in xr
                    .iter_mut()
                    .zip(ps)
                    .zip(phi.chunks_exact(sub.nz.max(1)))
                    .take(nx)
                {
                    *x = dot_from(*p, phi_r.get(..nz).unwrap_or(phi_r), z);
                }
            }
        }
        // u^(k), k = 0..N-1, zero from nu on
        let mut uk = [[T::ZERO; NU]; NK];
        for (k, u) in uk.iter_mut().enumerate().take(horizon) {
            for (j, uj) in u.iter_mut().enumerate().take(nu) {
                *uj = z.get(nx + k * nu + j).copied().unwrap_or(T::ZERO);
            }
        }
        let mut st = ScanState {
            judge: Judge::new(),
            row,
            metric,
        };
        // the norms hold every block from k = 0 (T's too: its rows start at
        // k = delta), in the layout of `norms_len`
        let norms = (self.mode.row_norms.len() == self.norms_len()).then_some(self.mode.row_norms);
        let places = self.places();
        // one pass over the steps k, each step's sets in the order of Eq. 35
        // (the QP's rows out of their order: the judge's verdict does not
        // depend on the order, the lowest index winning a tie)
        macro_rules! group {
            ($block:expr, $k:expr, $v:expr) => {
                let at = Step {
                    block: $block,
                    k: $k,
                };
                let place = &places[$block as usize];
                if let Some(scan) = self.scan_group(at, place, norms, &mut st, $v) {
                    return scan;
                }
            };
        }
        // a - b entry by entry over the whole arrays (of a length known at
        // compile time: no loop; the entries from nx or nu on only make the
        // origin-ball test more cautious, the rows read the set's width)
        fn minus<T: Real, const C: usize>(a: &[T; C], b: &[T; C]) -> [T; C] {
            core::array::from_fn(|i| a[i] - b[i])
        }
        let steps = xk
            .iter()
            .zip(uk.iter().zip(self.xref.iter().zip(self.uref)))
            .enumerate()
            .take(horizon + 1);
        // the blocks in `Block::ALL` order at each step, where they apply
        // (`Block::applies`, as `scan_groups` lists them for the probes)
        let (n, delta) = (horizon, self.delta);
        for (k, (x, (u, (xr, ur)))) in steps {
            // (35c) x - x^(0) in Z, at k = 0
            if Block::Z.applies(k, n, delta) {
                group!(Block::Z, k, minus(self.x, x));
            }
            // (35d) x^(k) - x~(t+k) in dE, (35e) u^(k) - u~(t+k) in dU
            if Block::De.applies(k, n, delta) {
                group!(Block::De, k, minus(x, xr));
            }
            if Block::Du.applies(k, n, delta) {
                group!(Block::Du, k, minus(u, ur));
            }
            // (35f) x^(k) in X^, u^(k) in U^
            if Block::Xhat.applies(k, n, delta) {
                group!(Block::Xhat, k, *x);
            }
            if Block::Uhat.applies(k, n, delta) {
                group!(Block::Uhat, k, *u);
            }
            // (35g) x^(k) in T for k >= delta
            if Block::T.applies(k, n, delta) {
                group!(Block::T, k, *x);
            }
        }
        st.judge.verdict()
    }

    /// Out of line, as the scan: the one copy the worst-case analysis
    /// times (docs/wcet.md).
    #[inline(never)]
    fn row(&self, i: usize, row: &mut [T; NZ]) -> T {
        let Some(key) = self.locate(i) else {
            *row = [T::ZERO; NZ];
            return T::ZERO;
        };
        let (k, r) = (key.k as usize, key.r as usize);
        let s = self.set(key.block);
        match key.block {
            // (35c) x - x^(0) in Z:  -H_Z Phi_0 z <= h_Z - H_Z x
            Block::Z => {
                let (h, _) = self.state_row(s, r, 0, row);
                for v in row.iter_mut() {
                    *v = -*v;
                }
                h - s.row_dot(r, self.x)
            }
            // (35d) x^(k) - x~(t+k) in dE
            Block::De => {
                let (h, hpsi) = self.state_row(s, r, k, row);
                let xr = self.xref.get(k).map(|v| s.row_dot(r, v)).unwrap_or(T::ZERO);
                h + xr - hpsi
            }
            // (35e) u^(k) - u~(t+k) in dU
            Block::Du => {
                let h = self.input_row(s, r, k, row);
                let ur = self.uref.get(k).map(|v| s.row_dot(r, v)).unwrap_or(T::ZERO);
                h + ur
            }
            // (35f) x^(k) in X^, (35g) x^(k) in T for k >= delta
            Block::Xhat | Block::T => {
                let (h, hpsi) = self.state_row(s, r, k, row);
                h - hpsi
            }
            // (35f) u^(k) in U^
            Block::Uhat => self.input_row(s, r, k, row),
        }
    }
}
