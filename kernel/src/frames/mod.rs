//! The frame codec of the bus, shared by the node firmware and the simulator.
//!
//! Sans-IO: a frame is a CAN id and a payload of bytes; this module turns typed
//! messages into payloads and back, and owns no clock, socket or buffer beyond
//! the caller's. The layouts are described in `docs/frames.md` (and, for the
//! paper's four 2-state, 1-input nodes, in `docs/dswmpc.dbc`).
//!
//! # Payload
//!
//! ```text
//! | body (postcard, fixed layout, little-endian) | zero padding | CRC |
//! ```
//!
//! - The body is the postcard encoding of the message struct: `u16` fields go
//!   through [`postcard::fixint::le`] (2 bytes, little-endian, never a varint),
//!   `u8` fields are one byte (postcard never varint-encodes a `u8`), `f32` fields
//!   are 4 bytes IEEE 754 little-endian, arrays are their elements back to back.
//!   There are no enums, options or lengths in a payload.
//! - A payload whose body plus a 1-byte CRC fits 8 bytes is a classic CAN
//!   payload: CRC-8/AUTOSAR, no padding (every length 0..=8 is a valid DLC).
//! - Any other payload is CAN FD: CRC-16/IBM-3740 (2 bytes, little-endian), and
//!   zero bytes between body and CRC bring the length to the next valid CAN FD
//!   length (12, 16, 20, 24, 32, 48, 64). The CRC is always the last byte(s).
//! - The CRC covers the CAN id (2 bytes, little-endian) followed by every payload
//!   byte before the CRC (body and padding).
//!
//! # Ids
//!
//! | id | message | node i |
//! |---|---|---|
//! | `0x080` | [`SyncFrame`] | (none) |
//! | `0x081` | [`RecoveryFrame`] | (none) |
//! | `0x100 + i` | [`Actuation`] | sender |
//! | `0x180 + i` | [`Measurement`] | receiver |
//! | `0x200 + i` | [`Reference`] | sender |
//! | `0x280 + i` | [`Replan`] | sender |
//! | `0x700 + i` | [`Heartbeat`] | sender |
//!
//! Node indices are `0..=0x7F` ([`MAX_NODE`]), 0-based as in the tables.
//!
//! # Dimensions
//!
//! [`Measurement`], [`Actuation`] and [`Reference`] are generic over the state
//! and input dimensions `NX`, `NU` of the subsystem the frame is about; a
//! payload's length follows from them, and every size is checked at compile time
//! ([`Measurement::LAYOUT`] and friends fail to evaluate for a frame over 64
//! bytes). A receiver that dispatches on the id uses [`Frame`], generic over
//! capacities `MX`, `MU` (the largest dimensions of the plant), and tells it each
//! sender's dimensions through [`SenderDims`] (a closure, one [`Dims`] for a
//! plant of equal subsystems, or the plant's [`PlantTable`]).
//!
//! ```
//! use dswmpc_kernel::frames::{Dims, Frame, FrameError, Reference};
//!
//! // Node 2 sends its reference (the paper's subsystems: NX = 2, NU = 1).
//! let r = Reference::<2, 1> { node: 2, tick: 9, counter: 1, x_ref: [0.5, -1.0], u_ref: [0.25] };
//! let mut buf = [0u8; 64];
//! let n = r.encode(&mut buf)?;
//! let id = r.can_id()?;
//! assert_eq!((id, n), (0x202, 20)); // CAN FD: 15 bytes of body, 3 of padding, CRC-16
//!
//! // A receiver dispatches on the id.
//! let paper = Dims { nx: 2, nu: 1 };
//! match Frame::<2, 1>::decode(id, &buf[..n], &paper)? {
//!     Frame::Reference { frame, .. } => assert_eq!(frame, r),
//!     other => panic!("{other:?}"),
//! }
//! # Ok::<(), FrameError>(())
//! ```
//!
//! A frame that does not fit 64 bytes does not compile:
//!
//! ```compile_fail
//! // 3 + 4 * 15 = 63 bytes of body, + 2 of CRC > 64.
//! let _ = dswmpc_kernel::frames::Measurement::<15>::LEN;
//! ```
//!
//! ```compile_fail
//! let _ = dswmpc_kernel::frames::Reference::<8, 7>::LEN;
//! ```
//!
//! # Receiving
//!
//! Decoding checks the id, the length, the CRC, the padding and that every float
//! is finite (in that order); [`RxState`] then checks the counter and the tick of an accepted
//! frame against the last one of the same stream (sender and kind), with the
//! receiver's time passed in.
//!
//! Nothing in this module panics on any input: no indexing or slicing that can
//! fail, no unwrap, no overflowing arithmetic (the lints below hold it to that).
#![deny(
    clippy::indexing_slicing,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::arithmetic_side_effects,
    clippy::unreachable,
    clippy::todo,
    clippy::unimplemented
)]

