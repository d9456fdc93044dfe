//! tables.rs: the design as `static` tables in the layout of
//! `dswmpc_kernel::tables`, once in f64 and once in f32. Deterministic: the same
//! design gives the same bytes (numbers printed in their shortest exact form).

use crate::design::Design;
use crate::error::DesignError;
use crate::lower::{Lowered, ModeData, PlantData, SetData, SubsystemData};
use std::fmt::Write;

#[derive(Clone, Copy)]
enum Float {
    F32,
    F64,
}

impl Float {
    fn name(self) -> &'static str {
        match self {
            Float::F32 => "f32",
            Float::F64 => "f64",
        }
    }
    fn lit(self, v: f64) -> String {
        let v = if v.abs() < 1e-300 { 0.0 } else { v };
        match self {
            Float::F32 => format!("{:?}", v as f32),
            Float::F64 => format!("{v:?}"),
        }
    }
    fn slice(self, v: &[f64]) -> String {
        let items: Vec<String> = v.iter().map(|x| self.lit(*x)).collect();
        format!("&[{}]", items.join(", "))
    }
    fn array(self, v: &[f64]) -> String {
        let items: Vec<String> = v.iter().map(|x| self.lit(*x)).collect();
        format!("[{}]", items.join(", "))
    }
    fn set(self, s: &SetData) -> String {
        format!(
            "SetTable {{ rows: {}, cols: {}, h_mat: {}, h: {}, pairs: {} }}",
            s.rows,
            s.cols,
            self.slice(&s.h_mat),
            self.slice(&s.h),
            s.pairs()
        )
    }
}

fn join<T: ToString>(v: &[T]) -> String {
    v.iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Which subsystems a table holds in full.
#[derive(Clone, Copy)]
enum View {
    /// The whole plant (`PLANT_F32`, `PLANT_F64`): the coordinator, the
    /// simulators and the self-tests.
    Whole,
    /// Node i's tables (`NODE_<i>_F32`): subsystem i in full, its re-plan's
    /// sources by their model, the others by their index and dimensions, no
    /// topology names. A node's image links only
    /// its own table, which keeps a plant of many modes or topologies
    /// (Example 3: 2401) within a node's flash.
    Node(usize),
}

impl View {
    fn holds(self, i: usize) -> bool {
        match self {
            View::Whole => true,
            View::Node(n) => n == i,
        }
    }
}

/// Another node's subsystem in a node's tables: index and dimensions only
/// (`SubsystemTable::is_full` is false).
fn stub(w: &mut String, index: usize, nx: usize, nu: usize) {
    let empty = "SetTable { rows: 0, cols: 0, h_mat: &[], h: &[], pairs: 0 }";
    let _ = writeln!(
        w,
        "        SubsystemTable {{ index: {index}, nx: {nx}, nu: {nu}, a: &[], b: &[], k: &[], q: &[], r: &[], p: &[], \
x_set: {empty}, u_set: {empty}, modes: &[], mode_of_topology: &[], transitions: &[], potential_neighbors: &[], \
replan_hood: &[], nz: 0, prediction: &[], hessian: &[], hessian_chol: &[], f_map: &[], max_iterations: 0 }},"
    );
}

fn plant(p: &PlantData, f: Float, view: View) -> String {
    let mut s = String::new();
    let w = &mut s;
    plant_header(w, p, f, view);
    let _ = writeln!(w, "    subsystems: &[");
    let hood = match view {
        View::Whole => Vec::new(),
        View::Node(i) => p.replan_hood(i),
    };
    for sub in &p.subsystems {
        if view.holds(sub.index) {
            subsystem(w, p, sub, f, Part::Full);
        } else if hood.contains(&(sub.index as u8)) {
            subsystem(w, p, sub, f, Part::Model);
        } else {
            stub(w, sub.index, sub.nx, sub.nu);
        }
    }
    let _ = writeln!(w, "    ],");
    let sw: Vec<String> = p
        .switching
        .iter()
        .map(|(t, k)| format!("({t}, {k})"))
        .collect();
    let _ = writeln!(w, "    switching: &[{}],", sw.join(", "));
    let _ = writeln!(w, "}};");
    s
}

/// The plant's static up to its subsystems: name, digest, horizon, dwell
/// time and topologies (named in the whole view only).
fn plant_header(w: &mut String, p: &PlantData, f: Float, view: View) {
    let t = f.name();
    let name = match view {
        View::Whole => format!("PLANT_{}", t.to_uppercase()),
        View::Node(i) => format!("NODE_{i}_{}", t.to_uppercase()),
    };
    if let View::Node(i) = view {
        let _ = writeln!(
            w,
            "/// Node {i}'s tables: subsystem {i} in full, its re-plan's sources by their model, the others by their dimensions."
        );
    }
    let _ = writeln!(
        w,
        "pub static {name}: PlantTable<'static, {t}> = PlantTable {{"
    );
    let _ = writeln!(w, "    name: {:?},", p.name);
    let d = crate::lower::file::short_digest(p).0;
    let _ = writeln!(
        w,
        "    digest: TablesDigest([{:#04x}, {:#04x}, {:#04x}]),",
        d[0], d[1], d[2]
    );
    let _ = writeln!(w, "    horizon: {},", p.horizon);
    let _ = writeln!(w, "    dwell_time: {},", p.dwell_time);
    let _ = writeln!(w, "    next_known: {},", p.next_known);
    let _ = writeln!(w, "    topology_count: {},", p.topologies.len());
    let names: Vec<String> = match view {
        View::Whole => p.topologies.iter().map(|t| format!("{t:?}")).collect(),
        View::Node(_) => Vec::new(),
    };
    let _ = writeln!(w, "    topology_names: &[{}],", names.join(", "));
}

/// How much of a subsystem a view holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Part {
    /// Everything: the node's own subsystem, or any in the whole view.
    Full,
    /// A re-plan source of the node (`SubsystemTable::replan_hood`): the
    /// model it runs the re-plan by (A, B, K, the modes' neighbours, the mode
    /// of every topology, the potential neighbours); no sets, no QP.
    Model,
}

