//! A public description of every body's fields, for tools that describe the
//! frames to others (the DBC generator of `dswmpc-sim dbc`): names, wire types
//! and, for given [`Dims`], byte offsets. The codec itself is the postcard
//! encoding of the structs in `messages.rs`; the tables here list the same
//! fields in declaration (= wire) order, and the constants below check at
//! compile time that they add up to the codec's body sizes. The offsets of
//! every field are checked against `encode()` in `kernel/tests/frames/dbc.rs`
//! (`field_offsets_match_the_codec`).

use super::*;

/// The wire type of a field (all little-endian).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FieldType {
    U8,
    U16,
    /// IEEE 754 binary32.
    F32,
}

impl FieldType {
    /// Bytes of one element.
    pub const fn size(self) -> usize {
        match self {
            FieldType::U8 => 1,
            FieldType::U16 => 2,
            FieldType::F32 => 4,
        }
    }
}

/// How many elements a field has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FieldCount {
    /// A scalar.
    One,
    /// One element per state (`NX`).
    Nx,
    /// One element per input (`NU`).
    Nu,
    /// A fixed number of elements (a byte string).
    Fixed(usize),
}

impl FieldCount {
    /// The number of elements for `dims`.
    pub const fn of(self, dims: Dims) -> usize {
        match self {
            FieldCount::One => 1,
            FieldCount::Nx => dims.nx,
            FieldCount::Nu => dims.nu,
            FieldCount::Fixed(n) => n,
        }
    }
}

/// One field of a message body: the struct field's name, its type, its count.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FieldDef {
    pub name: &'static str,
    pub ty: FieldType,
    pub count: FieldCount,
}

const fn def(name: &'static str, ty: FieldType, count: FieldCount) -> FieldDef {
    FieldDef { name, ty, count }
}

use FieldCount::{Nu, Nx, One};
use FieldType::{F32, U16, U8};

/// [`SyncFrame`]'s body.
pub const SYNC_FIELDS: &[FieldDef] = &[
    def("tick", U16, One),
    def("topology", U16, One),
    def("flags", U8, One),
    def("counter", U8, One),
];
/// [`RecoveryFrame`]'s body.
pub const RECOVERY_FIELDS: &[FieldDef] = &[
    def("tick", U16, One),
    def("topology", U16, One),
    def("counter", U8, One),
    def("replaced", U8, FieldCount::Fixed(MASK_BYTES)),
    def("resend", U8, FieldCount::Fixed(MASK_BYTES)),
    def("replan", U8, FieldCount::Fixed(MASK_BYTES)),
    def("rejoin_node", U8, One),
    def("rejoin_dwell", U8, One),
    def("rejoin_topology", U16, One),
    def("rejoin_actuation", U8, One),
    def("rejoin_reference", U8, One),
    def("rejoin_replan", U8, One),
    def("rejoin_heartbeat", U8, One),
];
/// [`Actuation`]'s body.
pub const ACTUATION_FIELDS: &[FieldDef] = &[
    def("tick", U16, One),
    def("status", U8, One),
    def("iterations", U8, One),
    def("counter", U8, One),
    def("u", F32, Nu),
    def("offset", F32, Nu),
];
/// [`Measurement`]'s body.
pub const MEASUREMENT_FIELDS: &[FieldDef] = &[
    def("tick", U16, One),
    def("counter", U8, One),
    def("x", F32, Nx),
];
/// [`Reference`]'s body.
pub const REFERENCE_FIELDS: &[FieldDef] = &[
    def("tick", U16, One),
    def("counter", U8, One),
    def("x_ref", F32, Nx),
    def("u_ref", F32, Nu),
];
/// [`Replan`]'s body.
pub const REPLAN_FIELDS: &[FieldDef] = &[
    def("tick", U16, One),
    def("round", U8, One),
    def("counter", U8, One),
    def("x", F32, Nx),
    def("u", F32, Nu),
];
/// [`Heartbeat`]'s body.
pub const HEARTBEAT_FIELDS: &[FieldDef] = &[
    def("tick", U16, One),
    def("state", U8, One),
    def("counter", U8, One),
    def("digest", U8, FieldCount::Fixed(3)),
];

/// Bytes of a body of these fields for `dims`, saturating (as [`body_len`]).
pub const fn body_size(fields: &[FieldDef], dims: Dims) -> usize {
    let mut rest = fields;
    let mut n = 0usize;
    while let Some((f, tail)) = rest.split_first() {
        n = n.saturating_add(f.ty.size().saturating_mul(f.count.of(dims)));
        rest = tail;
    }
    n
}

