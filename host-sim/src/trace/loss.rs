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
