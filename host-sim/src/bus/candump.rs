//! `candump -L` logs: written by every transport (`--candump FILE`), read by
//! `dswmpc-sim replay`.
//!
//! A line is `(SECONDS.MICROS) IFACE ID#DATA` for a classic frame and
//! `ID##F DATA` for a CAN FD frame, F the FD flags as one hex digit (1: bit-rate
//! switch, 2: error state indicator), as can-utils' `candump -L` and `-l`
//! write them and `canplayer` reads them. python-can's `can.Logger` (its
//! `CanutilsLogWriter`, for a `.log` file) writes the same lines with a
//! direction flag after them, `R` (received) or `T` (sent by its bus), and an
//! error frame as `20000080#` with no data: both are read too.

use super::transport::{Received, Transport, TransportStats};
use super::CanFrame;
use std::io::{self, Write};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// One `candump -L` line (the kernel's FD frames are sent with bit-rate switch).
pub fn candump_line(time_us: u64, iface: &str, f: &CanFrame) -> String {
    let data: String = f.data.iter().map(|b| format!("{b:02X}")).collect();
    let sep = if f.is_fd() { "##1" } else { "#" };
    format!(
        "({}.{:06}) {iface} {:03X}{sep}{data}",
        time_us / 1_000_000,
        time_us % 1_000_000,
        f.id
    )
}

/// One line of a log, read back.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogLine {
    pub time_us: u64,
    pub iface: String,
    /// A data frame, or an error frame's class bits.
    pub frame: Received,
}

/// Parse one `candump -L` line (with python-can's direction flag or
/// without); `Err` says what is wrong with it.
pub fn parse_line(line: &str) -> Result<LogLine, String> {
    let mut parts = line.split_whitespace();
    let (Some(time), Some(iface), Some(body), direction, None) = (
        parts.next(),
        parts.next(),
        parts.next(),
        parts.next(),
        parts.next(),
    ) else {
        return Err("expected `(TIME) IFACE ID#DATA`, then `R` or `T` or nothing".into());
    };
    if direction.is_some_and(|d| d != "R" && d != "T") {
        return Err("the direction flag after the frame is not `R` or `T`".into());
    }
    let time = time
        .strip_prefix('(')
        .and_then(|t| t.strip_suffix(')'))
        .ok_or("the time is not in parentheses")?;
    let (secs, micros) = time.split_once('.').ok_or("the time has no fraction")?;
    let secs: u64 = secs.parse().map_err(|_| "the time is not a number")?;
    if micros.len() != 6 {
        return Err("the time's fraction is not 6 digits".into());
    }
    let micros: u64 = micros.parse().map_err(|_| "the time is not a number")?;
    let (id, rest) = body.split_once('#').ok_or("no `#` between id and data")?;
    let id = u32::from_str_radix(id, 16).map_err(|_| format!("`{id}` is not a hex id"))?;
    let (fd, data) = match rest.strip_prefix('#') {
        Some(fd) => {
            let flags = fd.get(..1).ok_or("no FD flags after `##`")?;
            u8::from_str_radix(flags, 16).map_err(|_| "bad FD flags")?;
            (true, &fd[1..])
        }
        None => (false, rest),
    };
    if data.starts_with('R') {
        return Err("a remote frame".into());
    }
    if data.len() % 2 != 0 || data.len() > 128 || (!fd && data.len() > 16) {
        return Err(format!("`{data}` is not a frame's payload"));
    }
    let bytes = (0..data.len() / 2)
        .map(|k| u8::from_str_radix(&data[2 * k..2 * k + 2], 16))
        .collect::<Result<Vec<u8>, _>>()
        .map_err(|_| format!("`{data}` is not hex"))?;
    // an error frame has CAN_ERR_FLAG in its (8-digit) id
    let frame = if id & 0x2000_0000 != 0 {
        Received::Error(id & 0x1FFF_FFFF)
    } else if id < 0x800 && body.find('#') == Some(3) {
        Received::Frame(CanFrame { id, data: bytes })
    } else {
        Received::Frame(CanFrame {
            id: (id & 0x1FFF_FFFF) | super::transport::EXTENDED_ID_FLAG,
            data: bytes,
        })
    };
    Ok(LogLine {
        time_us: secs * 1_000_000 + micros,
        iface: iface.to_string(),
        frame,
    })
}

