//! The `[design]` table of a spec.

use super::{Checker, R};
use crate::spec::raw::*;
use crate::spec::*;

impl Checker<'_> {
    pub(super) fn design(&self, d: RawDesign) -> R<DesignParams> {
        let def = DesignParams::default();
        let frac = |field: &str, v: Option<f64>, dflt: f64| -> R<f64> {
            match v {
                None => Ok(dflt),
                Some(x) if x.is_finite() && x > 0.0 && x < 1.0 => Ok(x),
                Some(x) => self.err(
                    format!("design.{field}"),
                    format!("must be in (0, 1), is {x}"),
                ),
            }
        };
        let count = |field: &str, v: Option<i64>, dflt: usize| -> R<usize> {
            match v {
                None => Ok(dflt),
                Some(x) if (1..=100_000).contains(&x) => Ok(x as usize),
                Some(x) => self.err(
                    format!("design.{field}"),
                    format!("must be in 1..=100000, is {x}"),
                ),
            }
        };
        let deviation_scale = match d.deviation_scale {
            None => None,
            Some(x) if x.is_finite() && x > 0.0 && x <= 1.0 => Some(x),
            Some(x) => {
                return self.err(
                    "design.deviation_scale",
                    format!("must be in (0, 1] (leave it out to let the design choose), is {x}"),
                )
            }
        };
        Ok(DesignParams {
            deviation_margin: frac("deviation_margin", d.deviation_margin, def.deviation_margin)?,
            deviation_scale,
            max_state_tightening: frac(
                "max_state_tightening",
                d.max_state_tightening,
                def.max_state_tightening,
            )?,
            max_input_tightening: frac(
                "max_input_tightening",
                d.max_input_tightening,
                def.max_input_tightening,
            )?,
            rpi_epsilon: frac("rpi_epsilon", d.rpi_epsilon, def.rpi_epsilon)?,
            rpi_max_terms: count("rpi_max_terms", d.rpi_max_terms, def.rpi_max_terms)?,
            rci_max_iterations: count(
                "rci_max_iterations",
                d.rci_max_iterations,
                def.rci_max_iterations,
            )?,
            max_tube_rows: count("max_tube_rows", d.max_tube_rows, def.max_tube_rows)?,
            max_set_rows: count("max_set_rows", d.max_set_rows, def.max_set_rows)?,
            centralized_max_iterations: count(
                "centralized_max_iterations",
                d.centralized_max_iterations,
                def.centralized_max_iterations,
            )?,
            centralized_max_states: count(
                "centralized_max_states",
                d.centralized_max_states,
                def.centralized_max_states,
            )?,
            certify_max_regions: match d.certify_max_regions {
                None => def.certify_max_regions,
                Some(x) if (0..=10_000_000).contains(&x) => x as usize,
                Some(x) => {
                    return self.err(
                        "design.certify_max_regions",
                        format!("must be in 0..=10000000, is {x}"),
                    )
                }
            },
            lyapunov_slack: match d.lyapunov_slack {
                None => def.lyapunov_slack,
                Some(x) if x.is_finite() && (0.0..=100.0).contains(&x) => x,
                Some(x) => {
                    return self.err(
                        "design.lyapunov_slack",
                        format!("must be in [0, 100], is {x}"),
                    )
                }
            },
            certify_dwell: match d.certify_dwell {
                None => None,
                Some(x) if (1..=1_000_000_000).contains(&x) => Some(x as usize),
                Some(x) => {
                    return self.err(
                        "design.certify_dwell",
                        format!("must be in 1..=1000000000, is {x}"),
                    )
                }
            },
        })
    }
}
