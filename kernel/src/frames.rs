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
use serde::{Deserialize, Serialize};

use crate::tables::PlantTable;

/// The largest payload: CAN FD.
pub const MAX_PAYLOAD: usize = 64;
/// The largest classic CAN payload.
pub const CLASSIC_PAYLOAD: usize = 8;
/// The largest node index (the low 7 bits of a per-node id).
pub const MAX_NODE: u8 = 0x7F;

/// CAN id of [`SyncFrame`].
pub const SYNC_ID: u16 = 0x080;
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

/// The payload lengths a CAN FD frame can have (DLC 0..=15).
pub const DLC_LENGTHS: [usize; 16] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64];

/// Bytes of a [`Measurement`] body before `x`: tick u16, counter u8.
const MEASUREMENT_HEAD: usize = 3;
/// Bytes of an [`Actuation`] body before `u`: tick u16, status u8, iterations u8, counter u8.
const ACTUATION_HEAD: usize = 5;
/// Bytes of a [`Reference`] body before `x_ref`: tick u16, counter u8.
const REFERENCE_HEAD: usize = 3;
/// Bytes of a [`Replan`] body before `x`: tick u16, round u8, counter u8.
const REPLAN_HEAD: usize = 4;
/// Bytes of a [`SyncFrame`] body: tick u16, topology u16, flags u8, counter u8.
const SYNC_BODY: usize = 6;
/// Bytes of a [`Heartbeat`] body: tick u16, state u8, counter u8.
const HEARTBEAT_BODY: usize = 4;

const CRC8: Crc<u8> = Crc::<u8>::new(&CRC_8_AUTOSAR);
const CRC16: Crc<u16> = Crc::<u16>::new(&CRC_16_IBM_3740);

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
const fn body_len(head: usize, n1: usize, n2: usize) -> usize {
    head.saturating_add(n1.saturating_add(n2).saturating_mul(4))
}

// ---------------------------------------------------------------------------
// Ids

/// The message types of the bus (not serialized: the id tells the type).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FrameKind {
    Sync,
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
            _ if node > MAX_NODE => Err(FrameError::NodeOutOfRange),
            // The bases are multiples of 0x80 and node <= 0x7F: `|` is `+`.
            _ => Ok(self.base() | node as u16),
        }
    }

    /// The kind and node index of a received id (node 0 for Sync).
    pub const fn classify(id: u32) -> Result<(FrameKind, u8), FrameError> {
        let node = (id & 0x7F) as u8;
        let kind = match id {
            0x080 => FrameKind::Sync,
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

// ---------------------------------------------------------------------------
// Messages

/// Sync (plant or host -> all, id 0x080): starts tick `tick` in topology `topology`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct SyncFrame {
    /// The tick (sampling instant t) that starts now; wraps at 2^16.
    #[serde(with = "postcard::fixint::le")]
    pub tick: u16,
    /// Index into `PlantTable::topologies` of the topology in force at this tick.
    #[serde(with = "postcard::fixint::le")]
    pub topology: u16,
    /// Loop flags, a bit field (the sender defines the bits; 0 if none).
    pub flags: u8,
    /// Frame counter of this stream (wraps at 256).
    pub counter: u8,
}

/// Measurement (plant -> node `node`, id 0x180 + node): the state x_i(t).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Measurement<const NX: usize> {
    /// The node the measurement is for (from the id, not in the payload).
    #[serde(skip)]
    pub node: u8,
    /// The tick the state was measured at.
    #[serde(with = "postcard::fixint::le")]
    pub tick: u16,
    pub counter: u8,
    /// x_i(t).
    #[serde(with = "f32_array")]
    pub x: [f32; NX],
}

/// Actuation (node `node` -> plant, id 0x100 + node): the input u_i(t).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Actuation<const NU: usize> {
    /// The sending node (from the id, not in the payload).
    #[serde(skip)]
    pub node: u8,
    /// The tick of the measurement this input answers (an echo).
    #[serde(with = "postcard::fixint::le")]
    pub tick: u16,
    /// Status of the controller step (the controller defines the codes).
    pub status: u8,
    /// Iterations the QP solver took (saturating at 255).
    pub iterations: u8,
    pub counter: u8,
    /// u_i(t).
    #[serde(with = "f32_array")]
    pub u: [f32; NU],
}

/// Reference (node `node` -> neighbours, id 0x200 + node): the newest samples
/// of its reference trajectories, x~_i(t+N) and u~_i(t+N).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Reference<const NX: usize, const NU: usize> {
    /// The sending node (from the id, not in the payload).
    #[serde(skip)]
    pub node: u8,
    /// The tick t of the plan the samples come from.
    #[serde(with = "postcard::fixint::le")]
    pub tick: u16,
    pub counter: u8,
    /// x~_i(t+N).
    #[serde(with = "f32_array")]
    pub x_ref: [f32; NX],
    /// u~_i(t+N).
    #[serde(with = "f32_array")]
    pub u_ref: [f32; NU],
}

