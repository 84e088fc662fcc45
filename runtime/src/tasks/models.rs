//! Models by name, and the models of a scenario: the controller's nominal model, the plant's
//! perturbed one, and the plant's physics (friction and disturbances around its model).

use super::builders::{self, streams};
use crate::config::{ConfigError, ModelSpec, RobotSection, Scenario};
use crate::model::physics::{Disturbance, DisturbanceProfile, Friction, PlantPhysics};
use crate::model::Model;
use crate::rng::SplitMix64;

/// Builds a model with its nominal parameters; errors name the section.
pub type ModelBuilder = fn(&ModelSpec, &str) -> Result<Model, ConfigError>;
/// Builds a model with its parameters drawn inside their published ranges (the scale of
/// `robot.uncertainty`, from the seeded generator).
pub type PerturbedBuilder = fn(&ModelSpec, f64, &mut SplitMix64) -> Result<Model, ConfigError>;

/// A model by name (`robot.model`, `nominal.model`).
pub struct ModelEntry {
    /// The name a scenario gives.
    pub name: &'static str,
    /// What it is, in one line.
    pub about: &'static str,
    /// The model with its nominal parameters.
    pub build: ModelBuilder,
    /// The model with perturbed parameters; `None` for a model without published ranges.
    pub perturbed: Option<PerturbedBuilder>,
}

/// Every model.
pub const MODELS: &[ModelEntry] = &[
    ModelEntry {
        name: "double_integrator",
        about: "n decoupled double integrators m_i q̈_i = τ_i (inertia)",
        build: builders::double_integrator,
        perturbed: None,
    },
    ModelEntry {
        name: "puma560_3dof",
        about: "closed-form PUMA 560, joints 1–3 (AKB)",
        build: builders::puma560,
        perturbed: Some(builders::puma560_perturbed),
    },
    ModelEntry {
        name: "elastic_joint",
        about: "two-link arm with elastic joints, links and motors ([elastic] p1..p7, K1, K2)",
        build: builders::elastic_joint,
        perturbed: Some(builders::elastic_joint_perturbed),
    },
    ModelEntry {
        name: "parallel_legs",
        about: "seed 004's RPU+UPU+SPU parallel manipulator in its leg lengths ([parallel])",
        build: builders::parallel_legs,
        perturbed: Some(builders::parallel_legs_perturbed),
    },
    ModelEntry {
        name: "space_robot",
        about: "seed 001's flexible space robot, 15 coordinates ([space_robot] stations, ei)",
        build: super::space_robot::build,
        perturbed: None,
    },
    ModelEntry {
        name: "serial_chain",
        about: "a serial chain from a D-H table, RNEA/CRBA (chain or chain_file)",
        build: builders::serial_chain,
        perturbed: Some(builders::serial_chain_perturbed),
    },
];

/// The model `name` of `section`, or an error naming `<section>.model` and the models there
/// are.
pub fn model(name: &str, section: &str) -> Result<&'static ModelEntry, ConfigError> {
    MODELS.iter().find(|e| e.name == name).ok_or_else(|| {
        let known: Vec<&str> = MODELS.iter().map(|e| e.name).collect();
        ConfigError::unknown_name(format!("{section}.model"), name, &known)
    })
}

/// The model `spec` names, with its nominal parameters; errors name `section`.
pub fn build(spec: &ModelSpec, section: &str) -> Result<Model, ConfigError> {
    (model(&spec.model, section)?.build)(spec, section)
}

/// The controller's nominal model: `[nominal]`, or the robot's model with nominal parameters.
pub fn nominal(s: &Scenario) -> Result<Model, ConfigError> {
    let section = if s.nominal.is_some() {
        "nominal"
    } else {
        "robot"
    };
    build(&s.nominal_model(), section)
}

/// The plant's model: the robot's model with its parameters drawn inside their published ranges
/// (`robot.uncertainty`, seeded) and the payload attached.
pub fn plant(robot: &RobotSection, seed: u64) -> Result<Model, ConfigError> {
    let spec = robot.model_spec();
    let entry = model(&spec.model, "robot")?;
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
pub fn physics(s: &Scenario) -> Result<PlantPhysics, ConfigError> {
    let r = &s.robot;
    let profile = r.disturbance.as_ref().map(|d| DisturbanceProfile {
        eta_amplitude: &d.eta_amplitude,
        sine_amplitude: &d.sine_amplitude,
        sine_frequency_hz: d.sine_frequency_hz,
        step_amplitude: &d.step_amplitude,
        step_at_s: d.step_at_s,
    });
    Ok(PlantPhysics {
        model: plant(r, s.scenario.seed)?,
        friction: r
            .friction
            .as_ref()
            .map(|f| Friction::new(&f.viscous, &f.coulomb, f.smoothing)),
        disturbance: Disturbance::new(profile.as_ref(), s.scenario.seed, streams::DISTURBANCE),
        t: 0.0,
    })
}
