//! The plant's results.

use super::{LinkCounters, Percentiles};
use serde::{Deserialize, Serialize};

/// The plant's counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantCounters {
    /// Periods in which some input was saturated.
    pub saturations: u64,
    /// Periods run on the safe stop (no fresh command).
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

/// The plant's safe stop as derived when the plant was built (`report.json` →
/// `plant.safe_stop`): what it brakes with, how it holds, and the longest time to standstill.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafeStopReport {
    /// Coordinates the stop brakes and holds (those an actuator drives).
    pub actuated: Vec<bool>,
    /// Acceleration left at worst after holding gravity, `A = (τ_max − g_max) / M_max`,
    /// rad/s² (0 for an unactuated coordinate).
    pub accel_available: Vec<f64>,
    /// Deceleration of the braking ramp, `a_b = brake_fraction · A`, rad/s².
    pub brake_decel: Vec<f64>,
    /// Hold position gain, 1/s².
    pub hold_kp: f64,
    /// Hold velocity gain, 1/s.
    pub hold_kd: f64,
    /// Damping put on each unactuated elastic coordinate through the actuated one its spring
    /// couples it to, `c_j = 2 · 0.7 · √(K_jj · M_jj,max)`, N·s/m or N·m·s/rad (0 where none).
    pub free_damping: Vec<f64>,
    /// Settling time of the stop, s: the hold loop's `8 / min(√k_p, k_d / 2)`, or the decay
    /// of the damped unactuated coordinates (`free_settle_s`) if longer.
    pub settle_s: f64,
    /// Decay of the damped unactuated coordinates, s: 8 time constants at the slowest rate
    /// their damping gives, `16 M_jj,max / c_j` (0 for a rigid plant).
    pub free_settle_s: f64,
    /// The velocity bound the stop time is derived at (`constraints.qd_max`), rad/s; empty
    /// without one.
    pub velocity_bound: Vec<f64>,
    /// Longest time to standstill from the velocity bound, `qd_max / a_b + settle`, per
    /// coordinate, s (empty without a bound).
    pub stop_time_s: Vec<f64>,
    /// Configurations sampled for the inertia and gravity bounds.
    pub bound_samples: usize,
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
    /// The safe stop was on at the end.
    pub watchdog_active_at_end: bool,
    /// The safe stop's derived parameters.
    pub safe_stop: SafeStopReport,
    /// Commands adopted.
    pub commands_applied: u64,
    /// Simulated times the watchdog engaged, s (the first 64).
    pub watchdog_entries_s: Vec<f64>,
    /// From publishing state k to the fast loop publishing the command computed from it.
    pub sense_to_actuate_us: Percentiles,
    /// Lockstep: checks at which the plant waited for the logger to catch up (its lead over
    /// the recording is bounded by the logger's queues).
    #[serde(default)]
    pub recorder_waits: u64,
    /// Lockstep: wall time the plant waited for the logger, ms.
    #[serde(default)]
    pub recorder_wait_ms: f64,
}