/// Re-plan (node `node` -> neighbours, id 0x280 + node): one round of the
/// re-plan at a topology switch (docs/frames.md, "Re-plan at a switch").
///
/// At the first tick tau of a new topology every node computes y_i(l), the
/// coupled terminal-law trajectory of the new topology from its nominal state
/// y_i(0) = x^_i(1|tau-1), one sample per round: round l + 1 needs the
/// neighbours' round l. The samples become x~_i(tau + l), u~_i(tau + l).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Replan<const NX: usize, const NU: usize> {
    /// The sending node (from the id, not in the payload).
    #[serde(skip)]
    pub node: u8,
    /// The switch tick tau.
    #[serde(with = "postcard::fixint::le")]
    pub tick: u16,
    /// The round l (0..N-1): the sample is for tick tau + l.
    pub round: u8,
    pub counter: u8,
    /// y_i(l).
    #[serde(with = "f32_array")]
    pub x: [f32; NX],
    /// K_i y_i(l).
    #[serde(with = "f32_array")]
    pub u: [f32; NU],
}

/// Heartbeat (node `node` -> all, id 0x700 + node).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct Heartbeat {
    /// The sending node (from the id, not in the payload).
    #[serde(skip)]
    pub node: u8,
    /// The sender's latest tick.
    #[serde(with = "postcard::fixint::le")]
    pub tick: u16,
    /// The sender's state (the node defines the codes).
    pub state: u8,
    pub counter: u8,
}

/// `[f32; N]` as a postcard tuple (N floats back to back, no length) for any N.
mod f32_array {
    use core::fmt;
    use core::marker::PhantomData;

    use serde::de::{Error, SeqAccess, Visitor};
    use serde::ser::SerializeTuple;
    use serde::{Deserializer, Serializer};

    pub fn serialize<S: Serializer, const N: usize>(v: &[f32; N], s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(N)?;
        for x in v {
            t.serialize_element(x)?;
        }
        t.end()
    }

    struct ArrayVisitor<const N: usize>(PhantomData<[f32; N]>);

