//! The fast loop's results.

use super::{LinkCounters, Percentiles};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Tracking results per joint, e = q − q_ref.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackingSummary {
    /// Samples (fast-loop cycles) included.
    pub samples: u64,
    /// RMS of e per joint.
    pub rms_error: Vec<f64>,
    /// Largest |e| per joint.
    pub max_abs_error: Vec<f64>,
    /// e at the last sample per joint.
    pub final_error: Vec<f64>,
    /// E_c = RMS of the commanded acceleration v per joint (the switching term included).
    pub control_effort: Vec<f64>,
    /// E_c as the seed writes v on its MPC slide, v = u_MPC + ũ_eq: the RMS of the commanded
    /// acceleration with the switching term replaced by its filtered equivalent control.
    /// Absent in reports written before it existed.
    #[serde(default)]
    pub control_effort_eq: Vec<f64>,
}

/// Violation sample counts per joint: |q| > q_max, |q̇| > qd_max, |v| > v_max.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Violations {
    /// Position.
    pub q: Vec<u64>,
    /// Velocity.
    pub qd: Vec<u64>,
    /// Commanded acceleration.
    pub v: Vec<u64>,
}

impl Violations {
    /// Samples outside any bound.
    pub fn total(&self) -> u64 {
        self.q.iter().chain(&self.qd).chain(&self.v).sum()
    }
}

/// What the fast loop leaves for the report (`report.json` → `fast`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FastResults {
    /// The law that ran (its registry name).
    pub law: String,
    /// What the state link's faults did.
    pub state_link: LinkCounters,
    /// What the plan link's faults did.
    pub plan_link: LinkCounters,
    /// Commands sent corrupted on purpose.
    pub command_corrupted_sent: u64,
    /// Cycles that carried a compute-delay fault.
    pub delayed_cycles: u64,
    /// Times the sensor was judged frozen.
    pub sensor_frozen_detections: u64,
    /// Tracking against the plan's reference.
    pub tracking: TrackingSummary,
    /// Constraint violations.
    pub constraints: Violations,
    /// Compute time of the law (the whole step), µs.
    pub law_step_us: Percentiles,
    /// Largest magnitude of each of the law's signals after the first cycle, by the signal's
    /// name, per lane (`sigma`: |σ| per joint for the sliding mode; empty for a law with none).
    pub signal_abs_max: BTreeMap<String, Vec<f64>>,
    /// Cycles on the fallback law (no plan covering the instant), the start-up's not counted.
    pub fallback_cycles: u64,
    /// Cycles before the first plan came (the fallback law held the start; not a fault while
    /// the first plan was not overdue).
    #[serde(default)]
    pub startup_cycles: u64,
    /// Times the fallback law engaged.
    pub fallback_entries: u64,
    /// Simulated times the fallback law engaged, s (the first 64).
    pub fallback_entries_s: Vec<f64>,
    /// Plans adopted.
    pub plans_adopted: u64,
    /// Cycles with no new state to act on.
    pub cycles_without_state: u64,
    /// Age of a plan when adopted, µs.
    pub plan_age_us: Percentiles,
}
