//! The loopback bus of the Example 1 tables' nodes and coordinator, shared by
//! tests/coordinator.rs and examples/node_profile.rs.

use dswmpc_tables::{Coordinator, Node, CAPACITY, NODES_F32, PLANT_F32, START_F32, SUBSYSTEMS};

pub const NX: usize = CAPACITY.nx;
pub const NU: usize = CAPACITY.nu;

pub type Bus = Vec<(u16, Vec<u8>)>;
/// Sees every node frame before delivery; false drops it.
#[allow(dead_code)] // tests/recovery.rs runs its own loop
pub type Tamper<'a> = &'a mut dyn FnMut(&mut (u16, Vec<u8>)) -> bool;

/// One tick of the loop on a broadcast bus: the coordinator's frames, the
/// start plan at t = 0, rounds of node polls until quiet, then the deadline.
/// `tamper` sees every node frame before it is delivered and may drop it (false).
#[allow(dead_code)] // tests/recovery.rs runs its own loop
pub fn tick(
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

/// The nodes on the whole plant's tables.
#[allow(dead_code)] // used by tests/coordinator.rs and examples/node_profile.rs, not by examples/warm_cold.rs
pub fn nodes() -> Vec<Node<'static, f32>> {
    nodes_with(Default::default())
}

/// [`nodes`] with the controller's settings given.
#[allow(dead_code)] // used by examples/warm_cold.rs
pub fn nodes_with(settings: dswmpc_kernel::controller::Settings) -> Vec<Node<'static, f32>> {
    (0..SUBSYSTEMS)
        .map(|i| Node::new(&PLANT_F32, i, settings).unwrap())
        .collect()
}

/// The nodes each on its own tables (`NODES_F32[i]`), as a board's node is.
#[allow(dead_code)] // used by tests/coordinator.rs, not by the profiling example
pub fn own_table_nodes() -> Vec<Node<'static, f32>> {
    (0..SUBSYSTEMS)
        .map(|i| Node::new(NODES_F32[i], i, Default::default()).unwrap())
        .collect()
}

pub fn x0() -> [[f32; NX]; SUBSYSTEMS] {
    let start = START_F32.as_ref().unwrap();
    core::array::from_fn(|i| core::array::from_fn(|k| start.windows[i].x0[k]))
}