    impl<'de, const N: usize> Visitor<'de> for ArrayVisitor<N> {
        type Value = [f32; N];

        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            write!(f, "{N} f32")
        }

        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<[f32; N], A::Error> {
            let mut out = [0.0f32; N];
            for (k, slot) in out.iter_mut().enumerate() {
                *slot = seq
                    .next_element()?
                    .ok_or_else(|| A::Error::invalid_length(k, &self))?;
            }
            Ok(out)
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>, const N: usize>(
        d: D,
    ) -> Result<[f32; N], D::Error> {
        d.deserialize_tuple(N, ArrayVisitor::<N>(PhantomData))
    }
}

// ---------------------------------------------------------------------------
// The generic codec

/// What the generic encoder and decoder need of a message type.
trait Wire: Serialize + for<'de> Deserialize<'de> {
    const KIND: FrameKind;
    const LAYOUT: Layout;
    fn node(&self) -> u8;
    fn set_node(&mut self, node: u8);
    fn finite(&self) -> bool;
}

fn all_finite(v: &[f32]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Copy `src` into `dst` (equal lengths here; `copy_from_slice` would keep a
/// length-mismatch panic where the optimizer does not inline it).
fn copy(dst: &mut [u8], src: &[u8]) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d = *s;
    }
}

/// Zero `buf[layout.body..]`, then write the CRC of `id` and `buf[..len - crc]` at the end.
fn seal(id: u16, buf: &mut [u8; MAX_PAYLOAD], layout: Layout) -> Result<usize, FrameError> {
    let crc_at = layout
        .len
        .checked_sub(layout.crc.size())
        .ok_or(FrameError::Codec)?;
    buf.get_mut(layout.body..).ok_or(FrameError::Codec)?.fill(0);
    let (data, rest) = buf.split_at_mut_checked(crc_at).ok_or(FrameError::Codec)?;
    let crc = layout.crc.compute(id, data);
    let n = layout.crc.size();
    copy(
        rest.get_mut(..n).ok_or(FrameError::Codec)?,
        crc.get(..n).ok_or(FrameError::Codec)?,
    );
    Ok(layout.len)
}

/// Check length, CRC and padding of a payload; the body on success.
fn unseal(id: u16, bytes: &[u8], layout: Layout) -> Result<&[u8], FrameError> {
    if bytes.len() != layout.len {
        return Err(FrameError::WrongLength);
    }
    let crc_at = layout
        .len
        .checked_sub(layout.crc.size())
        .ok_or(FrameError::Codec)?;
    let (data, crc) = bytes.split_at_checked(crc_at).ok_or(FrameError::Codec)?;
    let expected = layout.crc.compute(id, data);
    if Some(crc) != expected.get(..layout.crc.size()) {
        return Err(FrameError::BadCrc);
    }
    let (body, padding) = data
        .split_at_checked(layout.body)
        .ok_or(FrameError::Codec)?;
    if padding.iter().any(|&b| b != 0) {
        return Err(FrameError::NonZeroPadding);
    }
    Ok(body)
}

/// postcard-decode a body that must be consumed exactly.
fn from_body<T: for<'de> Deserialize<'de>>(body: &[u8]) -> Result<T, FrameError> {
    match postcard::take_from_bytes::<T>(body) {
        Ok((v, [])) => Ok(v),
        _ => Err(FrameError::Codec),
    }
}

/// postcard-encode into `buf`; the body length.
fn to_body<T: Serialize>(v: &T, buf: &mut [u8; MAX_PAYLOAD]) -> Result<usize, FrameError> {
    postcard::to_slice(v, buf.as_mut_slice())
        .map(|s| s.len())
        .map_err(|_| FrameError::Codec)
}

fn encode_wire<T: Wire>(frame: &T, buf: &mut [u8; MAX_PAYLOAD]) -> Result<usize, FrameError> {
    let layout = T::LAYOUT;
    let id = T::KIND.id(frame.node())?;
    if !frame.finite() {
        return Err(FrameError::NonFinite);
    }
    if to_body(frame, buf)? != layout.body {
        return Err(FrameError::Codec);
    }
    seal(id, buf, layout)
}

fn decode_wire<T: Wire>(id: u32, bytes: &[u8]) -> Result<T, FrameError> {
    let (kind, node) = FrameKind::classify(id)?;
    if kind != T::KIND {
        return Err(FrameError::WrongId);
    }
    let id16 = kind.id(node)?;
    let body = unseal(id16, bytes, T::LAYOUT)?;
    let mut frame: T = from_body(body)?;
    frame.set_node(node);
    if !frame.finite() {
        return Err(FrameError::NonFinite);
    }
    Ok(frame)
}

macro_rules! inherent_codec {
    () => {
        /// The CAN id of this frame ([`FrameError::NodeOutOfRange`] for a node above 0x7F).
        pub fn can_id(&self) -> Result<u16, FrameError> {
            <Self as Wire>::KIND.id(<Self as Wire>::node(self))
        }

        /// Encode the payload into `buf`; its length ([`Self::LEN`]). Bytes of
        /// `buf` past the payload are zeroed. Rejects a node above 0x7F and
        /// non-finite floats.
        pub fn encode(&self, buf: &mut [u8; MAX_PAYLOAD]) -> Result<usize, FrameError> {
            encode_wire(self, buf)
        }

        /// Decode a payload received with CAN id `id` (checks id, length, CRC,
        /// padding, finite floats). Never panics.
        pub fn decode(id: impl Into<u32>, bytes: &[u8]) -> Result<Self, FrameError> {
            decode_wire(id.into(), bytes)
        }
    };
}

impl SyncFrame {
    /// Where body, padding and CRC lie (classic CAN).
    pub const LAYOUT: Layout = Layout::fixed(SYNC_BODY);
    /// Payload length.
    pub const LEN: usize = Self::LAYOUT.len;
    inherent_codec!();
}

impl Heartbeat {
    /// Where body, padding and CRC lie (classic CAN).
    pub const LAYOUT: Layout = Layout::fixed(HEARTBEAT_BODY);
    /// Payload length.
    pub const LEN: usize = Self::LAYOUT.len;
    inherent_codec!();
}

impl<const NX: usize> Measurement<NX> {
    /// Where body, padding and CRC lie; a compile error if over 64 bytes (NX > 14).
    pub const LAYOUT: Layout = Layout::fixed(body_len(MEASUREMENT_HEAD, NX, 0));
    /// Payload length.
    pub const LEN: usize = Self::LAYOUT.len;
    inherent_codec!();
}

impl<const NU: usize> Actuation<NU> {
    /// Where body, padding and CRC lie; a compile error if over 64 bytes (NU > 14).
    pub const LAYOUT: Layout = Layout::fixed(body_len(ACTUATION_HEAD, NU, 0));
    /// Payload length.
    pub const LEN: usize = Self::LAYOUT.len;
    inherent_codec!();
}

impl<const NX: usize, const NU: usize> Reference<NX, NU> {
    /// Where body, padding and CRC lie; a compile error if over 64 bytes (NX + NU > 14).
    pub const LAYOUT: Layout = Layout::fixed(body_len(REFERENCE_HEAD, NX, NU));
    /// Payload length.
    pub const LEN: usize = Self::LAYOUT.len;
    inherent_codec!();
}

impl<const NX: usize, const NU: usize> Replan<NX, NU> {
    /// Where body, padding and CRC lie; a compile error if over 64 bytes (NX + NU > 14).
    pub const LAYOUT: Layout = Layout::fixed(body_len(REPLAN_HEAD, NX, NU));
    /// Payload length.
    pub const LEN: usize = Self::LAYOUT.len;
    inherent_codec!();
}

// Sync and Heartbeat are classic CAN frames.
const _: () = assert!(SyncFrame::LAYOUT.is_classic() && SyncFrame::LEN == 7);
const _: () = assert!(Heartbeat::LAYOUT.is_classic() && Heartbeat::LEN == 5);
// The paper's subsystems (NX = 2, NU = 1) fit CAN FD.
const _: () = assert!(Measurement::<2>::LEN == 16);
const _: () = assert!(Actuation::<1>::LEN == 12);
const _: () = assert!(Reference::<2, 1>::LEN == 20);
const _: () = assert!(Replan::<2, 1>::LEN == 20);

impl Wire for SyncFrame {
    const KIND: FrameKind = FrameKind::Sync;
    const LAYOUT: Layout = SyncFrame::LAYOUT;
    fn node(&self) -> u8 {
        0
    }
    fn set_node(&mut self, _: u8) {}
    fn finite(&self) -> bool {
        true
    }
}

impl Wire for Heartbeat {
    const KIND: FrameKind = FrameKind::Heartbeat;
    const LAYOUT: Layout = Heartbeat::LAYOUT;
    fn node(&self) -> u8 {
        self.node
    }
    fn set_node(&mut self, node: u8) {
        self.node = node;
    }
    fn finite(&self) -> bool {
        true
    }
}

impl<const NX: usize> Wire for Measurement<NX> {
    const KIND: FrameKind = FrameKind::Measurement;
    const LAYOUT: Layout = Measurement::<NX>::LAYOUT;
    fn node(&self) -> u8 {
        self.node
    }
    fn set_node(&mut self, node: u8) {
        self.node = node;
    }
    fn finite(&self) -> bool {
        all_finite(&self.x)
    }
}

impl<const NU: usize> Wire for Actuation<NU> {
    const KIND: FrameKind = FrameKind::Actuation;
    const LAYOUT: Layout = Actuation::<NU>::LAYOUT;
    fn node(&self) -> u8 {
        self.node
    }
    fn set_node(&mut self, node: u8) {
        self.node = node;
    }
    fn finite(&self) -> bool {
        all_finite(&self.u)
    }
}

impl<const NX: usize, const NU: usize> Wire for Reference<NX, NU> {
    const KIND: FrameKind = FrameKind::Reference;
    const LAYOUT: Layout = Reference::<NX, NU>::LAYOUT;
    fn node(&self) -> u8 {
        self.node
    }
    fn set_node(&mut self, node: u8) {
        self.node = node;
    }
    fn finite(&self) -> bool {
        all_finite(&self.x_ref) && all_finite(&self.u_ref)
    }
}

impl<const NX: usize, const NU: usize> Wire for Replan<NX, NU> {
    const KIND: FrameKind = FrameKind::Replan;
    const LAYOUT: Layout = Replan::<NX, NU>::LAYOUT;
    fn node(&self) -> u8 {
        self.node
    }
    fn set_node(&mut self, node: u8) {
        self.node = node;
    }
    fn finite(&self) -> bool {
        all_finite(&self.x) && all_finite(&self.u)
    }
}

// ---------------------------------------------------------------------------
// Receiver-side dispatch

/// State and input dimensions of one subsystem.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Dims {
    pub nx: usize,
    pub nu: usize,
}