use core::fmt;

use crc::{Crc, CRC_16_IBM_3740, CRC_8_AUTOSAR};

/// The largest payload: CAN FD.
pub const MAX_PAYLOAD: usize = 64;
/// The largest classic CAN payload.
pub const CLASSIC_PAYLOAD: usize = 8;
/// The largest node index (the low 7 bits of a per-node id).
pub const MAX_NODE: u8 = 0x7F;

/// CAN id of [`SyncFrame`].
pub const SYNC_ID: u16 = 0x080;
/// CAN id of [`RecoveryFrame`].
pub const RECOVERY_ID: u16 = 0x081;
/// CAN id of node 0's [`Actuation`]; node i sends `0x100 + i`.
pub const ACTUATION_BASE: u16 = 0x100;
/// CAN id of node 0's [`Measurement`]; node i receives `0x180 + i`.
pub const MEASUREMENT_BASE: u16 = 0x180;
/// CAN id of node 0's [`Reference`]; node i sends `0x200 + i`.
pub const REFERENCE_BASE: u16 = 0x200;
/// CAN id of node 0's [`Replan`]; node i sends `0x280 + i`.
pub const REPLAN_BASE: u16 = 0x280;
/// CAN id of node 0's [`Heartbeat`]; node i sends `0x700 + i`.
pub const HEARTBEAT_BASE: u16 = 0x700;

/// [`SyncFrame::flags`] bit: a coordinator (the host) sends every node's
/// start-up plan at this tick, as Reference frames on the node's own id with
/// plan ticks t - N .. t - 1, before the node's first step. A node waits for
/// its plan (until the deadline) instead of starting on its own
/// (docs/frames.md, "Start-up").
pub const SYNC_FLAG_START_PLAN: u8 = 0x01;

/// [`SyncFrame::flags`] bit: the run ends; no tick follows. A node starts no
/// tick on it, stays idle and says so ([`crate::node::Node::ended`]); a host
/// node process exits (docs/frames.md, "Sync").
pub const SYNC_FLAG_END: u8 = 0x02;

/// [`SyncFrame::flags`] bit: a [`RecoveryFrame`] follows this Sync (some
/// node's Actuation or Reference of the tick before did not come). A node
/// waits for it before it steps (docs/notes.md, "Single faults").
pub const SYNC_FLAG_RECOVERY: u8 = 0x04;

/// [`SyncFrame::flags`] bit, beside [`SYNC_FLAG_RECOVERY`]: the tick before
/// was a start-plan tick, and the coordinator sends again the windows of the
/// nodes the Recovery names replaced (they did not start on the plan: a
/// frame of it was lost, or the Sync). Such a node waits for its window.
pub const SYNC_FLAG_WINDOW_AGAIN: u8 = 0x08;

/// [`SyncFrame::flags`] bit: the nodes run on a coordinated plan (one was
/// sent at an earlier tick). A node without a plan (it restarted) does not
/// start alone: it asks to rejoin in its Heartbeat, and the Recovery of the
/// next tick grants it with the windows it lost (docs/notes.md, "Single
/// faults", "A restarted node").
pub const SYNC_FLAG_RUNNING: u8 = 0x10;

/// Bytes of a [`NodeMask`]: one bit per node index 0..=[`MAX_NODE`].
pub const MASK_BYTES: usize = (MAX_NODE as usize + 1) / 8;

/// The payload lengths a CAN FD frame can have (DLC 0..=15).
pub const DLC_LENGTHS: [usize; 16] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64];

/// Bytes of a [`Measurement`] body before `x`: tick u16, counter u8.
pub(crate) const MEASUREMENT_HEAD: usize = 3;
/// Bytes of an [`Actuation`] body before `u` and `offset`: tick u16, status u8, iterations u8, counter u8.
pub(crate) const ACTUATION_HEAD: usize = 5;
/// Bytes of a [`Reference`] body before `x_ref`: tick u16, counter u8.
pub(crate) const REFERENCE_HEAD: usize = 3;
/// Bytes of a [`Replan`] body before `x`: tick u16, round u8, counter u8.
pub(crate) const REPLAN_HEAD: usize = 4;
/// Bytes of a [`SyncFrame`] body: tick u16, topology u16, flags u8, counter u8.
pub(crate) const SYNC_BODY: usize = 6;
/// Bytes of a [`RecoveryFrame`] body: tick u16, topology u16, counter u8,
/// three masks, a rejoin grant (node u8, dwell u8, topology u16, four u8
/// counters).
pub(crate) const RECOVERY_BODY: usize = 5 + 3 * MASK_BYTES + 8;
/// Bytes of a [`Heartbeat`] body: tick u16, state u8, counter u8, digest 3 x u8.
pub(crate) const HEARTBEAT_BODY: usize = 7;

