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

/// A model evaluated at one state: what `cadence model` prints.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Evaluation {
    /// Joints.
    pub dof: usize,
    /// Positions.
    pub q: Vec<f64>,
    /// Velocities.
    pub qd: Vec<f64>,
    /// Accelerations.
    pub qdd: Vec<f64>,
    /// Mass matrix M(q), row by row.
    #[serde(rename = "M")]
    pub m: Vec<Vec<f64>>,
    /// Coriolis/centrifugal torque C(q, q̇) q̇.
    #[serde(rename = "C_qd")]
    pub c_qd: Vec<f64>,
    /// Gravity torque g(q).
    pub g: Vec<f64>,
    /// Inverse dynamics τ = M q̈ + C q̇ + g.
    pub tau: Vec<f64>,
    /// Potential energy V(q).
    pub potential_energy: f64,
    /// Kinetic + potential energy.
    pub energy: f64,
    /// Tool pose, Jacobian and manipulability (serial chains).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kinematics: Option<super::kinematics::KinematicsReport>,
}

/// Evaluate `model` at (q, q̇, q̈) (slices of its dof; missing entries are zero).
pub fn evaluate(model: &AnyModel, q: &[f64], qd: &[f64], qdd: &[f64]) -> Evaluation {
    use super::linalg::{vec_from, ZERO_MAT, ZERO_VEC};
    use super::Manipulator;
    let n = model.dof();
    let (q, qd, qdd) = (vec_from(q), vec_from(qd), vec_from(qdd));
    let mut m = ZERO_MAT;
    let (mut c, mut g, mut tau) = (ZERO_VEC, ZERO_VEC, ZERO_VEC);
    model.mass_matrix(&q, &mut m);
    model.coriolis_torque(&q, &qd, &mut c);
    model.gravity(&q, &mut g);
    model.inverse_dynamics(&q, &qd, &qdd, &mut tau);
    Evaluation {
        dof: n,
        q: q[..n].to_vec(),
        qd: qd[..n].to_vec(),
        qdd: qdd[..n].to_vec(),
        m: (0..n).map(|i| m[i][..n].to_vec()).collect(),
        c_qd: c[..n].to_vec(),
        g: g[..n].to_vec(),
        tau: tau[..n].to_vec(),
        potential_energy: model.potential_energy(&q),
        energy: model.energy(&q, &qd),
        kinematics: match model {
            AnyModel::SerialChain(c) => Some(super::kinematics::kinematics_report(c, &q)),
            _ => None,
        },
    }
}