/// How a receiver learns the dimensions of the subsystem a frame is about
/// (the sender of an Actuation or Reference, the addressee of a Measurement).
pub trait SenderDims {
    /// The dimensions of node `node`, or `None` if it is not a node of the plant.
    fn dims(&self, node: u8) -> Option<Dims>;
}

/// Any closure `Fn(u8) -> Option<Dims>`.
impl<F: Fn(u8) -> Option<Dims>> SenderDims for F {
    fn dims(&self, node: u8) -> Option<Dims> {
        self(node)
    }
}

/// A plant whose every subsystem has these dimensions (every node index is accepted).
impl SenderDims for Dims {
    fn dims(&self, _: u8) -> Option<Dims> {
        Some(*self)
    }
}

/// The plant's tables: node i is the subsystem with `index == i`.
impl<T: 'static> SenderDims for PlantTable<'_, T> {
    fn dims(&self, node: u8) -> Option<Dims> {
        self.subsystems
            .iter()
            .find(|s| s.index == usize::from(node))
            .map(|s| Dims { nx: s.nx, nu: s.nu })
    }
}

/// A received frame of any type, for dispatch on the id (not serialized).
///
/// `MX`, `MU` are the receiver's capacities: the largest state and input
/// dimensions of the plant. A vector of a sender with smaller dimensions fills
/// the first `dims.nx` (`dims.nu`) entries; the rest are zero.
/// `Reference<MX, MU>` must fit 64 bytes (MX + MU <= 14), checked at compile time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Frame<const MX: usize, const MU: usize> {
    Sync(SyncFrame),
    Measurement {
        frame: Measurement<MX>,
        dims: Dims,
    },
    Actuation {
        frame: Actuation<MU>,
        dims: Dims,
    },
    Reference {
        frame: Reference<MX, MU>,
        dims: Dims,
    },
    Replan {
        frame: Replan<MX, MU>,
        dims: Dims,
    },
    Heartbeat(Heartbeat),
}

/// Copy `head` bytes, then for each `(n, from, to)` n floats of a group of
/// `from` floats in `src` into a group of `to` floats in `dst` (zero-filled).
/// Returns the bytes written; `src` must be consumed exactly.
fn regroup(
    src: &[u8],
    head: usize,
    groups: &[(usize, usize, usize)],
    dst: &mut [u8; MAX_PAYLOAD],
) -> Result<usize, FrameError> {
    dst.fill(0);
    let e = FrameError::Codec;
    copy(dst.get_mut(..head).ok_or(e)?, src.get(..head).ok_or(e)?);
    let (mut s, mut d) = (head, head);
    for &(n, from, to) in groups {
        if n > from || n > to {
            return Err(FrameError::DimsTooLarge);
        }
        let nb = n.checked_mul(4).ok_or(e)?;
        let src_end = s.checked_add(nb).ok_or(e)?;
        let dst_end = d.checked_add(nb).ok_or(e)?;
        copy(
            dst.get_mut(d..dst_end).ok_or(e)?,
            src.get(s..src_end).ok_or(e)?,
        );
        s = s.checked_add(from.checked_mul(4).ok_or(e)?).ok_or(e)?;
        d = d.checked_add(to.checked_mul(4).ok_or(e)?).ok_or(e)?;
    }
    if s != src.len() {
        return Err(e);
    }
    Ok(d)
}

