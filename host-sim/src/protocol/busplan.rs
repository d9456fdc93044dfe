//! `dswmpc-sim busplan`: a plant on several CAN FD buses joined by gateways.
//!
//! The model (docs/bus.md, "Several buses"):
//! - node i sits on bus `bus_of[i]`, with its subsystem's side of the plant
//!   (its Measurement in, its Actuation and Heartbeat out);
//! - the plant station (the coordinator) has an interface on every bus: it
//!   sends the Sync (and a Recovery) on each, and a node's start-up plan and
//!   rejoin windows on that node's bus;
//! - a gateway forwards every Reference frame of node j from j's bus to each
//!   other bus that holds a node with j as a potential neighbour, and its
//!   Replan frame to each that holds a node with j among its re-plan's
//!   sources (within N hops: `SubsystemTable::replan_hood`; the kernel's
//!   can-gw, one rule per id and pair of buses, its default of one hop, so
//!   that a forwarded frame is never forwarded again).
//!
//! A bus then carries the frames of its nodes and of the streams it
//! subscribes to, in the queue order of `dswmpc_kernel::frames::wire`
//! (which the single-bus `busload` uses). The plan fills one bus after the
//! other: the next node is the free one with the most links into the bus,
//! while every tick kind's worst-case utilisation (worst-case stuffing, as
//! busload) stays at or below the limit; a ring falls into arcs. The
//! response times are Davis et al.'s (2007) on each bus at the tick's
//! critical instant; a crossing frame's end-to-end bound is its response on
//! its home bus, the gateway's forwarding delay and its response on the
//! destination bus, all frames of the tick queued there at once.

use super::busload::{rates_name, response_time, rta_frames, tick_frames};
use super::BusPlant;
use crate::app::AppError;
use dswmpc_kernel::frames::wire::{BitRates, FrameBits, TickKind, TxFrame};
use dswmpc_kernel::frames::FrameKind;
use std::fmt::Write;

/// What the plan must keep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanLimits {
    /// Buses to use (`None`: as few as the limit allows).
    pub buses: Option<usize>,
    /// The control period, ns.
    pub period_ns: u64,
    /// The largest worst-case utilisation of any bus at any tick (0.5: 50 %).
    pub utilisation: f64,
    /// The gateway's forwarding delay, ns.
    pub gateway_ns: u64,
    pub rates: BitRates,
}

/// Which bus each node is on.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BusPlan {
    pub buses: usize,
    pub bus_of: Vec<usize>,
}

/// Frames with one id that a gateway forwards from one bus to another.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Crossing {
    pub from: usize,
    pub to: usize,
    pub id: u16,
    pub kind: FrameKind,
}

/// The node that sends (or, for the plant's frames, is addressed by) a
/// frame; `None` for the Sync and the Recovery frame.
fn node_of(f: &TxFrame) -> Option<usize> {
    match f.kind {
        FrameKind::Sync | FrameKind::Recovery => None,
        k => Some(usize::from(f.id - k.base())),
    }
}

/// Whether a frame is on bus `b` under `bus_of` (`None` entries: nodes not
/// yet placed, whose own frames are on no bus).
fn on_bus(plant: &BusPlant, bus_of: &[Option<usize>], b: usize, f: &TxFrame) -> bool {
    let Some(n) = node_of(f) else {
        return true; // the Sync and the Recovery frame: on every bus
    };
    let at = |i: usize| bus_of.get(i).copied().flatten() == Some(b);
    let listeners = match f.kind {
        FrameKind::Reference => plant.subscribers.get(n),
        FrameKind::Replan => plant.replan_listeners.get(n),
        _ => None,
    };
    at(n) || listeners.is_some_and(|subs| subs.iter().any(|&s| at(s)))
}

/// Each bus's frames of one tick, in queue order.
fn per_bus(
    plant: &BusPlant,
    bus_of: &[Option<usize>],
    buses: usize,
    tick: &[TxFrame],
) -> Vec<Vec<TxFrame>> {
    (0..buses)
        .map(|b| {
            tick.iter()
                .filter(|f| on_bus(plant, bus_of, b, f))
                .copied()
                .collect()
        })
        .collect()
}

/// Worst-case utilisation of a tick's frames in one period.
fn utilisation(frames: &[TxFrame], rates: BitRates, period_ns: u64) -> f64 {
    let busy: u64 = frames
        .iter()
        .map(|f| FrameBits::of(f.len).max_ns(rates))
        .sum();
    busy as f64 / period_ns as f64
}

/// Every tick kind's frames of the whole plant.
fn all_ticks(plant: &BusPlant) -> Vec<(TickKind, Vec<TxFrame>)> {
    TickKind::ALL
        .iter()
        .map(|&k| (k, tick_frames(plant, k)))
        .collect()
}

