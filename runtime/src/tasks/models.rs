//! Models from configuration: the builders the registry names, the controller's nominal model
//! and the plant's perturbed one, and the plant's friction and disturbances. This is where the
//! config's plain data becomes the numeric kernels' plain numbers.

use super::registry;
use crate::config::{
    ChainSection, ConfigError, DhConvention as DhName, JointKind as JointName, ModelSpec,
    RobotSection, Scenario,
};
use crate::model::physics::{Disturbance, DisturbanceProfile, Friction, PlantPhysics};
use crate::model::serial_chain::{DhConvention, JointKind, LinkSpec};
use crate::model::{DoubleIntegrator, Model, Puma560, Puma560Params, SerialChain, AKB_UNCERTAINTY};
use crate::rng::SplitMix64;

/// Random stream ids, so each use of the scenario seed draws independent numbers.
pub mod streams {
    /// Parameter perturbation.
    pub const PARAMETERS: u64 = 1;
    /// Seed-000 η noise.
    pub const DISTURBANCE: u64 = 2;
    /// Sensor noise.
    pub const SENSOR: u64 = 3;
}

/// The D-H table of a chain section, as the model takes it.
pub fn chain_table(chain: &ChainSection) -> (DhConvention, Vec<LinkSpec>) {
    let convention = match chain.convention {
        DhName::Standard => DhConvention::Standard,
        DhName::Modified => DhConvention::Modified,
    };
    let links = chain
        .links
        .iter()
        .map(|l| LinkSpec {
            joint: match l.joint {
                JointName::Revolute => JointKind::Revolute,
                JointName::Prismatic => JointKind::Prismatic,
            },
            a: l.a,
            alpha: l.alpha,
            d: l.d,
            theta: l.theta,
            mass: l.mass,
            com: l.com,
            inertia: l.inertia,
            armature: l.armature,
            locked: l.locked,
        })
        .collect();
    (convention, links)
}

/// Build the chain of a chain section; errors name `field`.
pub fn chain(chain: &ChainSection, field: &str) -> Result<SerialChain, ConfigError> {
    let (convention, links) = chain_table(chain);
    SerialChain::new(convention, &links, chain.gravity, chain.tool).map_err(|e| {
        ConfigError::invalid(
            format!("{field}.chain"),
            format!("{} links", chain.links.len()),
            e.to_string(),
        )
    })
}

fn chain_of<'a>(spec: &'a ModelSpec, section: &str) -> Result<&'a ChainSection, ConfigError> {
    spec.chain.as_ref().ok_or_else(|| {
        ConfigError::missing(
            format!("{section}.chain"),
            "model = \"serial_chain\" needs [chain] or chain_file",
        )
    })
}

/// `double_integrator`: n decoupled double integrators (needs `inertia`).
pub fn double_integrator(spec: &ModelSpec, section: &str) -> Result<Model, ConfigError> {
    if spec.inertia.is_empty() {
        return Err(ConfigError::missing(
            format!("{section}.inertia"),
            "model = \"double_integrator\" needs an inertia per joint",
        ));
    }
    Ok(Box::new(DoubleIntegrator::new(&spec.inertia)))
}

/// `puma560_3dof`: the closed-form PUMA 560, joints 1–3, with AKB's constants.
pub fn puma560(_spec: &ModelSpec, _section: &str) -> Result<Model, ConfigError> {
    Ok(Box::new(Puma560::new(Puma560Params::default())))
}

/// `puma560_3dof` with each AKB constant drawn uniform in ±scale·(its published range).
pub fn puma560_perturbed(
    _spec: &ModelSpec,
    scale: f64,
    rng: &mut SplitMix64,
) -> Result<Model, ConfigError> {
    let mut delta = [0.0; AKB_UNCERTAINTY.len()];
    for (d, u) in delta.iter_mut().zip(AKB_UNCERTAINTY.iter()) {
        *d = scale * u.range * rng.symmetric();
    }
    Ok(Box::new(Puma560::new(
        Puma560Params::default().perturbed(&delta),
    )))
}

/// `serial_chain`: a chain from a D-H table with inertial data (RNEA/CRBA).
pub fn serial_chain(spec: &ModelSpec, section: &str) -> Result<Model, ConfigError> {
    Ok(Box::new(chain(chain_of(spec, section)?, section)?))
}

/// `serial_chain` with each link's mass and inertia scaled by 1 ± scale·10 %.
pub fn serial_chain_perturbed(
    spec: &ModelSpec,
    scale: f64,
    rng: &mut SplitMix64,
) -> Result<Model, ConfigError> {
    let mut table = chain_of(spec, "robot")?.clone();
    for link in table.links.iter_mut() {
        let f = 1.0 + scale * 0.1 * rng.symmetric();
        link.mass *= f;
        for x in link.inertia.iter_mut() {
            *x *= f;
        }
    }
    Ok(Box::new(chain(&table, "robot")?))
}

/// The model `spec` names, with its nominal parameters; errors name `section`.
pub fn build(spec: &ModelSpec, section: &str) -> Result<Model, ConfigError> {
    (registry::model(&spec.model, section)?.build)(spec, section)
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
    let entry = registry::model(&spec.model, "robot")?;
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
