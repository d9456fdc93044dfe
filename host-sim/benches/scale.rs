//! Scale benchmark: `cargo bench -p dswmpc-sim --bench scale` (or
//! `scripts/bench-scale.sh`). Generated rings of M subsystems with two
//! switching neighbour sets (`dswmpc_codegen::spec::generate::ring_spec`),
//! M = 4, 16, 64, 256 (override with `SCALE_SIZES=4,16`), each designed and
//! verified, started on the coordinated plan, then run in closed loop for
//! `SCALE_STEPS` (default 40) steps from `SCALE_X0` (default 4) times the ring
//! spec's x0, with a seeded random admissible switching
//! signal, on 1 and on 2 threads (`dswmpc_sim::scale`). For M <= 64 also the
//! same loop with every node behind the frame codec on the in-process bus
//! (one thread), to show what the bus costs. Prints figures; asserts nothing
//! about time.

use dswmpc_codegen::spec::generate::ring_spec;
use dswmpc_codegen::spec::parse_spec;
use dswmpc_sim::bus::InProcessBus;
use dswmpc_sim::plant::Plant;
use dswmpc_sim::signal::Signal;
use nalgebra::DVector;
use std::time::Instant;

fn sizes() -> Vec<usize> {
    std::env::var("SCALE_SIZES")
        .ok()
        .map(|s| s.split(',').filter_map(|v| v.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![4, 16, 64, 256])
}

fn main() {
    let steps: usize = std::env::var("SCALE_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(40);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    // the ring spec's x0 (up to 0.15 of the unit bounds) times this: 4 makes
    // the constraints active in the first steps
    let x0_scale: f64 = std::env::var("SCALE_X0")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(4.0);
    println!(
        "scale benchmark: rings of M subsystems, {steps} steps, x0 = {x0_scale} x the ring's, f32 kernels, {cores} cores"
    );
    let mut rows = Vec::new();
    for m in sizes() {
        let name = format!("ring-{m}");
        let spec = match parse_spec(&ring_spec(m), &name) {
            Ok(s) => s,
            Err(e) => {
                println!("{name}: {e}");
                continue;
            }
        };
        let t = Instant::now();
        let v = match dswmpc_codegen::design_and_verify(&spec, &dswmpc_codegen::Bars::new()) {
            Ok(v) => v,
            Err(e) => {
                println!("{name}: design failed: {e}");
                continue;
            }
        };
        let design_s = t.elapsed().as_secs_f64();
        let arena = bumpalo::Bump::new();
        let tables = v.lowered.plant.tables_in::<f32>(&arena);
        let plant = Plant::new(&spec);
        let x0: Vec<DVector<f64>> = spec
            .subsystems
            .iter()
            .map(|s| s.x0.clone().unwrap_or_else(|| DVector::zeros(s.nx())) * x0_scale)
            .collect();
        let signal = Signal::random_with(&spec, steps, 1, Some(0), 0.5);
        let t = Instant::now();
        let start =
            match dswmpc_codegen::startup::plan(tables, signal.at(0), &x0, tables.dwell_time) {
                Ok(p) => p,
                Err(e) => {
                    println!("{name}: start-up plan: {e}");
                    continue;
                }
            };
        let plan_s = t.elapsed().as_secs_f64();
        let mut runs = Vec::new();
        for threads in [1, 2] {
            // the ring's exact sizes: 2 states, 1 input, 2 neighbours, nz = 2 + 5, window 8
            match dswmpc_sim::scale::run::<f32, 2, 1, 2, 7, 8>(
                tables, &plant, &signal, &x0, &start, threads,
            ) {
                Ok(r) => runs.push(r),
                Err(e) => println!("{name}: {e}"),
            }
        }
        // the same loop behind the frame codec on the in-process bus (node ids
        // are 7 bits: at most 128 nodes on one bus)
        let bus_rate = (m <= 64).then(|| {
            let mut bus = InProcessBus::new();
            let t = Instant::now();
            dswmpc_sim::sim::run_nodes(
                "dswmpc",
                dswmpc_sim::sim::LoopSetup {
                    tables,
                    plant: &plant,
                    signal: &signal,
                    x0: &x0,
                    start: Some(&start),
                },
                &mut bus,
                None,
            )
            .map(|_| steps as f64 / t.elapsed().as_secs_f64())
        });
        rows.push((m, design_s, plan_s, runs, bus_rate));
    }
    println!();
    println!("| M | design + verify (s) | start plan (ms) | steps/s, 1 thread | steps/s, 2 threads | speed-up | wall ns per subsystem-step (2 threads) | kernel ns per subsystem-step | steps/s over the bus (1 thread) | violations | fallbacks | max iter. | final norm |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (m, design_s, plan_s, runs, bus) in rows {
        let (Some(one), Some(two)) = (runs.first(), runs.get(1)) else {
            continue;
        };
        let bus = match bus {
            Some(Ok(r)) => format!("{r:.0}"),
            Some(Err(e)) => format!("error: {e}"),
            None => "- (over 128 nodes)".into(),
        };
        println!(
            "| {m} | {design_s:.1} | {:.1} | {:.0} | {:.0} | {:.2} | {:.0} | {:.0} | {bus} | {} | {} | {} | {:.1e} |",
            plan_s * 1e3,
            one.steps_per_second,
            two.steps_per_second,
            two.steps_per_second / one.steps_per_second,
            two.ns_per_subsystem_step,
            one.kernel_ns_per_subsystem_step,
            one.violations + two.violations,
            one.fallbacks + two.fallbacks,
            one.max_iterations.max(two.max_iterations),
            two.final_norm
        );
    }
}
