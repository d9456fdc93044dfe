//! Design-time benchmark: `cargo bench -p dswmpc-codegen --bench design`.
//!
//! Prints the wall time of each design step (and the total with verification) for
//! the paper's Example 3 and for generated rings of subsystems with two topology
//! modes. Figures, not assertions: the suite's tests do not time anything.

use dswmpc_codegen::design::Progress;
use std::cell::RefCell;
use std::time::{Duration, Instant};

#[derive(Default)]
struct StepTimer {
    current: RefCell<Option<(String, Instant)>>,
    steps: RefCell<Vec<(String, Duration)>>,
}

impl Progress for StepTimer {
    fn step(&self, name: &str, _: u64) {
        *self.current.borrow_mut() = Some((name.to_string(), Instant::now()));
    }
    fn tick(&self) {}
    fn done(&self) {
        if let Some((n, t)) = self.current.borrow_mut().take() {
            self.steps.borrow_mut().push((n, t.elapsed()));
        }
    }
}

fn run(label: &str, spec: dswmpc_codegen::spec::Spec) {
    let timer = StepTimer::default();
    let t0 = Instant::now();
    let result = dswmpc_codegen::design_and_verify(&spec, &timer);
    let total = t0.elapsed();
    println!(
        "{label}: {} subsystems, {} topologies",
        spec.subsystems.len(),
        spec.topologies.len()
    );
    for (name, d) in timer.steps.borrow().iter() {
        println!("  {name:45} {:8.3} s", d.as_secs_f64());
    }
    match result {
        Ok(dswmpc_codegen::Verified { checks, .. }) => println!(
            "  {:45} {:8.3} s  ({} checks passed)",
            "total (design + verification)",
            total.as_secs_f64(),
            checks.len()
        ),
        Err(e) => println!("  FAILED after {:.3} s: {e}", total.as_secs_f64()),
    }
}

fn main() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let ex3 = root.join("examples/paper/example3.toml");
    match dswmpc_codegen::spec::read_spec(&ex3) {
        Ok(s) => run("paper Example 3", s),
        Err(e) => println!("cannot read {}: {e}", ex3.display()),
    }
    for m in [16, 64] {
        let text = dswmpc_codegen::spec::generate::ring_spec(m);
        match dswmpc_codegen::spec::parse_spec(&text, &format!("ring-{m}")) {
            Ok(s) => run(&format!("ring of {m}"), s),
            Err(e) => println!("ring {m}: {e}"),
        }
    }
}
