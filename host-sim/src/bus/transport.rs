//! One interface for the real buses: a station sends frames and receives the
//! others' with a timeout; which bus it is comes from a [`BusSpec`].

use super::CanFrame;
use std::fmt;
use std::io;
use std::net::IpAddr;
use std::str::FromStr;
use std::time::Duration;

/// A frame id that is never a kernel id: an extended (29-bit) id as received,
/// with this bit set, so that it cannot alias the standard id of the same
/// number (the kernel's codec then rejects it as an unknown id).
pub const EXTENDED_ID_FLAG: u32 = 0x8000_0000;

/// What a station received.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Received {
    /// A data frame (classic or FD).
    Frame(CanFrame),
    /// An error frame: the SocketCAN error class bits (`CAN_ERR_*`).
    Error(u32),
}

/// What a transport counted since it was opened.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct TransportStats {
    pub sent: u64,
    pub received: u64,
    /// Error frames received.
    pub error_frames: u64,
    /// Received frames dropped before the kernel's codec: remote frames,
    /// datagrams that are not a python-can message.
    pub malformed: u64,
    /// Frames the kernel dropped from this station's full receive queue
    /// (its drop count, read where the stats are taken); a run with any
    /// cannot be the in-process one.
    pub dropped: u64,
}

/// A real bus, as one station sees it.
pub trait Transport: Send {
    /// Put a frame on the bus.
    fn send(&mut self, frame: &CanFrame) -> io::Result<()>;
    /// The next frame of another station, or `None` once `timeout` passed.
    fn recv(&mut self, timeout: Duration) -> io::Result<Option<Received>>;
    /// Receive only the ids for which `accepts` holds (a node's acceptance
    /// filter: kernel filters on SocketCAN, checked on receipt elsewhere).
    fn set_filter(&mut self, accepts: &dyn Fn(u32) -> bool) -> io::Result<()>;
    fn stats(&self) -> TransportStats;
    /// The interface name of candump logs (`vcan0`, `udp239.74.163.2`).
    fn iface(&self) -> String;
}

/// Which bus (`--bus`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BusSpec {
    /// The simulator's in-process bus (one process, rounds of delivery).
    InProcess,
    /// A SocketCAN interface (`socketcan:vcan0`), CAN FD raw sockets.
    SocketCan { iface: String },
    /// python-can's `udp_multicast` interface (`udp-multicast` or
    /// `udp-multicast:GROUP:PORT`).
    UdpMulticast { group: IpAddr, port: u16 },
}

impl BusSpec {
    /// python-can's default IPv4 group and port of `udp_multicast`.
    pub const UDP_DEFAULT_GROUP: &'static str = "239.74.163.2";
    pub const UDP_DEFAULT_PORT: u16 = 43113;
}

impl fmt::Display for BusSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BusSpec::InProcess => write!(f, "inproc"),
            BusSpec::SocketCan { iface } => write!(f, "socketcan:{iface}"),
            BusSpec::UdpMulticast { group, port } => write!(f, "udp-multicast:{group}:{port}"),
        }
    }
}

impl FromStr for BusSpec {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let usage = "expected `inproc`, `socketcan:IFACE` or `udp-multicast[:GROUP:PORT]`";
        if s == "inproc" {
            return Ok(BusSpec::InProcess);
        }
        if let Some(iface) = s.strip_prefix("socketcan:") {
            // IFNAMSIZ is 16 with the terminating NUL
            if iface.is_empty() || iface.len() > 15 || iface.contains(['/', ' ', ':']) {
                return Err(format!("`{s}`: `{iface}` is not a network interface name"));
            }
            return Ok(BusSpec::SocketCan {
                iface: iface.to_string(),
            });
        }
        if s == "udp-multicast" {
            return Ok(BusSpec::UdpMulticast {
                group: Self::UDP_DEFAULT_GROUP
                    .parse()
                    .map_err(|_| usage.to_string())?,
                port: Self::UDP_DEFAULT_PORT,
            });
        }
        if let Some(rest) = s.strip_prefix("udp-multicast:") {
            // the port is after the last colon (an IPv6 group has colons)
            let (group, port) = rest
                .rsplit_once(':')
                .ok_or_else(|| format!("`{s}`: {usage}"))?;
            let group: IpAddr = group
                .trim_matches(['[', ']'])
                .parse()
                .map_err(|_| format!("`{s}`: `{group}` is not an IP address"))?;
            if !group.is_multicast() {
                return Err(format!("`{s}`: {group} is not a multicast group"));
            }
            let port: u16 = port
                .parse()
                .ok()
                .filter(|&p| p != 0)
                .ok_or_else(|| format!("`{s}`: `{port}` is not a port number"))?;
            return Ok(BusSpec::UdpMulticast { group, port });
        }
        Err(format!("`{s}`: {usage}"))
    }
}

impl BusSpec {
    /// The segment of station k of an isolated run (`run --isolate`: the
    /// plant is station 0, node i station i; a gateway, such as the fault
    /// injector of tests/python, forwards between the segments): UDP port
    /// + k, or the interface whose trailing number is + k (`vcan0` -> `vcan3`).
    pub fn station(&self, k: usize) -> Result<BusSpec, String> {
        match self {
            BusSpec::InProcess => Err("the in-process bus has no segments".into()),
            BusSpec::UdpMulticast { group, port } => u16::try_from(k)
                .ok()
                .and_then(|k| port.checked_add(k))
                .map(|port| BusSpec::UdpMulticast {
                    group: *group,
                    port,
                })
                .ok_or_else(|| format!("{self}: no port for station {k}")),
            BusSpec::SocketCan { iface } => {
                let stem = iface.trim_end_matches(|c: char| c.is_ascii_digit());
                let n: usize = iface[stem.len()..].parse().unwrap_or(0);
                Ok(BusSpec::SocketCan {
                    iface: format!("{stem}{}", n + k),
                })
            }
        }
    }
}

/// Every standard (11-bit) id for which `accepts` holds.
pub fn accepted_ids(accepts: &dyn Fn(u32) -> bool) -> Vec<u32> {
    (0..0x800).filter(|&id| accepts(id)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bus_specs_parse_and_print() {
        for s in [
            "inproc",
            "socketcan:vcan0",
            "udp-multicast:239.74.163.2:43113",
            "udp-multicast:ff15:7079:7468:6f6e:6465:6d6f:6d63:6173:43113",
        ] {
            assert_eq!(s.parse::<BusSpec>().unwrap().to_string(), s);
        }
        assert_eq!(
            "udp-multicast".parse::<BusSpec>().unwrap().to_string(),
            "udp-multicast:239.74.163.2:43113"
        );
        let v = "socketcan:vcan0".parse::<BusSpec>().unwrap();
        assert_eq!(v.station(3).unwrap().to_string(), "socketcan:vcan3");
        let u = "udp-multicast:239.1.2.3:5000".parse::<BusSpec>().unwrap();
        assert_eq!(
            u.station(2).unwrap().to_string(),
            "udp-multicast:239.1.2.3:5002"
        );
        for bad in [
            "can",
            "socketcan:",
            "socketcan:a/b",
            "udp-multicast:10.0.0.1:5",
            "udp-multicast:239.1.1.1",
            "udp-multicast:239.1.1.1:0",
        ] {
            assert!(bad.parse::<BusSpec>().is_err(), "{bad}");
        }
    }
}
