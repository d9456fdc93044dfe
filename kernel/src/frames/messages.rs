//! The messages of the bus and their fixed layouts: the structs, the
//! postcard body codec, the CRC seal.

use super::*;
use serde::{Deserialize, Serialize};

// ---------------------------------------------------------------------------
// Messages

/// Sync (plant or host -> all, id 0x080): starts tick `tick` in topology `topology`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct SyncFrame {
    /// The tick (sampling instant t) that starts now; wraps at 2^16.
    #[serde(with = "postcard::fixint::le")]
    pub tick: u16,
    /// Index (below `PlantTable::topology_count`) of the topology in force at this tick.
    #[serde(with = "postcard::fixint::le")]
    pub topology: u16,
    /// Loop flags, a bit field (the sender defines the bits; 0 if none).
    pub flags: u8,
    /// Frame counter of this stream (wraps at 256).
    pub counter: u8,
}

/// Recovery (plant -> all, id 0x081): follows a Sync that carries
/// [`SYNC_FLAG_RECOVERY`]; says what the plant did at the tick before
/// (docs/notes.md, "Single faults"). Bit i of a mask (byte i / 8, bit i % 8)
/// is node i.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct RecoveryFrame {
    /// The tick that starts now (the Sync's); the masks are about tick - 1.
    #[serde(with = "postcard::fixint::le")]
    pub tick: u16,
    /// The topology in force at tick - 1.
    #[serde(with = "postcard::fixint::le")]
    pub topology: u16,
    pub counter: u8,
    /// Nodes whose Actuation of tick - 1 did not come by the deadline: the
    /// plant applied the packet of their Actuation before (the shifted plan's
    /// input), and each of them takes the shifted plan as its plan of tick - 1.
    pub replaced: NodeMask,
    /// Nodes whose Reference of tick - 1 must be sent again (every replaced
    /// node, and every node whose Reference the plant did not see): their
    /// neighbours drop the sample x~_i(tick - 1 + N) they hold and wait for it.
    pub resend: NodeMask,
    /// Nodes whose Replan frames of tick - 1 (a switch tick) the plant did
    /// not all see: each sends its samples of that re-plan again.
    pub replan: NodeMask,
    /// A restarted node let back in, with what it lost beside its windows.
    pub rejoin: RejoinGrant,
}

/// The part of a [`RecoveryFrame`] that lets a restarted node back in
/// (docs/notes.md, "A restarted node"). The node asked in its Heartbeat of
/// tick - 1 ([`crate::node::STATE_REJOIN`]) and the plant applied its packet
/// then (or, at a switch, K x); its own window x~(tick..tick+N-2) and its
/// potential neighbours' x~(tick..tick+N-1) follow this frame as Reference
/// frames on the owners' ids (none after a switch at tick - 1: the re-plan
/// of that tick, finished now, replaces the windows). The counters are the next ones of the node's streams, as the plant
/// saw them, so its receivers take its frames as the stream's next.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct RejoinGrant {
    /// The node let back in; [`RejoinGrant::NONE`] (or any index past
    /// [`MAX_NODE`]) if none.
    pub node: u8,
    /// Its remaining dwell time after its step of tick - 2 (Eq. 24), as the
    /// plant counts it from the topologies, and the topology of tick - 2.
    pub dwell: u8,
    #[serde(with = "postcard::fixint::le")]
    pub topology: u16,
    /// The next counters of its Actuation, Reference, Replan and Heartbeat streams.
    pub actuation: u8,
    pub reference: u8,
    pub replan: u8,
    pub heartbeat: u8,
}

impl RejoinGrant {
    /// The node index of "no node".
    pub const NONE: u8 = 0xFF;

    /// The node granted, if any.
    pub fn node(&self) -> Option<usize> {
        (self.node <= MAX_NODE).then_some(usize::from(self.node))
    }
}

impl Default for RejoinGrant {
    fn default() -> Self {
        RejoinGrant {
            node: Self::NONE,
            dwell: 0,
            topology: 0,
            actuation: 0,
            reference: 0,
            replan: 0,
            heartbeat: 0,
        }
    }
}

/// One bit per node index 0..=[`MAX_NODE`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct NodeMask(pub [u8; MASK_BYTES]);

