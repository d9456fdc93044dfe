use super::*;

// ---------------------------------------------------------------------------
// Counter and tick verdicts

pub(crate) const P: RxPolicy = RxPolicy {
    max_age: 2,
    max_lead: 0,
};

#[test]
fn counter_verdicts() {
    let mut s = RxState::new();
    assert!(s.timed_out(0, 100));
    assert_eq!(s.check(10, 100, 100, P), Verdict::First);
    assert_eq!(s.last(), Some((10, 100)));
    assert_eq!(s.check(10, 100, 100, P), Verdict::Repeated);
    assert_eq!(s.check(11, 100, 100, P), Verdict::New);
    assert_eq!(s.check(14, 101, 101, P), Verdict::Skipped { missed: 2 });
    assert_eq!(s.last(), Some((14, 101)));
    // A repetition is not accepted: the state stays.
    assert_eq!(s.check(14, 101, 101, P), Verdict::Repeated);
    assert_eq!(s.last(), Some((14, 101)));
    // Counter wraps 255 -> 0.
    let mut s = RxState::new();
    assert_eq!(s.check(255, 5, 5, P), Verdict::First);
    assert_eq!(s.check(0, 5, 5, P), Verdict::New);
    assert_eq!(s.check(0, 6, 6, P), Verdict::Repeated);
    // Counter one behind (255 ahead): reported as 254 missed, tick decides staleness.
    assert_eq!(s.check(255, 6, 6, P), Verdict::Skipped { missed: 254 });
    assert!(Verdict::Skipped { missed: 0 }.accepted());
    assert!(Verdict::First.accepted() && Verdict::New.accepted());
    assert!(
        !Verdict::Repeated.accepted() && !Verdict::Stale.accepted() && !Verdict::Future.accepted()
    );
}

#[test]
fn tick_verdicts() {
    let mut s = RxState::new();
    // Too old against now (age 3 > max_age 2), then old enough.
    assert_eq!(s.check(0, 97, 100, P), Verdict::Stale);
    assert_eq!(s.last(), None);
    assert_eq!(s.check(0, 98, 100, P), Verdict::First);
    // From the future.
    assert_eq!(s.check(1, 101, 100, P), Verdict::Future);
    let lead = RxPolicy {
        max_age: 2,
        max_lead: 1,
    };
    assert_eq!(s.check(1, 101, 100, lead), Verdict::New);
    // Older than the last accepted frame, though young enough against now.
    assert_eq!(s.check(2, 100, 101, P), Verdict::Stale);
    assert_eq!(s.check(2, 101, 101, P), Verdict::New);
    // Ticks wrap at 2^16.
    let mut s = RxState::new();
    assert_eq!(s.check(0, 0xFFFF, 0xFFFF, P), Verdict::First);
    assert_eq!(s.check(1, 0x0000, 0x0000, P), Verdict::New);
    assert_eq!(s.check(2, 0xFFFF, 0x0001, P), Verdict::Stale);
    assert_eq!(s.check(2, 0x0001, 0x0001, P), Verdict::New);
    // Timeout counts from the receiver's time of the last acceptance.
    assert!(!s.timed_out(0x0003, 2));
    assert!(s.timed_out(0x0004, 2));
    s.reset();
    assert_eq!(s.check(9, 0x0001, 0x0001, P), Verdict::First);
}

#[test]
fn tracker_per_sender() {
    let mut t = RxTracker::<4>::new();
    assert_eq!(t.check(0, 1, 10, 10, P), Ok(Verdict::First));
    assert_eq!(t.check(1, 1, 10, 10, P), Ok(Verdict::First));
    assert_eq!(t.check(0, 2, 10, 10, P), Ok(Verdict::New));
    assert_eq!(t.check(1, 1, 10, 10, P), Ok(Verdict::Repeated));
    assert_eq!(t.check(4, 1, 10, 10, P), Err(FrameError::UnknownNode));
    assert_eq!(t.state(0).and_then(|s| s.last()), Some((2, 10)));
    t.state_mut(0).unwrap().reset();
    assert_eq!(t.check(0, 7, 10, 10, P), Ok(Verdict::First));
    let mut c = TxCounter(254);
    assert_eq!(
        [c.next_value(), c.next_value(), c.next_value()],
        [254, 255, 0]
    );
}
