//! `parallel_legs`: seed 004's RPU+UPU+SPU parallel manipulator as a plant in its three leg
//! lengths, from `[robot.parallel]` / `[nominal.parallel]`.

use super::config::{parallel, ParallelSection};
use crate::config::{ConfigError, ModelSpec, PluginSections};
use crate::model::parallel::{Geometry, LegPlantParams, ParallelLegs, Pose};
use crate::model::Model;
use crate::rng::SplitMix64;

/// The parameters of the model `spec` (`[<section>.parallel]`).
pub fn params(spec: &ModelSpec, section: &str) -> Result<LegPlantParams, ConfigError> {
    params_of(&parallel(&spec.plugins, section)?, section)
}

/// The parameters of a `[parallel]` section; errors name `<section>.parallel.<field>`.
pub fn params_of(p: &ParallelSection, section: &str) -> Result<LegPlantParams, ConfigError> {
    let field = |name: &str| format!("{section}.parallel.{name}");
    for (name, v) in [
        ("base", p.base),
        ("platform", p.platform),
        ("platform_mass", p.platform_mass),
        ("leg_mass", p.leg_mass),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(ConfigError::invalid(
                field(name),
                v,
                "must be a positive finite number",
            ));
        }
    }
    let inertia: [f64; 3] = p.platform_inertia.as_slice().try_into().map_err(|_| {
        ConfigError::invalid(
            field("platform_inertia"),
            format!("{:?}", p.platform_inertia),
            "needs 3 values, [I_x, I_y, I_z] about O' in the platform frame",
        )
    })?;
    if let Some(x) = inertia.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
        return Err(ConfigError::invalid(
            field("platform_inertia"),
            format!("{:?}", p.platform_inertia),
            format!("{x} is not a positive finite inertia"),
        ));
    }
    let home: [f64; 3] = p.home.as_slice().try_into().map_err(|_| {
        ConfigError::invalid(
            field("home"),
            format!("{:?}", p.home),
            "needs 3 values, [alpha, lambda, zo]",
        )
    })?;
    let geometry = Geometry::new(p.base, p.platform).map_err(|e| {
        ConfigError::invalid(
            format!("{section}.parallel"),
            format!("base {}, platform {}", p.base, p.platform),
            e.to_string(),
        )
    })?;
    let home = Pose::from_array(home);
    geometry
        .inverse(&home)
        .map_err(|e| ConfigError::invalid(field("home"), format!("{:?}", p.home), e.to_string()))?;
    Ok(LegPlantParams {
        geometry,
        platform_mass: p.platform_mass,
        platform_inertia: inertia,
        leg_mass: p.leg_mass,
        gravity: 9.81,
        home,
    })
}

/// `parallel_legs` with its nominal parameters (3 lead-screw legs).
pub fn build(spec: &ModelSpec, section: &str) -> Result<Model, ConfigError> {
    Ok(Box::new(ParallelLegs::new(params(spec, section)?)))
}

/// `parallel_legs` with the platform's mass and inertias and the legs' mass scaled by
/// 1 ± scale·10 % (uniform); the geometry is the robot's as built.
pub fn perturbed(spec: &ModelSpec, scale: f64, rng: &mut SplitMix64) -> Result<Model, ConfigError> {
    let mut p = params(spec, "robot")?;
    p.platform_mass *= 1.0 + scale * 0.1 * rng.symmetric();
    for x in p.platform_inertia.iter_mut() {
        *x *= 1.0 + scale * 0.1 * rng.symmetric();
    }
    p.leg_mass *= 1.0 + scale * 0.1 * rng.symmetric();
    if !(p.platform_mass > 0.0 && p.leg_mass > 0.0 && p.platform_inertia.iter().all(|x| *x > 0.0)) {
        return Err(ConfigError::invalid(
            "robot.uncertainty.scale",
            scale,
            "the perturbed masses of the parallel manipulator are not all positive",
        ));
    }
    Ok(Box::new(ParallelLegs::new(p)))
}

/// The check of a present `[<section>.parallel]`: it parses and makes a mechanism.
pub fn check_parallel(plugins: &PluginSections, section: &str) -> Result<(), ConfigError> {
    params_of(&parallel(plugins, section)?, section).map(|_| ())
}
