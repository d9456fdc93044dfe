//! Generated large-scale plants for scale tests and benchmarks.

use std::fmt::Write;

/// A ring of `m` two-state, one-input subsystems. Subsystem i couples to its left
/// neighbour i-1 in topology "left" and to its right neighbour i+1 in topology
/// "right"; the mode graph is left <-> right, the next topology is known. The local
/// dynamics vary deterministically around an unstable oscillator so subsystems
/// differ. Returns the spec as TOML text.
pub fn ring_spec(m: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Generated: ring of {m} subsystems with two topology modes."
    );
    let _ = writeln!(s, "name = \"ring-{m}\"");
    let _ = writeln!(s, "horizon = 5\ndwell_time = 3\nnext_topology = \"known\"");
    let _ = writeln!(
        s,
        "transitions = [[\"left\", \"right\"], [\"right\", \"left\"]]\n"
    );
    for i in 0..m {
        let v = (i % 7) as f64 / 7.0;
        let _ = writeln!(s, "[[subsystem]]");
        let _ = writeln!(
            s,
            "A = [[1.0, {:.3}], [{:.3}, 1.0]]",
            0.4 + 0.3 * v,
            -0.1 + 0.05 * v
        );
        let _ = writeln!(s, "B = [[0.5], [1.0]]");
        let _ = writeln!(s, "X = {{ min = [-1.0, -1.0], max = [1.0, 1.0] }}");
        let _ = writeln!(s, "U = {{ min = [-0.8], max = [0.8] }}");
        let x0 = 0.3 * (((i * 37) % 11) as f64 / 11.0 - 0.5);
        let _ = writeln!(s, "x0 = [{:.3}, {:.3}]\n", x0, -x0);
    }
    for i in 0..m {
        for j in [(i + m - 1) % m, (i + 1) % m] {
            if j == i {
                continue;
            }
            let _ = writeln!(
                s,
                "[[coupling]]\nto = {}\nfrom = {}\nA = 0.04\n",
                i + 1,
                j + 1
            );
        }
    }
    for (name, step) in [("left", m - 1), ("right", 1)] {
        let _ = writeln!(s, "[[topology]]\nname = \"{name}\"");
        let entries: Vec<String> = (0..m)
            .map(|i| format!("{} = [{}]", i + 1, (i + step) % m + 1))
            .collect();
        let _ = writeln!(s, "neighbors = {{ {} }}\n", entries.join(", "));
    }
    s
}

/// The shape of a random plant ([`random_spec`]): sizes drawn per subsystem
/// from the ranges, entries from a seeded generator, so a seed names a plant.
#[derive(Debug, Clone, PartialEq)]
pub struct RandomPlant {
    pub seed: u64,
    pub subsystems: usize,
    /// Smallest and largest state dimension (2..=6 for the host capacities).
    pub nx: (usize, usize),
    /// Smallest and largest input dimension (at most nx; 1..=3).
    pub nu: (usize, usize),
    /// Spectral radius of each A_ii is drawn from this range (about 1: open-loop
    /// marginal, as the paper's subsystems).
    pub radius: (f64, f64),
    /// Largest magnitude of a coupling entry (state and input couplings) of a
    /// neighbour with 2 states or inputs; scaled by 2 / their number otherwise.
    pub coupling: f64,
    /// Input couplings B_ij besides the state couplings A_ij.
    pub input_coupling: bool,
    /// Number of topologies (each gives every subsystem one or both of its two
    /// ring neighbours).
    pub topologies: usize,
    /// Next topology known in advance (a cyclic mode graph) or unknown (any
    /// transition; every ring neighbour possible).
    pub next_known: bool,
}

impl Default for RandomPlant {
    fn default() -> Self {
        RandomPlant {
            seed: 1,
            subsystems: 5,
            nx: (2, 6),
            nu: (1, 3),
            radius: (0.95, 1.05),
            coupling: 0.03,
            input_coupling: true,
            topologies: 3,
            next_known: true,
        }
    }
}

