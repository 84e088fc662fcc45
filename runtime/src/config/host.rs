//! The sections about the host and the run rather than the controller: `[logger]`,
//! `[realtime]`, `[lockstep]`, and the operating `[constraints]` the report counts.

use super::error::{check_vec, invalid, ConfigError};
use super::timing::LoopTiming;
use serde::{Deserialize, Serialize};

/// `[constraints]`: per joint, |q| ≤ q_max, |q̇| ≤ qd_max, |v| ≤ v_max (v the commanded
/// acceleration of the decoupled double integrators).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstraintsSection {
    /// Position bound, rad.
    pub q_max: Vec<f64>,
    /// Velocity bound, rad/s.
    pub qd_max: Vec<f64>,
    /// Acceleration-input bound, rad/s².
    pub v_max: Vec<f64>,
}

impl ConstraintsSection {
    /// Check the bounds for `n` joints.
    pub fn validate(&self, n: usize) -> Result<(), ConfigError> {
        check_vec("constraints.q_max", &self.q_max, n, |v| v > 0.0, "> 0")?;
        check_vec("constraints.qd_max", &self.qd_max, n, |v| v > 0.0, "> 0")?;
        check_vec("constraints.v_max", &self.v_max, n, |v| v > 0.0, "> 0")
    }
}

/// `[logger]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoggerSection {
    /// Timing and placement (the file has its keys at the section's top level).
    pub timing: LoopTiming,
}

impl Default for LoggerSection {
    fn default() -> Self {
        LoggerSection {
            timing: LoopTiming {
                period_us: 10_000,
                phase_us: 0,
                deadline_us: None,
                core: None,
                priority: None,
            },
        }
    }
}

/// `[realtime]`
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RealtimeSection {
    /// Ask for SCHED_FIFO at each loop's `priority`.
    #[serde(default = "yes")]
    pub sched_fifo: bool,
    /// Ask for mlockall.
    #[serde(default = "yes")]
    pub mlockall: bool,
    /// Hold /dev/cpu_dma_latency at 0.
    #[serde(default = "yes")]
    pub cpu_dma_latency: bool,
    /// Busy-spin before each release, µs (0: sleep only).
    #[serde(default)]
    pub spin_us: u64,
    /// Timer slack, ns.
    #[serde(default = "one")]
    pub timer_slack_ns: u64,
}

fn yes() -> bool {
    true
}
fn one() -> u64 {
    1
}

impl Default for RealtimeSection {
    fn default() -> Self {
        RealtimeSection {
            sched_fifo: true,
            mlockall: true,
            cpu_dma_latency: true,
            spin_us: 0,
            timer_slack_ns: 1,
        }
    }
}

/// `[lockstep]`
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LockstepSection {
    /// How long a tick waits for an input before the peer is declared absent, ms (wall clock).
    #[serde(default = "default_timeout_ms")]
    pub timeout_ms: u64,
}

fn default_timeout_ms() -> u64 {
    3000
}

impl Default for LockstepSection {
    fn default() -> Self {
        LockstepSection {
            timeout_ms: default_timeout_ms(),
        }
    }
}

impl LockstepSection {
    /// Check the section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.timeout_ms == 0 {
            return Err(invalid("lockstep.timeout_ms", 0, "must be > 0"));
        }
        Ok(())
    }
}