/// Whether two nodes exchange References (either listens to the other).
fn linked(plant: &BusPlant, a: usize, b: usize) -> bool {
    let has = |j: usize, i: usize| plant.subscribers.get(j).is_some_and(|s| s.contains(&i));
    has(a, b) || has(b, a)
}

/// The worst utilisation of bus `b` over the tick kinds, and that tick.
fn worst_on(
    plant: &BusPlant,
    bus_of: &[Option<usize>],
    b: usize,
    ticks: &[(TickKind, Vec<TxFrame>)],
    l: &PlanLimits,
) -> (f64, TickKind) {
    let mut worst = (0.0, TickKind::Steady);
    for (kind, frames) in ticks {
        let on: Vec<TxFrame> = frames
            .iter()
            .filter(|f| on_bus(plant, bus_of, b, f))
            .copied()
            .collect();
        let u = utilisation(&on, l.rates, l.period_ns);
        if u > worst.0 {
            worst = (u, *kind);
        }
    }
    worst
}

/// Fill bus after bus (see the module doc); an error names what does not fit.
pub fn plan(plant: &BusPlant, l: &PlanLimits) -> Result<BusPlan, String> {
    let m = plant.dims.len();
    let ticks = all_ticks(plant);
    let cap = l.buses.map_or(m, |b| m.div_ceil(b.max(1)));
    let max_buses = l.buses.unwrap_or(m);
    let mut bus_of: Vec<Option<usize>> = vec![None; m];
    let mut b = 0;
    while let Some(first) = bus_of.iter().position(Option::is_none) {
        if b >= max_buses {
            return Err(format!(
                "{} nodes do not fit {max_buses} buses at {:.0} % of a {} ms period: the plan needs more buses",
                m,
                100.0 * l.utilisation,
                l.period_ns as f64 / 1e6
            ));
        }
        bus_of[first] = Some(b);
        let (u, kind) = worst_on(plant, &bus_of, b, &ticks, l);
        if u > l.utilisation {
            return Err(format!(
                "node {} alone takes {:.1} % of bus time at its {} tick (limit {:.0} %): a longer period or faster bit rates",
                first + 1,
                100.0 * u,
                kind.name(),
                100.0 * l.utilisation
            ));
        }
        let mut members = 1;
        while members < cap {
            // the free node with the most links into this bus (lowest index first)
            let best = (0..m).filter(|&i| bus_of[i].is_none()).max_by_key(|&i| {
                let links = (0..m)
                    .filter(|&j| bus_of[j] == Some(b) && linked(plant, i, j))
                    .count();
                (links, std::cmp::Reverse(i))
            });
            let Some(next) = best else { break };
            bus_of[next] = Some(b);
            if worst_on(plant, &bus_of, b, &ticks, l).0 > l.utilisation {
                bus_of[next] = None;
                break;
            }
            members += 1;
        }
        b += 1;
    }
    let buses = l.buses.unwrap_or(b).max(b);
    Ok(BusPlan {
        buses,
        bus_of: bus_of.into_iter().map(|b| b.unwrap_or(0)).collect(),
    })
}

impl BusPlan {
    fn placed(&self) -> Vec<Option<usize>> {
        self.bus_of.iter().map(|&b| Some(b)).collect()
    }

    /// Each bus's frames of one tick kind, in queue order.
    pub fn frames(&self, plant: &BusPlant, tick: TickKind) -> Vec<Vec<TxFrame>> {
        per_bus(plant, &self.placed(), self.buses, &tick_frames(plant, tick))
    }

    /// The frames the gateways forward: each id once per pair of buses.
    pub fn crossings(&self, plant: &BusPlant) -> Vec<Crossing> {
        let mut out = Vec::new();
        for j in 0..plant.dims.len() {
            let from = self.bus_of[j];
            for (kind, subs) in [
                (FrameKind::Reference, &plant.subscribers[j]),
                (FrameKind::Replan, &plant.replan_listeners[j]),
            ] {
                let mut to: Vec<usize> = subs
                    .iter()
                    .map(|&s| self.bus_of[s])
                    .filter(|&b| b != from)
                    .collect();
                to.sort_unstable();
                to.dedup();
                let Ok(id) = kind.id(j as u8) else { continue };
                for &t in &to {
                    out.push(Crossing {
                        from,
                        to: t,
                        id,
                        kind,
                    });
                }
            }
        }
        out.sort_unstable_by_key(|c| (c.from, c.to, c.id));
        out
    }
}

/// The can-gw rules (can-utils' `cangw`) for the crossings, the buses named
/// `{prefix}{b}`: CAN FD rules (`-X`), the exact 11-bit id (the mask takes
/// in the extended-frame and remote flags, so that neither matches).
pub fn cangw_rules(crossings: &[Crossing], prefix: &str) -> Vec<String> {
    crossings
        .iter()
        .map(|c| {
            format!(
                "cangw -A -s {prefix}{} -d {prefix}{} -X -f {:03X}:C00007FF",
                c.from, c.to, c.id
            )
        })
        .collect()
}