/// The layout of a frame kind for runtime dimensions.
fn dyn_layout(kind: FrameKind, dims: Dims) -> Result<Layout, FrameError> {
    let body = match kind {
        FrameKind::Sync => SYNC_BODY,
        FrameKind::Heartbeat => HEARTBEAT_BODY,
        FrameKind::Measurement => body_len(MEASUREMENT_HEAD, dims.nx, 0),
        FrameKind::Actuation => body_len(ACTUATION_HEAD, dims.nu, 0),
        FrameKind::Reference => body_len(REFERENCE_HEAD, dims.nx, dims.nu),
        FrameKind::Replan => body_len(REPLAN_HEAD, dims.nx, dims.nu),
    };
    Layout::for_body(body).ok_or(FrameError::DimsTooLarge)
}

impl<const MX: usize, const MU: usize> Frame<MX, MU> {
    /// Compile-time check that the capacities fit 64 bytes.
    const CAPACITY: (Layout, Layout, Layout, Layout) = (
        Measurement::<MX>::LAYOUT,
        Actuation::<MU>::LAYOUT,
        Reference::<MX, MU>::LAYOUT,
        Replan::<MX, MU>::LAYOUT,
    );

    /// Decode a payload received with CAN id `id`; `dims` gives the dimensions
    /// of the node in the id (not asked for Sync and Heartbeat). Never panics.
    pub fn decode(
        id: impl Into<u32>,
        bytes: &[u8],
        dims: &impl SenderDims,
    ) -> Result<Self, FrameError> {
        let _ = Self::CAPACITY;
        let id = id.into();
        let (kind, node) = FrameKind::classify(id)?;
        let d = match kind {
            FrameKind::Sync => return SyncFrame::decode(id, bytes).map(Frame::Sync),
            FrameKind::Heartbeat => return Heartbeat::decode(id, bytes).map(Frame::Heartbeat),
            _ => dims.dims(node).ok_or(FrameError::UnknownNode)?,
        };
        if d.nx > MX || d.nu > MU {
            return Err(FrameError::DimsTooLarge);
        }
        let body = unseal(kind.id(node)?, bytes, dyn_layout(kind, d)?)?;
        let mut wide = [0u8; MAX_PAYLOAD];
        let frame = match kind {
            FrameKind::Measurement => {
                let n = regroup(body, MEASUREMENT_HEAD, &[(d.nx, d.nx, MX)], &mut wide)?;
                let mut frame: Measurement<MX> =
                    from_body(wide.get(..n).ok_or(FrameError::Codec)?)?;
                frame.node = node;
                Frame::Measurement { frame, dims: d }
            }
            FrameKind::Actuation => {
                let n = regroup(body, ACTUATION_HEAD, &[(d.nu, d.nu, MU)], &mut wide)?;
                let mut frame: Actuation<MU> = from_body(wide.get(..n).ok_or(FrameError::Codec)?)?;
                frame.node = node;
                Frame::Actuation { frame, dims: d }
            }
            FrameKind::Replan => {
                let groups = [(d.nx, d.nx, MX), (d.nu, d.nu, MU)];
                let n = regroup(body, REPLAN_HEAD, &groups, &mut wide)?;
                let mut frame: Replan<MX, MU> = from_body(wide.get(..n).ok_or(FrameError::Codec)?)?;
                frame.node = node;
                Frame::Replan { frame, dims: d }
            }
            _ => {
                let groups = [(d.nx, d.nx, MX), (d.nu, d.nu, MU)];
                let n = regroup(body, REFERENCE_HEAD, &groups, &mut wide)?;
                let mut frame: Reference<MX, MU> =
                    from_body(wide.get(..n).ok_or(FrameError::Codec)?)?;
                frame.node = node;
                Frame::Reference { frame, dims: d }
            }
        };
        if !frame.finite() {
            return Err(FrameError::NonFinite);
        }
        Ok(frame)
    }

