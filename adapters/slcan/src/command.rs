//! The commands a host sends to an SLCAN adapter.

use crate::encode::{put, EncodeError};

/// A command line (not a frame).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// `O`: open the channel.
    Open,
    /// `L`: open the channel listen-only.
    ListenOnly,
    /// `C`: close the channel.
    Close,
    /// `Sn`: the nominal bit rate by its code, 0-9 (10, 20, 50, 100, 125,
    /// 250, 500, 750, 1000 and 83.3 kbit/s).
    Bitrate(u8),
    /// `Yn`: the CAN FD data bit rate by its code (python-can sends `Y2` for
    /// 2 Mbit/s and `Y5` for 5 Mbit/s).
    DataBitrate(u8),
    /// `V`: the hardware and software version.
    Version,
    /// `N`: the serial number.
    SerialNumber,
    /// An empty line: python-can sends one for "no data bit rate".
    Empty,
    /// A command this codec does not interpret, by its letter (for example
    /// `s` bit-timing registers, `F` status flags, `Z` time stamps): an
    /// adapter answers BEL.
    Other(u8),
}

/// The nominal bit rates of the codes of `Sn`, in bit/s.
pub const BITRATES: [u32; 10] = [
    10_000, 20_000, 50_000, 100_000, 125_000, 250_000, 500_000, 750_000, 1_000_000, 83_300,
];

impl Command {
    /// The command of a line (without its `\r`) whose first byte is not a
    /// frame letter.
    pub(crate) fn parse(line: &[u8]) -> Command {
        let digit = |l: &[u8]| match l {
            [_, d @ b'0'..=b'9'] => Some(d - b'0'),
            _ => None,
        };
        match line {
            [] => Command::Empty,
            [b'O'] => Command::Open,
            [b'L'] => Command::ListenOnly,
            [b'C'] => Command::Close,
            [b'V'] => Command::Version,
            [b'N'] => Command::SerialNumber,
            [b'S', ..] => digit(line).map_or(Command::Other(b'S'), Command::Bitrate),
            [b'Y', ..] => digit(line).map_or(Command::Other(b'Y'), Command::DataBitrate),
            [c, ..] => Command::Other(*c),
        }
    }

    /// The nominal bit rate of a [`Command::Bitrate`] code, in bit/s.
    pub fn bitrate(code: u8) -> Option<u32> {
        BITRATES.get(usize::from(code)).copied()
    }

    /// Write the command's line, `\r` included, into `out`; the bytes written.
    /// [`Command::Other`] is written as its letter alone.
    pub fn encode(&self, out: &mut [u8]) -> Result<usize, EncodeError> {
        let mut n = 0;
        let (letter, arg) = match *self {
            Command::Open => (Some(b'O'), None),
            Command::ListenOnly => (Some(b'L'), None),
            Command::Close => (Some(b'C'), None),
            Command::Bitrate(c) if c <= 9 => (Some(b'S'), Some(c)),
            Command::DataBitrate(c) if c <= 9 => (Some(b'Y'), Some(c)),
            Command::Bitrate(_) | Command::DataBitrate(_) => return Err(EncodeError::Argument),
            Command::Version => (Some(b'V'), None),
            Command::SerialNumber => (Some(b'N'), None),
            Command::Empty => (None, None),
            Command::Other(c) => (Some(c), None),
        };
        if let Some(l) = letter {
            put(out, &mut n, l)?;
        }
        if let Some(a) = arg {
            put(out, &mut n, b'0' + a)?;
        }
        put(out, &mut n, b'\r')?;
        Ok(n)
    }
}
