//! The body of the fuzz target `slcan` (`fuzz/fuzz_targets/slcan.rs`), a
//! plain function so that the crate's property tests run it on stable.

use crate::{encode_frame, Command, Decoder, Message, MAX_LINE};

/// What the fuzz body found wrong with an input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FuzzFailure {
    /// The decoder gave a result where no line ended, or none where one did.
    LineCount { ends: usize, results: usize },
    /// A decoded frame or command does not encode.
    Unencodable,
    /// A decoded message re-encodes to a line that decodes to another one.
    RoundTrip,
}

/// Feed `data` to a [`Decoder`] byte by byte: exactly one result per `\r`
/// or BEL, and every frame and known command decoded re-encodes to a line that
/// decodes to the same message.
pub fn fuzz_decode(data: &[u8]) -> Result<(), FuzzFailure> {
    let mut dec = Decoder::new();
    let (mut ends, mut results) = (0usize, 0usize);
    for &b in data {
        ends += usize::from(b == b'\r' || b == 0x07);
        let Some(got) = dec.push(b) else { continue };
        results += 1;
        if let Ok(m) = got {
            round_trip(&m)?;
        }
    }
    if ends != results {
        return Err(FuzzFailure::LineCount { ends, results });
    }
    Ok(())
}

fn round_trip(m: &Message) -> Result<(), FuzzFailure> {
    let mut line = [0u8; MAX_LINE];
    let n = match m {
        Message::Frame(f) => encode_frame(f, &mut line),
        // an unknown or malformed command (`Ct`, `S12`) is what is refused
        // with BEL: it has no line of its own to come back from
        Message::Command(Command::Other(_)) | Message::Bell => return Ok(()),
        Message::Command(c) => c.encode(&mut line),
    }
    .map_err(|_| FuzzFailure::Unencodable)?;
    let mut dec = Decoder::new();
    let again = line
        .get(..n)
        .unwrap_or(&[])
        .iter()
        .find_map(|&b| dec.push(b));
    match again {
        Some(Ok(ref a)) if a == m => Ok(()),
        _ => Err(FuzzFailure::RoundTrip),
    }
}
