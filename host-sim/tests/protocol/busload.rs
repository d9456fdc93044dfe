use super::*;

// ---------------------------------------------------------------------------
// Bus load of a tick

#[test]
fn busload_of_example1() {
    let plant = BusPlant::read(&Path::new(ROOT).join("examples/paper/example1.toml"))
        .map_err(|e| e.message().to_string())
        .unwrap();
    let steady = tick_frames(&plant, TickKind::Steady);
    assert_eq!(steady.len(), 1 + 4 * 4);
    // one Replan per node at a switch, N = 5 start References per node
    assert_eq!(tick_frames(&plant, TickKind::Switch).len(), 17 + 4);
    assert_eq!(tick_frames(&plant, TickKind::Start).len(), 17 + 4 * 5);
    // the Recovery frame, the re-plan and every Reference sent again
    assert_eq!(
        tick_frames(&plant, TickKind::Recovery).len(),
        1 + 17 + 4 + 4
    );
    let period = 10_000_000;
    let l = tick_load(&plant, TickKind::Steady, false, period);
    // Sync 7, and per node Measurement 16, Actuation 16, Reference 20, Heartbeat 8
    assert_eq!(l.payload_bytes, 7 + 4 * (16 + 16 + 20 + 8));
    let c = |len: usize| FrameBits::of(len).max_ns(BitRates::FD_500K_2M);
    let total = c(7) + 4 * (c(16) + c(16) + c(20) + c(8));
    assert_eq!(l.ns_max, total);
    // the lowest frame, nothing blocks it, everything else once: the whole tick
    assert_eq!(l.lowest_response_ns, Some(total));
    // classic only: 16 -> 2, 16 -> 2, 20 -> 3 frames
    let k = tick_load(&plant, TickKind::Steady, true, period);
    assert_eq!(k.frames, 1 + 4 * (2 + 2 + 3 + 1));
    assert_eq!(k.payload_bytes, l.payload_bytes);
    let text = busload_command(&BusloadOptions {
        specs: vec![],
        rings: vec![8],
        period_ms: None,
    })
    .map_err(|e| e.message().to_string())
    .unwrap();
    assert!(
        text.contains("ring-8")
            && text.contains("CAN FD 500k/2M steady")
            && text.contains("errors"),
        "{text}"
    );
}

/// The error term of the response-time analysis: three frames of 1 ms, a
/// 10 ms period, a bit time of 1 us. The lowest frame waits for the other
/// two, so R = 3 ms, and each error adds the error frame (31 bits) and one
/// retransmission of the longest frame: R = 3 + 1.031 k ms, so 6 errors are
/// the most that keep R within 10 ms.
#[test]
fn each_bus_error_costs_an_error_frame_and_a_retransmission() {
    let ms = 1_000_000;
    let frames: Vec<RtaFrame> = (1..=3)
        .map(|id| RtaFrame {
            id,
            c_ns: ms,
            period_ns: 10 * ms,
        })
        .collect();
    assert_eq!(response_time(&frames, 2, 1_000), Some(3 * ms));
    for k in 0..=6 {
        assert_eq!(
            response_time_with_errors(&frames, 2, 1_000, k),
            Some(3 * ms + k * (31_000 + ms)),
            "{k} errors"
        );
    }
    assert!(response_time_with_errors(&frames, 2, 1_000, 7).unwrap() > 10 * ms);
}

/// The burst that Example 1's ticks survive: every frame of the tick meets
/// the period with that many errors, and the lowest-priority frame misses
/// it with one more; faster rates survive more.
#[test]
fn the_error_burst_each_tick_survives() {
    let plant = BusPlant::read(&Path::new(ROOT).join("examples/paper/example1.toml"))
        .map_err(|e| e.message().to_string())
        .unwrap();
    let period = 10_000_000;
    let mut seen = Vec::new();
    for rates in [BitRates::FD_500K_2M, BitRates::FD_1M_5M] {
        for tick in [TickKind::Steady, TickKind::Switch, TickKind::Recovery] {
            let l = tick_load_at(&plant, tick, false, rates, period);
            let k = l.errors_survived.expect("the tick fits without errors");
            let rta: Vec<RtaFrame> = tick_frames(&plant, tick)
                .iter()
                .map(|f| RtaFrame {
                    id: u32::from(f.id),
                    c_ns: FrameBits::of(f.len).max_ns(rates),
                    period_ns: period,
                })
                .collect();
            let r =
                |m: usize, e: u64| response_time_with_errors(&rta, m, rates.nominal_bit_ns(), e);
            for m in 0..rta.len() {
                assert!(
                    r(m, k).is_some_and(|r| r <= period),
                    "{rates:?} {tick:?} frame {m}"
                );
            }
            let worst_next = (0..rta.len()).filter_map(|m| r(m, k + 1)).max().unwrap();
            assert!(
                worst_next > period,
                "{rates:?} {tick:?}: {} errors fit too",
                k + 1
            );
            seen.push(k);
        }
    }
    println!(
        "errors survived (500k/2M steady, switch, recovery; 1M/5M steady, switch, recovery): {seen:?}"
    );
    assert!(
        seen[0] > seen[1] && seen[1] > seen[2] && seen[3] > seen[0] && seen[5] > seen[2],
        "{seen:?}"
    );
    assert!(
        seen[2] >= 1,
        "the recovery tick at 500k/2M survives no error"
    );
}

/// The tick after a restart away from a switch (the Recovery and the windows
/// of the node with the most) is within the recovery tick in bits, on the
/// paper's examples, so the timing plans that have the recovery tick (the
/// board's) cover it (docs/notes.md, "A restarted node").
#[test]
fn the_rejoin_tick_carries_the_windows_of_the_node_with_the_most() {
    for e in 1..=3 {
        let plant =
            BusPlant::read(&Path::new(ROOT).join(format!("examples/paper/example{e}.toml")))
                .map_err(|e| e.message().to_string())
                .unwrap();
        let (m, n) = (plant.dims.len(), plant.horizon);
        let rejoin = tick_frames(&plant, TickKind::Rejoin);
        let steady = tick_frames(&plant, TickKind::Steady).len();
        // the Recovery, N - 1 own entries and N per potential neighbour
        let extra = rejoin.len() - steady - 1;
        assert!(extra >= n - 1 && extra < n * m, "example {e}: {extra}");
        assert_eq!((extra - (n - 1)) % n, 0, "example {e}: {extra}");
        let period = 10_000_000;
        let r = tick_load(&plant, TickKind::Rejoin, false, period);
        assert!(r.ns_max > tick_load(&plant, TickKind::Steady, false, period).ns_max);
        // the windows cost more than a re-plan sent again: the rejoin is the
        // worst tick after a single fault (one Replan per node)
        let c = tick_load(&plant, TickKind::Recovery, false, period);
        assert!(
            r.ns_max > c.ns_max,
            "example {e}: {} <= {}",
            r.ns_max,
            c.ns_max
        );
    }
}
