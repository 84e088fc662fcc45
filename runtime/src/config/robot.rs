//! `[robot]` and `[nominal]`: which model, its parameters, and what makes the plant differ from
//! the controller's nominal model (parameter perturbation, friction, payload, disturbance,
//! sensor noise).

use super::{check_vec, invalid, ConfigError};
use crate::model::serial_chain::{DhConvention, LinkSpec, SerialChain};
use crate::wire::MAX_DOF;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Models a config can name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    /// n decoupled double integrators `m_i q̈_i = τ_i` (needs `inertia`).
    DoubleIntegrator,
    /// Closed-form PUMA 560, joints 1–3 (AKB abbreviated model).
    #[serde(rename = "puma560_3dof")]
    Puma5603dof,
    /// A serial chain from a D-H table (needs `chain` or `chain_file`).
    SerialChain,
}

/// A D-H table with inertial data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChainSpec {
    /// D-H convention of the table.
    pub convention: DhConvention,
    /// Gravity in the base frame, m/s².
    #[serde(default = "default_gravity")]
    pub gravity: [f64; 3],
    /// Tool point in the last link's D-H frame (where a payload sits), m.
    #[serde(default)]
    pub tool: [f64; 3],
    /// One entry per link, base to tip.
    pub links: Vec<LinkSpec>,
}

fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -9.81]
}

impl ChainSpec {
    /// Build the chain (validates the table).
    pub fn build(&self, field: &str) -> Result<SerialChain, ConfigError> {
        SerialChain::new(self.convention, &self.links, self.gravity, self.tool).map_err(|e| {
            ConfigError::Invalid {
                field: format!("{field}.chain"),
                value: format!("{} links", self.links.len()),
                why: e.to_string(),
            }
        })
    }

    /// Joints that move (links not locked).
    pub fn dof(&self) -> usize {
        self.links.iter().filter(|l| !l.locked).count()
    }
}

/// Which model and its parameters (used by `[robot]` for the plant and `[nominal]` for the
/// controller).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelSpec {
    /// Which model.
    pub model: ModelKind,
    /// Inertia per joint (double integrator), kg·m².
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub inertia: Vec<f64>,
    /// The chain table, inline.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chain: Option<ChainSpec>,
    /// The chain table in a TOML file, relative to the scenario file (inlined on load).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chain_file: Option<String>,
}

impl ModelSpec {
    /// Read `chain_file` (relative to `base`) into `chain`.
    pub fn inline_chain_file(&mut self, base: &Path, section: &str) -> Result<(), ConfigError> {
        if let Some(file) = self.chain_file.take() {
            let path = base.join(&file);
            let text = std::fs::read_to_string(&path).map_err(|e| ConfigError::Invalid {
                field: format!("{section}.chain_file"),
                value: format!("{file:?}"),
                why: format!("cannot read {}: {e}", path.display()),
            })?;
            let chain: ChainSpec = toml::from_str(&text).map_err(|e| ConfigError::Invalid {
                field: format!("{section}.chain_file"),
                value: format!("{file:?}"),
                why: format!("not a valid chain table: {e}"),
            })?;
            self.chain = Some(chain);
        }
        Ok(())
    }

    /// Check the model's fields against `dof`.
    pub fn validate(&self, section: &str, dof: usize) -> Result<(), ConfigError> {
        match self.model {
            ModelKind::DoubleIntegrator => check_vec(
                &format!("{section}.inertia"),
                &self.inertia,
                dof,
                |v| v > 0.0,
                "> 0",
            ),
            ModelKind::Puma5603dof => {
                if dof != 3 {
                    return Err(invalid("robot.dof", dof, "puma560_3dof has 3 joints"));
                }
                Ok(())
            }
            ModelKind::SerialChain => {
                if self.chain_file.is_some() {
                    return Err(invalid(
                        format!("{section}.chain_file"),
                        &self.chain_file,
                        "was not read (load the scenario from its file)",
                    ));
                }
                let chain = self.chain.as_ref().ok_or_else(|| {
                    invalid(
                        format!("{section}.chain"),
                        "missing",
                        "model = \"serial_chain\" needs [chain] or chain_file",
                    )
                })?;
                chain.build(section)?;
                if chain.dof() != dof {
                    return Err(invalid(
                        format!("{section}.chain.links"),
                        chain.dof(),
                        format!("moving joints must equal robot.dof = {dof}"),
                    ));
                }
                Ok(())
            }
        }
    }
}

