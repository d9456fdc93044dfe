//! The adapter's derivations on the paper's Examples 1-3, from their tables:
//!
//! - for every subsystem's node, the FDCAN filter elements (as the `fdcan`
//!   crate writes them, evaluated as RM0440 says) store exactly the standard
//!   ids `Node::accepts` says true for, and nothing else;
//! - the bit rates and bit timing the board derives, and the rule of the
//!   rates on Example 1's ticks;
//! - the same through `dswmpc-tables` (the board's own tables and `Node`
//!   type, Example 1).
//!
//! The examples are designed and lowered here (about 15 s each in release;
//! the independent verification is skipped: only the tables matter).

use dswmpc_codegen::design::NoProgress;
use dswmpc_codegen::lower::{lower, HostNode};
use dswmpc_codegen::spec::read_spec;
use dswmpc_fdcan::filter::{hardware_verdict, Element, FilterSet, Verdict};
use dswmpc_fdcan::rates::{choose_rates, DATA_RATE};
use dswmpc_fdcan::timing::{bus_timing, BitTiming};
use dswmpc_fdcan::{bus_setup, BusSetup};
use dswmpc_kernel::controller::Settings;
use dswmpc_kernel::frames::wire::{tick_sum, BitRates, TickKind};
use dswmpc_kernel::tables::PlantTable;
use std::path::PathBuf;

/// The board's FDCAN kernel clock (PLL Q) and deadline after the Sync.
const CLOCK_HZ: u32 = 80_000_000;
const BUDGET_US: u32 = 8_000;

fn check_node<'t>(node: &HostNode<'t, f32>, plant: &PlantTable<'t, f32>, what: &str) -> BusSetup {
    let setup =
        bus_setup(node, plant, CLOCK_HZ, BUDGET_US).unwrap_or_else(|e| panic!("{what}: {e}"));
    let hw = setup.filters.standard_filters();
    let mut accepted = 0;
    for id in 0..=0x7FFu16 {
        let want = node.accepts(u32::from(id));
        accepted += usize::from(want);
        let v = hardware_verdict(&hw, id);
        assert_eq!(
            matches!(v, Verdict::Stored { fifo: 0, .. }),
            want,
            "{what}: id {id:#05x}: {v:?}"
        );
        // never by the global filter: the last element rejects the rest
        assert!(!matches!(v, Verdict::Stored { element: None, .. }));
    }
    // Sync, Recovery, Measurement, own Reference, the Reference of each
    // potential neighbour and the Replan of each other re-plan source
    let sub = &plant.subsystems[usize::from(node.index())];
    let (p, s) = (sub.potential_neighbors.len(), sub.replan_hood.len() - 1);
    assert_eq!(accepted, 4 + p + s, "{what}");
    assert!(
        setup.filters.elements().len() <= (4 + p + s).div_ceil(2),
        "{what}"
    );
    setup
}

fn example(n: usize) -> (String, Vec<BusSetup>) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/paper")
        .join(format!("example{n}.toml"));
    let spec = read_spec(&path).unwrap();
    let design = dswmpc_codegen::pipeline::design(&spec, &NoProgress).unwrap();
    let lowered = lower(&design, &NoProgress).unwrap();
    let arena = bumpalo::Bump::new();
    let plant: &PlantTable<f32> = lowered.plant.tables_in(&arena);
    let mut setups = Vec::new();
    for i in 0..plant.subsystems.len() {
        let node = HostNode::<f32>::new(plant, i, Settings::default()).unwrap();
        setups.push(check_node(
            &node,
            plant,
            &format!("example {n}, node {}", i + 1),
        ));
    }
    (plant.name.to_string(), setups)
}

/// The rule of `choose_rates` on Example 1, with the kernel's tick counts:
/// the worst tick is over the 8 ms budget at 250 kbit/s and within it at
/// 500 kbit/s, so 500 kbit/s is chosen, with that tick as the plan's worst.
fn example1_rates(plant: &PlantTable<f32>) {
    let at = |nominal| BitRates {
        nominal,
        data: DATA_RATE,
    };
    let worst = |r: BitRates| {
        TickKind::ALL
            .iter()
            .map(|&k| tick_sum(plant, k).unwrap())
            .max_by_key(|t| t.ns_max(r))
            .unwrap()
    };
    let budget_ns = u64::from(BUDGET_US) * 1000;
    assert!(worst(at(250_000)).ns_max(at(250_000)) > budget_ns);
    let w = worst(at(500_000));
    assert!(w.ns_max(at(500_000)) <= budget_ns, "{w:?}");
    let plan = choose_rates(plant, BUDGET_US).unwrap();
    assert_eq!((plan.rates, plan.worst), (at(500_000), w));
}

#[test]
fn example1() {
    let (_, setups) = example(1);
    let s = &setups[0];
    // the worst tick, the rejoin after a restart (7.31 ms at 500 kbit/s),
    // is within the 8 ms budget: 500 kbit/s
    assert_eq!(s.plan.rates.nominal, 500_000);
    assert_eq!(s.plan.worst.kind, TickKind::Rejoin);
    assert_eq!(
        (s.timing.nominal, s.timing.data),
        (
            BitTiming {
                prescaler: 1,
                seg1: 127,
                seg2: 32,
                sjw: 32
            },
            BitTiming {
                prescaler: 1,
                seg1: 29,
                seg2: 10,
                sjw: 10
            }
        )
    );
    // every node of a plant gets the same rates and timing
    assert!(setups
        .iter()
        .all(|x| x.plan == s.plan && x.timing == s.timing));
    // node 1 (0-based 0): Sync, 0x180, and Reference/Replan of itself and its neighbours
    for (i, x) in setups.iter().enumerate() {
        eprintln!("example 1, node {}: {:x?}", i + 1, x.filters.elements());
    }
}

#[test]
fn example2() {
    let (name, setups) = example(2);
    for s in &setups {
        assert_eq!(s.timing, bus_timing(CLOCK_HZ, s.plan.rates).unwrap());
    }
    eprintln!(
        "{name}: {:?}, worst {:?}",
        setups[0].plan.rates, setups[0].plan.worst
    );
}

#[test]
fn example3() {
    let (name, setups) = example(3);
    eprintln!(
        "{name}: {:?}, worst {:?}",
        setups[0].plan.rates, setups[0].plan.worst
    );
}

/// The board's own path: the tables crate's static tables and `Node` type.
#[test]
fn the_tables_crate() {
    use dswmpc_tables::{Node, PLANT_F32, SUBSYSTEMS};
    let plant: &'static PlantTable<'static, f32> = &PLANT_F32;
    example1_rates(plant);
    let plan = choose_rates(plant, BUDGET_US).unwrap();
    assert_eq!(plan.rates.nominal, 500_000);
    for i in 0..SUBSYSTEMS {
        let node = Node::<f32>::new(plant, i, Settings::default()).unwrap();
        let s = bus_setup(&node, plant, CLOCK_HZ, BUDGET_US).unwrap();
        let set = FilterSet::from_accepts(|id| node.accepts(id)).unwrap();
        assert_eq!(s.filters, set);
        for id in 0..0x800u32 {
            assert_eq!(
                set.accepts(id),
                node.accepts(id),
                "node {} id {id:#x}",
                i + 1
            );
        }
        assert!(set
            .elements()
            .iter()
            .all(|e| matches!(e, Element::Dual(..) | Element::Mask { .. })));
    }
}
