use super::*;

// ---------------------------------------------------------------------------
// Response-time analysis

#[test]
fn response_time_of_a_tiny_example() {
    // three frames, one period of 10 us; C = 1, 2, 3 us
    let f = |id, c| RtaFrame {
        id,
        c_ns: c,
        period_ns: 10_000,
    };
    let frames = [f(1, 1_000), f(2, 2_000), f(3, 3_000)];
    // lowest: no blocking, both others interfere once: 1 + 2 + 3 = 6 us
    assert_eq!(response_time(&frames, 2, 2), Some(6_000));
    // highest: blocked by the longest lower frame (3 us), then itself
    assert_eq!(response_time(&frames, 0, 2), Some(4_000));
    // middle: blocked 3, the highest once, itself 2
    assert_eq!(response_time(&frames, 1, 2), Some(6_000));
    // a frame of the same id queued earlier interferes
    let same = [f(5, 1_000), f(5, 1_000)];
    assert_eq!(response_time(&same, 1, 2), Some(2_000));
    assert_eq!(response_time(&same, 0, 2), Some(1_000));
    // over 100% utilisation: no bound
    let over = [f(1, 6_000), f(2, 6_000)];
    assert_eq!(response_time(&over, 1, 2), None);
}

#[test]
fn response_time_of_the_refuted_example() {
    // Davis et al. (2007), the example that refutes the original analysis:
    // three frames of 1 ms (125 kbit/s, tau_bit = 8 us), periods 2.5, 3.5 and
    // 3.5 ms. The lowest's busy period is 7 ms, 2 instances; the first
    // responds in 3 ms (all the original analysis sees), the second in
    // w = 6 ms - 3.5 ms + 1 ms = 3.5 ms.
    let ms = 1_000_000;
    let frames = [
        RtaFrame {
            id: 1,
            c_ns: ms,
            period_ns: 2_500_000,
        },
        RtaFrame {
            id: 2,
            c_ns: ms,
            period_ns: 3_500_000,
        },
        RtaFrame {
            id: 3,
            c_ns: ms,
            period_ns: 3_500_000,
        },
    ];
    assert_eq!(response_time(&frames, 2, 8_000), Some(3_500_000));
}
