//! `dswmpc-sim busplan`.

use super::print;
use clap::Args;
use dswmpc_kernel::frames::wire::BitRates;
use dswmpc_sim::app::AppError;
use dswmpc_sim::protocol::busplan::{busplan_command, BusplanOptions, PlanLimits};
use dswmpc_sim::protocol::BusPlant;
use std::path::PathBuf;

/// The plant on several CAN FD buses joined by gateways: which node on which
/// bus, each bus's worst-case utilisation and response times per tick kind,
/// the frames that cross, their end-to-end bounds, and the can-gw rules.
#[derive(Args)]
pub struct BusplanArgs {
    /// The spec (or --ring).
    spec: Option<PathBuf>,
    /// A generated ring of M subsystems instead of a spec.
    #[arg(long, value_name = "M", conflicts_with = "spec")]
    ring: Option<usize>,
    /// Buses to use (default: as few as the limit allows).
    #[arg(long)]
    buses: Option<usize>,
    /// The control period in ms.
    #[arg(long, default_value_t = 10.0)]
    period_ms: f64,
    /// The largest worst-case utilisation of a bus at any tick, %.
    #[arg(long, default_value_t = 50.0)]
    limit: f64,
    /// The gateway's forwarding delay, us.
    #[arg(long, default_value_t = 200.0)]
    gateway_us: f64,
    /// Bit rates: 500k/2M or 1M/5M.
    #[arg(long, default_value = "500k/2M")]
    rates: String,
    /// The buses' interface names are PREFIX0, PREFIX1, ...
    #[arg(long, default_value = "can")]
    iface_prefix: String,
    /// Also write the plan as JSON to FILE (only if it holds).
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
}

pub fn run(a: BusplanArgs) -> Result<(), AppError> {
    let (plant, source) = match (&a.spec, a.ring) {
        (Some(p), None) => (BusPlant::read(p)?, p.display().to_string()),
        (None, Some(m)) => {
            let name = format!("--ring {m}, generated");
            let text = dswmpc_codegen::spec::generate::ring_spec(m);
            let spec = dswmpc_codegen::spec::parse_spec(&text, &name)
                .map_err(|e| AppError::input(e.to_string()))?;
            (BusPlant::from_spec(&spec).map_err(AppError::input)?, name)
        }
        _ => return Err(AppError::input("busplan: give a SPEC or --ring M")),
    };
    let number = |v: f64, what: &str, lo: f64, hi: f64| {
        if v.is_finite() && v > lo && v <= hi {
            Ok(v)
        } else {
            Err(AppError::input(format!(
                "busplan: {what} {v}: must be in ({lo}, {hi}]"
            )))
        }
    };
    let period_ms = number(a.period_ms, "--period-ms", 0.0, 60_000.0)?;
    let limit = number(a.limit, "--limit", 0.0, 100.0)?;
    if !(a.gateway_us.is_finite() && (0.0..=1e6).contains(&a.gateway_us)) {
        return Err(AppError::input(format!(
            "busplan: --gateway-us {}: must be in [0, 1000000]",
            a.gateway_us
        )));
    }
    let gateway_us = a.gateway_us;
    let rates = match a.rates.as_str() {
        "500k/2M" => BitRates::FD_500K_2M,
        "1M/5M" => BitRates::FD_1M_5M,
        r => {
            return Err(AppError::input(format!(
                "busplan: --rates {r}: 500k/2M or 1M/5M"
            )))
        }
    };
    if a.buses == Some(0) {
        return Err(AppError::input("busplan: --buses 0: at least one bus"));
    }
    print(busplan_command(&BusplanOptions {
        plant,
        source,
        limits: PlanLimits {
            buses: a.buses,
            period_ns: (period_ms * 1e6).round() as u64,
            utilisation: limit / 100.0,
            gateway_ns: (gateway_us * 1e3).round() as u64,
            rates,
        },
        prefix: a.iface_prefix,
        json: a.json,
    })?)
}
