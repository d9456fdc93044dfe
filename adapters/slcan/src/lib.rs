//! dswmpc-slcan: SLCAN, the serial-line CAN protocol of the Lawicel CAN232
//! and of USB-CAN adapters such as the CANable, with the CAN FD extension of
//! the CANable 2.0 firmware, as python-can's `slcan` interface speaks it.
//!
//! Every message is one ASCII line ended by `\r`:
//!
//! | line | meaning |
//! |---|---|
//! | `tIIILDD..` / `TIIIIIIIILDD..` | classic data frame, 11-bit / 29-bit id, L = 0-8 bytes |
//! | `rIIIL` / `RIIIIIIIIL` | classic remote frame |
//! | `dIIIL..` / `DIIIIIIIIL..` | CAN FD frame, L the DLC code 0-F (0-8, 12, 16, 20, 24, 32, 48, 64 bytes) |
//! | `bIIIL..` / `BIIIIIIIIL..` | CAN FD frame with bit-rate switch |
//! | `O`, `L`, `C` | open the channel, open listen-only, close it |
//! | `Sn`, `Yn` | nominal bit rate (0-9: 10 k .. 1 M, 83.3 k), data bit rate (CAN FD) |
//! | `V`, `N` | version, serial number |
//!
//! The adapter answers a command with `\r` (done) or BEL (0x07, refused).
//!
//! The codec is sans-IO: the [`Decoder`] takes bytes as they come from the
//! serial line and gives each complete line, parsed; [`encode_frame`] and
//! [`Command::encode`] write a line into a caller's buffer. Nothing
//! allocates and nothing panics, on any input: the property tests and the
//! fuzz target `slcan` (`fuzz/`) run [`fuzz_decode`] on arbitrary bytes.
//!
//! ```
//! use dswmpc_slcan::{encode_frame, Decoder, Frame, Id, Kind, Message};
//! let f = Frame::new(Id::standard(0x080).unwrap(), Kind::FdBrs, &[1, 2, 3]).unwrap();
//! let mut line = [0u8; dswmpc_slcan::MAX_LINE];
//! let n = encode_frame(&f, &mut line).unwrap();
//! assert_eq!(&line[..n], b"b0803010203\r");
//! let mut dec = Decoder::new();
//! let got = line[..n].iter().find_map(|&b| dec.push(b));
//! assert_eq!(got, Some(Ok(Message::Frame(f))));
//! ```
#![no_std]
#![forbid(unsafe_code)]

mod command;
mod decode;
mod encode;
mod frame;
mod fuzz;

pub use command::Command;
pub use decode::{parse, DecodeError, Decoder, Message};
pub use encode::{encode_frame, EncodeError, BELL, OK};
pub use frame::{dlc_of_len, len_of_dlc, Frame, Id, Kind, MAX_DATA};
pub use fuzz::{fuzz_decode, FuzzFailure};

/// The longest line: `B`, an 8-digit id, the length code, 64 bytes in hex
/// and the `\r`.
pub const MAX_LINE: usize = 1 + 8 + 1 + 2 * MAX_DATA + 1;
