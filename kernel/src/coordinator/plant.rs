//! The plant of Eqs. 9-11 in the tables' own numbers, for a coordinator that
//! also simulates the plant (the firmware self-test, a one-node image).

use crate::linalg::mul_add;
use crate::real::Real;
use crate::tables::PlantTable;

/// One step of the coupled plant (Eqs. 10-11) on the tables, in topology
/// `top`: x_i+ = A_ii x_i + B_ii u_i + sum_{j in N_i} (A_ij x_j + B_ij u_j),
/// written to `next(i)`. The target's plant model (self-tests, the terminal-law
/// neighbours of a one-node image); the host simulator keeps its own f64 plant
/// built from the spec, independent of the designed tables it checks.
pub fn plant_step<T: Real, const NX: usize, const NU: usize, const M: usize>(
    plant: &PlantTable<'_, T>,
    top: usize,
    x: &[[T; NX]; M],
    u: &[[T; NU]; M],
) -> [[T; NX]; M] {
    let mut next = [[T::ZERO; NX]; M];
    for (i, (s, xn)) in plant.subsystems.iter().zip(next.iter_mut()).enumerate() {
        let (Some(xi), Some(ui)) = (x.get(i), u.get(i)) else {
            continue;
        };
        mul_add(s.a, s.nx, s.nx, xi, xn);
        mul_add(s.b, s.nx, s.nu, ui, xn);
        let mode = s
            .mode_of_topology
            .get(top)
            .and_then(|&m| s.modes.get(m as usize));
        for nb in mode.map_or(&[][..], |m| m.neighbors) {
            if let (Some(xj), Some(uj)) = (x.get(nb.index), u.get(nb.index)) {
                mul_add(nb.a, s.nx, nb.nx, xj, xn);
                mul_add(nb.b, s.nx, nb.nu, uj, xn);
            }
        }
    }
    next
}
