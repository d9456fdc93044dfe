//! The SLCAN codec: python-can's lines, round trips, every refusal, and any
//! byte stream without a panic.
use dswmpc_slcan::{
    encode_frame, len_of_dlc, parse, Command, DecodeError, Decoder, EncodeError, Frame, Id, Kind,
    Message, MAX_LINE,
};
use proptest::prelude::*;

fn line(f: &Frame) -> Vec<u8> {
    let mut out = [0u8; MAX_LINE];
    let n = encode_frame(f, &mut out).expect("MAX_LINE fits every frame");
    out[..n].to_vec()
}

fn decode_all(bytes: &[u8]) -> Vec<Result<Message, DecodeError>> {
    let mut d = Decoder::new();
    bytes.iter().filter_map(|&b| d.push(b)).collect()
}

fn std_id(raw: u32) -> Id {
    Id::standard(raw).unwrap()
}

/// The lines python-can 4.6's `slcan` interface writes for each kind of
/// message (`SlcanBus.send`: upper-case hex, `{dlc:X}` for CAN FD).
#[test]
fn python_can_lines() {
    let data12: Vec<u8> = (0..12).collect();
    let cases: Vec<(Frame, &[u8])> = vec![
        (
            Frame::new(std_id(0x080), Kind::Classic, &[0xDE, 0xAD]).unwrap(),
            b"t0802DEAD\r",
        ),
        (
            Frame::new(Id::extended(0x1ABC_DEF0).unwrap(), Kind::Classic, &[]).unwrap(),
            b"T1ABCDEF00\r",
        ),
        (Frame::remote(std_id(0x7FF), 8).unwrap(), b"r7FF8\r"),
        (
            Frame::new(std_id(0x123), Kind::FdBrs, &data12).unwrap(),
            b"b1239000102030405060708090A0B\r",
        ),
        (
            Frame::new(std_id(0x001), Kind::Fd, &[0xFF; 8]).unwrap(),
            b"d0018FFFFFFFFFFFFFFFF\r",
        ),
    ];
    for (f, want) in cases {
        assert_eq!(line(&f), want, "{f:?}");
        assert_eq!(decode_all(want), vec![Ok(Message::Frame(f))]);
    }
    // lower-case hex (some adapters) decodes the same
    let f = Frame::new(std_id(0x0AB), Kind::FdBrs, &[0xAB]).unwrap();
    assert_eq!(decode_all(b"b0ab1ab\r"), vec![Ok(Message::Frame(f))]);
}

/// What python-can sends at start and at shutdown: the bit rates (an empty
/// line where no data bit rate is given), open, close; CR LF tolerated.
#[test]
fn python_can_commands() {
    let got = decode_all(b"S6\rY2\r\rO\r\nC\rV\rN\rs011C\rZ1\r");
    let want = [
        Command::Bitrate(6),
        Command::DataBitrate(2),
        Command::Empty,
        Command::Open,
        Command::Close,
        Command::Version,
        Command::SerialNumber,
        Command::Other(b's'),
        Command::Other(b'Z'),
    ];
    assert_eq!(got, want.map(|c| Ok(Message::Command(c))).to_vec());
    assert_eq!(Command::bitrate(6), Some(500_000));
    assert_eq!(Command::bitrate(9), Some(83_300));
    assert_eq!(Command::bitrate(10), None);
    let mut out = [0u8; 4];
    for (c, want) in [
        (Command::Bitrate(6), &b"S6\r"[..]),
        (Command::DataBitrate(5), b"Y5\r"),
        (Command::Open, b"O\r"),
        (Command::Close, b"C\r"),
        (Command::Empty, b"\r"),
    ] {
        let n = c.encode(&mut out).unwrap();
        assert_eq!(&out[..n], want);
    }
    assert_eq!(
        Command::Bitrate(10).encode(&mut out),
        Err(EncodeError::Argument)
    );
    assert_eq!(
        Command::Open.encode(&mut out[..1]),
        Err(EncodeError::BufferTooSmall)
    );
    // the adapter's answers
    assert_eq!(
        decode_all(b"\x07\r"),
        vec![Ok(Message::Bell), Ok(Message::Command(Command::Empty))]
    );
}

