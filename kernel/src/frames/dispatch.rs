//! Receiver-side dispatch: a frame of any kind from its id and bytes, with
//! the sender's dimensions looked up in the tables.

use super::*;
use crate::tables::PlantTable;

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
/// `Reference<MX, MU>` must fit 64 bytes (MX + MU <= 14), and `Actuation<MU>`
/// too (MU <= 7), checked at compile time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Frame<const MX: usize, const MU: usize> {
    Sync(SyncFrame),
    Recovery(RecoveryFrame),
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
pub(crate) fn regroup(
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
pub(crate) fn dyn_layout(kind: FrameKind, dims: Dims) -> Result<Layout, FrameError> {
    let body = match kind {
        FrameKind::Sync => SYNC_BODY,
        FrameKind::Recovery => RECOVERY_BODY,
        FrameKind::Heartbeat => HEARTBEAT_BODY,
        FrameKind::Measurement => body_len(MEASUREMENT_HEAD, dims.nx, 0),
        FrameKind::Actuation => body_len(ACTUATION_HEAD, dims.nu, dims.nu),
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
            FrameKind::Recovery => return RecoveryFrame::decode(id, bytes).map(Frame::Recovery),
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
                let groups = [(d.nu, d.nu, MU), (d.nu, d.nu, MU)];
                let n = regroup(body, ACTUATION_HEAD, &groups, &mut wide)?;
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
            Frame::Recovery(f) => return f.encode(buf),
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
            FrameKind::Actuation => regroup(src, head, &[(d.nu, MU, d.nu), (d.nu, MU, d.nu)], buf)?,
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
            Frame::Recovery(_) => FrameKind::Recovery,
            Frame::Measurement { .. } => FrameKind::Measurement,
            Frame::Actuation { .. } => FrameKind::Actuation,
            Frame::Reference { .. } => FrameKind::Reference,
            Frame::Replan { .. } => FrameKind::Replan,
            Frame::Heartbeat(_) => FrameKind::Heartbeat,
        }
    }

    /// The node in the id (sender, or addressee of a Measurement); `None` for
    /// Sync and Recovery.
    pub fn node(&self) -> Option<u8> {
        match self {
            Frame::Sync(_) | Frame::Recovery(_) => None,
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
            Frame::Recovery(f) => f.tick,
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
            Frame::Recovery(f) => f.counter,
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
        let offset = match self {
            Frame::Actuation { frame, dims } => frame.offset.get(..dims.nu).unwrap_or(&[]),
            _ => &[],
        };
        all_finite(self.x()) && all_finite(self.u()) && all_finite(offset)
    }
}
