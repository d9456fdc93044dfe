//! The frames on the wire (`frames::wire`): the bit counts of one frame,
//! checked against the formulas' sources by hand, and the frames of each
//! kind of tick on a small plant.

use dswmpc_kernel::frames::wire::*;
use dswmpc_kernel::frames::{Dims, FrameKind, Heartbeat, Measurement, Reference};

const R: BitRates = BitRates::FD_500K_2M;

#[test]
fn classic_frame_bits_are_davis_et_al() {
    // 8 data bytes, 11-bit id: 47 + 64 = 111 bits, worst-case stuffing
    // floor((34 + 64 - 1) / 4) = 24 more: 135 = 55 + 10 * 8
    let b = FrameBits::classic(8);
    assert_eq!((b.min_bits(), b.max_bits()), (111, 135));
    assert_eq!(b.max_ns(R), 135 * 2_000);
    for s in 0..=8u64 {
        let b = FrameBits::classic(s as usize);
        assert_eq!(b.min_bits(), 47 + 8 * s);
        assert_eq!(b.max_bits(), 55 + 10 * s, "s = {s}");
        assert_eq!((b.data, b.data_stuff), (0, 0));
    }
    // the Heartbeat (8 bytes): 111 .. 135 bits, 270 us at worst
    assert_eq!(FrameBits::of(Heartbeat::LEN), FrameBits::classic(8));
    assert_eq!(FrameBits::classic(8).max_ns(R), 270_000);
}

#[test]
fn fd_frame_bits_are_iso_11898_1_2015() {
    // 12 bytes, CRC-17: 29 nominal bits (SOF..BRS 17, ACK..IFS 12); data phase
    // ESI 1 + DLC 4 + 96 + stuff count 4 + CRC 17 + delimiter 1 + 6 fixed
    // stuff bits = 129; dynamic stuffing over 22 + 96 bits: floor(117 / 4) = 29,
    // 4 of them at the nominal rate
    let b = FrameBits::fd(12);
    assert_eq!(
        (b.nominal, b.data, b.nominal_stuff, b.data_stuff),
        (29, 129, 4, 25)
    );
    assert_eq!(b.min_ns(R), 29 * 2_000 + 129 * 500);
    assert_eq!(b.max_ns(R), 33 * 2_000 + 154 * 500);
    // 16 bytes is the last CRC-17 length
    assert_eq!(FrameBits::fd(16).data, 10 + 128 + 17 + 6);
    // 20 bytes, CRC-21 and 7 fixed stuff bits: 157 us without stuffing (the
    // "about 0.15 ms" of docs/frames.md), 185.5 us at worst
    let b = FrameBits::fd(20);
    assert_eq!(
        (b.nominal, b.data, b.nominal_stuff, b.data_stuff),
        (29, 198, 4, 41)
    );
    assert_eq!((b.min_ns(R), b.max_ns(R)), (157_000, 185_500));
    // 64 bytes
    let b = FrameBits::fd(64);
    assert_eq!((b.data, b.data_stuff), (10 + 512 + 21 + 7, 133 - 4));
    // the codec's frames over 8 bytes are FD, up to 8 classic
    assert_eq!(FrameBits::of(Reference::<2, 1>::LEN), FrameBits::fd(20));
    assert_eq!(FrameBits::of(Measurement::<1>::LEN), FrameBits::classic(8));
}

/// Three nodes of different sizes on a line (1 - 2 - 3), horizon 3.
struct Line;

impl WirePlant for Line {
    fn nodes(&self) -> usize {
        3
    }
    fn dims(&self, i: usize) -> Dims {
        [
            Dims { nx: 2, nu: 1 },
            Dims { nx: 4, nu: 2 },
            Dims { nx: 1, nu: 1 },
        ][i]
    }
    fn horizon(&self) -> usize {
        3
    }
    fn listens(&self, i: usize, j: usize) -> bool {
        i.abs_diff(j) == 1
    }
}

fn frames(tick: TickKind) -> Vec<TxFrame> {
    let mut v = Vec::new();
    tick_frames(&Line, tick, |f| v.push(f)).unwrap();
    v
}

fn count(v: &[TxFrame], kind: FrameKind) -> usize {
    v.iter().filter(|f| f.kind == kind).count()
}

