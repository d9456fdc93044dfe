//! SLCAN lines into frames and commands.

use crate::command::Command;
use crate::frame::{len_of_dlc, Frame, Id, Kind};
use crate::MAX_LINE;

/// One parsed line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Message {
    Frame(Frame),
    /// A command, or (from an adapter) an empty line: the answer "done".
    Command(Command),
    /// BEL: an adapter refused a command.
    Bell,
}

/// Why a line is not a message. The line is dropped; the next one decodes
/// on its own.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DecodeError {
    /// Longer than [`MAX_LINE`] before its `\r`.
    TooLong,
    /// A BEL in the middle of a line.
    Interrupted,
    /// The id is not hex, or above 0x7FF (standard) or 0x1FFF_FFFF (extended).
    BadId,
    /// The length code is missing, not a digit, or above 8 for a classic frame.
    BadLength,
    /// A data digit is not hex.
    BadHex,
    /// The data digits are not two per byte of the length code.
    WrongLength,
}

/// Parse one line, without its `\r`.
pub fn parse(line: &[u8]) -> Result<Message, DecodeError> {
    let Some((&letter, rest)) = line.split_first() else {
        return Ok(Message::Command(Command::Empty));
    };
    let (kind, extended) = match letter {
        b't' => (Kind::Classic, false),
        b'T' | b'x' => (Kind::Classic, true),
        b'r' => (Kind::Remote, false),
        b'R' => (Kind::Remote, true),
        b'd' => (Kind::Fd, false),
        b'D' => (Kind::Fd, true),
        b'b' => (Kind::FdBrs, false),
        b'B' => (Kind::FdBrs, true),
        _ => return Ok(Message::Command(Command::parse(line))),
    };
    parse_frame(rest, kind, extended).map(Message::Frame)
}

fn hex(b: u8) -> Option<u8> {
    match b {
        b'0'..=b'9' => Some(b - b'0'),
        b'a'..=b'f' => Some(b - b'a' + 10),
        b'A'..=b'F' => Some(b - b'A' + 10),
        _ => None,
    }
}

fn parse_frame(rest: &[u8], kind: Kind, extended: bool) -> Result<Frame, DecodeError> {
    let digits = if extended { 8 } else { 3 };
    let (id_digits, rest) = rest.split_at_checked(digits).ok_or(DecodeError::BadId)?;
    let raw = id_digits
        .iter()
        .try_fold(0u32, |acc, &d| hex(d).map(|v| (acc << 4) | u32::from(v)));
    let id = raw
        .and_then(|r| {
            if extended {
                Id::extended(r)
            } else {
                Id::standard(r)
            }
        })
        .ok_or(DecodeError::BadId)?;
    let (&code, data) = rest.split_first().ok_or(DecodeError::BadLength)?;
    let code = hex(code).ok_or(DecodeError::BadLength)?;
    let len = if kind.is_fd() {
        len_of_dlc(code).ok_or(DecodeError::BadLength)?
    } else if code <= 8 {
        usize::from(code)
    } else {
        return Err(DecodeError::BadLength);
    };
    if kind == Kind::Remote {
        return if data.is_empty() {
            Frame::remote(id, len).ok_or(DecodeError::BadLength)
        } else {
            Err(DecodeError::WrongLength)
        };
    }
    if data.len() != 2 * len {
        return Err(DecodeError::WrongLength);
    }
    let mut bytes = [0u8; crate::MAX_DATA];
    for (b, pair) in bytes.iter_mut().zip(data.chunks_exact(2)) {
        let (Some(hi), Some(lo)) = (
            pair.first().and_then(|&c| hex(c)),
            pair.get(1).and_then(|&c| hex(c)),
        ) else {
            return Err(DecodeError::BadHex);
        };
        *b = (hi << 4) | lo;
    }
    let payload = bytes.get(..len).ok_or(DecodeError::WrongLength)?;
    Frame::new(id, kind, payload).ok_or(DecodeError::BadLength)
}

/// Lines from a byte stream: [`Decoder::push`] each byte as it arrives.
#[derive(Debug, Clone)]
pub struct Decoder {
    buf: [u8; MAX_LINE],
    len: usize,
    overlong: bool,
}

impl Default for Decoder {
    fn default() -> Self {
        Self::new()
    }
}

impl Decoder {
    pub const fn new() -> Self {
        Decoder {
            buf: [0; MAX_LINE],
            len: 0,
            overlong: false,
        }
    }

    /// Take one byte; at the end of a line (`\r`, or a BEL) its message, or
    /// why it is none. A `\n` before a line is skipped (CR LF senders).
    pub fn push(&mut self, byte: u8) -> Option<Result<Message, DecodeError>> {
        match byte {
            b'\r' => {
                let line = if self.overlong {
                    Err(DecodeError::TooLong)
                } else {
                    parse(self.buf.get(..self.len).unwrap_or(&[]))
                };
                self.reset();
                Some(line)
            }
            0x07 => {
                let partial = self.len > 0 || self.overlong;
                self.reset();
                Some(if partial {
                    Err(DecodeError::Interrupted)
                } else {
                    Ok(Message::Bell)
                })
            }
            b'\n' if self.len == 0 && !self.overlong => None,
            _ => {
                match self.buf.get_mut(self.len) {
                    Some(slot) => {
                        *slot = byte;
                        self.len += 1;
                    }
                    None => self.overlong = true,
                }
                None
            }
        }
    }

    fn reset(&mut self) {
        self.len = 0;
        self.overlong = false;
    }
}
