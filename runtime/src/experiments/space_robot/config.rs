//! Seed 001's sections: the flexible space robot's parameters (`[robot.space_robot]`) and the
//! perturbation controller's (`[fast.tvlqr]`), each parsed and checked here.

use crate::config::{ConfigError, PluginSections};
use serde::{Deserialize, Serialize};

/// `[robot.space_robot]` (and `[nominal.space_robot]`): seed 001's flexible space robot, the
/// paper's parameters (section VII.B) with these choices.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpaceRobotSection {
    /// Force actuators per arm (eq. 34's f_ji), 0..=5, evenly spaced to the tip; the inputs
    /// are 5 + 2·stations.
    #[serde(default = "default_stations")]
    pub stations: usize,
    /// Bending stiffness of both arms, N·m² (the paper's 1e4).
    #[serde(default = "default_ei")]
    pub ei: f64,
}

fn default_stations() -> usize {
    5
}

fn default_ei() -> f64 {
    1e4
}

impl SpaceRobotSection {
    /// Check the section (`section` names where it is).
    pub fn validate(&self, section: &str) -> Result<(), ConfigError> {
        if self.stations > 5 {
            return Err(ConfigError::invalid(
                format!("{section}.space_robot.stations"),
                self.stations,
                "must be 0..=5 (one actuator per assumed mode at most)",
            ));
        }
        if !(self.ei.is_finite() && self.ei > 0.0) {
            return Err(ConfigError::invalid(
                format!("{section}.space_robot.ei"),
                self.ei,
                "must be finite and > 0 (N·m²)",
            ));
        }
        Ok(())
    }
}

/// `[<section>.space_robot]` of `plugins`, checked; `None` when absent (the paper's
/// parameters).
pub fn present_robot_section(
    plugins: &PluginSections,
    section: &str,
) -> Result<Option<SpaceRobotSection>, ConfigError> {
    let s = plugins.parse::<SpaceRobotSection>(section, "space_robot")?;
    if let Some(s) = &s {
        s.validate(section)?;
    }
    Ok(s)
}

/// `[fast.tvlqr]`: seed 001's perturbation controller along the planned maneuver
/// (`model = "space_robot"`): u = Q0 + u_o − G(t) x. Both parts can be turned off: with neither,
/// the law is the feedforward Q0 alone (the paper's "uncontrolled").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TvlqrSection {
    /// The initial configuration of section VII.A: 1 or 2.
    pub case: usize,
    /// Apply the TV-LQR feedback −G(t) x (eq. 55).
    #[serde(default = "yes")]
    pub feedback: bool,
    /// Apply u_o = −B_f† d (eq. 51).
    #[serde(default = "yes")]
    pub open_loop: bool,
    /// Q on the displacement states (eq. 54).
    #[serde(default = "default_q_displacement")]
    pub q_displacement: f64,
    /// Q on the rate states.
    #[serde(default)]
    pub q_rate: f64,
    /// R = r I.
    #[serde(default = "default_r")]
    pub r: f64,
    /// The schedule file; the launcher plans it into the run directory and sets this.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub schedule: Option<String>,
}

fn default_q_displacement() -> f64 {
    1e3
}

fn default_r() -> f64 {
    1.0
}

impl TvlqrSection {
    /// Check the section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(1..=2).contains(&self.case) {
            return Err(ConfigError::invalid(
                "fast.tvlqr.case",
                self.case,
                "the paper has cases 1 and 2",
            ));
        }
        for (field, v) in [
            ("fast.tvlqr.q_displacement", self.q_displacement),
            ("fast.tvlqr.q_rate", self.q_rate),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ConfigError::invalid(field, v, "must be finite and ≥ 0"));
            }
        }
        if !(self.r.is_finite() && self.r > 0.0) {
            return Err(ConfigError::invalid(
                "fast.tvlqr.r",
                self.r,
                "must be finite and > 0",
            ));
        }
        Ok(())
    }
}

fn yes() -> bool {
    true
}

/// `[fast.tvlqr]` of `plugins`, checked, or an error naming the table a `tvlqr` run needs.
pub fn tvlqr_section(plugins: &PluginSections) -> Result<TvlqrSection, ConfigError> {
    let t = plugins
        .parse::<TvlqrSection>("fast", "tvlqr")?
        .ok_or_else(|| {
            ConfigError::missing(
                "fast.tvlqr",
                "law = \"tvlqr\" and reference = \"maneuver\" need [fast.tvlqr] with case = 1 or 2",
            )
        })?;
    t.validate()?;
    Ok(t)
}

/// The check of a present `[<section>.space_robot]`.
pub fn check_robot_section(plugins: &PluginSections, section: &str) -> Result<(), ConfigError> {
    present_robot_section(plugins, section).map(|_| ())
}

/// The check of a present `[fast.tvlqr]`.
pub fn check_tvlqr_section(plugins: &PluginSections, _parent: &str) -> Result<(), ConfigError> {
    tvlqr_section(plugins).map(|_| ())
}