#[test]
fn refusals() {
    let cases: &[(&[u8], DecodeError)] = &[
        (b"t80\r", DecodeError::BadId),
        (b"t0801\r", DecodeError::WrongLength),
        (b"t80G0\r", DecodeError::BadId),
        (b"t080\r", DecodeError::BadLength),
        (b"t0809\r", DecodeError::BadLength),
        (b"t080X\r", DecodeError::BadLength),
        (b"t0801ZZ\r", DecodeError::BadHex),
        (b"t0801AB12\r", DecodeError::WrongLength),
        (b"b8001AB\r", DecodeError::BadId),
        (b"T2000000000\r", DecodeError::BadId),
        (b"b0809\r", DecodeError::WrongLength),
        (b"r0802AA\r", DecodeError::WrongLength),
        (b"t08\x07", DecodeError::Interrupted),
    ];
    for (bytes, want) in cases {
        assert_eq!(
            decode_all(bytes),
            vec![Err(*want)],
            "{:?}",
            String::from_utf8_lossy(bytes)
        );
    }
    // a line that never ends is cut, and the next one decodes
    let mut long = vec![b'b'; 3 * MAX_LINE];
    long.push(b'\r');
    long.extend_from_slice(b"t0800\r");
    assert_eq!(
        decode_all(&long),
        vec![
            Err(DecodeError::TooLong),
            Ok(Message::Frame(
                Frame::new(std_id(0x080), Kind::Classic, &[]).unwrap()
            ))
        ]
    );
    assert_eq!(parse(b""), Ok(Message::Command(Command::Empty)));
}

#[test]
fn frame_rules() {
    assert!(Id::standard(0x800).is_none());
    assert!(Id::extended(0x2000_0000).is_none());
    assert!(Frame::new(std_id(1), Kind::Classic, &[0; 9]).is_none());
    assert!(Frame::new(std_id(1), Kind::Fd, &[0; 9]).is_none());
    assert!(Frame::new(std_id(1), Kind::Fd, &[0; 65]).is_none());
    assert!(Frame::new(std_id(1), Kind::Remote, &[]).is_none());
    assert!(Frame::remote(std_id(1), 9).is_none());
    assert!(Frame::new(std_id(1), Kind::FdBrs, &[0; 64]).is_some());
    assert_eq!(Frame::remote(std_id(1), 3).unwrap().data(), &[] as &[u8]);
}

fn any_id() -> impl Strategy<Value = Id> {
    prop_oneof![
        (0u32..=0x7FF).prop_map(|r| Id::standard(r).unwrap()),
        (0u32..=0x1FFF_FFFF).prop_map(|r| Id::extended(r).unwrap()),
    ]
}

fn any_frame() -> impl Strategy<Value = Frame> {
    let classic = (any_id(), proptest::collection::vec(any::<u8>(), 0..=8))
        .prop_map(|(id, d)| Frame::new(id, Kind::Classic, &d).unwrap());
    let remote = (any_id(), 0usize..=8).prop_map(|(id, l)| Frame::remote(id, l).unwrap());
    let fd = (any_id(), 0u8..16, any::<bool>(), any::<[u8; 64]>()).prop_map(|(id, c, brs, d)| {
        let len = len_of_dlc(c).unwrap();
        let kind = if brs { Kind::FdBrs } else { Kind::Fd };
        Frame::new(id, kind, &d[..len]).unwrap()
    });
    prop_oneof![classic, remote, fd]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// Every frame comes back from its line, even split into any chunks.
    #[test]
    fn round_trip(frames in proptest::collection::vec(any_frame(), 1..6)) {
        let stream: Vec<u8> = frames.iter().flat_map(line).collect();
        let want: Vec<_> = frames.into_iter().map(|f| Ok(Message::Frame(f))).collect();
        prop_assert_eq!(decode_all(&stream), want);
    }

    /// Any bytes: no panic, one result per `\r` or BEL, and what decodes
    /// round-trips (the fuzz target's body).
    #[test]
    fn any_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        let ends = bytes.iter().filter(|&&b| b == b'\r' || b == 0x07).count();
        prop_assert_eq!(decode_all(&bytes).len(), ends);
        prop_assert_eq!(dswmpc_slcan::fuzz_decode(&bytes), Ok(()));
    }

    /// Lines made of the grammar's own characters, which reach deeper than
    /// random bytes: no panic, and what decodes encodes to the same line
    /// (up to the case of the hex digits).
    #[test]
    fn grammar_bytes(body in proptest::collection::vec(
        prop::sample::select(b"tTrRdDbBx0123456789abcdefABCDEFOCLSYVN".to_vec()), 0..140)) {
        let mut bytes = body.clone();
        bytes.push(b'\r');
        prop_assert_eq!(dswmpc_slcan::fuzz_decode(&bytes), Ok(()));
        if let [Ok(Message::Frame(f))] = decode_all(&bytes)[..] {
            let mut again = line(&f);
            again.pop();
            let upper: Vec<u8> = body.to_ascii_uppercase();
            let letter = body[0];
            prop_assert_eq!(&again[1..], &upper[1..]);
            prop_assert!(again[0] == letter || (letter == b'x' && again[0] == b'T'));
        }
    }
}
