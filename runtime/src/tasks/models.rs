//! The models of a scenario, by the names the catalog resolves: the controller's nominal model,
//! the plant's perturbed one, and the plant's physics (friction and disturbances around its
//! model).

use super::builders::streams;
use super::{Catalog, Setup};
use crate::config::{ConfigError, ModelSpec};
use crate::model::physics::{Disturbance, DisturbanceProfile, Friction, PlantPhysics};
use crate::model::Model;
use crate::rng::SplitMix64;

/// The model `spec` names, with its nominal parameters; errors name `section`.
pub fn build(catalog: &Catalog, spec: &ModelSpec, section: &str) -> Result<Model, ConfigError> {
    (catalog.model(&spec.model, section)?.build)(spec, section)
}

/// The controller's nominal model: `[nominal]`, or the robot's model with nominal parameters.
pub fn nominal(setup: &Setup<'_>) -> Result<Model, ConfigError> {
    build(
        setup.catalog,
        &setup.scenario.nominal_model(),
        setup.nominal_section(),
    )
}

/// The plant's model: the robot's model with its parameters drawn inside their published ranges
/// (`robot.uncertainty`, seeded by `scenario.seed`) and the payload attached.
pub fn plant(setup: &Setup<'_>) -> Result<Model, ConfigError> {
    let robot = &setup.scenario.robot;
    let seed = setup.scenario.scenario.seed;
    let spec = robot.model_spec();
    let entry = setup.catalog.model(&spec.model, "robot")?;
    let scale = robot.uncertainty.map(|u| u.scale).unwrap_or(0.0);
    let mut model = match (entry.perturbed, robot.uncertainty) {
        (Some(perturbed), _) if scale > 0.0 => {
            let mut rng = SplitMix64::new(seed, streams::PARAMETERS);
            perturbed(&spec, scale, &mut rng)?
        }
        (None, Some(_)) => {
            return Err(ConfigError::invalid(
                "robot.uncertainty",
                "set",
                format!("{} has no published parameter ranges", spec.model),
            ))
        }
        _ => (entry.build)(&spec, "robot")?,
    };
    // Set even when 0: a chain's last body is rebuilt with the payload either way.
    if !model.set_payload(robot.payload_kg) && robot.payload_kg > 0.0 {
        return Err(ConfigError::invalid(
            "robot.payload_kg",
            robot.payload_kg,
            format!(
                "{} has no tool point to carry a payload (a serial chain has)",
                spec.model
            ),
        ));
    }
    Ok(model)
}

/// The plant's physics: its model, friction and disturbances, at t = 0.
pub fn physics(setup: &Setup<'_>) -> Result<PlantPhysics, ConfigError> {
    let s = setup.scenario;
    let r = &s.robot;
    let profile = r.disturbance.as_ref().map(|d| DisturbanceProfile {
        eta_amplitude: &d.eta_amplitude,
        sine_amplitude: &d.sine_amplitude,
        sine_frequency_hz: d.sine_frequency_hz,
        step_amplitude: &d.step_amplitude,
        step_at_s: d.step_at_s,
    });
    Ok(PlantPhysics {
        model: plant(setup)?,
        friction: r
            .friction
            .as_ref()
            .map(|f| Friction::new(&f.viscous, &f.coulomb, f.smoothing)),
        disturbance: Disturbance::new(profile.as_ref(), s.scenario.seed, streams::DISTURBANCE),
        t: 0.0,
    })
}
