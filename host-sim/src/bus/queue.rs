//! A station's receive queue in the kernel. A station that is not scheduled
//! for a while (a loaded machine, a node in an emulated VM) finds its
//! neighbours' frames queued in its socket; when the queue is full the kernel
//! drops the next frame, and the run then differs from the in-process one
//! without an error anywhere. So a host station asks for a queue far beyond
//! the frames of any tick ([`super::Queue::Deep`]), and every station reads
//! the kernel's drop count back into its counters
//! ([`TransportStats::dropped`](super::TransportStats)).
//!
//! Both go through `setsockopt`/`getsockopt` of `SOL_SOCKET`, the safe
//! wrappers of the `socketcan` crate's [`SocketOptions`], which work on any
//! socket (the UDP ones too).

use socketcan::SocketOptions;
use std::os::fd::{AsRawFd, BorrowedFd, RawFd};

/// The receive queue each station asks for: about 4,000 CAN FD frames (the
/// kernel charges a frame's buffer, not its bytes), where a switch tick of
/// the largest plant in the tests carries some hundreds.
pub const RECEIVE_QUEUE_BYTES: i32 = 4 << 20;

/// Any socket, for `SocketOptions`' option calls.
struct Sock<'a>(BorrowedFd<'a>);

impl AsRawFd for Sock<'_> {
    fn as_raw_fd(&self) -> RawFd {
        self.0.as_raw_fd()
    }
}

impl SocketOptions for Sock<'_> {}

/// Ask for a receive queue of [`RECEIVE_QUEUE_BYTES`]: beyond
/// `net.core.rmem_max` where the process may (`SO_RCVBUFFORCE`, with
/// CAP_NET_ADMIN), else up to it (`SO_RCVBUF`). Returns the size the kernel
/// granted.
pub fn grow(fd: BorrowedFd<'_>) -> std::io::Result<i32> {
    let s = Sock(fd);
    let want = RECEIVE_QUEUE_BYTES;
    if s.set_socket_option_int(libc::SOL_SOCKET, libc::SO_RCVBUFFORCE, want)
        .is_err()
    {
        s.set_socket_option_int(libc::SOL_SOCKET, libc::SO_RCVBUF, want)?;
    }
    s.get_socket_option_int(libc::SOL_SOCKET, libc::SO_RCVBUF)
}

/// The frames (datagrams) the kernel dropped from this socket's receive queue
/// since it was opened (`SO_MEMINFO`'s `SK_MEMINFO_DROPS`); 0 where the
/// kernel does not say.
pub fn dropped(fd: BorrowedFd<'_>) -> u64 {
    // the counters up to and with the drops (older kernels know no more)
    let at = 4 * libc::SK_MEMINFO_DROPS as usize;
    let mut buf = [0u8; 4 * (libc::SK_MEMINFO_DROPS as usize + 1)];
    match Sock(fd).get_socket_option_bytes(libc::SOL_SOCKET, libc::SO_MEMINFO, &mut buf) {
        Ok(n) if n >= at + 4 => {
            let mut w = [0u8; 4];
            w.copy_from_slice(&buf[at..at + 4]);
            u64::from(u32::from_ne_bytes(w))
        }
        _ => 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::UdpSocket;
    use std::os::fd::AsFd;

    #[test]
    fn a_socket_gets_a_larger_queue_and_counts_no_drops_when_idle() {
        let s = UdpSocket::bind("127.0.0.1:0").unwrap();
        let before = Sock(s.as_fd())
            .get_socket_option_int(libc::SOL_SOCKET, libc::SO_RCVBUF)
            .unwrap();
        let granted = grow(s.as_fd()).unwrap();
        assert!(granted > before, "{granted} <= {before}");
        assert_eq!(dropped(s.as_fd()), 0);
    }

    #[test]
    fn a_full_queue_is_counted() {
        // a small queue, flooded without reading: the kernel drops and says so
        let rx = UdpSocket::bind("127.0.0.1:0").unwrap();
        Sock(rx.as_fd())
            .set_socket_option_int(libc::SOL_SOCKET, libc::SO_RCVBUF, 4096)
            .unwrap();
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        let to = rx.local_addr().unwrap();
        for _ in 0..200 {
            tx.send_to(&[0u8; 64], to).unwrap();
        }
        assert!(dropped(rx.as_fd()) > 0);
    }
}