pub(crate) const CRC8: Crc<u8> = Crc::<u8>::new(&CRC_8_AUTOSAR);
pub(crate) const CRC16: Crc<u16> = Crc::<u16>::new(&CRC_16_IBM_3740);

// ---------------------------------------------------------------------------
// Errors

/// Why a frame was rejected (or could not be encoded).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FrameError {
    /// The id is none of the bus's frames (this includes every id above 0x7FF).
    UnknownId,
    /// The id belongs to the bus, but to another message type than the one asked for.
    WrongId,
    /// The payload length is not this frame's length (truncated or extended).
    WrongLength,
    /// The CRC does not match the id and payload.
    BadCrc,
    /// A padding byte between body and CRC is not zero.
    NonZeroPadding,
    /// A float is NaN or infinite.
    NonFinite,
    /// A node index above [`MAX_NODE`] (encoding).
    NodeOutOfRange,
    /// The sender (or addressee) of a frame is not a node of the plant ([`SenderDims`] said none).
    UnknownNode,
    /// The sender's dimensions exceed the receiver's capacities, or do not fit a 64-byte payload.
    DimsTooLarge,
    /// postcard could not read or write the body (cannot happen for these fixed
    /// layouts once the length is checked; kept so that nothing panics).
    Codec,
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = match self {
            FrameError::UnknownId => "unknown CAN id",
            FrameError::WrongId => "CAN id of another message type",
            FrameError::WrongLength => "wrong payload length",
            FrameError::BadCrc => "CRC mismatch",
            FrameError::NonZeroPadding => "padding byte not zero",
            FrameError::NonFinite => "non-finite float",
            FrameError::NodeOutOfRange => "node index above 0x7F",
            FrameError::UnknownNode => "node not in the plant",
            FrameError::DimsTooLarge => "dimensions exceed the receiver's capacity or 64 bytes",
            FrameError::Codec => "postcard could not read or write the body",
        };
        f.write_str(s)
    }
}

impl core::error::Error for FrameError {}

// ---------------------------------------------------------------------------
// Layout

/// Which CRC protects a payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CrcKind {
    /// CRC-8/AUTOSAR (poly 0x2F, init 0xFF, xorout 0xFF), 1 byte: classic CAN payloads.
    Crc8Autosar,
    /// CRC-16/IBM-3740 (CCITT-FALSE: poly 0x1021, init 0xFFFF), 2 bytes little-endian: CAN FD payloads.
    Crc16Ibm3740,
}

impl CrcKind {
    /// Bytes of the CRC field.
    pub const fn size(self) -> usize {
        match self {
            CrcKind::Crc8Autosar => 1,
            CrcKind::Crc16Ibm3740 => 2,
        }
    }

    /// The CRC of `id` (2 bytes, little-endian) followed by `data`, as the
    /// little-endian bytes of the field (the second byte is 0 for CRC-8).
    pub fn compute(self, id: u16, data: &[u8]) -> [u8; 2] {
        match self {
            CrcKind::Crc8Autosar => {
                let mut d = CRC8.digest();
                d.update(&id.to_le_bytes());
                d.update(data);
                [d.finalize(), 0]
            }
            CrcKind::Crc16Ibm3740 => {
                let mut d = CRC16.digest();
                d.update(&id.to_le_bytes());
                d.update(data);
                d.finalize().to_le_bytes()
            }
        }
    }
}

/// Where the parts of a payload lie: `body` bytes from 0, zero padding up to
/// `len - crc.size()`, the CRC in the last `crc.size()` bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Layout {
    /// Bytes of the postcard body.
    pub body: usize,
    /// The CRC (and so classic CAN or CAN FD).
    pub crc: CrcKind,
    /// The payload length: a valid DLC length.
    pub len: usize,
}

