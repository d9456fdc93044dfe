//! python-can's `udp_multicast` interface, byte for byte: one msgpack map per
//! datagram with the keys of python-can 4.6's `pack_message`, in its order
//! (`msgpack.packb(.., use_bin_type=True)`: string keys, `data` as bin), sent to
//! a multicast group (default 239.74.163.2, port 43113). python-can's tools
//! (`python -m can.logger -i udp_multicast -c 239.74.163.2`, `can.viewer`,
//! `can.player`) join such a bus as peers.
//!
//! Every station on the host shares the port (SO_REUSEADDR and SO_REUSEPORT,
//! as python-can sets them) and the kernel loops every datagram back to every
//! member, the sender included; a station sends from its own ephemeral port
//! and drops the datagrams that come from it. Run it in a network namespace of
//! its own (tests/python/README): multicast in the machine's default namespace
//! can leave the machine.

use super::transport::{Received, Transport, TransportStats, EXTENDED_ID_FLAG};
use super::CanFrame;
use serde::{Deserialize, Serialize};
use socket2::{Domain, Protocol, Socket, Type};
use std::io;
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr, UdpSocket};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// SocketCAN's error-frame flag in an id word (`CAN_ERR_FLAG`).
const CAN_ERR_FLAG: u32 = 0x2000_0000;

/// python-can's `Message` as `pack_message` writes it (field order = key order).
#[derive(Debug, Serialize)]
struct WireOut<'a> {
    timestamp: f64,
    arbitration_id: u32,
    is_extended_id: bool,
    is_remote_frame: bool,
    is_error_frame: bool,
    channel: Option<&'a str>,
    dlc: u8,
    #[serde(with = "serde_bytes")]
    data: &'a [u8],
    is_fd: bool,
    bitrate_switch: bool,
    error_state_indicator: bool,
}

/// A received message: python-can's keys; the ones it may omit or that we do
/// not use are defaulted (`unpack_message` passes the map to `Message(**map)`).
#[derive(Debug, Deserialize)]
struct WireIn {
    arbitration_id: u32,
    #[serde(default)]
    is_extended_id: bool,
    #[serde(default)]
    is_remote_frame: bool,
    #[serde(default)]
    is_error_frame: bool,
    #[serde(default, with = "serde_bytes")]
    data: Vec<u8>,
}

/// The msgpack datagram of `frame` as python-can 4.6 packs it.
pub fn pack(frame: &CanFrame, timestamp: f64) -> Vec<u8> {
    let fd = frame.is_fd();
    let msg = WireOut {
        timestamp,
        arbitration_id: frame.id,
        is_extended_id: false,
        is_remote_frame: false,
        is_error_frame: false,
        channel: None,
        dlc: frame.data.len().min(64) as u8,
        data: &frame.data,
        is_fd: fd,
        bitrate_switch: fd,
        error_state_indicator: false,
    };
    // a struct of plain fields always serializes
    rmp_serde::to_vec_named(&msg).unwrap_or_default()
}

/// What a datagram carries: a frame, an error frame, or `None` for anything
/// that is not a python-can data or error message (remote frames, garbage).
pub fn unpack(datagram: &[u8]) -> Option<Received> {
    let m: WireIn = rmp_serde::from_slice(datagram).ok()?;
    if m.is_error_frame {
        return Some(Received::Error(m.arbitration_id & !CAN_ERR_FLAG));
    }
    if m.is_remote_frame || m.data.len() > 64 {
        return None;
    }
    let id = if m.is_extended_id {
        (m.arbitration_id & 0x1FFF_FFFF) | EXTENDED_ID_FLAG
    } else if m.arbitration_id < 0x800 {
        m.arbitration_id
    } else {
        return None; // not a standard id
    };
    Some(Received::Frame(CanFrame { id, data: m.data }))
}

/// A station on a python-can UDP multicast bus.
pub struct UdpMulticast {
    rx: UdpSocket,
    tx: UdpSocket,
    dest: SocketAddr,
    own_port: u16,
    filter: Option<Vec<bool>>,
    group: IpAddr,
    stats: TransportStats,
}

