//! Profiling aid: Example 1's coordinated closed loop (the firmware
//! self-test's) with the tables' nodes at the firmware's capacities, repeated;
//! run under `valgrind --tool=callgrind` for the cost of a node poll by line.

#[path = "../tests/support/loopback.rs"]
mod loopback;

use dswmpc_kernel::coordinator::plant_step;
use dswmpc_tables::{Coordinator, PLANT_F32, SUBSYSTEMS};
use loopback::{nodes, tick, x0, NU};

fn main() {
    let reps: usize = std::env::args().nth(1).map_or(20, |s| s.parse().unwrap());
    for _ in 0..reps {
        let mut coord = Coordinator::new(&PLANT_F32).unwrap();
        let mut nodes = nodes();
        let mut x = x0();
        for t in 0..15 {
            let u = tick(&mut coord, &mut nodes, t, &x, &mut |_| true);
            let u: [[f32; NU]; SUBSYSTEMS] = core::array::from_fn(|i| u[i].expect("every input"));
            x = plant_step(&PLANT_F32, PLANT_F32.scheduled_topology(t), &x, &u);
        }
    }
}
