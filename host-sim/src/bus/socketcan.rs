//! A SocketCAN station (`socketcan:vcan0`, `socketcan:can0`) through the
//! `socketcan` crate: a CAN FD raw socket (classic frames for payloads of up
//! to 8 bytes, FD frames with bit-rate switch above), the node's acceptance
//! filter as kernel filters, every error class enabled and counted, the
//! receive queue of its [`super::Queue`].

use super::transport::{accepted_ids, Received, Transport, TransportStats, EXTENDED_ID_FLAG};
use super::CanFrame;
use socketcan::{
    CanAnyFrame, CanDataFrame, CanFdFrame, CanFdSocket, CanFilter, EmbeddedFrame, Frame,
    ShouldRetry, Socket, SocketOptions, StandardId,
};
use std::io;
use std::os::fd::AsFd;
use std::time::Duration;

/// A station on a SocketCAN interface.
pub struct SocketCan {
    socket: CanFdSocket,
    iface: String,
    stats: TransportStats,
}

impl SocketCan {
    /// Open `iface` (it must exist and be up; for CAN FD its MTU is 72).
    pub fn open(iface: &str, queue: super::Queue) -> io::Result<Self> {
        let socket = CanFdSocket::open(iface).map_err(|e| {
            io::Error::new(
                e.kind(),
                format!("socketcan:{iface}: {e} (is the interface up, with mtu 72 for CAN FD?)"),
            )
        })?;
        socket.set_error_filter_accept_all()?;
        if queue == super::Queue::Deep {
            super::queue::grow(socket.as_fd())?;
        }
        Ok(SocketCan {
            socket,
            iface: iface.to_string(),
            stats: TransportStats::default(),
        })
    }
}

impl Transport for SocketCan {
    fn send(&mut self, frame: &CanFrame) -> io::Result<()> {
        let bad = || io::Error::new(io::ErrorKind::InvalidInput, format!("{frame:?}"));
        let id = u16::try_from(frame.id)
            .ok()
            .and_then(StandardId::new)
            .ok_or_else(bad)?;
        let any = if frame.is_fd() {
            let mut fd = CanFdFrame::new(id, &frame.data).ok_or_else(bad)?;
            fd.set_brs(true);
            CanAnyFrame::Fd(fd)
        } else {
            CanAnyFrame::Normal(CanDataFrame::new(id, &frame.data).ok_or_else(bad)?)
        };
        self.socket.write_frame(&any)?;
        self.stats.sent += 1;
        Ok(())
    }

    fn recv(&mut self, timeout: Duration) -> io::Result<Option<Received>> {
        if timeout.is_zero() {
            return Ok(None);
        }
        let frame = match self.socket.read_frame_timeout(timeout) {
            Ok(f) => f,
            Err(e)
                if e.should_retry()
                    || matches!(
                        e.kind(),
                        io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock
                    ) =>
            {
                return Ok(None)
            }
            Err(e) => return Err(e),
        };
        let (id, extended, data) = match &frame {
            CanAnyFrame::Normal(f) => (f.raw_id(), f.is_extended(), f.data().to_vec()),
            CanAnyFrame::Fd(f) => (f.raw_id(), f.is_extended(), f.data().to_vec()),
            CanAnyFrame::Error(e) => {
                self.stats.error_frames += 1;
                return Ok(Some(Received::Error(e.error_bits())));
            }
            CanAnyFrame::Remote(_) => {
                self.stats.malformed += 1;
                return Ok(None);
            }
        };
        self.stats.received += 1;
        let id = if extended { id | EXTENDED_ID_FLAG } else { id };
        Ok(Some(Received::Frame(CanFrame { id, data })))
    }

    fn set_filter(&mut self, accepts: &dyn Fn(u32) -> bool) -> io::Result<()> {
        // one exact-match rule per standard id (CAN_SFF_MASK; the EFF bit in
        // the mask keeps extended frames of the same number out)
        let filters: Vec<CanFilter> = accepted_ids(accepts)
            .into_iter()
            .map(|id| CanFilter::new(id, 0x7FF | 0x8000_0000))
            .collect();
        self.socket.set_filters(&filters)
    }

    fn stats(&self) -> TransportStats {
        TransportStats {
            dropped: super::queue::dropped(self.socket.as_fd()),
            ..self.stats
        }
    }

    fn iface(&self) -> String {
        self.iface.clone()
    }
}
