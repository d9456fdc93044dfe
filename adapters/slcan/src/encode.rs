//! Frames into SLCAN lines.

use crate::frame::{dlc_of_len, Frame, Kind};

/// The answer to a command that was carried out.
pub const OK: &[u8] = b"\r";
/// The answer to a command that was refused (BEL).
pub const BELL: &[u8] = b"\x07";

/// Why a line could not be written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EncodeError {
    /// The buffer is shorter than the line ([`crate::MAX_LINE`] always fits).
    BufferTooSmall,
    /// A bit-rate code above 9.
    Argument,
}

pub(crate) fn put(out: &mut [u8], n: &mut usize, b: u8) -> Result<(), EncodeError> {
    let slot = out.get_mut(*n).ok_or(EncodeError::BufferTooSmall)?;
    *slot = b;
    *n += 1;
    Ok(())
}

fn put_hex(out: &mut [u8], n: &mut usize, v: u32, digits: u32) -> Result<(), EncodeError> {
    for k in (0..digits).rev() {
        let d = ((v >> (4 * k)) & 0xF) as u8;
        put(out, n, if d < 10 { b'0' + d } else { b'A' + d - 10 })?;
    }
    Ok(())
}

/// Write `f`'s line, `\r` included, into `out` (upper-case hex, as python-can
/// and the CANable write it); the bytes written.
pub fn encode_frame(f: &Frame, out: &mut [u8]) -> Result<usize, EncodeError> {
    let ext = f.id.is_extended();
    let letter = match (f.kind, ext) {
        (Kind::Classic, false) => b't',
        (Kind::Classic, true) => b'T',
        (Kind::Remote, false) => b'r',
        (Kind::Remote, true) => b'R',
        (Kind::Fd, false) => b'd',
        (Kind::Fd, true) => b'D',
        (Kind::FdBrs, false) => b'b',
        (Kind::FdBrs, true) => b'B',
    };
    let mut n = 0;
    put(out, &mut n, letter)?;
    put_hex(out, &mut n, f.id.raw(), if ext { 8 } else { 3 })?;
    // a Frame's length is one its kind has (Frame::new), so a code exists
    let code = if f.kind.is_fd() {
        dlc_of_len(f.len()).unwrap_or(0)
    } else {
        f.len() as u8
    };
    put_hex(out, &mut n, u32::from(code), 1)?;
    for &b in f.data() {
        put_hex(out, &mut n, u32::from(b), 2)?;
    }
    put(out, &mut n, b'\r')?;
    Ok(n)
}
