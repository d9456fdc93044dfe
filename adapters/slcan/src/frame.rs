//! CAN ids and frames as SLCAN carries them.

/// The most data a frame carries (CAN FD).
pub const MAX_DATA: usize = 64;

/// The lengths of the CAN FD DLC codes 0-15.
const FD_LENGTHS: [u8; 16] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64];

/// The length of DLC code `dlc` (0-15), or `None`.
pub fn len_of_dlc(dlc: u8) -> Option<usize> {
    FD_LENGTHS.get(usize::from(dlc)).map(|&l| usize::from(l))
}

/// The DLC code of a CAN FD payload of exactly `len` bytes, or `None` if no
/// code has that length (a sender pads to the next one).
pub fn dlc_of_len(len: usize) -> Option<u8> {
    FD_LENGTHS
        .iter()
        .position(|&l| usize::from(l) == len)
        .map(|p| p as u8)
}

/// A CAN identifier: 11-bit standard or 29-bit extended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Id {
    raw: u32,
    extended: bool,
}

impl Id {
    /// The largest standard id.
    pub const MAX_STANDARD: u32 = 0x7FF;
    /// The largest extended id.
    pub const MAX_EXTENDED: u32 = 0x1FFF_FFFF;

    /// A standard (11-bit) id, or `None` above 0x7FF.
    pub fn standard(raw: u32) -> Option<Id> {
        (raw <= Self::MAX_STANDARD).then_some(Id {
            raw,
            extended: false,
        })
    }

    /// An extended (29-bit) id, or `None` above 0x1FFF_FFFF.
    pub fn extended(raw: u32) -> Option<Id> {
        (raw <= Self::MAX_EXTENDED).then_some(Id {
            raw,
            extended: true,
        })
    }

    pub fn raw(&self) -> u32 {
        self.raw
    }

    pub fn is_extended(&self) -> bool {
        self.extended
    }
}

/// What kind of frame a line carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    /// Classic CAN data frame (`t`/`T`), 0-8 bytes.
    Classic,
    /// Classic remote frame (`r`/`R`): a length but no data.
    Remote,
    /// CAN FD frame without bit-rate switch (`d`/`D`).
    Fd,
    /// CAN FD frame with bit-rate switch (`b`/`B`).
    FdBrs,
}

impl Kind {
    pub fn is_fd(self) -> bool {
        matches!(self, Kind::Fd | Kind::FdBrs)
    }
}

/// One frame: its id, kind and payload (for a remote frame, the requested
/// length and no data).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Frame {
    pub id: Id,
    pub kind: Kind,
    len: u8,
    data: [u8; MAX_DATA],
}

impl Frame {
    /// A data frame of `kind` with payload `data`, or `None` if the length is
    /// not one the kind has (classic: 0-8; CAN FD: a DLC code's length).
    /// For [`Kind::Remote`] use [`Frame::remote`].
    pub fn new(id: Id, kind: Kind, data: &[u8]) -> Option<Frame> {
        let ok = match kind {
            Kind::Classic => data.len() <= 8,
            Kind::Remote => false,
            Kind::Fd | Kind::FdBrs => dlc_of_len(data.len()).is_some(),
        };
        if !ok {
            return None;
        }
        let mut f = Frame {
            id,
            kind,
            len: data.len() as u8,
            data: [0; MAX_DATA],
        };
        f.data.get_mut(..data.len())?.copy_from_slice(data);
        Some(f)
    }

    /// A remote frame requesting `len` (0-8) bytes.
    pub fn remote(id: Id, len: usize) -> Option<Frame> {
        (len <= 8).then_some(Frame {
            id,
            kind: Kind::Remote,
            len: len as u8,
            data: [0; MAX_DATA],
        })
    }

    /// The payload (empty for a remote frame).
    pub fn data(&self) -> &[u8] {
        if self.kind == Kind::Remote {
            return &[];
        }
        self.data.get(..usize::from(self.len)).unwrap_or(&[])
    }

    /// The length field: the payload's length, or a remote frame's request.
    pub fn len(&self) -> usize {
        usize::from(self.len)
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}
