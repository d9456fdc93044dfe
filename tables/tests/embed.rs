//! The embedding of the kernel's front door (`tables/examples/embed.rs`, shown
//! in `dswmpc-kernel`'s crate doc) runs: the node is built from the tables'
//! node type and ends on the end-of-run Sync.

#[path = "../examples/embed.rs"]
mod embed;

#[test]
fn the_front_door_example_runs() {
    embed::main();
}
