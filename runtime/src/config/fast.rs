//! `[fast]`: the fast loop, which law it runs (a name in the task registry) and the sections
//! the laws read.

use super::error::{check_optional_vec, check_vec, invalid, ConfigError};
use super::sections::PluginSections;
use super::timing::LoopTiming;
use serde::{Deserialize, Serialize};

/// `[fast.ism]`: the integral sliding mode of seed 000.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IsmSection {
    /// false: v = u_MPC alone (the comparison's "MPC alone").
    #[serde(default = "yes")]
    pub enabled: bool,
    /// Surface slope c per joint, 1/s.
    pub c: Vec<f64>,
    /// Switching gain U_max per joint, rad/s².
    pub gain: Vec<f64>,
    /// Equivalent-control filter time constant μ per joint, s.
    pub mu: Vec<f64>,
    /// Boundary layer ε per joint (0 or absent: pure sign, the seed's law).
    #[serde(default)]
    pub boundary_layer: Vec<f64>,
}

fn yes() -> bool {
    true
}

impl IsmSection {
    /// Check the section for `n` joints.
    pub fn validate(&self, n: usize) -> Result<(), ConfigError> {
        check_vec("fast.ism.c", &self.c, n, |v| v > 0.0, "> 0")?;
        check_vec("fast.ism.gain", &self.gain, n, |v| v >= 0.0, ">= 0")?;
        check_vec("fast.ism.mu", &self.mu, n, |v| v > 0.0, "> 0")?;
        check_optional_vec(
            "fast.ism.boundary_layer",
            &self.boundary_layer,
            n,
            |v| v >= 0.0,
            ">= 0",
        )
    }
}

/// `[fast.pd]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PdGains {
    /// Position gain per joint, 1/s².
    pub kp: Vec<f64>,
    /// Velocity gain per joint, 1/s.
    pub kd: Vec<f64>,
    /// Integral gain per joint, 1/s³ (absent: PD).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ki: Vec<f64>,
}

impl PdGains {
    /// Check the gains for `n` joints.
    pub fn validate(&self, n: usize) -> Result<(), ConfigError> {
        check_vec("fast.pd.kp", &self.kp, n, |v| v >= 0.0, ">= 0")?;
        check_vec("fast.pd.kd", &self.kd, n, |v| v >= 0.0, ">= 0")?;
        check_optional_vec("fast.pd.ki", &self.ki, n, |v| v >= 0.0, ">= 0")
    }
}

/// `[fast.open_loop]`: τ = amplitude · sin(omega t + phase) (+ ĝ(q) with gravity compensation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpenLoopSection {
    /// Torque amplitude per input.
    pub amplitude: Vec<f64>,
    /// Angular frequency per input, rad/s.
    pub omega: Vec<f64>,
    /// Phase per input, rad.
    #[serde(default)]
    pub phase: Vec<f64>,
    /// Add the nominal gravity torque (so a lift does not fall).
    #[serde(default)]
    pub gravity_compensation: bool,
}

impl OpenLoopSection {
    /// Check the section for `m` inputs.
    pub fn validate(&self, m: usize) -> Result<(), ConfigError> {
        check_vec(
            "fast.open_loop.amplitude",
            &self.amplitude,
            m,
            |_| true,
            "finite",
        )?;
        check_vec("fast.open_loop.omega", &self.omega, m, |v| v >= 0.0, ">= 0")?;
        check_optional_vec("fast.open_loop.phase", &self.phase, m, |_| true, "finite")
    }
}

/// `[fast]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FastSection {
    /// Timing and placement (the file has its keys at the section's top level).
    pub timing: LoopTiming,
    /// The law's name in the task registry (`pd`, `ism_mpc`, `open_loop`, ...).
    pub law: String,
    /// Gains of the PD law.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pd: Option<PdGains>,
    /// The sliding mode of the ISM/MPC law.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ism: Option<IsmSection>,
    /// The open-loop torque.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub open_loop: Option<OpenLoopSection>,
    /// The sections of laws config does not know (`[fast.<key>]`), as written: each law
    /// parses its own.
    #[serde(skip)]
    pub plugins: PluginSections,
}

impl FastSection {
    /// The section's own tables: a `[fast.<key>]` table of another key is a law's own.
    pub const TABLES: &'static [&'static str] = &["timing", "pd", "ism", "open_loop"];

    /// Check the section and every law table present, for `n` coordinates and `m` inputs.
    pub fn validate(&self, n: usize, m: usize) -> Result<(), ConfigError> {
        self.timing.validate("fast")?;
        if self.law.trim().is_empty() {
            return Err(invalid("fast.law", &self.law, "must name a law"));
        }
        if let Some(g) = &self.pd {
            g.validate(n)?;
        }
        if let Some(i) = &self.ism {
            i.validate(n)?;
        }
        if let Some(o) = &self.open_loop {
            o.validate(m)?;
        }
        Ok(())
    }
}