    /// Encode the payload (only the first `dims.nx` / `dims.nu` entries of each
    /// vector are sent); its length. Bytes of `buf` past the payload are zeroed.
    pub fn encode(&self, buf: &mut [u8; MAX_PAYLOAD]) -> Result<usize, FrameError> {
        let _ = Self::CAPACITY;
        let (head, d) = match self {
            Frame::Sync(f) => return f.encode(buf),
            Frame::Heartbeat(f) => return f.encode(buf),
            Frame::Measurement { dims, .. } => (MEASUREMENT_HEAD, *dims),
            Frame::Actuation { dims, .. } => (ACTUATION_HEAD, *dims),
            Frame::Reference { dims, .. } => (REFERENCE_HEAD, *dims),
            Frame::Replan { dims, .. } => (REPLAN_HEAD, *dims),
        };
        if d.nx > MX || d.nu > MU {
            return Err(FrameError::DimsTooLarge);
        }
        let kind = self.kind();
        let id = self.can_id()?;
        if !self.finite() {
            return Err(FrameError::NonFinite);
        }
        let mut wide = [0u8; MAX_PAYLOAD];
        let n = match self {
            Frame::Measurement { frame, .. } => to_body(frame, &mut wide)?,
            Frame::Actuation { frame, .. } => to_body(frame, &mut wide)?,
            Frame::Reference { frame, .. } => to_body(frame, &mut wide)?,
            Frame::Replan { frame, .. } => to_body(frame, &mut wide)?,
            _ => return Err(FrameError::Codec),
        };
        let src = wide.get(..n).ok_or(FrameError::Codec)?;
        let body = match kind {
            FrameKind::Measurement => regroup(src, head, &[(d.nx, MX, d.nx)], buf)?,
            FrameKind::Actuation => regroup(src, head, &[(d.nu, MU, d.nu)], buf)?,
            _ => regroup(src, head, &[(d.nx, MX, d.nx), (d.nu, MU, d.nu)], buf)?,
        };
        let layout = dyn_layout(kind, d)?;
        if body != layout.body {
            return Err(FrameError::Codec);
        }
        seal(id, buf, layout)
    }

    /// The message type.
    pub fn kind(&self) -> FrameKind {
        match self {
            Frame::Sync(_) => FrameKind::Sync,
            Frame::Measurement { .. } => FrameKind::Measurement,
            Frame::Actuation { .. } => FrameKind::Actuation,
            Frame::Reference { .. } => FrameKind::Reference,
            Frame::Replan { .. } => FrameKind::Replan,
            Frame::Heartbeat(_) => FrameKind::Heartbeat,
        }
    }

    /// The node in the id (sender, or addressee of a Measurement); `None` for Sync.
    pub fn node(&self) -> Option<u8> {
        match self {
            Frame::Sync(_) => None,
            Frame::Measurement { frame, .. } => Some(frame.node),
            Frame::Actuation { frame, .. } => Some(frame.node),
            Frame::Reference { frame, .. } => Some(frame.node),
            Frame::Replan { frame, .. } => Some(frame.node),
            Frame::Heartbeat(f) => Some(f.node),
        }
    }

    /// The CAN id.
    pub fn can_id(&self) -> Result<u16, FrameError> {
        self.kind().id(self.node().unwrap_or(0))
    }

    /// The tick field.
    pub fn tick(&self) -> u16 {
        match self {
            Frame::Sync(f) => f.tick,
            Frame::Measurement { frame, .. } => frame.tick,
            Frame::Actuation { frame, .. } => frame.tick,
            Frame::Reference { frame, .. } => frame.tick,
            Frame::Replan { frame, .. } => frame.tick,
            Frame::Heartbeat(f) => f.tick,
        }
    }

    /// The counter field.
    pub fn counter(&self) -> u8 {
        match self {
            Frame::Sync(f) => f.counter,
            Frame::Measurement { frame, .. } => frame.counter,
            Frame::Actuation { frame, .. } => frame.counter,
            Frame::Reference { frame, .. } => frame.counter,
            Frame::Replan { frame, .. } => frame.counter,
            Frame::Heartbeat(f) => f.counter,
        }
    }

    /// The sent part of the state vector (x of a Measurement and a Replan, x_ref of a Reference).
    pub fn x(&self) -> &[f32] {
        match self {
            Frame::Measurement { frame, dims } => frame.x.get(..dims.nx).unwrap_or(&[]),
            Frame::Reference { frame, dims } => frame.x_ref.get(..dims.nx).unwrap_or(&[]),
            Frame::Replan { frame, dims } => frame.x.get(..dims.nx).unwrap_or(&[]),
            _ => &[],
        }
    }

    /// The sent part of the input vector (u of an Actuation and a Replan, u_ref of a Reference).
    pub fn u(&self) -> &[f32] {
        match self {
            Frame::Actuation { frame, dims } => frame.u.get(..dims.nu).unwrap_or(&[]),
            Frame::Reference { frame, dims } => frame.u_ref.get(..dims.nu).unwrap_or(&[]),
            Frame::Replan { frame, dims } => frame.u.get(..dims.nu).unwrap_or(&[]),
            _ => &[],
        }
    }

    fn finite(&self) -> bool {
        all_finite(self.x()) && all_finite(self.u())
    }
}

// ---------------------------------------------------------------------------
// Counter and tick checks

/// Sender side: the counter of one stream, wrapping at 256.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct TxCounter(pub u8);

impl TxCounter {
    /// The counter for the next frame (then advance).
    pub fn next_value(&mut self) -> u8 {
        let c = self.0;
        self.0 = c.wrapping_add(1);
        c
    }
}

/// How old or early a frame's tick may be, in ticks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RxPolicy {
    /// A frame whose tick is more than `max_age` ticks before `now` is stale.
    pub max_age: u16,
    /// A frame whose tick is more than `max_lead` ticks after `now` is from the future.
    pub max_lead: u16,
}

impl Default for RxPolicy {
    /// The current or the previous tick; none ahead.
    fn default() -> Self {
        RxPolicy {
            max_age: 1,
            max_lead: 0,
        }
    }
}

