//! The bus between the plant and the nodes, behind one interface so the
//! in-process bus of `cargo run` and a SocketCAN bus are interchangeable.
//!
//! The in-process bus carries the same frames, ids and ordering as CAN: every
//! frame is broadcast to every attached station, and the frames sent in one
//! round are delivered in arbitration order (lower id first; frames of equal id
//! in the order sent, as one sender's queue would).

use std::io::Write;

/// A CAN (FD) frame: an 11-bit id and up to 64 payload bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CanFrame {
    pub id: u32,
    pub data: Vec<u8>,
}

/// A broadcast bus.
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
    log: Option<Box<dyn Write>>,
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
    pub fn with_log(mut self, w: Box<dyn Write>) -> Self {
        self.log = Some(w);
        self
    }
}

/// One `candump -L` line: `(seconds.micros) iface id#data`, with `##<flags>`
/// for CAN FD frames (payload over 8 bytes).
pub fn candump_line(time_us: u64, iface: &str, f: &CanFrame) -> String {
    let data: String = f.data.iter().map(|b| format!("{b:02X}")).collect();
    let sep = if f.data.len() > 8 { "##0" } else { "#" };
    format!(
        "({}.{:06}) {iface} {:03X}{sep}{data}",
        time_us / 1_000_000,
        time_us % 1_000_000,
        f.id
    )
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