/// One subsystem: its model and weights, sets, modes (Eq. 35's tables of
/// each), and its QP's fixed matrices; or its model alone ([`Part::Model`]).
fn subsystem(w: &mut String, p: &PlantData, sub: &SubsystemData, f: Float, part: Part) {
    let full = part == Part::Full;
    let none: &[f64] = &[];
    let _ = writeln!(w, "        SubsystemTable {{");
    let _ = writeln!(w, "            index: {},", sub.index);
    let _ = writeln!(w, "            nx: {},", sub.nx);
    let _ = writeln!(w, "            nu: {},", sub.nu);
    for (name, m) in [
        ("a", &sub.a[..]),
        ("b", &sub.b[..]),
        ("k", &sub.k[..]),
        ("q", if full { &sub.q[..] } else { none }),
        ("r", if full { &sub.r[..] } else { none }),
        ("p", if full { &sub.p[..] } else { none }),
    ] {
        let _ = writeln!(w, "            {name}: {},", f.slice(m));
    }
    let empty = "SetTable { rows: 0, cols: 0, h_mat: &[], h: &[], pairs: 0 }";
    if full {
        let _ = writeln!(w, "            x_set: {},", f.set(&sub.x_set));
        let _ = writeln!(w, "            u_set: {},", f.set(&sub.u_set));
    } else {
        let _ = writeln!(w, "            x_set: {empty},");
        let _ = writeln!(w, "            u_set: {empty},");
    }
    let _ = writeln!(w, "            modes: &[");
    for m in &sub.modes {
        mode(w, m, f, part);
    }
    let _ = writeln!(w, "            ],");
    let _ = writeln!(
        w,
        "            mode_of_topology: &[{}],",
        join(&sub.mode_of_topology)
    );
    let tr: Vec<String> = sub
        .transitions
        .iter()
        .map(|(a, b)| format!("({a}, {b})"))
        .collect();
    let tr = if full { tr.join(", ") } else { String::new() };
    let _ = writeln!(w, "            transitions: &[{tr}],");
    let _ = writeln!(
        w,
        "            potential_neighbors: &[{}],",
        join(&sub.potential_neighbors)
    );
    let hood = if full {
        p.replan_hood(sub.index)
    } else {
        Vec::new()
    };
    let _ = writeln!(w, "            replan_hood: &[{}],", join(&hood));
    if !full {
        let _ = writeln!(
            w,
            "            nz: 0, prediction: &[], hessian: &[], hessian_chol: &[], f_map: &[], max_iterations: 0,"
        );
        let _ = writeln!(w, "        }},");
        return;
    }
    let _ = writeln!(w, "            nz: {},", sub.nz);
    let _ = writeln!(w, "            prediction: {},", f.slice(&sub.prediction));
    let _ = writeln!(w, "            hessian: {},", f.slice(&sub.hessian));
    let _ = writeln!(
        w,
        "            hessian_chol: {},",
        f.slice(&sub.hessian_chol)
    );
    let _ = writeln!(w, "            f_map: {},", f.slice(&sub.f_map));
    let _ = writeln!(w, "            max_iterations: {},", sub.max_iterations);
    let _ = writeln!(w, "        }},");
}

