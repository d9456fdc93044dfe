//! The host's capacities: the const parameters of every kernel controller,
//! node and coordinator a host tool builds, so that one monomorphized type
//! serves every plant up to them.

use dswmpc_kernel::controller::Controller;
use dswmpc_kernel::node::Node;
use dswmpc_kernel::tables::Capacity;

/// The capacities of the host's controllers and nodes: the controller that
/// samples the design's iteration bound and the simulator's nodes. Large,
/// so that any plant a host tool designs fits; the design refuses a plant
/// that does not fit, naming the subsystem and the capacity.
pub const HOST_CAPACITY: Capacity = Capacity {
    nx: 6,
    nu: 3,
    nb: 12,
    nz: 48,
    nk: 24,
    // a re-plan's sources can be the whole plant
    nh: HOST_SUBSYSTEMS,
};

/// A kernel controller at [`HOST_CAPACITY`].
pub type HostController<'t, T> = Controller<
    't,
    T,
    { HOST_CAPACITY.nx },
    { HOST_CAPACITY.nu },
    { HOST_CAPACITY.nb },
    { HOST_CAPACITY.nz },
    { HOST_CAPACITY.nk },
>;

/// A kernel node at [`HOST_CAPACITY`].
pub type HostNode<'t, T> = Node<
    't,
    T,
    { HOST_CAPACITY.nx },
    { HOST_CAPACITY.nu },
    { HOST_CAPACITY.nb },
    { HOST_CAPACITY.nz },
    { HOST_CAPACITY.nk },
    { HOST_CAPACITY.nh },
>;

/// The most subsystems a host tool runs: every node id of the frame format
/// (`dswmpc_kernel::frames::MAX_NODE` + 1).
pub const HOST_SUBSYSTEMS: usize = dswmpc_kernel::frames::MAX_NODE as usize + 1;

/// The plant side of the bus at [`HOST_CAPACITY`], for [`HOST_SUBSYSTEMS`].
pub type HostCoordinator<'t, T> = dswmpc_kernel::coordinator::Coordinator<
    't,
    T,
    { HOST_CAPACITY.nx },
    { HOST_CAPACITY.nu },
    HOST_SUBSYSTEMS,
    { HOST_CAPACITY.nk },
>;
