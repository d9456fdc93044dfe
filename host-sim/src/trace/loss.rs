//! The one frame a recording loses on the bus: which ([`Loss`], from
//! `--lose KIND:NODE@TICK`) and the in-process bus that loses it.

use crate::app::AppError;
use crate::bus::{Bus, CanFrame, InProcessBus};
use dswmpc_kernel::frames::{
    ACTUATION_BASE, HEARTBEAT_BASE, MEASUREMENT_BASE, REFERENCE_BASE, REPLAN_BASE, SYNC_ID,
};

/// The frame lost on the bus: the first one with this id delivered during
/// this tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Loss {
    pub id: u32,
    pub tick: usize,
}

impl Loss {
    /// `KIND:NODE@TICK` (node 1-based; `sync@TICK` has no node), KIND one of
    /// sync, measurement, actuation, reference, replan, heartbeat.
    pub fn parse(s: &str) -> Result<Loss, AppError> {
        let bad = || {
            AppError::input(format!("`{s}`: expected KIND:NODE@TICK (KIND sync, measurement, actuation, reference, replan, heartbeat; NODE from 1) or sync@TICK"))
        };
        let (what, tick) = s.split_once('@').ok_or_else(bad)?;
        let tick: usize = tick.parse().map_err(|_| bad())?;
        let (kind, node) = match what.split_once(':') {
            Some((k, n)) => (k, Some(n.parse::<u16>().map_err(|_| bad())?)),
            None => (what, None),
        };
        let base = match kind {
            "sync" if node.is_none() => {
                return Ok(Loss {
                    id: u32::from(SYNC_ID),
                    tick,
                })
            }
            "measurement" => MEASUREMENT_BASE,
            "actuation" => ACTUATION_BASE,
            "reference" => REFERENCE_BASE,
            "replan" => REPLAN_BASE,
            "heartbeat" => HEARTBEAT_BASE,
            _ => return Err(bad()),
        };
        match node {
            Some(n) if (1..=128).contains(&n) => Ok(Loss {
                id: u32::from(base) + u32::from(n - 1),
                tick,
            }),
            _ => Err(bad()),
        }
    }
}

/// The in-process bus that loses one frame ([`Loss`]); the recorder sets
/// `tick` before each tick.
pub struct LossBus {
    inner: InProcessBus,
    loss: Loss,
    pub tick: usize,
    /// The frames lost: (tick, id).
    pub lost: Vec<(usize, u32)>,
}

impl LossBus {
    pub fn new(loss: Loss) -> Self {
        LossBus {
            inner: InProcessBus::new(),
            loss,
            tick: 0,
            lost: Vec::new(),
        }
    }
}

impl Bus for LossBus {
    fn send(&mut self, frame: CanFrame) {
        self.inner.send(frame);
    }

    fn deliver(&mut self) -> Vec<CanFrame> {
        let mut out = self.inner.deliver();
        if self.lost.is_empty() && self.tick == self.loss.tick {
            if let Some(k) = out.iter().position(|f| f.id == self.loss.id) {
                out.remove(k);
                self.lost.push((self.tick, self.loss.id));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loss_parses() {
        assert_eq!(
            Loss::parse("reference:1@2"),
            Ok(Loss {
                id: u32::from(REFERENCE_BASE),
                tick: 2
            })
        );
        assert_eq!(
            Loss::parse("sync@7"),
            Ok(Loss {
                id: u32::from(SYNC_ID),
                tick: 7
            })
        );
        assert!(Loss::parse("reference:0@2").is_err());
        assert!(Loss::parse("sync:1@2").is_err());
        assert!(Loss::parse("bogus:1@2").is_err());
        assert!(Loss::parse("reference:1").is_err());
    }

    #[test]
    fn loss_bus_drops_one_frame() {
        let loss = Loss { id: 0x201, tick: 1 };
        let mut bus = LossBus::new(loss);
        let f = |id| CanFrame {
            id,
            data: vec![1, 2],
        };
        for t in 0..3 {
            bus.tick = t;
            bus.send(f(0x201));
            bus.send(f(0x201));
            bus.send(f(0x200));
            let got = bus.deliver();
            assert_eq!(got.len(), if t == 1 { 2 } else { 3 }, "tick {t}");
        }
        assert_eq!(bus.lost, vec![(1, 0x201)]);
    }
}
