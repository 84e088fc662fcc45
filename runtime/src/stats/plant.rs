//! The plant's results.

use super::{LinkCounters, Percentiles};
use serde::{Deserialize, Serialize};

/// The plant's counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantCounters {
    /// Periods in which some input was saturated.
    pub saturations: u64,
    /// Periods run on the safe torque (no fresh command).
    pub watchdog_periods: u64,
    /// Times the watchdog engaged.
    pub watchdog_engagements: u64,
    /// Periods ended with a joint outside its limits.
    pub limit_periods: u64,
    /// Times a joint left its limits.
    pub limit_entries: u64,
}

/// The plant's energy books at a point in the run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnergyReport {
    /// E(0), J.
    pub initial: f64,
    /// E(now), J.
    pub current: f64,
    /// ∫(B u)·q̇ dt, J.
    pub input_work: f64,
    /// ∫τ_f·q̇ dt, J.
    pub friction_loss: f64,
    /// (E(now) − E(0)) − (input_work − friction_loss), J.
    pub residual: f64,
    /// |residual| / max(|E(0)|, |E(now)|, input_work magnitude, 1 J).
    pub relative_residual: f64,
    /// A disturbance acts on the plant: its work is not booked, the balance does not close.
    pub disturbance_active: bool,
}

/// What the plant leaves for the report (`report.json` → `plant`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantResults {
    /// What the command link's faults did.
    pub command_link: LinkCounters,
    /// States sent corrupted on purpose.
    pub state_corrupted_sent: u64,
    /// States published frozen by a sensor fault.
    pub sensor_frozen_samples: u64,
    /// States published with burst noise.
    pub sensor_noisy_samples: u64,
    /// Last tick integrated.
    pub ticks: u64,
    /// Final true positions.
    pub final_q: Vec<f64>,
    /// Final true velocities.
    pub final_qd: Vec<f64>,
    /// Fingerprint of every true state, hexadecimal.
    pub trajectory_hash: String,
    /// Saturation, watchdog and limit counters.
    pub counters: PlantCounters,
    /// The energy books at the end.
    pub energy: EnergyReport,
    /// The safe torque was on at the end.
    pub watchdog_active_at_end: bool,
    /// Commands adopted.
    pub commands_applied: u64,
    /// Simulated times the watchdog engaged, s (the first 64).
    pub watchdog_entries_s: Vec<f64>,
    /// From publishing state k to the fast loop publishing the command computed from it.
    pub sense_to_actuate_us: Percentiles,
}