/// One bus at one tick kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BusTick {
    pub frames: usize,
    pub utilisation: f64,
    /// Worst-case response time of the lowest-priority frame, ns.
    pub lowest_response_ns: Option<u64>,
}

/// A crossing frame's end-to-end bound at one tick kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EndToEnd {
    pub crossing: Crossing,
    pub tick: TickKind,
    pub home_ns: u64,
    pub destination_ns: u64,
    pub total_ns: u64,
}

/// The response time of the last queued frame with `id` on a bus.
fn response_of(frames: &[TxFrame], id: u16, l: &PlanLimits) -> Option<u64> {
    let wire: Vec<(u16, FrameBits)> = frames
        .iter()
        .map(|f| (f.id, FrameBits::of(f.len)))
        .collect();
    let rta = rta_frames(&wire, l.rates, l.period_ns);
    let m = frames.iter().rposition(|f| f.id == id)?;
    response_time(&rta, m, l.rates.nominal_bit_ns())
}

/// Per bus and tick kind, and the worst crossing of each tick kind.
pub fn analyse(
    plant: &BusPlant,
    p: &BusPlan,
    l: &PlanLimits,
) -> (Vec<Vec<BusTick>>, Vec<Option<EndToEnd>>) {
    let crossings = p.crossings(plant);
    let mut buses = vec![Vec::new(); p.buses];
    let mut worst = Vec::new();
    for tick in TickKind::ALL {
        let on = p.frames(plant, tick);
        for (b, frames) in on.iter().enumerate() {
            let lowest = frames
                .iter()
                .enumerate()
                .max_by_key(|(k, f)| (f.id, *k))
                .and_then(|(_, f)| response_of(frames, f.id, l));
            buses[b].push(BusTick {
                frames: frames.len(),
                utilisation: utilisation(frames, l.rates, l.period_ns),
                lowest_response_ns: lowest,
            });
        }
        let mut w: Option<EndToEnd> = None;
        for c in &crossings {
            let (Some(home), Some(dest)) = (
                response_of(&on[c.from], c.id, l),
                response_of(&on[c.to], c.id, l),
            ) else {
                continue; // not sent at this tick (a Replan away from a switch)
            };
            let total = home + l.gateway_ns + dest;
            if w.is_none_or(|w| total > w.total_ns) {
                w = Some(EndToEnd {
                    crossing: *c,
                    tick,
                    home_ns: home,
                    destination_ns: dest,
                    total_ns: total,
                });
            }
        }
        worst.push(w);
    }
    (buses, worst)
}

/// What `dswmpc-sim busplan` was asked.
#[derive(Debug, Clone, PartialEq)]
pub struct BusplanOptions {
    pub plant: BusPlant,
    /// Where the plant came from (for the report).
    pub source: String,
    pub limits: PlanLimits,
    /// Interface names: `{prefix}0`, `{prefix}1`, ...
    pub prefix: String,
    /// Also the plan as JSON in this file ([`plan_json`]), written only if
    /// the plan holds.
    pub json: Option<std::path::PathBuf>,
}

/// The plan as JSON: the buses of the nodes (1-based), each bus's figures
/// per tick kind, the crossings, the end-to-end bounds and the rules.
pub fn plan_json(o: &BusplanOptions, p: &BusPlan) -> serde_json::Value {
    let (l, plant) = (&o.limits, &o.plant);
    let (buses, worst) = analyse(plant, p, l);
    let crossings = p.crossings(plant);
    let kind = |k: FrameKind| format!("{k:?}");
    serde_json::json!({
        "plant": plant.name,
        "source": o.source,
        "period_ns": l.period_ns,
        "limit": l.utilisation,
        "gateway_ns": l.gateway_ns,
        "rates": { "nominal": l.rates.nominal, "data": l.rates.data },
        "interfaces": (0..p.buses).map(|b| format!("{}{b}", o.prefix)).collect::<Vec<_>>(),
        "bus_of_node": p.bus_of,
        "buses": buses.iter().map(|ticks| {
            TickKind::ALL.iter().zip(ticks).map(|(k, t)| serde_json::json!({
                "tick": k.name(),
                "frames": t.frames,
                "utilisation": t.utilisation,
                "lowest_response_ns": t.lowest_response_ns,
            })).collect::<Vec<_>>()
        }).collect::<Vec<_>>(),
        "crossings": crossings.iter().map(|c| serde_json::json!({
            "from": c.from, "to": c.to, "id": c.id, "kind": kind(c.kind),
        })).collect::<Vec<_>>(),
        "end_to_end": worst.iter().flatten().map(|w| serde_json::json!({
            "tick": w.tick.name(),
            "id": w.crossing.id,
            "from": w.crossing.from,
            "to": w.crossing.to,
            "home_ns": w.home_ns,
            "destination_ns": w.destination_ns,
            "total_ns": w.total_ns,
        })).collect::<Vec<_>>(),
        "cangw": cangw_rules(&crossings, &o.prefix),
    })
}

