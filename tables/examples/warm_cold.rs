//! The controller's default cold start against `Settings::warm_start` on
//! Example 1's coordinated closed loop (the firmware self-test's): active-set
//! changes per step, in all and at most, and the closed loop's SSE of each.
//! `cargo run --release -p dswmpc-tables --example warm_cold`

#[path = "../tests/support/loopback.rs"]
mod loopback;

use dswmpc_kernel::controller::Settings;
use dswmpc_kernel::coordinator::plant_step;
use dswmpc_tables::{Coordinator, PLANT_F32, SUBSYSTEMS};
use loopback::{nodes_with, tick, x0, NU};

fn main() {
    for warm in [false, true] {
        let settings = Settings {
            warm_start: warm,
            ..Settings::default()
        };
        let mut coord = Coordinator::new(&PLANT_F32).unwrap();
        let mut nodes = nodes_with(settings);
        let mut x = x0();
        let (mut total, mut most, mut steps, mut sse) = (0u32, 0u16, 0u32, 0f64);
        for t in 0..15 {
            let u = tick(&mut coord, &mut nodes, t, &x, &mut |_| true);
            for n in &nodes {
                if let Some(out) = n.last_output() {
                    total += u32::from(out.qp.iterations);
                    most = most.max(out.qp.iterations);
                    steps += 1;
                }
            }
            let u: [[f32; NU]; SUBSYSTEMS] = core::array::from_fn(|i| u[i].expect("every input"));
            for (xi, ui) in x.iter().zip(&u) {
                sse += xi.iter().map(|v| f64::from(*v).powi(2)).sum::<f64>()
                    + ui.iter().map(|v| f64::from(*v).powi(2)).sum::<f64>();
            }
            x = plant_step(&PLANT_F32, PLANT_F32.scheduled_topology(t), &x, &u);
        }
        println!(
            "{}: {steps} steps, {total} active-set changes ({:.2} per step), at most {most}; sum of squares of x and u {sse:.6}",
            if warm { "warm start" } else { "cold start" },
            f64::from(total) / f64::from(steps)
        );
    }
}
