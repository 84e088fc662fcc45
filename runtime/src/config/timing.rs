//! Placement and timing of a loop: the fields every loop section shares.

use super::error::{invalid, ConfigError};
use serde::{Deserialize, Serialize};

/// Period, phase, deadline, core and priority of one loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoopTiming {
    /// Period, µs.
    pub period_us: u64,
    /// Release offset from the epoch, µs (< period).
    #[serde(default)]
    pub phase_us: u64,
    /// Relative deadline, µs (default: the period).
    #[serde(default)]
    pub deadline_us: Option<u64>,
    /// Core to pin to (realtime clock).
    #[serde(default)]
    pub core: Option<usize>,
    /// SCHED_FIFO priority 1..=99 (realtime clock, when granted); absent: normal policy.
    #[serde(default)]
    pub priority: Option<i32>,
}

impl LoopTiming {
    /// Period, ns.
    pub fn period_ns(&self) -> u64 {
        self.period_us * 1000
    }
    /// Phase, ns.
    pub fn phase_ns(&self) -> u64 {
        self.phase_us * 1000
    }
    /// Deadline, ns.
    pub fn deadline_ns(&self) -> u64 {
        self.deadline_us.unwrap_or(self.period_us) * 1000
    }

    /// Check the fields of section `section`.
    pub fn validate(&self, section: &str) -> Result<(), ConfigError> {
        if self.period_us == 0 || self.period_us > 10_000_000 {
            return Err(invalid(
                format!("{section}.period_us"),
                self.period_us,
                "must be in 1..=10000000 µs",
            ));
        }
        if self.phase_us >= self.period_us {
            return Err(invalid(
                format!("{section}.phase_us"),
                self.phase_us,
                format!("must be less than {section}.period_us ({})", self.period_us),
            ));
        }
        if let Some(d) = self.deadline_us {
            if d == 0 || d > self.period_us {
                return Err(invalid(
                    format!("{section}.deadline_us"),
                    d,
                    format!("must be in 1..={} (the period)", self.period_us),
                ));
            }
        }
        if let Some(p) = self.priority {
            if !(1..=99).contains(&p) {
                return Err(invalid(
                    format!("{section}.priority"),
                    p,
                    "must be in 1..=99",
                ));
            }
        }
        if let Some(c) = self.core {
            if c >= 1024 {
                return Err(invalid(
                    format!("{section}.core"),
                    c,
                    "must be a core index < 1024",
                ));
            }
        }
        Ok(())
    }
}
