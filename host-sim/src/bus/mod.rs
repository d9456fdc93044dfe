//! The bus between the plant and the nodes.
//!
//! Two interfaces, for two kinds of run:
//! - [`Bus`]: the simulator's synchronous bus, delivered in rounds
//!   ([`InProcessBus`], the default of `dswmpc-sim run`): every frame is
//!   broadcast to every station, and the frames sent in one round are
//!   delivered in arbitration order (lower id first; frames of equal id in the
//!   order sent, as one sender's queue would).
//! - [`Transport`]: a real bus in real time, one station per process
//!   (`dswmpc-sim node`, `dswmpc-sim plant`): SocketCAN ([`socketcan`], CAN FD
//!   sockets) or python-can's UDP multicast ([`udp`]), chosen by a
//!   [`BusSpec`] (`--bus`).
//!
//! A serial CAN link ([`slcan`]) joins an emulated firmware node to a real
//! bus (`dswmpc-sim pil`).
//!
//! Both carry the same [`CanFrame`]s: an 11-bit id and the payload the kernel's
//! codec wrote (`kernel::frames`; payloads over 8 bytes are CAN FD frames, sent
//! with bit-rate switch).

use std::io::Write;

pub mod candump;
#[cfg(target_os = "linux")]
mod queue;
pub mod slcan;
#[cfg(target_os = "linux")]
pub mod socketcan;
mod transport;
pub mod udp;

pub use candump::candump_line;
pub use transport::{BusSpec, Received, Transport, TransportStats};

/// Open the bus of `spec` for one station. It lives here, beside the
/// modules of the transports, so that `transport.rs` (the trait and the
/// spec) imports neither of them.
pub fn open(spec: &BusSpec, queue: Queue) -> std::io::Result<Box<dyn Transport>> {
    use std::io::{Error, ErrorKind};
    match spec {
        BusSpec::InProcess => Err(Error::new(
            ErrorKind::Unsupported,
            "the in-process bus has no stations in other processes: choose socketcan:IFACE or udp-multicast",
        )),
        BusSpec::UdpMulticast { group, port } => {
            Ok(Box::new(udp::UdpMulticast::open(*group, *port, queue)?))
        }
        #[cfg(target_os = "linux")]
        BusSpec::SocketCan { iface } => Ok(Box::new(socketcan::SocketCan::open(iface, queue)?)),
        #[cfg(not(target_os = "linux"))]
        BusSpec::SocketCan { .. } => Err(Error::new(
            ErrorKind::Unsupported,
            "SocketCAN exists only on Linux",
        )),
    }
}

/// How deep a station's receive queue in the kernel is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Queue {
    /// Deep enough for many ticks of frames (4 MiB): a host station that is
    /// not scheduled for a while (a loaded machine, an emulated VM) loses
    /// nothing, and passes over what is out of date by its tick.
    Deep,
    /// The kernel's default size: for a station behind a slower link (the
    /// processor-in-the-loop bridge, whose serial line carries a tick's
    /// frames in about a tick), which should lose what it cannot pass on in
    /// time, as a CAN controller's receive FIFO would, rather than queue
    /// seconds of old frames for the image.
    Kernel,
}

/// A CAN (FD) frame: an 11-bit id and up to 64 payload bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CanFrame {
    pub id: u32,
    pub data: Vec<u8>,
}

impl CanFrame {
    /// A CAN FD frame (a payload over the 8 bytes of classic CAN).
    pub fn is_fd(&self) -> bool {
        self.data.len() > 8
    }
}

/// The simulator's broadcast bus, delivered in rounds.
pub trait Bus {
    /// Queue a frame for transmission.
    fn send(&mut self, frame: CanFrame);
    /// The frames on the bus since the last call, in the order stations
    /// receive them.
    fn deliver(&mut self) -> Vec<CanFrame>;
}

/// The in-process bus, with an optional candump log (`candump -L` format).
#[derive(Default)]
pub struct InProcessBus {
    pending: Vec<CanFrame>,
    log: Option<Box<dyn Write + Send>>,
    /// Simulated time of the log lines, in microseconds.
    pub time_us: u64,
    pub frames: u64,
    pub bytes: u64,
}

impl InProcessBus {
    pub fn new() -> Self {
        Self::default()
    }

    /// Write every delivered frame to `w` as `candump -L` lines on `vcan0`.
    pub fn with_log(mut self, w: Box<dyn Write + Send>) -> Self {
        self.log = Some(w);
        self
    }
}

impl Bus for InProcessBus {
    fn send(&mut self, frame: CanFrame) {
        self.pending.push(frame);
    }

    fn deliver(&mut self) -> Vec<CanFrame> {
        let mut out = std::mem::take(&mut self.pending);
        out.sort_by_key(|f| f.id); // stable: equal ids keep their order
        self.frames += out.len() as u64;
        self.bytes += out.iter().map(|f| f.data.len() as u64).sum::<u64>();
        if let Some(w) = self.log.as_mut() {
            for f in &out {
                let _ = writeln!(w, "{}", candump_line(self.time_us, "vcan0", f));
                self.time_us += 1;
            }
        }
        out
    }
}