/// A random plant as spec TOML text: `shape.subsystems` subsystems on a ring
/// (each may couple to its two ring neighbours, so at most 2 neighbours), A_ii
/// scaled to a spectral radius in `shape.radius`, B_ii with a full-rank
/// controllability matrix, box constraints, small state and input couplings.
/// Deterministic: the same shape gives the same text.
pub fn random_spec(shape: &RandomPlant) -> String {
    use rand::SeedableRng;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(shape.seed);
    let m = shape.subsystems.max(2);
    let mut s = String::new();
    let names = header(&mut s, shape, m);
    let mut dims = Vec::new();
    for i in 0..m {
        dims.push(subsystem(&mut s, shape, i, &mut rng));
    }
    couplings(&mut s, shape, &dims, &mut rng);
    if !shape.next_known {
        let _ = writeln!(s, "\n[possible_neighbors]");
        for i in 0..m {
            let n: Vec<String> = ring(m, i).iter().map(|j| (j + 1).to_string()).collect();
            let _ = writeln!(s, "{} = [{}]", i + 1, n.join(", "));
        }
    }
    // with an unknown next topology the topologies are every combination of
    // the possible neighbours (the spec must not list them)
    let listed = if shape.next_known { &names[..] } else { &[] };
    for (t, name) in listed.iter().enumerate() {
        let _ = writeln!(s, "\n[[topology]]\nname = \"{name}\"");
        let entries: Vec<String> = (0..m)
            .map(|i| {
                let r = ring(m, i);
                // topology t: both neighbours, the left one or the right one
                let pick: Vec<usize> = match (t % 3, r.len()) {
                    (_, 1) => r.clone(),
                    (0, _) => r.clone(),
                    (1, _) => vec![r[0]],
                    _ => vec![r[1]],
                };
                let v: Vec<String> = pick.iter().map(|j| (j + 1).to_string()).collect();
                format!("{} = [{}]", i + 1, v.join(", "))
            })
            .collect();
        let _ = writeln!(s, "neighbors = {{ {} }}", entries.join(", "));
    }
    s
}

/// The spec's first lines: the shape as a comment, the name, N and d, the
/// topology knowledge and the mode graph (a cycle of the topologies when
/// the next one is known). The topologies' names.
fn header(s: &mut String, shape: &RandomPlant, m: usize) -> Vec<String> {
    let _ = writeln!(s, "# Generated by spec::generate::random_spec: {shape:?}");
    let _ = writeln!(s, "name = \"random-{}-seed{}\"", m, shape.seed);
    let known = if shape.next_known { "known" } else { "unknown" };
    let _ = writeln!(
        s,
        "horizon = 5\ndwell_time = 3\nnext_topology = \"{known}\""
    );
    let nt = shape.topologies.max(1);
    let names: Vec<String> = (1..=nt).map(|t| format!("T{t}")).collect();
    if shape.next_known && nt > 1 {
        let edges: Vec<String> = (0..nt)
            .map(|t| format!("[\"{}\", \"{}\"]", names[t], names[(t + 1) % nt]))
            .collect();
        let _ = writeln!(s, "transitions = [{}]", edges.join(", "));
    } else {
        // one topology (no switching), or an unknown next topology
        let _ = writeln!(s, "transitions = \"any\"");
    }
    names
}