impl Layout {
    /// The layout of a payload with a body of `body` bytes, or `None` if it does
    /// not fit 64 bytes.
    pub const fn for_body(body: usize) -> Option<Layout> {
        match body.checked_add(1) {
            Some(n) if n <= CLASSIC_PAYLOAD => {
                return Some(Layout {
                    body,
                    crc: CrcKind::Crc8Autosar,
                    len: n,
                })
            }
            _ => {}
        }
        let Some(n) = body.checked_add(2) else {
            return None;
        };
        match fd_length(n) {
            Some(len) => Some(Layout {
                body,
                crc: CrcKind::Crc16Ibm3740,
                len,
            }),
            None => None,
        }
    }

    /// [`Layout::for_body`] for the associated constants: evaluated at compile
    /// time, where a frame over 64 bytes is a compile error.
    #[allow(clippy::panic)]
    const fn fixed(body: usize) -> Layout {
        match Layout::for_body(body) {
            Some(l) => l,
            None => panic!("frame does not fit a 64-byte CAN FD payload"),
        }
    }

    /// True for a classic CAN payload (at most 8 bytes, CRC-8).
    pub const fn is_classic(&self) -> bool {
        self.len <= CLASSIC_PAYLOAD
    }

    /// Bytes of zero padding between body and CRC.
    pub const fn padding(&self) -> usize {
        self.len
            .saturating_sub(self.body)
            .saturating_sub(self.crc.size())
    }
}

/// The smallest valid CAN FD payload length of at least `n` bytes.
pub const fn fd_length(n: usize) -> Option<usize> {
    let mut k = 0;
    while k < DLC_LENGTHS.len() {
        // `k < 16` holds: the indexing cannot fail.
        #[allow(clippy::indexing_slicing)]
        let len = DLC_LENGTHS[k];
        if len >= n {
            return Some(len);
        }
        k = k.saturating_add(1);
    }
    None
}

/// `head + 4 (n1 + n2)`, saturating (a saturated length fits no frame).
pub(crate) const fn body_len(head: usize, n1: usize, n2: usize) -> usize {
    head.saturating_add(n1.saturating_add(n2).saturating_mul(4))
}

// ---------------------------------------------------------------------------
// Ids

/// The message types of the bus (not serialized: the id tells the type).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FrameKind {
    Sync,
    Recovery,
    Actuation,
    Measurement,
    Reference,
    Replan,
    Heartbeat,
}

impl FrameKind {
    /// The id of node 0's frame of this kind (the only id of [`FrameKind::Sync`]).
    pub const fn base(self) -> u16 {
        match self {
            FrameKind::Sync => SYNC_ID,
            FrameKind::Recovery => RECOVERY_ID,
            FrameKind::Actuation => ACTUATION_BASE,
            FrameKind::Measurement => MEASUREMENT_BASE,
            FrameKind::Reference => REFERENCE_BASE,
            FrameKind::Replan => REPLAN_BASE,
            FrameKind::Heartbeat => HEARTBEAT_BASE,
        }
    }

    /// The CAN id of node `node`'s frame of this kind (`node` is ignored for Sync).
    pub const fn id(self, node: u8) -> Result<u16, FrameError> {
        match self {
            FrameKind::Sync => Ok(SYNC_ID),
            FrameKind::Recovery => Ok(RECOVERY_ID),
            _ if node > MAX_NODE => Err(FrameError::NodeOutOfRange),
            // The bases are multiples of 0x80 and node <= 0x7F: `|` is `+`.
            _ => Ok(self.base() | node as u16),
        }
    }

    /// The kind and node index of a received id (node 0 for Sync and Recovery).
    pub const fn classify(id: u32) -> Result<(FrameKind, u8), FrameError> {
        let node = (id & 0x7F) as u8;
        let kind = match id {
            0x080 => FrameKind::Sync,
            0x081 => FrameKind::Recovery,
            0x100..=0x17F => FrameKind::Actuation,
            0x180..=0x1FF => FrameKind::Measurement,
            0x200..=0x27F => FrameKind::Reference,
            0x280..=0x2FF => FrameKind::Replan,
            0x700..=0x77F => FrameKind::Heartbeat,
            _ => return Err(FrameError::UnknownId),
        };
        Ok((kind, node))
    }
}

mod dispatch;
mod fields;
// the fuzz harness serves cargo-fuzz and the tests, on a host: no image has it
#[cfg(not(target_os = "none"))]
mod fuzz;
mod messages;
mod rx;
pub mod wire;

pub use dispatch::*;
pub use fields::*;
#[cfg(not(target_os = "none"))]
pub use fuzz::*;
pub use messages::*;
pub use rx::*;
