//! A kernel frame (standard id + payload) as an FDCAN frame, and back.
//!
//! As on the other buses (docs/bus.md): a payload of up to 8 bytes goes out
//! as a classic CAN frame, a longer one as CAN FD with bit-rate switch. The
//! kernel's codec already pads every FD payload to a CAN FD length (12, 16,
//! 20, 24, 32, 48, 64; `dswmpc_kernel::frames::DLC_LENGTHS`), so the DLC is
//! exact: a payload of any other length is refused here rather than rounded
//! up by the controller (which would put bytes on the bus the codec did not
//! write).

use dswmpc_kernel::frames::{CLASSIC_PAYLOAD, DLC_LENGTHS, MAX_PAYLOAD};
use fdcan::frame::{FrameFormat, RxFrameInfo, TxFrameHeader};
use fdcan::id::{Id, StandardId};

/// The largest 11-bit standard id.
pub const STANDARD_ID_MAX: u16 = 0x7FF;

/// Why a frame was not handed to the controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TxError {
    /// The id is above 0x7FF (the kernel's ids are all standard).
    Id(u16),
    /// The length is no CAN FD data length, or 0 (the `fdcan` crate sends a
    /// zero-length frame as a remote frame).
    Length(usize),
    /// The software transmit queue is full: the frame was dropped.
    QueueFull,
}

/// The DLC code of a payload length: 0..=8 for 0..=8 bytes, 9..=15 for 12,
/// 16, 20, 24, 32, 48, 64; `None` for any other length.
pub const fn dlc(len: usize) -> Option<u8> {
    let mut k = 0;
    while k < DLC_LENGTHS.len() {
        if DLC_LENGTHS[k] == len {
            return Some(k as u8);
        }
        k += 1;
    }
    None
}

/// The transmit header of a kernel frame: classic CAN up to 8 bytes, CAN FD
/// with bit-rate switch above.
pub fn tx_header(id: u16, len: usize) -> Result<TxFrameHeader, TxError> {
    let sid = StandardId::new(id).ok_or(TxError::Id(id))?;
    if len == 0 || dlc(len).is_none() {
        return Err(TxError::Length(len));
    }
    let classic = len <= CLASSIC_PAYLOAD;
    Ok(TxFrameHeader {
        len: len as u8,
        frame_format: if classic {
            FrameFormat::Standard
        } else {
            FrameFormat::Fdcan
        },
        id: Id::Standard(sid),
        bit_rate_switching: !classic,
        marker: None,
    })
}

/// What a received frame is to the node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RxKind {
    /// A data frame with a standard id: for the node, with this id and length.
    Data { id: u16, len: usize },
    /// An extended (29-bit) id: never the kernel's, and not to be confused
    /// with the standard id of the same number; dropped.
    Extended,
    /// A remote frame: the protocol has none; dropped.
    Remote,
}

/// Classify a received frame's header.
pub fn rx_kind(info: &RxFrameInfo) -> RxKind {
    if info.rtr {
        return RxKind::Remote;
    }
    match info.id {
        Id::Standard(s) => RxKind::Data {
            id: s.as_raw(),
            len: usize::from(info.len).min(MAX_PAYLOAD),
        },
        Id::Extended(_) => RxKind::Extended,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dswmpc_kernel::frames::{fd_length, Dims, FrameKind, Layout};

    /// RM0440, "DLC coding": the lengths of DLC 9..=15.
    #[test]
    fn dlc_codes_are_rm0440s() {
        for len in 0..=8 {
            assert_eq!(dlc(len), Some(len as u8));
        }
        for (len, code) in [
            (12, 9),
            (16, 10),
            (20, 11),
            (24, 12),
            (32, 13),
            (48, 14),
            (64, 15),
        ] {
            assert_eq!(dlc(len), Some(code));
        }
        let valid = (0..=64).filter(|&n| dlc(n).is_some()).count();
        assert_eq!(valid, 16);
        assert_eq!(dlc(65), None);
    }

    /// The codec's padding rounds to the lengths the DLC can say.
    #[test]
    fn codec_padding_matches_the_dlc() {
        for n in 0..=64 {
            let len = fd_length(n).unwrap();
            assert!(dlc(len).is_some(), "{n} -> {len}");
            assert!(len >= n);
            // the smallest such length
            assert!((n..len).all(|k| dlc(k).is_none()), "{n} -> {len}");
        }
        for body in 0..=62 {
            let l = Layout::for_body(body).unwrap();
            assert!(dlc(l.len).is_some());
        }
    }

    /// Every frame of every dimension the codec can encode goes out with an
    /// exact DLC, classic iff the codec chose CRC-8.
    #[test]
    fn every_kernel_frame_has_a_header() {
        let kinds = [
            FrameKind::Sync,
            FrameKind::Actuation,
            FrameKind::Measurement,
            FrameKind::Reference,
            FrameKind::Replan,
            FrameKind::Heartbeat,
        ];
        let mut seen = 0;
        for kind in kinds {
            for nx in 0..=16 {
                for nu in 0..=16 {
                    let Ok(l) = kind.layout(Dims { nx, nu }) else {
                        continue;
                    };
                    let id = kind.id(0x7F).unwrap();
                    let h = tx_header(id, l.len).unwrap();
                    assert_eq!(usize::from(h.len), l.len);
                    let classic = h.frame_format == FrameFormat::Standard;
                    assert_eq!(classic, l.is_classic(), "{kind:?} {nx} {nu}");
                    assert_eq!(h.bit_rate_switching, !classic);
                    seen += 1;
                }
            }
        }
        assert!(seen > 100);
    }

    #[test]
    fn bad_frames_are_refused() {
        assert_eq!(tx_header(0x800, 8).unwrap_err(), TxError::Id(0x800));
        assert_eq!(tx_header(0x80, 0).unwrap_err(), TxError::Length(0));
        assert_eq!(tx_header(0x80, 10).unwrap_err(), TxError::Length(10));
        assert_eq!(tx_header(0x80, 65).unwrap_err(), TxError::Length(65));
        let h = tx_header(0x7FF, 64).unwrap();
        assert_eq!(h.frame_format, FrameFormat::Fdcan);
        let h = tx_header(0x80, 8).unwrap();
        assert_eq!(h.frame_format, FrameFormat::Standard);
        assert!(!h.bit_rate_switching);
    }
}