/// Subsystem `i`: its sizes, a random model (A scaled to a spectral radius
/// in `shape.radius`, (A, B) controllable and not barely so), box
/// constraints and x0; its (nx, nu).
fn subsystem(
    s: &mut String,
    shape: &RandomPlant,
    i: usize,
    rng: &mut rand_pcg::Pcg64,
) -> (usize, usize) {
    use nalgebra::DMatrix;
    use rand::RngExt;
    let nx = rng.random_range(shape.nx.0.max(1)..=shape.nx.1.max(shape.nx.0));
    let nu = rng
        .random_range(shape.nu.0.max(1)..=shape.nu.1.max(shape.nu.0))
        .min(nx);
    let rho = rng.random_range(shape.radius.0..=shape.radius.1.max(shape.radius.0));
    let (a, b) = loop {
        let g = DMatrix::from_fn(nx, nx, |_, _| rng.random_range(-1.0..1.0));
        let b = DMatrix::from_fn(nx, nu, |_, _| rng.random_range(-1.0..1.0));
        let r = g
            .complex_eigenvalues()
            .iter()
            .map(|l| l.norm())
            .fold(0.0, f64::max);
        if r < 1e-3 {
            continue;
        }
        let a = g * (rho / r);
        // controllable, and not barely so
        let mut ctrb = DMatrix::zeros(nx, nx * nu);
        let mut p = b.clone();
        for k in 0..nx {
            ctrb.view_mut((0, k * nu), (nx, nu)).copy_from(&p);
            p = &a * p;
        }
        let sv = ctrb.singular_values();
        if sv.min() > 1e-2 * sv.max() {
            break (a, b);
        }
    };
    let _ = writeln!(s, "\n[[subsystem]]\nname = \"S{}\"", i + 1);
    let _ = writeln!(s, "A = {}", fmt_mat(&a));
    let _ = writeln!(s, "B = {}", fmt_mat(&b));
    let xmax: Vec<f64> = (0..nx).map(|_| rng.random_range(1.0..2.0)).collect();
    let umax: Vec<f64> = (0..nu).map(|_| rng.random_range(0.5..1.5)).collect();
    let neg = |v: &[f64]| v.iter().map(|x| -x).collect::<Vec<_>>();
    let _ = writeln!(
        s,
        "X = {{ min = {}, max = {} }}",
        fmt_row(&neg(&xmax)),
        fmt_row(&xmax)
    );
    let _ = writeln!(
        s,
        "U = {{ min = {}, max = {} }}",
        fmt_row(&neg(&umax)),
        fmt_row(&umax)
    );
    let x0: Vec<f64> = xmax
        .iter()
        .map(|x| 0.05 * x * rng.random_range(-1.0..1.0))
        .collect();
    let _ = writeln!(s, "x0 = {}", fmt_row(&x0));
    (nx, nu)
}

/// Every subsystem's couplings to its ring neighbours: A_ij, and B_ij if
/// `shape.input_coupling`.
fn couplings(
    s: &mut String,
    shape: &RandomPlant,
    dims: &[(usize, usize)],
    rng: &mut rand_pcg::Pcg64,
) {
    use nalgebra::DMatrix;
    use rand::RngExt;
    let m = dims.len();
    for i in 0..m {
        for j in ring(m, i) {
            let (nxi, _) = dims[i];
            let (nxj, nuj) = dims[j];
            // entries scaled by 2 / columns: the coupling's row sums, and so its
            // gain, about those of a 2-state plant with entries of `coupling`
            let c = shape.coupling * 2.0 / nxj as f64;
            let a = DMatrix::from_fn(nxi, nxj, |_, _| rng.random_range(-c..c));
            let _ = writeln!(s, "\n[[coupling]]\nto = {}\nfrom = {}", i + 1, j + 1);
            let _ = writeln!(s, "A = {}", fmt_mat(&a));
            if shape.input_coupling {
                let cu = shape.coupling * 2.0 / (nuj as f64).max(2.0);
                let b = DMatrix::from_fn(nxi, nuj, |_, _| rng.random_range(-cu..cu));
                let _ = writeln!(s, "B = {}", fmt_mat(&b));
            }
        }
    }
}

/// Subsystem i's two neighbours on a ring of m (one if m = 2).
fn ring(m: usize, i: usize) -> Vec<usize> {
    let mut v = vec![(i + m - 1) % m, (i + 1) % m];
    v.dedup();
    v.retain(|&j| j != i);
    v
}

fn fmt_row(r: &[f64]) -> String {
    let v: Vec<String> = r.iter().map(|x| format!("{x:.4}")).collect();
    format!("[{}]", v.join(", "))
}

fn fmt_mat(mat: &nalgebra::DMatrix<f64>) -> String {
    let rows: Vec<String> = (0..mat.nrows())
        .map(|r| fmt_row(&mat.row(r).iter().copied().collect::<Vec<_>>()))
        .collect();
    format!("[{}]", rows.join(", "))
}