/// One local mode: its neighbours' models and its sets (none for a
/// [`Part::Model`]).
fn mode(w: &mut String, m: &ModeData, f: Float, part: Part) {
    let _ = writeln!(w, "                ModeTable {{");
    let _ = writeln!(w, "                    name: {:?},", m.name);
    let _ = writeln!(w, "                    neighbors: &[");
    for nb in &m.neighbors {
        let _ = writeln!(
            w,
            "                        NeighborTable {{ index: {}, nx: {}, nu: {}, a: {}, b: {} }},",
            nb.index,
            nb.nx,
            nb.nu,
            f.slice(&nb.a),
            f.slice(&nb.b)
        );
    }
    let _ = writeln!(w, "                    ],");
    if part == Part::Model {
        let empty = "SetTable { rows: 0, cols: 0, h_mat: &[], h: &[], pairs: 0 }";
        for name in ["z", "de", "du", "xhat", "uhat", "t"] {
            let _ = writeln!(w, "                    {name}: {empty},");
        }
        let _ = writeln!(w, "                    row_norms: &[],");
        let _ = writeln!(w, "                    origin_ball: [0.0; 6],");
        let _ = writeln!(w, "                }},");
        return;
    }
    for (name, set) in [
        ("z", &m.z),
        ("de", &m.de),
        ("du", &m.du),
        ("xhat", &m.xhat),
        ("uhat", &m.uhat),
        ("t", &m.t),
    ] {
        let _ = writeln!(w, "                    {name}: {},", f.set(set));
    }
    let _ = writeln!(
        w,
        "                    row_norms: {},",
        f.slice(&m.row_norms)
    );
    let _ = writeln!(
        w,
        "                    origin_ball: {},",
        f.array(&m.origin_ball)
    );
    let _ = writeln!(w, "                }},");
}

/// The start-up plan from the spec's x0 in the topology of its first step
/// (its `switching`, else the first topology), as `START_F64` / `START_F32`;
/// `None` (with the reason in a comment) when the spec has no x0 for every
/// subsystem or no plan exists from it.
fn start(d: &Design, p: &PlantData, f: Float) -> String {
    let t = f.name();
    let name = format!("START_{}", t.to_uppercase());
    let x0: Option<Vec<nalgebra::DVector<f64>>> =
        d.spec.subsystems.iter().map(|s| s.x0.clone()).collect();
    let topology = d
        .spec
        .switching
        .as_ref()
        .and_then(|sw| sw.first())
        .map_or(0, |&(_, tp)| tp);
    let none = |why: &str| {
        format!(
            "// {why}
pub static {name}: Option<StartTable<'static, {t}>> = None;
"
        )
    };
    let Some(x0) = x0 else {
        return none("no start-up plan: the spec has no x0 for every subsystem");
    };
    let arena = bumpalo::Bump::new();
    let tables = p.tables_in::<f64>(&arena);
    let plan = match crate::startup::plan(tables, topology, &x0, tables.dwell_time) {
        Ok(plan) => plan,
        Err(e) => return none(&format!("no start-up plan from the spec's x0: {e}")),
    };
    let mut s = String::new();
    let w = &mut s;
    let _ = writeln!(
        w,
        "/// The start-up plan from the spec's x0 (dswmpc_codegen::startup), cost {}.",
        f.lit(plan.cost)
    );
    let _ = writeln!(
        w,
        "pub static {name}: Option<StartTable<'static, {t}>> = Some(StartTable {{"
    );
    let _ = writeln!(w, "    topology: {topology},");
    let _ = writeln!(w, "    windows: &[");
    let n = tables.horizon;
    for ((x, u), x0) in plan.x.iter().zip(&plan.u).zip(&x0) {
        let xs: Vec<f64> = x.iter().take(n).flatten().copied().collect();
        let us: Vec<f64> = u.iter().flatten().copied().collect();
        let x0: Vec<f64> = x0.iter().copied().collect();
        let _ = writeln!(
            w,
            "        StartWindow {{ x0: {}, x: {}, u: {} }},",
            f.slice(&x0),
            f.slice(&xs),
            f.slice(&us)
        );
    }
    let _ = writeln!(w, "    ],");
    let _ = writeln!(w, "}});");
    s
}

