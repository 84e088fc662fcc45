//! `[plant]`: the plant loop and the plant's own safety behaviour.

use super::error::{check_optional_vec, invalid, ConfigError};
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
    /// No fresh command for this long → safe torque (nominal gravity compensation + damping).
    #[serde(default = "default_watchdog_ms")]
    pub watchdog_ms: f64,
    /// Damping of the safe torque per coordinate, N·m·s/rad (default 10 each).
    #[serde(default)]
    pub safe_damping: Vec<f64>,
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
    /// Damping of the safe torque for `dof` coordinates.
    pub fn safe_damping(&self, dof: usize) -> Vec<f64> {
        if self.safe_damping.is_empty() {
            vec![10.0; dof]
        } else {
            self.safe_damping.clone()
        }
    }

    /// Watchdog time in plant periods (at least one).
    pub fn watchdog_ticks(&self) -> u64 {
        ((self.watchdog_ms * 1e6) / self.timing.period_ns() as f64)
            .ceil()
            .max(1.0) as u64
    }

    /// Check the section for `dof` coordinates.
    pub fn validate(&self, dof: usize) -> Result<(), ConfigError> {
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
        check_optional_vec(
            "plant.safe_damping",
            &self.safe_damping,
            dof,
            |v| v >= 0.0,
            ">= 0",
        )?;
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
