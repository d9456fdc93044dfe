//! The bus plan (`dswmpc-sim busplan`): on one bus it is busload's figures;
//! on a ring that needs several buses every bus keeps the limit at every
//! tick, the nodes of a bus form an arc, and the crossings (and the can-gw
//! rules) are exactly the Reference and Replan ids a node on another bus
//! listens to.

use super::*;
use dswmpc_sim::protocol::busplan::*;

fn ring(m: usize) -> BusPlant {
    let text = dswmpc_codegen::spec::generate::ring_spec(m);
    let spec = dswmpc_codegen::spec::parse_spec(&text, "ring").unwrap();
    BusPlant::from_spec(&spec).unwrap()
}

/// At 20 ms: at 10 ms one node of the ring alone takes 51.5 % of its bus at
/// the recovery tick (with its two neighbours' streams).
fn limits(buses: Option<usize>, utilisation: f64) -> PlanLimits {
    PlanLimits {
        buses,
        period_ns: 20_000_000,
        utilisation,
        gateway_ns: 200_000,
        rates: BitRates::FD_500K_2M,
    }
}

#[test]
fn one_bus_is_busloads_bus() {
    let plant = BusPlant::read(&Path::new(ROOT).join("examples/paper/example1.toml"))
        .map_err(|e| e.message().to_string())
        .unwrap();
    let l = limits(Some(1), 1.0);
    let p = plan(&plant, &l).unwrap();
    assert_eq!((p.buses, p.bus_of.clone()), (1, vec![0; 4]));
    assert!(p.crossings(&plant).is_empty());
    let (buses, worst) = analyse(&plant, &p, &l);
    for (k, tick) in TickKind::ALL.into_iter().enumerate() {
        let one = tick_load(&plant, tick, false, l.period_ns);
        let b = buses[0][k];
        assert_eq!(b.frames, one.frames, "{tick:?}");
        assert_eq!(
            b.utilisation,
            one.ns_max as f64 / l.period_ns as f64,
            "{tick:?}"
        );
        assert_eq!(b.lowest_response_ns, one.lowest_response_ns, "{tick:?}");
        assert!(worst[k].is_none());
    }
}

#[test]
fn a_ring_falls_into_arcs_within_the_limit_and_exactly_its_crossings_cross() {
    let m = 24;
    let plant = ring(m);
    let l = limits(None, 0.5);
    // one bus cannot carry it
    let one = plan(&plant, &limits(Some(1), 0.5)).unwrap_err();
    assert!(one.contains("needs more buses"), "{one}");
    let p = plan(&plant, &l).unwrap();
    assert!(p.buses > 1, "{p:?}");
    // every bus at or below the limit at every tick kind
    let (buses, worst) = analyse(&plant, &p, &l);
    for (b, ticks) in buses.iter().enumerate() {
        for (k, t) in ticks.iter().enumerate() {
            assert!(
                t.utilisation <= 0.5,
                "bus {b} {:?}: {}",
                TickKind::ALL[k],
                t.utilisation
            );
            assert!(t.lowest_response_ns.is_some_and(|r| r <= l.period_ns));
        }
    }
    // the nodes of a bus are consecutive (a ring's arcs), in bus order
    for i in 1..m {
        assert!(p.bus_of[i] == p.bus_of[i - 1] || p.bus_of[i] == p.bus_of[i - 1] + 1);
    }
    // the crossings, brute force: node j's Reference goes from j's bus to
    // every other bus with a ring neighbour of j, its Replan to every other
    // bus with a node within N ring hops of j (j among its re-plan's
    // sources), and nothing else
    let n = plant.horizon;
    let hops = |i: usize, j: usize| {
        let d = (i + m - j) % m;
        d.min(m - d)
    };
    let mut expected = Vec::new();
    for j in 0..m {
        for (kind, reach) in [(FrameKind::Reference, 1), (FrameKind::Replan, n)] {
            let mut to: Vec<usize> = (0..m)
                .filter(|&i| i != j && hops(i, j) <= reach && p.bus_of[i] != p.bus_of[j])
                .map(|i| p.bus_of[i])
                .collect();
            to.sort_unstable();
            to.dedup();
            for &t in &to {
                expected.push((p.bus_of[j], t, kind.id(j as u8).unwrap()));
            }
        }
    }
    expected.sort_unstable();
    let got: Vec<(usize, usize, u16)> = p
        .crossings(&plant)
        .iter()
        .map(|c| (c.from, c.to, c.id))
        .collect();
    assert_eq!(got, expected);
    // a ring's arcs: each bus sends to its two neighbours' buses (two nodes' streams each)
    assert!(!got.is_empty());
    // the rules, one per crossing
    let rules = cangw_rules(&p.crossings(&plant), "vcan");
    assert_eq!(rules.len(), got.len());
    let (from, to, id) = got[0];
    assert_eq!(
        rules[0],
        format!("cangw -A -s vcan{from} -d vcan{to} -X -f {id:03X}:C00007FF")
    );
    // each crossing kind has an end-to-end bound within the period
    for w in worst.iter().flatten() {
        assert_eq!(w.total_ns, w.home_ns + l.gateway_ns + w.destination_ns);
        assert!(w.total_ns <= l.period_ns, "{w:?}");
    }
    // a forwarded frame is on both buses, counted once on each
    let switch = p.frames(&plant, TickKind::Switch);
    let c = p.crossings(&plant)[0];
    let count = |b: usize| switch[b].iter().filter(|f| f.id == c.id).count();
    assert_eq!(count(c.from), count(c.to));
    // the same plan again
    assert_eq!(plan(&plant, &l).unwrap(), p);
}

#[test]
fn a_plan_with_the_buses_given_balances_them_or_says_it_cannot() {
    let plant = ring(24);
    let free = plan(&plant, &limits(None, 0.5)).unwrap();
    let b = free.buses + 1;
    let p = plan(&plant, &limits(Some(b), 0.5)).unwrap();
    assert_eq!(p.buses, b);
    let per = |p: &BusPlan, k: usize| p.bus_of.iter().filter(|&&x| x == k).count();
    for k in 0..b {
        assert!(per(&p, k) <= 24usize.div_ceil(b), "{p:?}");
    }
    // a period no bus can hold one node in: refused, naming the node and the tick
    let mut short = limits(None, 0.5);
    short.period_ns = 100_000;
    let e = plan(&plant, &short).unwrap_err();
    assert!(e.contains("node 1 alone") && e.contains("tick"), "{e}");
}
