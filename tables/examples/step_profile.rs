//! Profiling aid: Example 1's closed loop (15 steps from the tables' start-up
//! plan) with f32 controllers at the firmware's capacities, repeated; prints
//! the mean time per controller step. Run under `valgrind --tool=callgrind`
//! for a per-line breakdown of the kernel step.

use dswmpc_kernel::controller::{Controller, Settings};
use dswmpc_tables::{PLANT_F32, START_F32};

type Ctl<'t> = Controller<'t, f32, 2, 1, 3, 7, 8>;

fn main() {
    let reps: usize = std::env::args().nth(1).map_or(200, |s| s.parse().unwrap());
    let warm = std::env::args().nth(2).map_or(true, |s| s != "cold");
    let plant = &PLANT_F32;
    let m = plant.subsystems.len();
    let n = plant.horizon;
    let start = START_F32.as_ref().expect("a start-up plan");
    let topology_at = |t: u32| (t / 5).min(2) as usize;
    let mut steps = 0u64;
    let mut iters = 0u64;
    let mut max_it = 0u16;
    let t0 = std::time::Instant::now();
    for _ in 0..reps {
        let settings = Settings {
            warm_start: warm,
            ..Settings::default()
        };
        let mut ctl: Vec<Ctl> = (0..m)
            .map(|i| Ctl::new(plant, i, settings).unwrap())
            .collect();
        for (i, w) in start.windows.iter().enumerate() {
            for k in 0..n {
                for c in ctl.iter_mut() {
                    c.set_reference(i, k as u32, &w.x[2 * k..2 * k + 2], &w.u[k..k + 1]);
                }
            }
        }
        let mut x: Vec<[f32; 2]> = (0..m)
            .map(|i| [start.windows[i].x0[0], start.windows[i].x0[1]])
            .collect();
        for t in 0..15u32 {
            let top = topology_at(t);
            let mut us = vec![0.0f32; m];
            let mut refs = Vec::new();
            for i in 0..m {
                let out = ctl[i].step(t, top, &x[i]);
                steps += 1;
                iters += u64::from(out.qp.iterations);
                max_it = max_it.max(out.qp.iterations);
                us[i] = out.u[0];
                refs.push((out.ref_tick, out.x_ref, out.u_ref));
            }
            for i in 0..m {
                for c in ctl.iter_mut() {
                    c.set_reference(i, refs[i].0, &refs[i].1[..2], &refs[i].2[..1]);
                }
            }
            let mut next = x.clone();
            for i in 0..m {
                let s = &plant.subsystems[i];
                let mode = &s.modes[s.mode_of_topology[top] as usize];
                for r in 0..2 {
                    let mut v = s.a[r * 2] * x[i][0] + s.a[r * 2 + 1] * x[i][1] + s.b[r] * us[i];
                    for nb in mode.neighbors {
                        v += nb.a[r * 2] * x[nb.index][0] + nb.a[r * 2 + 1] * x[nb.index][1];
                    }
                    next[i][r] = v;
                }
            }
            x = next;
        }
    }
    let dt = t0.elapsed().as_secs_f64();
    println!(
        "{steps} steps, {:.2} us per step, mean {:.2} iterations, max {max_it} (warm start {warm})",
        dt * 1e6 / steps as f64,
        iters as f64 / steps as f64
    );
}