// The tables add up to the codec's sizes: the scalar heads, and 4 bytes per
// element of each vector (the codec's `body_len`).
const D0: Dims = Dims { nx: 0, nu: 0 };
const D1: Dims = Dims { nx: 3, nu: 5 };
const _: () = assert!(body_size(SYNC_FIELDS, D1) == SYNC_BODY);
const _: () = assert!(body_size(HEARTBEAT_FIELDS, D1) == HEARTBEAT_BODY);
const _: () = assert!(body_size(RECOVERY_FIELDS, D1) == RECOVERY_BODY);
const _: () = assert!(body_size(MEASUREMENT_FIELDS, D0) == MEASUREMENT_HEAD);
const _: () = assert!(body_size(MEASUREMENT_FIELDS, D1) == body_len(MEASUREMENT_HEAD, 3, 0));
const _: () = assert!(body_size(ACTUATION_FIELDS, D0) == ACTUATION_HEAD);
const _: () = assert!(body_size(ACTUATION_FIELDS, D1) == body_len(ACTUATION_HEAD, 5, 5));
const _: () = assert!(body_size(REFERENCE_FIELDS, D0) == REFERENCE_HEAD);
const _: () = assert!(body_size(REFERENCE_FIELDS, D1) == body_len(REFERENCE_HEAD, 3, 5));
const _: () = assert!(body_size(REPLAN_FIELDS, D0) == REPLAN_HEAD);
const _: () = assert!(body_size(REPLAN_FIELDS, D1) == body_len(REPLAN_HEAD, 3, 5));

impl FrameKind {
    /// Every kind, in id order.
    pub const ALL: [FrameKind; 7] = [
        FrameKind::Sync,
        FrameKind::Recovery,
        FrameKind::Actuation,
        FrameKind::Measurement,
        FrameKind::Reference,
        FrameKind::Replan,
        FrameKind::Heartbeat,
    ];

    /// The fields of this kind's body, in wire order.
    pub const fn fields(self) -> &'static [FieldDef] {
        match self {
            FrameKind::Sync => SYNC_FIELDS,
            FrameKind::Recovery => RECOVERY_FIELDS,
            FrameKind::Actuation => ACTUATION_FIELDS,
            FrameKind::Measurement => MEASUREMENT_FIELDS,
            FrameKind::Reference => REFERENCE_FIELDS,
            FrameKind::Replan => REPLAN_FIELDS,
            FrameKind::Heartbeat => HEARTBEAT_FIELDS,
        }
    }

    /// The payload layout of this kind for a subsystem of `dims` (ignored for
    /// Sync, Recovery and Heartbeat): [`FrameError::DimsTooLarge`] if over 64 bytes.
    pub fn layout(self, dims: Dims) -> Result<Layout, FrameError> {
        dyn_layout(self, dims)
    }

    /// Every element of every field with its byte offset, for `dims`.
    pub const fn wire_fields(self, dims: Dims) -> WireFields {
        WireFields {
            rest: self.fields(),
            dims,
            element: 0,
            offset: 0,
        }
    }
}

/// One element of a field on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct WireField {
    /// The struct field's name.
    pub name: &'static str,
    pub ty: FieldType,
    /// The element of a vector field (`None` for a scalar).
    pub element: Option<usize>,
    /// Byte offset in the payload.
    pub offset: usize,
}

/// The iterator of [`FrameKind::wire_fields`].
#[derive(Debug, Clone)]
pub struct WireFields {
    rest: &'static [FieldDef],
    dims: Dims,
    element: usize,
    offset: usize,
}

impl Iterator for WireFields {
    type Item = WireField;

    fn next(&mut self) -> Option<WireField> {
        loop {
            let (f, tail) = self.rest.split_first()?;
            if self.element >= f.count.of(self.dims) {
                self.rest = tail;
                self.element = 0;
                continue;
            }
            let field = WireField {
                name: f.name,
                ty: f.ty,
                element: match f.count {
                    FieldCount::One => None,
                    _ => Some(self.element),
                },
                offset: self.offset,
            };
            self.offset = self.offset.saturating_add(f.ty.size());
            self.element = self.element.saturating_add(1);
            return Some(field);
        }
    }
}
