//! Profiling aid: Example 1's coordinated closed loop (the firmware
//! self-test's) with the tables' nodes at the firmware's capacities, repeated;
//! run under `valgrind --tool=callgrind` for the cost of a node poll by line.

use dswmpc_kernel::coordinator::plant_step;
use dswmpc_tables::{Coordinator, Node, CAPACITY, PLANT_F32, START_F32, SUBSYSTEMS};

const NX: usize = CAPACITY.nx;
const NU: usize = CAPACITY.nu;

type Bus = Vec<(u16, Vec<u8>)>;
/// Sees every node frame before delivery; false drops it.
type Tamper<'a> = &'a mut dyn FnMut(&mut (u16, Vec<u8>)) -> bool;

/// One tick of the loop on a broadcast bus: the coordinator's frames, the
/// start plan at t = 0, rounds of node polls until quiet, then the deadline.
/// `tamper` sees every node frame before it is delivered and may drop it (false).
fn tick(
    coord: &mut Coordinator<'static, f32>,
    nodes: &mut [Node<'static, f32>],
    t: u32,
    x: &[[f32; NX]; SUBSYSTEMS],
    tamper: Tamper<'_>,
) -> [Option<[f32; NU]>; SUBSYSTEMS] {
    let top = PLANT_F32.scheduled_topology(t);
    let mut bus: Bus = Vec::new();
    coord.begin(t as u16, top, t == 0, |i, buf| *buf = x[i], &mut |id, d| {
        bus.push((id, d.to_vec()))
    });
    if t == 0 {
        coord.send_start_table(START_F32.as_ref().unwrap(), &mut |id, d| {
            bus.push((id, d.to_vec()))
        });
    }
    let rounds = PLANT_F32.horizon + 4;
    for round in 0..rounds {
        for (id, data) in std::mem::take(&mut bus) {
            for n in nodes.iter_mut() {
                n.receive(u32::from(id), &data);
            }
            coord.receive(id, &data);
        }
        for n in nodes.iter_mut() {
            let mut out: Bus = Vec::new();
            n.poll(round + 1 == rounds, &mut |id, d| out.push((id, d.to_vec())));
            for mut f in out {
                if tamper(&mut f) {
                    bus.push(f);
                }
            }
        }
    }
    for (id, data) in bus.drain(..) {
        coord.receive(id, &data);
    }
    let reports = coord.deadline();
    core::array::from_fn(|i| reports[i].u)
}

fn nodes() -> Vec<Node<'static, f32>> {
    (0..SUBSYSTEMS)
        .map(|i| Node::new(&PLANT_F32, i, Default::default()).unwrap())
        .collect()
}

fn x0() -> [[f32; NX]; SUBSYSTEMS] {
    let start = START_F32.as_ref().unwrap();
    core::array::from_fn(|i| core::array::from_fn(|k| start.windows[i].x0[k]))
}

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