fn now_us() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as u64)
}

/// A transport that logs every frame it sends and receives, in wall-clock
/// time, as `candump -L` lines (a plant station sees the whole bus).
pub struct Logged {
    inner: Box<dyn Transport>,
    log: Box<dyn Write + Send>,
    iface: String,
}

impl Logged {
    pub fn new(inner: Box<dyn Transport>, log: Box<dyn Write + Send>) -> Self {
        let iface = inner.iface();
        Logged { inner, log, iface }
    }

    fn write(&mut self, f: &CanFrame) {
        let _ = writeln!(self.log, "{}", candump_line(now_us(), &self.iface, f));
    }
}

impl Transport for Logged {
    fn send(&mut self, frame: &CanFrame) -> io::Result<()> {
        self.inner.send(frame)?;
        self.write(frame);
        Ok(())
    }

    fn recv(&mut self, timeout: Duration) -> io::Result<Option<Received>> {
        let r = self.inner.recv(timeout)?;
        match &r {
            Some(Received::Frame(f)) => self.write(f),
            Some(Received::Error(bits)) => {
                let t = now_us();
                let _ = writeln!(
                    self.log,
                    "({}.{:06}) {} {:08X}#0000000000000000",
                    t / 1_000_000,
                    t % 1_000_000,
                    self.iface,
                    bits | 0x2000_0000
                );
            }
            None => {}
        }
        Ok(r)
    }

    fn set_filter(&mut self, accepts: &dyn Fn(u32) -> bool) -> io::Result<()> {
        self.inner.set_filter(accepts)
    }

    fn stats(&self) -> TransportStats {
        self.inner.stats()
    }

    fn iface(&self) -> String {
        self.iface.clone()
    }
}

impl Drop for Logged {
    fn drop(&mut self) {
        let _ = self.log.flush();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_round_trip() {
        let classic = CanFrame {
            id: 0x080,
            data: vec![1, 0, 0, 0, 0xAB],
        };
        let fd = CanFrame {
            id: 0x202,
            data: (0..20).collect(),
        };
        for f in [classic, fd] {
            let line = candump_line(1_700_000_000_123_456, "vcan0", &f);
            let back = parse_line(&line).unwrap();
            assert_eq!(back.time_us, 1_700_000_000_123_456);
            assert_eq!(back.iface, "vcan0");
            assert_eq!(back.frame, Received::Frame(f));
        }
        assert_eq!(
            candump_line(
                1_000_001,
                "vcan0",
                &CanFrame {
                    id: 0x202,
                    data: vec![0; 12]
                }
            ),
            "(1.000001) vcan0 202##1000000000000000000000000"
        );
        let err = parse_line("(1.000000) vcan0 20000004#0000000000000000").unwrap();
        assert_eq!(err.frame, Received::Error(4));
        // python-can 4.6's CanutilsLogWriter: the direction flag, FD flags 0
        // (no bit-rate switch), and its error frame with no data
        let rx = parse_line("(1798052252.921774) vcan0 080#0000000001004B T").unwrap();
        assert_eq!(rx.time_us, 1_798_052_252_921_774);
        assert_eq!(
            rx.frame,
            Received::Frame(CanFrame {
                id: 0x080,
                data: vec![0, 0, 0, 0, 1, 0, 0x4B]
            })
        );
        let fd = parse_line("(1.000001) 239.74.163.2 202##0000102030405060708090A0B R").unwrap();
        assert_eq!(fd.iface, "239.74.163.2");
        assert!(matches!(fd.frame, Received::Frame(ref f) if f.id == 0x202 && f.data.len() == 12));
        let err = parse_line("(2.000000) vcan0 20000080#").unwrap();
        assert_eq!(err.frame, Received::Error(0x80));
        for bad in [
            "",
            "(1.0) vcan0 080#00",
            "(1.000000) vcan0 080#0",
            "(x) a b",
            "(1.000000) vcan0 080#00 X",
            "(1.000000) vcan0 080#00 R extra",
        ] {
            assert!(parse_line(bad).is_err(), "{bad}");
        }
    }
}
