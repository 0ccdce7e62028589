//! Evaluation: a run's maxima (or a settlement profile) against a pack, a verdict per
//! criterion, with the limit converted to SI once, here.

use serde::{Deserialize, Serialize};

use super::chord::chord_offset_max;
use super::pack::Standard;
use crate::model::Settlement;
use crate::solver::RunResult;

/// The result of one criterion for one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CriterionResult {
    /// Criterion id.
    pub id: String,
    /// Metric name.
    pub metric: String,
    /// Value in the criterion's unit (`None` when the run has no such value).
    pub value: Option<f64>,
    /// Effective limit in the criterion's unit.
    pub limit: f64,
    /// Unit.
    pub unit: String,
    /// (limit − value)/limit.
    pub margin: Option<f64>,
    /// value ≤ limit.
    pub pass: bool,
}

/// Judge a finished run against every criterion of a pack.
pub fn evaluate(standard: &Standard, r: &RunResult, speed_km_h: f64) -> Vec<CriterionResult> {
    standard
        .criteria
        .iter()
        .map(|c| {
            let (_, f) = c.unit.si();
            let lim = c.limit_si(speed_km_h, r.static_wheel_load_n);
            let v = c.metric.value(r);
            CriterionResult {
                id: c.id.clone(),
                metric: c.metric.name().to_string(),
                value: v.map(|v| v / f),
                limit: lim / f,
                unit: c.unit.symbol().to_string(),
                margin: v.map(|v| (lim - v) / lim),
                pass: v.is_some_and(|v| v <= lim),
            }
        })
        .collect()
}

/// Judge a settlement profile against the chord criteria of a pack (speed-independent).
pub fn evaluate_chords(standard: &Standard, s: &Settlement) -> Vec<CriterionResult> {
    standard
        .chords
        .iter()
        .map(|ch| {
            let (_, f) = ch.unit.si();
            let lim = ch.limit * f;
            let (v, _) = chord_offset_max(s, ch.chord_m);
            CriterionResult {
                id: ch.id.clone(),
                metric: format!("chord_offset_{}m", ch.chord_m),
                value: Some(v / f),
                limit: ch.limit,
                unit: ch.unit.symbol().to_string(),
                margin: Some((lim - v) / lim),
                pass: v <= lim,
            }
        })
        .collect()
}