impl NodeMask {
    /// True if node `i`'s bit is set.
    pub fn contains(&self, i: usize) -> bool {
        self.0.get(i / 8).is_some_and(|b| b & (1u8 << (i % 8)) != 0)
    }

    /// Set node `i`'s bit (nothing for an index past the mask).
    pub fn insert(&mut self, i: usize) {
        if let Some(b) = self.0.get_mut(i / 8) {
            *b |= 1u8 << (i % 8);
        }
    }

    /// True if no bit is set.
    pub fn is_empty(&self) -> bool {
        self.0.iter().all(|&b| b == 0)
    }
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
    /// The packet for the next tick (packetized actuation, docs/notes.md,
    /// "Single faults"): v_i(t) = u^_i(1|t) - K_i x^_i(1|t), so that the plant
    /// can apply u_i(t+1) = v_i(t) + K_i x_i(t+1), the shifted plan's tube
    /// input, when Actuation_i(t+1) does not come.
    #[serde(with = "f32_array")]
    pub offset: [f32; NU],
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
    /// Always 0 (the sample is y_i(0), for tau); a frame of another round
    /// is stale.
    pub round: u8,
    pub counter: u8,
    /// y_i(0).
    #[serde(with = "f32_array")]
    pub x: [f32; NX],
    /// K_i y_i(0).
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
    /// The identity of the tables the sender runs.
    pub digest: crate::tables::TablesDigest,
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
pub(crate) trait Wire: Serialize + for<'de> Deserialize<'de> {
    const KIND: FrameKind;
    const LAYOUT: Layout;
    fn node(&self) -> u8;
    fn set_node(&mut self, node: u8);
    fn finite(&self) -> bool;
}

pub(crate) fn all_finite(v: &[f32]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Copy `src` into `dst` (equal lengths here; `copy_from_slice` would keep a
/// length-mismatch panic where the optimizer does not inline it).
pub(crate) fn copy(dst: &mut [u8], src: &[u8]) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d = *s;
    }
}

/// Zero `buf[layout.body..]`, then write the CRC of `id` and `buf[..len - crc]` at the end.
pub(crate) fn seal(
    id: u16,
    buf: &mut [u8; MAX_PAYLOAD],
    layout: Layout,
) -> Result<usize, FrameError> {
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
pub(crate) fn unseal(id: u16, bytes: &[u8], layout: Layout) -> Result<&[u8], FrameError> {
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
pub(crate) fn from_body<T: for<'de> Deserialize<'de>>(body: &[u8]) -> Result<T, FrameError> {
    match postcard::take_from_bytes::<T>(body) {
        Ok((v, [])) => Ok(v),
        _ => Err(FrameError::Codec),
    }
}

/// postcard-encode into `buf`; the body length.
pub(crate) fn to_body<T: Serialize>(
    v: &T,
    buf: &mut [u8; MAX_PAYLOAD],
) -> Result<usize, FrameError> {
    postcard::to_slice(v, buf.as_mut_slice())
        .map(|s| s.len())
        .map_err(|_| FrameError::Codec)
}

pub(crate) fn encode_wire<T: Wire>(
    frame: &T,
    buf: &mut [u8; MAX_PAYLOAD],
) -> Result<usize, FrameError> {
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

pub(crate) fn decode_wire<T: Wire>(id: u32, bytes: &[u8]) -> Result<T, FrameError> {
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

impl RecoveryFrame {
    /// Where body, padding and CRC lie (CAN FD).
    pub const LAYOUT: Layout = Layout::fixed(RECOVERY_BODY);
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
    /// Where body, padding and CRC lie; a compile error if over 64 bytes (NU > 7).
    pub const LAYOUT: Layout = Layout::fixed(body_len(ACTUATION_HEAD, NU, NU));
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
const _: () = assert!(Heartbeat::LAYOUT.is_classic() && Heartbeat::LEN == 8);
// The paper's subsystems (NX = 2, NU = 1) fit CAN FD.
const _: () = assert!(Measurement::<2>::LEN == 16);
const _: () = assert!(Actuation::<1>::LEN == 16);
const _: () = assert!(RecoveryFrame::LEN == 64);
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

impl Wire for RecoveryFrame {
    const KIND: FrameKind = FrameKind::Recovery;
    const LAYOUT: Layout = RecoveryFrame::LAYOUT;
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
        all_finite(&self.u) && all_finite(&self.offset)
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