/// The verdict on a received frame's counter and tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Verdict {
    /// The first frame of this stream (or the first after a reset): accepted.
    First,
    /// Counter one past the last accepted: accepted.
    New,
    /// Counter `missed + 1` past the last accepted (`missed` frames lost): accepted.
    Skipped { missed: u8 },
    /// The counter of the last accepted frame: a repetition, rejected.
    Repeated,
    /// Tick before the last accepted frame's, or more than `max_age` before now: rejected.
    Stale,
    /// Tick more than `max_lead` after now: rejected.
    Future,
}

impl Verdict {
    /// True for the verdicts that accept the frame.
    pub const fn accepted(self) -> bool {
        matches!(
            self,
            Verdict::First | Verdict::New | Verdict::Skipped { .. }
        )
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Accepted {
    counter: u8,
    tick: u16,
    at: u16,
}

/// Receiver side: the last accepted frame of one stream (one sender, one kind).
///
/// Ticks and counters wrap: a tick is before another when their wrapping
/// difference, as a signed 16-bit number, is negative.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RxState {
    last: Option<Accepted>,
}

/// `b - a` as a signed tick difference.
const fn tick_diff(b: u16, a: u16) -> i16 {
    b.wrapping_sub(a) as i16
}

impl RxState {
    pub const fn new() -> Self {
        RxState { last: None }
    }

    /// Judge a frame with `counter` and `tick` received at the receiver's tick
    /// `now`; an accepted frame becomes the last accepted one.
    pub fn check(&mut self, counter: u8, tick: u16, now: u16, policy: RxPolicy) -> Verdict {
        let age = tick_diff(now, tick);
        if age < 0 {
            if age.unsigned_abs() > policy.max_lead {
                return Verdict::Future;
            }
        } else if age.unsigned_abs() > policy.max_age {
            return Verdict::Stale;
        }
        let verdict = match self.last {
            None => Verdict::First,
            Some(last) => {
                if tick_diff(tick, last.tick) < 0 {
                    return Verdict::Stale;
                }
                match counter.wrapping_sub(last.counter) {
                    0 => return Verdict::Repeated,
                    1 => Verdict::New,
                    d => Verdict::Skipped {
                        missed: d.wrapping_sub(1),
                    },
                }
            }
        };
        self.last = Some(Accepted {
            counter,
            tick,
            at: now,
        });
        verdict
    }

    /// True if no frame was accepted, or the last was accepted more than
    /// `timeout` ticks before `now`.
    pub fn timed_out(&self, now: u16, timeout: u16) -> bool {
        match self.last {
            None => true,
            Some(last) => {
                let d = tick_diff(now, last.at);
                d < 0 || d.unsigned_abs() > timeout
            }
        }
    }

    /// Counter and tick of the last accepted frame.
    pub fn last(&self) -> Option<(u8, u16)> {
        self.last.map(|l| (l.counter, l.tick))
    }

    /// Forget the last accepted frame (the next one is [`Verdict::First`]).
    pub fn reset(&mut self) {
        self.last = None;
    }
}

/// [`RxState`] for nodes `0..N` of one frame kind (one tracker per kind).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RxTracker<const N: usize> {
    states: [RxState; N],
}

impl<const N: usize> Default for RxTracker<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> RxTracker<N> {
    pub const fn new() -> Self {
        RxTracker {
            states: [RxState::new(); N],
        }
    }

    /// [`RxState::check`] for node `node`; [`FrameError::UnknownNode`] for `node >= N`.
    pub fn check(
        &mut self,
        node: u8,
        counter: u8,
        tick: u16,
        now: u16,
        policy: RxPolicy,
    ) -> Result<Verdict, FrameError> {
        self.states
            .get_mut(usize::from(node))
            .map(|s| s.check(counter, tick, now, policy))
            .ok_or(FrameError::UnknownNode)
    }

    /// The state of node `node`'s stream.
    pub fn state(&self, node: u8) -> Option<&RxState> {
        self.states.get(usize::from(node))
    }

    /// Mutable state of node `node`'s stream (to reset it).
    pub fn state_mut(&mut self, node: u8) -> Option<&mut RxState> {
        self.states.get_mut(usize::from(node))
    }
}

// ---------------------------------------------------------------------------
// Fuzzing

/// A property that [`fuzz_decode`] found broken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FuzzFailure {
    /// The decoder whose accepted frame did not re-encode to the same bytes and id.
    pub decoder: &'static str,
    pub id: u16,
}

/// Decode with `T`; an accepted frame must re-encode to the same id and bytes.
fn fuzz_one<T: Wire>(name: &'static str, id: u16, bytes: &[u8]) -> Result<bool, FuzzFailure> {
    let fail = FuzzFailure { decoder: name, id };
    match decode_wire::<T>(u32::from(id), bytes) {
        Err(_) => Ok(false),
        Ok(frame) => {
            let mut buf = [0u8; MAX_PAYLOAD];
            let n = encode_wire(&frame, &mut buf).map_err(|_| fail)?;
            if T::KIND.id(frame.node()) != Ok(id) || buf.get(..n) != Some(bytes) {
                return Err(fail);
            }
            Ok(true)
        }
    }
}