/// The capacities of the plant's nodes (the least that hold every
/// subsystem, by the kernel's own `PlantTable::capacity`), the node type a
/// target builds from them, and a compile-time check that the tables fit.
/// That check holds by construction for the generated `CAPACITY`; it is the
/// guard for a target that fixes its own capacities
/// (`const _: () = assert!(PLANT_F32.fits(MY_CAPACITY));`).
fn capacity(p: &PlantData) -> String {
    let arena = bumpalo::Bump::new();
    let c = p.tables_in::<f64>(&arena).capacity();
    format!(
        "/// The least node capacities that hold every subsystem of this plant.
pub const CAPACITY: Capacity = Capacity {{ nx: {nx}, nu: {nu}, nb: {nb}, nz: {nz}, nk: {nk}, nh: {nh} }};
/// A node of this plant (`dswmpc_kernel::node::Node` at [`CAPACITY`]).
pub type Node<'t, T> = dswmpc_kernel::node::Node<'t, T, {nx}, {nu}, {nb}, {nz}, {nk}, {nh}>;
/// The plant side of the bus for this plant (`dswmpc_kernel::coordinator`).
pub type Coordinator<'t, T> = dswmpc_kernel::coordinator::Coordinator<'t, T, {nx}, {nu}, {m}, {nk}>;
/// The frames of this plant.
pub type Frame = dswmpc_kernel::frames::Frame<{nx}, {nu}>;
/// Number of subsystems.
pub const SUBSYSTEMS: usize = {m};
const _: () = assert!(PLANT_F32.fits(CAPACITY) && PLANT_F64.fits(CAPACITY));
const _: () = assert!(PLANT_F32.subsystems.len() == SUBSYSTEMS);
",
        nx = c.nx,
        nu = c.nu,
        nb = c.nb,
        nz = c.nz,
        nk = c.nk,
        nh = c.nh,
        m = p.subsystems.len(),
    )
}

/// The whole generated file: the lowered tables of `d`, the start-up plan
/// from the spec's x0 and the capacities.
pub fn tables_rs(d: &Design, lowered: &Lowered) -> Result<String, DesignError> {
    let p = &lowered.plant;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "// Generated by dswmpc-codegen from the spec {:?}. Do not edit.",
        p.name
    );
    let _ = writeln!(
        s,
        "// Layout: dswmpc_kernel::tables. Row-major matrices; sets are {{x : H x <= h}}."
    );
    let _ = writeln!(
        s,
        "#[allow(clippy::all, clippy::excessive_precision, clippy::approx_constant)]"
    );
    let _ = writeln!(s, "pub mod generated {{");
    let _ = writeln!(s, "use dswmpc_kernel::tables::*;");
    s.push_str(&plant(p, Float::F64, View::Whole));
    s.push_str(&plant(p, Float::F32, View::Whole));
    for i in 0..p.subsystems.len() {
        s.push_str(&plant(p, Float::F32, View::Node(i)));
    }
    let nodes: Vec<String> = (0..p.subsystems.len())
        .map(|i| format!("&NODE_{i}_F32"))
        .collect();
    let _ = writeln!(
        s,
        "/// Every node's tables, by subsystem (0-based): an image that indexes this
/// with a constant links that node's table alone.
pub const NODES_F32: [&PlantTable<'static, f32>; {}] = [{}];",
        nodes.len(),
        nodes.join(", ")
    );
    s.push_str(&start(d, p, Float::F64));
    s.push_str(&start(d, p, Float::F32));
    s.push_str(&capacity(p));
    let _ = writeln!(s, "}}");
    Ok(s)
}