#[test]
fn each_tick_has_its_frames_in_queue_order() {
    use FrameKind::*;
    let steady = frames(TickKind::Steady);
    let kinds: Vec<FrameKind> = steady.iter().map(|f| f.kind).collect();
    assert_eq!(kinds[0], Sync);
    assert_eq!(
        kinds[1..],
        [
            [Measurement; 3],
            [Actuation; 3],
            [Reference; 3],
            [Heartbeat; 3]
        ]
        .concat()
    );
    let ids: Vec<u16> = steady[1..4].iter().map(|f| f.id).collect();
    assert_eq!(ids, [0x180, 0x181, 0x182]);
    // one Replan per node at a switch, N = 3 start References per node
    let switch = frames(TickKind::Switch);
    assert_eq!((switch.len(), count(&switch, Replan)), (13 + 3, 3));
    let start = frames(TickKind::Start);
    assert_eq!((start.len(), count(&start, Reference)), (13 + 9, 12));
    // the recovery tick: the Recovery frame, the re-plan, every Reference again
    let recovery = frames(TickKind::Recovery);
    assert_eq!(recovery[1].kind, Recovery);
    assert_eq!(recovery.len(), 1 + 13 + 3 + 3);
    // the rejoin tick: node 2 (index 1) listens to both others and has the
    // most bytes of windows: its own 2 entries, 3 of each neighbour
    let rejoin = frames(TickKind::Rejoin);
    let windows: Vec<u16> = rejoin[2..10].iter().map(|f| f.id).collect();
    assert_eq!(
        windows,
        [0x201, 0x201, 0x200, 0x200, 0x200, 0x202, 0x202, 0x202]
    );
    assert_eq!(rejoin.len(), 1 + 13 + 8);
    // lengths are the codec's
    let len = |kind: FrameKind, d: Dims| kind.layout(d).unwrap().len;
    let d2 = Dims { nx: 4, nu: 2 };
    assert_eq!(steady[2].len, len(Measurement, d2));
    assert_eq!(steady[8].len, len(Reference, d2));
}

#[test]
fn a_tick_sum_adds_its_frames() {
    for tick in TickKind::ALL {
        let v = frames(tick);
        let s = tick_sum(&Line, tick).unwrap();
        assert_eq!(s.kind, tick);
        assert_eq!(s.frames, v.len());
        assert_eq!(s.payload_bytes, v.iter().map(|f| f.len).sum::<usize>());
        let bits = |f: &TxFrame| FrameBits::of(f.len);
        assert_eq!(
            s.bits_max(),
            v.iter().map(|f| bits(f).max_bits()).sum::<u64>()
        );
        assert_eq!(
            s.bits_min(),
            v.iter().map(|f| bits(f).min_bits()).sum::<u64>()
        );
        // at rates that divide a second into whole ns, the sum of the frames
        assert_eq!(
            s.ns_max(R),
            v.iter().map(|f| bits(f).max_ns(R)).sum::<u64>()
        );
        assert_eq!(
            s.ns_min(R),
            v.iter().map(|f| bits(f).min_ns(R)).sum::<u64>()
        );
        assert!(s.bits_min() < s.bits_max() && s.ns_min(R) < s.ns_max(R));
    }
    // every tick is at least the steady tick
    let steady = tick_sum(&Line, TickKind::Steady).unwrap().ns_max(R);
    assert!(TickKind::ALL
        .iter()
        .all(|&k| tick_sum(&Line, k).unwrap().ns_max(R) >= steady));
}

/// A node whose frame the codec cannot lay out is named, not skipped.
#[test]
fn a_frame_over_64_bytes_is_an_error() {
    struct Big;
    impl WirePlant for Big {
        fn nodes(&self) -> usize {
            2
        }
        fn dims(&self, i: usize) -> Dims {
            Dims {
                nx: 2 + 20 * i,
                nu: 1,
            }
        }
        fn horizon(&self) -> usize {
            2
        }
        fn listens(&self, _: usize, _: usize) -> bool {
            false
        }
    }
    let e = tick_sum(&Big, TickKind::Steady).unwrap_err();
    assert_eq!(e.subsystem, 1);
    assert_eq!(e.kind, FrameKind::Measurement);
}

#[test]
fn rates_give_bit_times() {
    assert_eq!(R.nominal_bit_ns(), 2_000);
    assert_eq!(BitRates::FD_1M_5M.nominal_bit_ns(), 1_000);
    // a zero rate carries nothing, without overflow
    let zero = BitRates {
        nominal: 0,
        data: 0,
    };
    assert!(FrameBits::of(64).max_ns(zero) >= u64::MAX / 4);
    assert_eq!(
        FrameBits::of(8).max_ns(BitRates {
            nominal: 500_000,
            data: 0
        }),
        270_000
    );
}