/// `[robot.friction]`: joint friction of the plant (the nominal model has none).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionSpec {
    /// Viscous coefficient per joint, N·m·s/rad.
    pub viscous: Vec<f64>,
    /// Coulomb level per joint, N·m.
    pub coulomb: Vec<f64>,
    /// Velocity scale of the smooth sign tanh(q̇/ε), rad/s.
    #[serde(default = "default_smoothing")]
    pub smoothing: f64,
}

fn default_smoothing() -> f64 {
    0.01
}

/// `[robot.uncertainty]`: the plant's parameters drawn around the nominal ones (seeded by
/// `scenario.seed`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UncertaintySpec {
    /// Fraction of the published ± range to sample from (PUMA: each AKB constant uniform in
    /// ±scale·range; serial chain: each link mass and inertia scaled by 1 ± scale·10 %).
    pub scale: f64,
}

/// `[robot.disturbance]`: additive matched disturbances on q̈ (rad/s² per joint).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceSpec {
    /// Seed-000 η amplitude a_i: η_i = 0.5 a sin q + 0.2 a clamp(q̇, −1, 1) + 0.3 a w,
    /// w uniform in [−1, 1] resampled every plant period.
    #[serde(default)]
    pub eta_amplitude: Vec<f64>,
    /// Sinusoid amplitude per joint.
    #[serde(default)]
    pub sine_amplitude: Vec<f64>,
    /// Sinusoid frequency, Hz.
    #[serde(default)]
    pub sine_frequency_hz: f64,
    /// Step amplitude per joint.
    #[serde(default)]
    pub step_amplitude: Vec<f64>,
    /// Step time, s.
    #[serde(default)]
    pub step_at_s: f64,
}

/// `[robot.sensor]`: what the measurement adds to the true state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Gaussian noise on q, standard deviation (rad).
    #[serde(default)]
    pub q_noise_std: f64,
    /// Gaussian noise on q̇, standard deviation (rad/s).
    #[serde(default)]
    pub qd_noise_std: f64,
    /// Quantisation step of q (an encoder's resolution), rad; 0: none.
    #[serde(default)]
    pub q_quantum: f64,
}

/// `[robot]`: the plant's model, initial state, limits and imperfections.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotSection {
    /// The model (plant) and its parameters.
    #[serde(flatten)]
    pub model: ModelSpec,
    /// Joints.
    pub dof: usize,
    /// Initial positions.
    pub q0: Vec<f64>,
    /// Initial velocities (zeros if absent).
    #[serde(default)]
    pub qd0: Vec<f64>,
    /// Torque limit per joint; commands are saturated to ±tau_max.
    pub tau_max: Vec<f64>,
    /// Lower joint limits (the arm's stops); absent: none.
    #[serde(default)]
    pub q_min: Vec<f64>,
    /// Upper joint limits; absent: none.
    #[serde(default)]
    pub q_max: Vec<f64>,
    /// Friction (plant only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction: Option<FrictionSpec>,
    /// Parameter perturbation (plant only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uncertainty: Option<UncertaintySpec>,
    /// Point-mass payload at the tool, kg (serial chains only).
    #[serde(default)]
    pub payload_kg: f64,
    /// Matched disturbances (plant only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub disturbance: Option<DisturbanceSpec>,
    /// Measurement imperfections (plant only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor: Option<SensorSpec>,
}