/// Node indices (1-based) as ranges: "1-4, 9".
fn ranges(nodes: &[usize]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut k = 0;
    while k < nodes.len() {
        let start = nodes[k];
        let mut end = start;
        while k + 1 < nodes.len() && nodes[k + 1] == end + 1 {
            k += 1;
            end = nodes[k];
        }
        out.push(if start == end {
            format!("{}", start + 1)
        } else {
            format!("{}-{}", start + 1, end + 1)
        });
        k += 1;
    }
    out.join(", ")
}

/// The plan, each bus's load and response times, the crossings with their
/// end-to-end bounds, and the rules; an error if no plan keeps the limit or
/// a crossing misses the period.
pub fn busplan_command(o: &BusplanOptions) -> Result<String, AppError> {
    let l = &o.limits;
    let plant = &o.plant;
    let p = plan(plant, l).map_err(|e| AppError::design(format!("busplan: {}: {e}", o.source)))?;
    let (buses, worst) = analyse(plant, &p, l);
    let crossings = p.crossings(plant);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "busplan of {} ({}): M = {} nodes, N = {}, {} buses, period {} ms, limit {:.0} %, CAN FD {}, gateway {} us",
        plant.name,
        o.source,
        plant.dims.len(),
        plant.horizon,
        p.buses,
        l.period_ns as f64 / 1e6,
        100.0 * l.utilisation,
        rates_name(l.rates),
        l.gateway_ns as f64 / 1e3
    );
    let _ = write!(s, "{:<8} {:<16}", "bus", "nodes");
    for t in TickKind::ALL {
        let _ = write!(s, " {:>9}", format!("{} %", t.name()));
    }
    let _ = writeln!(s, " {:>14}", "R lowest us");
    for (b, ticks) in buses.iter().enumerate() {
        let nodes: Vec<usize> = (0..plant.dims.len())
            .filter(|&i| p.bus_of[i] == b)
            .collect();
        let _ = write!(
            s,
            "{:<8} {:<16}",
            format!("{}{b}", o.prefix),
            ranges(&nodes)
        );
        for t in ticks {
            let _ = write!(s, " {:>9.1}", 100.0 * t.utilisation);
        }
        let r = ticks
            .iter()
            .filter_map(|t| t.lowest_response_ns)
            .max()
            .map_or("-".to_string(), |r| format!("{:.1}", r as f64 / 1e3));
        let _ = writeln!(s, " {r:>14}");
    }
    let _ = writeln!(
        s,
        "crossing frames: {} (id, from -> to); worst end-to-end per tick (home R + gateway + destination R, deadline T = {} ms):",
        crossings.len(),
        l.period_ns as f64 / 1e6
    );
    let mut late = Vec::new();
    for w in worst.iter().flatten() {
        let ok = w.total_ns <= l.period_ns;
        let _ = writeln!(
            s,
            "  {:<9} {:?} {:#05x} {}{} -> {}{}: {:.1} + {:.1} + {:.1} = {:.1} us {}",
            w.tick.name(),
            w.crossing.kind,
            w.crossing.id,
            o.prefix,
            w.crossing.from,
            o.prefix,
            w.crossing.to,
            w.home_ns as f64 / 1e3,
            l.gateway_ns as f64 / 1e3,
            w.destination_ns as f64 / 1e3,
            w.total_ns as f64 / 1e3,
            if ok { "<= T" } else { "> T" }
        );
        if !ok {
            late.push(w.tick.name());
        }
    }
    let _ = writeln!(
        s,
        "can-gw rules (with can-gw's default of one hop; `grep ^cangw` gives them):"
    );
    for r in cangw_rules(&crossings, &o.prefix) {
        let _ = writeln!(s, "{r}");
    }
    if !late.is_empty() {
        return Err(AppError::design(format!(
            "{s}busplan: {}: a crossing frame misses the period at the {} tick",
            o.source,
            late.join(", ")
        )));
    }
    if let Some(path) = &o.json {
        let text = serde_json::to_string_pretty(&plan_json(o, &p))
            .map_err(|e| AppError::io(format!("{}: {e}", path.display())))?;
        crate::paper::write_atomic(path, &(text + "\n"))?;
        let _ = writeln!(s, "plan written to {}", path.display());
    }
    Ok(s.trim_end().to_string())
}
