//! Seed 002's sections: the arm's parameters (`[robot.elastic]`, `[nominal.elastic]`), the
//! backstepping gains (`[fast.backstepping]`) and the equilibrium the run holds
//! (`[slow.equilibrium]`), each parsed and checked here.

use crate::config::{ConfigError, PluginSections};
use serde::{Deserialize, Serialize};

/// `[robot.elastic]` (and `[nominal.elastic]`): the parameters of seed 002's two-link
/// elastic-joint arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ElasticSection {
    /// p1..p7: link-1 inertia `p1 + p2 cos² q_l2`, link-2 inertia p3, the coupling p4 of
    /// motor 2's rotor with link 1, motor inertias p5, p6 (kg·m²), gravity torque p7 (N·m).
    pub p: Vec<f64>,
    /// Spring constants K1, K2 (N·m/rad).
    pub k: Vec<f64>,
}

/// `[fast.backstepping]`: the backstepping law of seed 002 on the elastic-joint arm's chain
/// form, with the report's gains on the time scale `ω t`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BacksteppingSection {
    /// Time scale ω, rad/s: every step's damping and coupling gain (κ = σ = ω), so
    /// `V(t) = V(0) e^{−2ωt}`. 1 is the report's design.
    pub omega: f64,
}

/// `[slow.equilibrium]`: the rest state of an elastic plant with its links at `links` (the
/// motors where the springs hold the links against gravity), held.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EquilibriumSection {
    /// Positions of the unactuated coordinates (the links), in model order.
    pub links: Vec<f64>,
}

/// `[<section>.elastic]` of `plugins`, or an error naming the table the model needs.
pub fn elastic(plugins: &PluginSections, section: &str) -> Result<ElasticSection, ConfigError> {
    plugins.parse(section, "elastic")?.ok_or_else(|| {
        ConfigError::missing(
            format!("{section}.elastic"),
            "model = \"elastic_joint\" needs [elastic] with p (7 values) and k (2 values)",
        )
    })
}

/// `[fast.backstepping]` of `plugins`, checked.
pub fn backstepping(plugins: &PluginSections) -> Result<BacksteppingSection, ConfigError> {
    let b: BacksteppingSection = plugins.parse("fast", "backstepping")?.ok_or_else(|| {
        ConfigError::missing(
            "fast.backstepping",
            "law = \"backstepping\" needs a [fast.backstepping] table (omega)",
        )
    })?;
    if !b.omega.is_finite() || b.omega <= 0.0 {
        return Err(ConfigError::invalid(
            "fast.backstepping.omega",
            b.omega,
            "must be finite and > 0 (rad/s)",
        ));
    }
    Ok(b)
}

/// `[slow.equilibrium]` of `plugins`, checked.
pub fn equilibrium(plugins: &PluginSections) -> Result<EquilibriumSection, ConfigError> {
    let e: EquilibriumSection = plugins.parse("slow", "equilibrium")?.ok_or_else(|| {
        ConfigError::invalid(
            "slow.reference",
            "equilibrium",
            "needs a [slow.equilibrium] table (links)",
        )
    })?;
    if let Some((i, x)) = e.links.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(ConfigError::invalid(
            format!("slow.equilibrium.links[{i}]"),
            x,
            "must be finite",
        ));
    }
    Ok(e)
}

/// The check of a present `[fast.backstepping]`.
pub fn check_backstepping(plugins: &PluginSections, _parent: &str) -> Result<(), ConfigError> {
    backstepping(plugins).map(|_| ())
}

/// The check of a present `[slow.equilibrium]`.
pub fn check_equilibrium(plugins: &PluginSections, _parent: &str) -> Result<(), ConfigError> {
    equilibrium(plugins).map(|_| ())
}
