//! The TOML layer of the plant spec: what a user writes, before any check.
//!
//! Every field is optional at this level so that a missing field is reported by
//! [`super::validate`] with its full path, not by serde's generic message.

use serde::Deserialize;
use std::collections::BTreeMap;

/// A matrix, or a scalar meaning that scalar times the identity of the right size.
#[derive(Debug, Clone, Deserialize)]
#[serde(
    untagged,
    expecting = "a number or a matrix (a list of rows of numbers)"
)]
pub enum MatrixOrScalar {
    Scalar(f64),
    Matrix(Vec<Vec<f64>>),
}

/// A polytope in the spec: a box `{min, max}`, a half-space form `{H, h}`,
/// or a scaling of the subsystem's own constraint set (`{scale}`, for E and Eu only).
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawSet {
    pub min: Option<Vec<f64>>,
    pub max: Option<Vec<f64>>,
    #[serde(rename = "H")]
    pub h_mat: Option<Vec<Vec<f64>>>,
    pub h: Option<Vec<f64>>,
    pub scale: Option<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSubsystem {
    pub name: Option<String>,
    #[serde(rename = "A")]
    pub a: Option<Vec<Vec<f64>>>,
    #[serde(rename = "B")]
    pub b: Option<Vec<Vec<f64>>>,
    #[serde(rename = "X")]
    pub x: Option<RawSet>,
    #[serde(rename = "U")]
    pub u: Option<RawSet>,
    #[serde(rename = "Q")]
    pub q: Option<MatrixOrScalar>,
    #[serde(rename = "R")]
    pub r: Option<MatrixOrScalar>,
    pub x0: Option<Vec<f64>>,
    #[serde(rename = "E")]
    pub e: Option<RawSet>,
    #[serde(rename = "Eu")]
    pub eu: Option<RawSet>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCoupling {
    pub to: Option<i64>,
    pub from: Option<i64>,
    #[serde(rename = "A")]
    pub a: Option<MatrixOrScalar>,
    #[serde(rename = "B")]
    pub b: Option<MatrixOrScalar>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTopology {
    pub name: Option<String>,
    /// Subsystem index (as a string key, from 1) -> neighbour indices.
    pub neighbors: Option<BTreeMap<String, Vec<i64>>>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(
    untagged,
    expecting = "\"any\" or a list of [from, to] pairs of topology names"
)]
pub enum RawTransitions {
    Keyword(String),
    Edges(Vec<Vec<String>>),
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawDesign {
    pub deviation_margin: Option<f64>,
    pub deviation_scale: Option<f64>,
    pub max_state_tightening: Option<f64>,
    pub max_input_tightening: Option<f64>,
    pub rpi_epsilon: Option<f64>,
    pub rpi_max_terms: Option<i64>,
    pub rci_max_iterations: Option<i64>,
    pub max_tube_rows: Option<i64>,
    pub max_set_rows: Option<i64>,
    pub centralized_max_iterations: Option<i64>,
    pub centralized_max_states: Option<i64>,
    pub certify_max_regions: Option<i64>,
    pub lyapunov_slack: Option<f64>,
    pub certify_dwell: Option<i64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSpec {
    pub name: Option<String>,
    pub horizon: Option<i64>,
    pub dwell_time: Option<i64>,
    /// "known" (Example 1) or "unknown" (Examples 2 and 3).
    pub next_topology: Option<String>,
    #[serde(default)]
    pub subsystem: Vec<RawSubsystem>,
    #[serde(default)]
    pub coupling: Vec<RawCoupling>,
    #[serde(default)]
    pub topology: Vec<RawTopology>,
    /// For an unknown next topology: subsystem -> every neighbour it may have.
    pub possible_neighbors: Option<BTreeMap<String, Vec<i64>>>,
    pub transitions: Option<RawTransitions>,
    /// A scripted switching signal: `[[t, topology name], ...]`, each topology in
    /// force from step t on. Kept as a TOML value so that every shape error is
    /// reported with its entry (`switching[k]`), not by serde's generic message.
    pub switching: Option<toml::Value>,
    pub design: Option<RawDesign>,
}
