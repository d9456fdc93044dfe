//! tables.rs: the design as `static` tables in the layout of
//! `dswmpc_kernel::tables`, once in f64 and once in f32. Deterministic: the same
//! design gives the same bytes (numbers printed in their shortest exact form).

use crate::design::qp::condensed;
use crate::design::Design;
use crate::error::DesignError;
use crate::poly::Polytope;
use nalgebra::DMatrix;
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
    fn slice(self, v: impl IntoIterator<Item = f64>) -> String {
        let items: Vec<String> = v.into_iter().map(|x| self.lit(x)).collect();
        format!("&[{}]", items.join(", "))
    }
    fn mat(self, m: &DMatrix<f64>) -> String {
        self.slice((0..m.nrows()).flat_map(|r| (0..m.ncols()).map(move |c| m[(r, c)])))
    }
    fn set(self, p: &Polytope) -> String {
        format!(
            "SetTable {{ rows: {}, cols: {}, h_mat: {}, h: {} }}",
            p.len(),
            p.dim(),
            self.mat(&p.hm),
            self.slice(p.h.iter().copied())
        )
    }
}

fn plant(d: &Design, f: Float) -> Result<String, DesignError> {
    let spec = &d.spec;
    let t = f.name();
    let mut s = String::new();
    let w = &mut s;
    let _ = writeln!(
        w,
        "pub static PLANT_{}: PlantTable<{t}> = PlantTable {{",
        t.to_uppercase()
    );
    let _ = writeln!(w, "    name: {:?},", spec.name);
    let _ = writeln!(w, "    horizon: {},", spec.horizon);
    let _ = writeln!(w, "    dwell_time: {},", spec.dwell_time);
    let _ = writeln!(w, "    next_known: {},", spec.next_known);
    let names: Vec<String> = spec
        .topologies
        .iter()
        .map(|t| format!("{:?}", t.name))
        .collect();
    let _ = writeln!(w, "    topologies: &[{}],", names.join(", "));
    let _ = writeln!(w, "    subsystems: &[");
    for (i, (sub, sd)) in spec.subsystems.iter().zip(&d.subsystems).enumerate() {
        let qp = condensed(&sub.a, &sub.b, &sub.q, &sub.r, &sd.p, spec.horizon, i)?;
        let _ = writeln!(w, "        SubsystemTable {{");
        let _ = writeln!(w, "            index: {i},");
        let _ = writeln!(w, "            nx: {},", sub.nx());
        let _ = writeln!(w, "            nu: {},", sub.nu());
        for (name, m) in [
            ("a", &sub.a),
            ("b", &sub.b),
            ("k", &sd.k),
            ("q", &sub.q),
            ("r", &sub.r),
            ("p", &sd.p),
        ] {
            let _ = writeln!(w, "            {name}: {},", f.mat(m));
        }
        let _ = writeln!(w, "            modes: &[");
        for m in &sd.modes {
            let _ = writeln!(w, "                ModeTable {{");
            let _ = writeln!(w, "                    name: {:?},", m.name);
            let tops: Vec<String> = m.topologies.iter().map(|t| t.to_string()).collect();
            let _ = writeln!(w, "                    topologies: &[{}],", tops.join(", "));
            let _ = writeln!(w, "                    neighbors: &[");
            for &j in &m.active {
                let c = spec.coupling(i, j);
                let zero_a = DMatrix::zeros(sub.nx(), spec.subsystems[j].nx());
                let zero_b = DMatrix::zeros(sub.nx(), spec.subsystems[j].nu());
                let _ = writeln!(
                    w,
                    "                        NeighborTable {{ index: {j}, nx: {}, nu: {}, a: {}, b: {} }},",
                    spec.subsystems[j].nx(),
                    spec.subsystems[j].nu(),
                    f.mat(c.map(|c| &c.a).unwrap_or(&zero_a)),
                    f.mat(c.map(|c| &c.b).unwrap_or(&zero_b)),
                );
            }
            let _ = writeln!(w, "                    ],");
            for (name, p) in [
                ("z", &m.z),
                ("de", &m.de),
                ("du", &m.du),
                ("xhat", &m.xhat),
                ("uhat", &m.uhat),
                ("t", &m.t),
            ] {
                let _ = writeln!(w, "                    {name}: {},", f.set(p));
            }
            let _ = writeln!(w, "                }},");
        }
        let _ = writeln!(w, "            ],");
        let mot: Vec<String> = sd.mode_of_topology.iter().map(|k| k.to_string()).collect();
        let _ = writeln!(w, "            mode_of_topology: &[{}],", mot.join(", "));
        let tr: Vec<String> = sd
            .transitions
            .iter()
            .map(|(a, b)| format!("({a}, {b})"))
            .collect();
        let _ = writeln!(w, "            transitions: &[{}],", tr.join(", "));
        let pn: Vec<String> = spec.possible_neighbors[i]
            .iter()
            .map(|j| j.to_string())
            .collect();
        let _ = writeln!(w, "            potential_neighbors: &[{}],", pn.join(", "));
        let _ = writeln!(w, "            nz: {},", qp.nz);
        let pred = qp
            .prediction
            .iter()
            .flat_map(|m| (0..m.nrows()).flat_map(move |r| (0..m.ncols()).map(move |c| m[(r, c)])));
        let _ = writeln!(w, "            prediction: {},", f.slice(pred));
        let _ = writeln!(w, "            hessian: {},", f.mat(&qp.hessian));
        let _ = writeln!(w, "            hessian_chol: {},", f.mat(&qp.chol));
        let _ = writeln!(w, "        }},");
    }
    let _ = writeln!(w, "    ],");
    let _ = writeln!(w, "}};");
    Ok(s)
}

/// The whole generated file.
pub fn tables_rs(d: &Design) -> Result<String, DesignError> {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "// Generated by dswmpc-codegen from the spec {:?}. Do not edit.",
        d.spec.name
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
    s.push_str(&plant(d, Float::F64)?);
    s.push_str(&plant(d, Float::F32)?);
    let _ = writeln!(s, "}}");
    Ok(s)
}
