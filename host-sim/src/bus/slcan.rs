//! The host end of a serial CAN link (SLCAN, `dswmpc-slcan`): what python-can's
//! `slcan` interface does with a USB-CAN adapter, here on a byte stream (the
//! TCP socket of an emulated node's UART). The channel is opened as
//! python-can opens it (nominal and data bit rate, then `O`); frames are
//! lines, classic up to 8 bytes and CAN FD with bit-rate switch above, as on
//! the other buses.

use super::CanFrame;
use dswmpc_slcan::{encode_frame, Command, DecodeError, Decoder, Frame, Id, Kind, Message};
use std::io::{self, BufRead, BufReader, Read, Write};

/// The bit-rate codes sent at open: `S6` (500 kbit/s) and `Y2` (2 Mbit/s),
/// the bus of docs/bus.md.
pub const NOMINAL: u8 = 6;
pub const DATA: u8 = 2;

/// A frame's SLCAN form: classic up to 8 bytes, CAN FD with bit-rate switch
/// above; `None` for an id or length SLCAN cannot carry.
pub fn to_slcan(f: &CanFrame) -> Option<Frame> {
    let kind = if f.is_fd() {
        Kind::FdBrs
    } else {
        Kind::Classic
    };
    Frame::new(Id::standard(f.id)?, kind, &f.data)
}

/// A received SLCAN frame as the buses carry it; `None` for a remote frame.
/// Extended ids are flagged so that they never alias a kernel id.
pub fn from_slcan(f: &Frame) -> Option<CanFrame> {
    if f.kind == Kind::Remote {
        return None;
    }
    let id = if f.id.is_extended() {
        f.id.raw() | super::transport::EXTENDED_ID_FLAG
    } else {
        f.id.raw()
    };
    Some(CanFrame {
        id,
        data: f.data().to_vec(),
    })
}

/// Write one frame's line.
pub fn write_frame(w: &mut impl Write, f: &CanFrame) -> io::Result<()> {
    let frame = to_slcan(f).ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!(
                "id {:#x} with {} bytes is no SLCAN frame",
                f.id,
                f.data.len()
            ),
        )
    })?;
    let mut line = [0u8; dswmpc_slcan::MAX_LINE];
    let n = encode_frame(&frame, &mut line)
        .map_err(|e| io::Error::other(format!("SLCAN encode: {e:?}")))?;
    w.write_all(&line[..n])
}

/// Write one command's line.
pub fn write_command(w: &mut impl Write, c: Command) -> io::Result<()> {
    let mut line = [0u8; 4];
    let n = c
        .encode(&mut line)
        .map_err(|e| io::Error::other(format!("SLCAN encode {c:?}: {e:?}")))?;
    w.write_all(&line[..n])
}

/// Lines from a byte stream, decoded.
pub struct LineReader<R> {
    r: BufReader<R>,
    dec: Decoder,
}

impl<R: Read> LineReader<R> {
    pub fn new(r: R) -> Self {
        LineReader {
            r: BufReader::new(r),
            dec: Decoder::new(),
        }
    }

    /// The next line, reading as needed; `None` at the end of the stream. A
    /// read timeout of the stream comes back as its error.
    pub fn next_line(&mut self) -> io::Result<Option<Result<Message, DecodeError>>> {
        loop {
            let buf = self.r.fill_buf()?;
            if buf.is_empty() {
                return Ok(None);
            }
            let mut used = 0;
            let mut line = None;
            for &b in buf {
                used += 1;
                line = self.dec.push(b);
                if line.is_some() {
                    break;
                }
            }
            self.r.consume(used);
            if line.is_some() {
                return Ok(line);
            }
        }
    }
}

/// Open the channel as python-can does: the bit rates, then `O`; each must
/// be answered with `\r`.
pub fn open_channel<R: Read>(r: &mut LineReader<R>, w: &mut impl Write) -> io::Result<()> {
    for c in [
        Command::Bitrate(NOMINAL),
        Command::DataBitrate(DATA),
        Command::Open,
    ] {
        write_command(w, c)?;
        w.flush()?;
        match r.next_line()? {
            Some(Ok(Message::Command(Command::Empty))) => {}
            Some(Ok(Message::Bell)) => {
                return Err(io::Error::other(format!("SLCAN: {c:?} refused (BEL)")))
            }
            Some(other) => {
                return Err(io::Error::other(format!(
                    "SLCAN: {c:?} answered with {other:?}"
                )))
            }
            None => {
                return Err(io::Error::new(
                    io::ErrorKind::UnexpectedEof,
                    format!("SLCAN: the link closed before {c:?} was answered"),
                ))
            }
        }
    }
    Ok(())
}
