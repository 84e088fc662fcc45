//! Seed 004's sections: the mechanism and its masses (`[robot.parallel]`,
//! `[nominal.parallel]`) and the platform's move (`[slow.platform]`), each parsed and checked
//! here.

use crate::config::{check_vec, ConfigError, PluginSections};
use serde::{Deserialize, Serialize};

/// `[robot.parallel]` (and `[nominal.parallel]`): seed 004's RPU+UPU+SPU parallel
/// manipulator as a plant in its leg lengths.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParallelSection {
    /// E: distance from the base centre to each base joint (m).
    pub base: f64,
    /// e: distance from the platform centre to each platform joint (m).
    pub platform: f64,
    /// The platform's mass (kg), its centre of mass at O'.
    pub platform_mass: f64,
    /// Its principal inertia about O' in its own frame, [I_x, I_y, I_z] (kg·m²).
    pub platform_inertia: Vec<f64>,
    /// Each leg's axial moving mass with the reflected screw and rotor inertia (kg).
    pub leg_mass: f64,
    /// The pose [α, λ, Z_o] (rad, rad, m) whose assembly mode the plant lives in: the forward
    /// solve from leg lengths starts there.
    pub home: Vec<f64>,
}

/// `[slow.platform]`: the platform moved rest to rest from pose `start` to `goal` ([α, λ,
/// Z_o], a quintic in each), the legs' references from the inverse model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatformMove {
    /// Start pose [α, λ, Z_o] (rad, rad, m).
    pub start: Vec<f64>,
    /// Goal pose [α, λ, Z_o].
    pub goal: Vec<f64>,
    /// Duration of the move, s.
    pub move_s: f64,
    /// Start of the move, s.
    #[serde(default)]
    pub start_s: f64,
}

/// `[<section>.parallel]` of `plugins`, or an error naming the table the model needs.
pub fn parallel(plugins: &PluginSections, section: &str) -> Result<ParallelSection, ConfigError> {
    plugins.parse(section, "parallel")?.ok_or_else(|| {
        ConfigError::missing(
            format!("{section}.parallel"),
            "model = \"parallel_legs\" needs [parallel] with base, platform, platform_mass, \
             platform_inertia (3 values), leg_mass and home ([alpha, lambda, zo])",
        )
    })
}

/// `[slow.platform]` of `plugins`, checked.
pub fn platform_move(plugins: &PluginSections) -> Result<PlatformMove, ConfigError> {
    let m: PlatformMove = plugins.parse("slow", "platform")?.ok_or_else(|| {
        ConfigError::missing(
            "slow.platform",
            "reference = \"platform\" needs a [slow.platform] table (start, goal, move_s)",
        )
    })?;
    check_vec("slow.platform.start", &m.start, 3, |_| true, "finite")?;
    check_vec("slow.platform.goal", &m.goal, 3, |_| true, "finite")?;
    if !(m.move_s.is_finite() && m.move_s > 0.0) {
        return Err(ConfigError::invalid(
            "slow.platform.move_s",
            m.move_s,
            "must be > 0",
        ));
    }
    if !(m.start_s.is_finite() && m.start_s >= 0.0) {
        return Err(ConfigError::invalid(
            "slow.platform.start_s",
            m.start_s,
            "must be >= 0",
        ));
    }
    Ok(m)
}

/// The check of a present `[slow.platform]`.
pub fn check_platform_move(plugins: &PluginSections, _parent: &str) -> Result<(), ConfigError> {
    platform_move(plugins).map(|_| ())
}