fn fuzz_frame<const MX: usize, const MU: usize>(
    name: &'static str,
    id: u16,
    bytes: &[u8],
    dims: &impl SenderDims,
) -> Result<bool, FuzzFailure> {
    let fail = FuzzFailure { decoder: name, id };
    match Frame::<MX, MU>::decode(id, bytes, dims) {
        Err(_) => Ok(false),
        Ok(frame) => {
            let mut buf = [0u8; MAX_PAYLOAD];
            let n = frame.encode(&mut buf).map_err(|_| fail)?;
            if frame.can_id() != Ok(id) || buf.get(..n) != Some(bytes) {
                return Err(fail);
            }
            Ok(true)
        }
    }
}

/// The body of the fuzz target `decode` (fuzz/fuzz_targets/decode.rs), a plain
/// function so that the property also runs on stable (kernel/tests/frames.rs).
///
/// `data` is a CAN id (2 bytes, little-endian) followed by the payload. Feeds it
/// to every decoder: the typed ones for several dimensions and [`Frame`] with
/// homogeneous and mixed dimensions. Nothing may panic, and every accepted frame
/// must re-encode to the same id and bytes. Returns how many decoders accepted it.
pub fn fuzz_decode(data: &[u8]) -> Result<usize, FuzzFailure> {
    let (id, bytes) = match data {
        [a, b, rest @ ..] => (u16::from_le_bytes([*a, *b]), rest),
        _ => return Ok(0),
    };
    let mixed = |node: u8| match node % 4 {
        0 => Some(Dims { nx: 2, nu: 1 }),
        1 => Some(Dims { nx: 1, nu: 1 }),
        2 => Some(Dims { nx: 4, nu: 2 }),
        _ => None,
    };
    let sync = fuzz_one::<SyncFrame>("SyncFrame", id, bytes)?;
    let heartbeat = fuzz_one::<Heartbeat>("Heartbeat", id, bytes)?;
    let m0 = fuzz_one::<Measurement<0>>("Measurement<0>", id, bytes)?;
    let m1 = fuzz_one::<Measurement<1>>("Measurement<1>", id, bytes)?;
    let m2 = fuzz_one::<Measurement<2>>("Measurement<2>", id, bytes)?;
    let m4 = fuzz_one::<Measurement<4>>("Measurement<4>", id, bytes)?;
    let m14 = fuzz_one::<Measurement<14>>("Measurement<14>", id, bytes)?;
    let a1 = fuzz_one::<Actuation<1>>("Actuation<1>", id, bytes)?;
    let a2 = fuzz_one::<Actuation<2>>("Actuation<2>", id, bytes)?;
    let a14 = fuzz_one::<Actuation<14>>("Actuation<14>", id, bytes)?;
    let r11 = fuzz_one::<Reference<1, 1>>("Reference<1, 1>", id, bytes)?;
    let r21 = fuzz_one::<Reference<2, 1>>("Reference<2, 1>", id, bytes)?;
    let r42 = fuzz_one::<Reference<4, 2>>("Reference<4, 2>", id, bytes)?;
    let r77 = fuzz_one::<Reference<7, 7>>("Reference<7, 7>", id, bytes)?;
    let p11 = fuzz_one::<Replan<1, 1>>("Replan<1, 1>", id, bytes)?;
    let p21 = fuzz_one::<Replan<2, 1>>("Replan<2, 1>", id, bytes)?;
    let p42 = fuzz_one::<Replan<4, 2>>("Replan<4, 2>", id, bytes)?;
    let p77 = fuzz_one::<Replan<7, 7>>("Replan<7, 7>", id, bytes)?;
    let paper = fuzz_frame::<2, 1>("Frame<2, 1>", id, bytes, &Dims { nx: 2, nu: 1 })?;
    let mixed42 = fuzz_frame::<4, 2>("Frame<4, 2> mixed", id, bytes, &mixed)?;
    let mixed122 = fuzz_frame::<12, 2>("Frame<12, 2> mixed", id, bytes, &mixed)?;

    // The dispatcher accepts exactly what the typed decoder of the sender's
    // dimensions accepts.
    let paper_typed = sync || heartbeat || m2 || a1 || r21 || p21;
    if paper != paper_typed {
        return Err(FuzzFailure {
            decoder: "Frame<2, 1> disagrees with the typed decoders",
            id,
        });
    }
    let node = (id & 0x7F) as u8;
    let mixed_typed = sync
        || heartbeat
        || match mixed(node) {
            Some(Dims { nx: 2, nu: 1 }) => m2 || a1 || r21 || p21,
            Some(Dims { nx: 1, nu: 1 }) => m1 || a1 || r11 || p11,
            Some(Dims { nx: 4, nu: 2 }) => m4 || a2 || r42 || p42,
            _ => false,
        };
    if mixed42 != mixed_typed || mixed122 != mixed_typed {
        return Err(FuzzFailure {
            decoder: "Frame with mixed dimensions disagrees with the typed decoders",
            id,
        });
    }
    let results = [
        sync, heartbeat, m0, m1, m2, m4, m14, a1, a2, a14, r11, r21, r42, r77, p11, p21, p42, p77,
        paper, mixed42, mixed122,
    ];
    Ok(results.iter().filter(|&&ok| ok).count())
}
