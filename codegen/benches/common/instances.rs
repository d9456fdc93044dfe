//! QP instances of the kernel (Eq. 35) on the paper's examples, drawn by
//! `dswmpc_codegen::lower::sample::Sampler` as the parity test draws them.
//!
//! Each instance keeps the f64 and f32 controllers just before their step (to
//! replay `Controller::step`) and just after it (for `Controller::last_qp`).

use dswmpc_codegen::design::{Design, NoProgress};
use dswmpc_codegen::lower::sample::Sampler;
use dswmpc_kernel::controller::Controller;
use dswmpc_kernel::tables::PlantTable;

/// Capacities of the paper's examples: nx = 2, nu = 1, three potential
/// neighbours, nz = nx + N nu = 7 (N = 5), reference windows of 8.
pub const NZ: usize = 7;
pub type C64<'t> = Controller<'t, f64, 2, 1, 3, NZ, 8>;
pub type C32<'t> = Controller<'t, f32, 2, 1, 3, NZ, 8>;

/// The tables of one example in both precisions (in an arena of the
/// caller's), and its design.
pub struct Example<'a> {
    pub name: &'static str,
    pub p64: &'a PlantTable<'a, f64>,
    pub p32: &'a PlantTable<'a, f32>,
    pub design: Design,
}

impl<'a> Example<'a> {
    /// Design (and verify) `examples/paper/<name>` and lay out its run-time
    /// tables in `arena`.
    pub fn load(name: &'static str, arena: &'a bumpalo::Bump) -> Example<'a> {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../examples/paper")
            .join(name);
        let spec = dswmpc_codegen::spec::read_spec(&path)
            .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        let v = dswmpc_codegen::design_and_verify(&spec, &NoProgress)
            .unwrap_or_else(|e| panic!("{name}: design failed: {e}"));
        Example {
            name,
            p64: v.lowered.plant.tables_in::<f64>(arena),
            p32: v.lowered.plant.tables_in::<f32>(arena),
            design: v.design,
        }
    }
}

/// One drawn instance: the controllers before the step and after it.
pub struct Instance<'a> {
    /// Index of the example in the list given to [`generate`].
    pub example: usize,
    pub subsystem: usize,
    pub topology: usize,
    /// The measured state.
    pub x: [f64; 2],
    pub before64: C64<'a>,
    pub before32: C32<'a>,
    pub after64: C64<'a>,
    pub after32: C32<'a>,
}

impl<'a> Instance<'a> {
    /// Replay the f64 step on a fresh copy of `before64`.
    pub fn step64(&self, c: &mut C64<'a>) {
        let _ = std::hint::black_box(c.step(0, self.topology, &self.x));
    }
    /// Replay the f32 step on a fresh copy of `before32`.
    pub fn step32(&self, c: &mut C32<'a>) {
        let x = [self.x[0] as f32, self.x[1] as f32];
        let _ = std::hint::black_box(c.step(0, self.topology, &x));
    }
}

/// Draw `count` instances of example number `example` with the given seed, from
/// `lower::sample::Sampler` (the distribution of the parity test and of the
/// iteration bound). Instances whose step solved no QP are skipped.
pub fn generate<'a>(
    ex: &Example<'a>,
    example: usize,
    count: usize,
    seed: u64,
) -> Vec<Instance<'a>> {
    let (p64, p32) = (ex.p64, ex.p32);
    let mut sampler = Sampler::new(&ex.design, seed);
    let mut out = Vec::with_capacity(count);
    for inst in 0..count {
        let i = sampler.below(p64.subsystems.len());
        let draw = sampler.draw(p64, i, inst);
        let mut c64: C64 = draw.controller(p64, None).expect("f64 controller");
        let mut c32: C32 = draw.controller(p32, None).expect("f32 controller");
        let x = [draw.x[0], draw.x[1]];
        let (before64, before32) = (c64.clone(), c32.clone());
        let _ = c64.step(0, draw.topology, &x);
        let _ = c32.step(0, draw.topology, &[x[0] as f32, x[1] as f32]);
        if c64.last_qp().is_none() || c32.last_qp().is_none() {
            continue;
        }
        out.push(Instance {
            example,
            subsystem: i,
            topology: draw.topology,
            x,
            before64,
            before32,
            after64: c64,
            after32: c32,
        });
    }
    out
}
