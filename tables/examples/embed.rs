//! Embedding a node: the whole loop of a firmware image, on any CAN transport
//! (docs/frames.md). The node is sans-IO: frames in through `receive`, frames
//! out through the callback of `poll`, and the deadline passed in. The
//! transport here delivers one end-of-run Sync, so the loop runs once.
use core::mem::MaybeUninit;
use dswmpc_kernel::{frames::SyncFrame, Settings, SetupError};
use dswmpc_tables::{Node, NODES_F32};

/// What the firmware's driver gives the node (the board's FDCAN adapter, a
/// SocketCAN socket, a serial line).
trait Can {
    fn recv(&mut self) -> Option<(u32, [u8; 64], usize)>;
    fn send(&mut self, id: u16, data: &[u8]);
    /// The current tick's deadline has passed (the board's timer).
    fn deadline_passed(&self) -> bool;
}

fn run(can: &mut impl Can, index: usize) -> Result<(), SetupError> {
    let mut slot = MaybeUninit::uninit(); // a static in a firmware image
    let node = Node::<f32>::new_in(&mut slot, NODES_F32[index], index, Settings::default())?;
    while !node.ended() {
        while let Some((id, buf, len)) = can.recv() {
            if node.accepts(id) {
                node.receive(id, &buf[..len]);
            }
        }
        let deadline = can.deadline_passed();
        node.poll(deadline, &mut |id, data| can.send(id, data));
    }
    Ok(())
}

/// A transport that delivers the end-of-run Sync once.
struct EndOfRun(bool);

impl Can for EndOfRun {
    fn recv(&mut self) -> Option<(u32, [u8; 64], usize)> {
        let end = SyncFrame {
            flags: dswmpc_kernel::frames::SYNC_FLAG_END,
            ..SyncFrame::default()
        };
        let mut buf = [0u8; 64];
        let len = end.encode(&mut buf).ok()?;
        core::mem::replace(&mut self.0, false).then_some((0x080, buf, len))
    }
    fn send(&mut self, _id: u16, _data: &[u8]) {}
    fn deadline_passed(&self) -> bool {
        true
    }
}

pub fn main() {
    run(&mut EndOfRun(true), 0).expect("the node of subsystem 1");
    println!("node 0 ran to the end of the run");
}
