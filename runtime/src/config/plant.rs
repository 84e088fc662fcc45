//! `[plant]`: the plant loop and the plant's own safety behaviour.

use super::error::{invalid, ConfigError};
use super::timing::LoopTiming;
use serde::{Deserialize, Serialize};

/// `[plant]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantSection {
    /// Timing and placement (the file has its keys at the section's top level).
    pub timing: LoopTiming,
    /// RK4 sub-steps per period.
    #[serde(default = "default_substeps")]
    pub substeps: u32,
    /// No fresh command for this long → the safe stop (brake, then hold the position).
    #[serde(default = "default_watchdog_ms")]
    pub watchdog_ms: f64,
    /// The safe stop's parameters.
    #[serde(default)]
    pub safe_stop: SafeStopSection,
}

/// `[plant.safe_stop]`: how the plant brakes and holds when commands stop (see
/// `control::SafeStop`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SafeStopSection {
    /// Share of the worst-case available acceleration `A = (τ_max − g_max) / M_max` that the
    /// braking ramp uses; the rest is the hold loop's headroom against the disturbance and
    /// the model's error. In (0, 1].
    pub brake_fraction: f64,
    /// Position gain of the hold, 1/s².
    pub hold_kp: f64,
    /// Velocity gain of the hold, 1/s (critically damped at 2√k_p).
    pub hold_kd: f64,
}

impl Default for SafeStopSection {
    fn default() -> Self {
        // ω_n = 100 rad/s, ζ = 1: the seed-000 disturbance on joint 3 (up to 68 rad/s²) moves
        // a held joint by 68 / 10⁴ rad.
        SafeStopSection {
            brake_fraction: 0.5,
            hold_kp: 1.0e4,
            hold_kd: 200.0,
        }
    }
}

/// The longest a plant may run on a stale command before its safe stop, ms.
pub const MAX_WATCHDOG_MS: f64 = 100.0;

fn default_watchdog_ms() -> f64 {
    5.0
}

fn default_substeps() -> u32 {
    10
}

impl PlantSection {
    /// Watchdog time in plant periods (at least one).
    pub fn watchdog_ticks(&self) -> u64 {
        ((self.watchdog_ms * 1e6) / self.timing.period_ns() as f64)
            .ceil()
            .max(1.0) as u64
    }

    /// Check the section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.timing.validate("plant")?;
        let w = self.watchdog_ms;
        if !(w.is_finite() && w > 0.0 && w <= MAX_WATCHDOG_MS) {
            return Err(invalid(
                "plant.watchdog_ms",
                w,
                format!("must be in (0, {MAX_WATCHDOG_MS}] ms: the plant must notice a silent controller within a fraction of a second"),
            ));
        }
        if w * 1000.0 < self.timing.period_us as f64 {
            return Err(invalid(
                "plant.watchdog_ms",
                w,
                format!(
                    "must be at least one plant period ({} µs)",
                    self.timing.period_us
                ),
            ));
        }
        let st = &self.safe_stop;
        let dt = self.timing.period_ns() as f64 * 1e-9;
        if !(st.brake_fraction > 0.0 && st.brake_fraction <= 1.0) {
            return Err(invalid(
                "plant.safe_stop.brake_fraction",
                st.brake_fraction,
                "must be in (0, 1]: the share of the available deceleration the brake uses",
            ));
        }
        // Both gains act on a zero-order hold of one plant period: beyond these the discrete
        // loop rings or goes unstable.
        if !(st.hold_kp.is_finite() && st.hold_kp > 0.0 && st.hold_kp * dt * dt <= 0.1) {
            return Err(invalid(
                "plant.safe_stop.hold_kp",
                st.hold_kp,
                format!(
                    "must be in (0, {:.0}] 1/s² (k_p·T² ≤ 0.1 at the plant period T)",
                    0.1 / (dt * dt)
                ),
            ));
        }
        if !(st.hold_kd.is_finite() && st.hold_kd > 0.0 && st.hold_kd * dt <= 1.0) {
            return Err(invalid(
                "plant.safe_stop.hold_kd",
                st.hold_kd,
                format!(
                    "must be in (0, {:.0}] 1/s (k_d·T ≤ 1 at the plant period T)",
                    1.0 / dt
                ),
            ));
        }
        if self.substeps == 0 || self.substeps > 1000 {
            return Err(invalid(
                "plant.substeps",
                self.substeps,
                "must be in 1..=1000",
            ));
        }
        Ok(())
    }
}
