//! Models from configuration: the controller's nominal model and the plant's perturbed one.

use super::{AnyModel, DoubleIntegrator, Puma560, Puma560Params, AKB_UNCERTAINTY};
use crate::config::{ConfigError, ModelKind, ModelSpec, RobotSection};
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

/// The model a spec names, with its nominal parameters.
pub fn build_model(spec: &ModelSpec, section: &str) -> Result<AnyModel, ConfigError> {
    Ok(match spec.model {
        ModelKind::DoubleIntegrator => {
            AnyModel::DoubleIntegrator(DoubleIntegrator::new(&spec.inertia))
        }
        ModelKind::Puma5603dof => AnyModel::Puma560(Puma560::new(Puma560Params::default())),
        ModelKind::SerialChain => {
            let chain = spec.chain.as_ref().ok_or_else(|| ConfigError::Invalid {
                field: format!("{section}.chain"),
                value: "missing".into(),
                why: "model = \"serial_chain\" needs a chain".into(),
            })?;
            AnyModel::SerialChain(Box::new(chain.build(section)?))
        }
    })
}

/// The plant's model: the robot's model with its parameters drawn inside their published ranges
/// (`robot.uncertainty`, seeded) and the payload attached.
pub fn plant_model(robot: &RobotSection, seed: u64) -> Result<AnyModel, ConfigError> {
    let mut rng = SplitMix64::new(seed, streams::PARAMETERS);
    let scale = robot.uncertainty.map(|u| u.scale).unwrap_or(0.0);
    let model = match robot.model.model {
        ModelKind::Puma5603dof if scale > 0.0 => {
            let mut delta = [0.0; AKB_UNCERTAINTY.len()];
            for (d, u) in delta.iter_mut().zip(AKB_UNCERTAINTY.iter()) {
                *d = scale * u.range * rng.symmetric();
            }
            AnyModel::Puma560(Puma560::new(Puma560Params::default().perturbed(&delta)))
        }
        ModelKind::SerialChain if scale > 0.0 => {
            let mut spec = robot.model.clone();
            if let Some(chain) = spec.chain.as_mut() {
                for link in chain.links.iter_mut() {
                    let f = 1.0 + scale * 0.1 * rng.symmetric();
                    link.mass *= f;
                    for x in link.inertia.iter_mut() {
                        *x *= f;
                    }
                }
            }
            build_model(&spec, "robot")?
        }
        _ => build_model(&robot.model, "robot")?,
    };
    Ok(match model {
        AnyModel::SerialChain(mut c) => {
            c.set_payload(robot.payload_kg);
            AnyModel::SerialChain(c)
        }
        m => m,
    })
}
