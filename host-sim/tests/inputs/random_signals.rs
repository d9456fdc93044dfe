use super::*;

// ---------------------------------------------------------------- random signals

/// The plants the properties run on: the paper's examples and rings.
pub(crate) fn plants() -> Vec<&'static Spec> {
    let mut v: Vec<&Spec> = (1..=3).map(example).collect();
    v.extend((3..=12).map(ring));
    v
}

/// Reproducible runs (a fixed seed), no regression files.
pub(crate) fn cfg(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        rng_seed: RngSeed::Fixed(0x51_6e61_15ee_d000),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(cfg(300))]

    #[test]
    fn random_signals_are_admissible(
        plant in 0..13usize,
        steps in 0..120usize,
        seed in any::<u64>(),
        start in proptest::option::of(0..3usize),
        p in 0.05..=1.0f64,
    ) {
        let spec = plants()[plant];
        let start = start.map(|s| s % spec.topologies.len());
        let sig = Signal::random_with(spec, steps, seed, start, p);
        prop_assert_eq!(sig.len(), steps);
        let sw = sig.switches();
        if steps > 0 {
            prop_assert_eq!(spec.check_schedule(&sw), Ok(()));
            if let Some(s) = start {
                prop_assert_eq!(sig.at(0), s);
            }
        } else {
            prop_assert!(sw.is_empty());
        }
        // the signal is its own schedule, and reads back from its CSV
        if steps > 0 {
            prop_assert_eq!(&Signal::from_schedule(spec, &sw, steps).unwrap(), &sig);
            let csv = sig.to_csv(spec);
            let back = Signal::parse_csv(csv.as_bytes(), "signal.csv", spec, steps).unwrap();
            prop_assert_eq!(&back, &sig);
        }
    }

    #[test]
    fn the_default_random_signal_is_admissible(
        plant in 0..13usize,
        seed in any::<u64>(),
    ) {
        let spec = plants()[plant];
        let sig = Signal::random(spec, 200, seed, None);
        prop_assert_eq!(spec.check_schedule(&sig.switches()), Ok(()));
        // with p = 1/2 past d, 200 steps switch (unless the start has no successor)
        prop_assert!(sig.switches().len() > 1);
    }

    #[test]
    fn random_signals_are_deterministic(
        plant in 0..13usize,
        steps in 1..150usize,
        seed in any::<u64>(),
    ) {
        let spec = plants()[plant];
        let a = Signal::random(spec, steps, seed, None);
        prop_assert_eq!(&a, &Signal::random(spec, steps, seed, None));
        // a longer signal of the same seed extends the shorter one
        let longer = Signal::random(spec, steps + 30, seed, None);
        prop_assert_eq!(&longer.as_slice()[..steps], a.as_slice());
    }
}

#[test]
fn seeds_give_different_signals() {
    let s = example(3);
    let signals: std::collections::BTreeSet<Vec<usize>> = (0..20)
        .map(|seed| Signal::random(s, 50, seed, None).as_slice().to_vec())
        .collect();
    assert_eq!(signals.len(), 20);
    // the hold times past d: geometric, about one step on average
    let spec = example(1);
    let mut extra = 0;
    let mut segments = 0;
    for seed in 0..200 {
        let sw = Signal::random(spec, 300, seed, Some(0)).switches();
        for w in sw.windows(2) {
            extra += w[1].0 - w[0].0 - spec.dwell_time;
            segments += 1;
        }
    }
    let mean = extra as f64 / segments as f64;
    assert!((0.8..1.2).contains(&mean), "mean hold past d: {mean}");
}