impl UdpMulticast {
    /// Join `group` on `port` (IPv4 or IPv6).
    pub fn open(group: IpAddr, port: u16, queue: super::Queue) -> io::Result<Self> {
        let domain = match group {
            IpAddr::V4(_) => Domain::IPV4,
            IpAddr::V6(_) => Domain::IPV6,
        };
        let rx = Socket::new(domain, Type::DGRAM, Some(Protocol::UDP))?;
        rx.set_reuse_address(true)?;
        rx.set_reuse_port(true)?;
        let any: SocketAddr = match group {
            IpAddr::V4(_) => (Ipv4Addr::UNSPECIFIED, port).into(),
            IpAddr::V6(_) => (Ipv6Addr::UNSPECIFIED, port).into(),
        };
        rx.bind(&any.into())?;
        #[cfg(target_os = "linux")]
        if queue == super::Queue::Deep {
            super::queue::grow(std::os::fd::AsFd::as_fd(&rx))?;
        }
        #[cfg(not(target_os = "linux"))]
        let _ = queue;
        let tx = Socket::new(domain, Type::DGRAM, Some(Protocol::UDP))?;
        match group {
            IpAddr::V4(g) => {
                rx.join_multicast_v4(&g, &Ipv4Addr::UNSPECIFIED)?;
                tx.set_multicast_ttl_v4(1)?; // python-can's default hop limit
                tx.set_multicast_loop_v4(true)?;
                tx.bind(&SocketAddr::from((Ipv4Addr::UNSPECIFIED, 0)).into())?;
            }
            IpAddr::V6(g) => {
                rx.join_multicast_v6(&g, 0)?;
                tx.set_multicast_hops_v6(1)?;
                tx.set_multicast_loop_v6(true)?;
                tx.bind(&SocketAddr::from((Ipv6Addr::UNSPECIFIED, 0)).into())?;
            }
        }
        let (rx, tx) = (UdpSocket::from(rx), UdpSocket::from(tx));
        let own_port = tx.local_addr()?.port();
        Ok(UdpMulticast {
            rx,
            tx,
            dest: SocketAddr::new(group, port),
            own_port,
            filter: None,
            group,
            stats: TransportStats::default(),
        })
    }
}

impl Transport for UdpMulticast {
    fn send(&mut self, frame: &CanFrame) -> io::Result<()> {
        let now = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64());
        self.tx.send_to(&pack(frame, now), self.dest)?;
        self.stats.sent += 1;
        Ok(())
    }

    fn recv(&mut self, timeout: Duration) -> io::Result<Option<Received>> {
        let deadline = std::time::Instant::now() + timeout;
        let mut buf = [0u8; 4096]; // python-can's max_buffer
        loop {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            self.rx.set_read_timeout(Some(left))?;
            let (n, from) = match self.rx.recv_from(&mut buf) {
                Ok(r) => r,
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                    ) =>
                {
                    return Ok(None)
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            };
            if from.port() == self.own_port {
                continue; // our own datagram, looped back
            }
            match unpack(&buf[..n]) {
                None => self.stats.malformed += 1,
                Some(Received::Error(e)) => {
                    self.stats.error_frames += 1;
                    return Ok(Some(Received::Error(e)));
                }
                Some(Received::Frame(f)) => {
                    let wanted = self
                        .filter
                        .as_ref()
                        .is_none_or(|ok| ok.get(f.id as usize).copied().unwrap_or(false));
                    if wanted {
                        self.stats.received += 1;
                        return Ok(Some(Received::Frame(f)));
                    }
                }
            }
        }
    }

    fn set_filter(&mut self, accepts: &dyn Fn(u32) -> bool) -> io::Result<()> {
        self.filter = Some((0..0x800).map(accepts).collect());
        Ok(())
    }

    fn stats(&self) -> TransportStats {
        #[cfg(target_os = "linux")]
        let dropped = super::queue::dropped(std::os::fd::AsFd::as_fd(&self.rx));
        #[cfg(not(target_os = "linux"))]
        let dropped = 0;
        TransportStats {
            dropped,
            ..self.stats
        }
    }

    fn iface(&self) -> String {
        format!("udp{}", self.group)
    }
}