impl RobotSection {
    /// Check every field; returns the dof.
    pub fn validate(&self) -> Result<usize, ConfigError> {
        if self.dof == 0 || self.dof > MAX_DOF {
            return Err(invalid(
                "robot.dof",
                self.dof,
                format!("must be in 1..={MAX_DOF}"),
            ));
        }
        let n = self.dof;
        self.model.validate("robot", n)?;
        check_vec("robot.q0", &self.q0, n, |_| true, "finite")?;
        if !self.qd0.is_empty() {
            check_vec("robot.qd0", &self.qd0, n, |_| true, "finite")?;
        }
        check_vec("robot.tau_max", &self.tau_max, n, |v| v > 0.0, "> 0")?;
        if !self.q_min.is_empty() || !self.q_max.is_empty() {
            check_vec("robot.q_min", &self.q_min, n, |_| true, "finite")?;
            check_vec("robot.q_max", &self.q_max, n, |_| true, "finite")?;
            for i in 0..n {
                if self.q_min[i] >= self.q_max[i] {
                    return Err(invalid(
                        format!("robot.q_min[{i}]"),
                        self.q_min[i],
                        format!("must be below robot.q_max[{i}] = {}", self.q_max[i]),
                    ));
                }
            }
        }
        if let Some(f) = &self.friction {
            check_vec(
                "robot.friction.viscous",
                &f.viscous,
                n,
                |v| v >= 0.0,
                ">= 0",
            )?;
            check_vec(
                "robot.friction.coulomb",
                &f.coulomb,
                n,
                |v| v >= 0.0,
                ">= 0",
            )?;
            if !(f.smoothing.is_finite() && f.smoothing > 0.0) {
                return Err(invalid(
                    "robot.friction.smoothing",
                    f.smoothing,
                    "must be > 0",
                ));
            }
        }
        if let Some(u) = &self.uncertainty {
            if !(u.scale.is_finite() && (0.0..=1.0).contains(&u.scale)) {
                return Err(invalid(
                    "robot.uncertainty.scale",
                    u.scale,
                    "must be in [0, 1] (a fraction of the published range)",
                ));
            }
            if self.model.model == ModelKind::DoubleIntegrator {
                return Err(invalid(
                    "robot.uncertainty",
                    "set",
                    "double_integrator has no published parameter ranges",
                ));
            }
        }
        if !(self.payload_kg.is_finite() && self.payload_kg >= 0.0) {
            return Err(invalid("robot.payload_kg", self.payload_kg, "must be >= 0"));
        }
        if self.payload_kg > 0.0 && self.model.model != ModelKind::SerialChain {
            return Err(invalid("robot.payload_kg", self.payload_kg, "a payload needs model = \"serial_chain\" (the closed forms have no tool kinematics)"));
        }
        if let Some(d) = &self.disturbance {
            for (field, v) in [
                ("eta_amplitude", &d.eta_amplitude),
                ("sine_amplitude", &d.sine_amplitude),
                ("step_amplitude", &d.step_amplitude),
            ] {
                if !v.is_empty() {
                    check_vec(
                        &format!("robot.disturbance.{field}"),
                        v,
                        n,
                        |x| x >= 0.0 || field != "eta_amplitude",
                        "finite (eta: >= 0)",
                    )?;
                }
            }
            if !(d.sine_frequency_hz.is_finite() && d.sine_frequency_hz >= 0.0) {
                return Err(invalid(
                    "robot.disturbance.sine_frequency_hz",
                    d.sine_frequency_hz,
                    "must be >= 0",
                ));
            }
            if !(d.step_at_s.is_finite() && d.step_at_s >= 0.0) {
                return Err(invalid(
                    "robot.disturbance.step_at_s",
                    d.step_at_s,
                    "must be >= 0",
                ));
            }
        }
        if let Some(s) = &self.sensor {
            for (field, v) in [
                ("q_noise_std", s.q_noise_std),
                ("qd_noise_std", s.qd_noise_std),
                ("q_quantum", s.q_quantum),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(invalid(format!("robot.sensor.{field}"), v, "must be >= 0"));
                }
            }
        }
        Ok(n)
    }
}
