//! `[robot]` and `[nominal]`: which model, its parameters, and what makes the plant differ from
//! the controller's nominal model (parameter perturbation, friction, payload, disturbance,
//! sensor noise). Plain data: the models themselves are built by the task registry.

use super::error::{check_optional_vec, check_vec, invalid, ConfigError};
use super::sections::PluginSections;
use crate::dims::MAX_DOF;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Which D-H convention a table uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DhConvention {
    /// Spong/Paul: `T = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i)`; inertial data in frame i (distal).
    Standard,
    /// Craig: `T = Rx(α_{i−1}) Tx(a_{i−1}) Rz(θ_i) Tz(d_i)`; inertial data in frame i.
    Modified,
}

/// Revolute or prismatic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JointKind {
    /// q is θ (rad).
    Revolute,
    /// q is d (m).
    Prismatic,
}

/// `[[chain.links]]`: one row of a D-H table plus the link's inertial parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkSection {
    /// Joint type.
    pub joint: JointKind,
    /// a (m): a_i (standard) or a_{i−1} (modified).
    pub a: f64,
    /// α (rad): α_i (standard) or α_{i−1} (modified).
    pub alpha: f64,
    /// d (m); for a prismatic joint, the offset added to q.
    #[serde(default)]
    pub d: f64,
    /// θ offset (rad); for a revolute joint, added to q.
    #[serde(default)]
    pub theta: f64,
    /// Link mass (kg).
    pub mass: f64,
    /// Centre of mass in the link's D-H frame (m).
    #[serde(default)]
    pub com: [f64; 3],
    /// Inertia about the centre of mass in the link's D-H frame: Ixx, Iyy, Izz, Ixy, Iyz, Ixz.
    #[serde(default)]
    pub inertia: [f64; 6],
    /// Reflected actuator inertia added to the joint's diagonal of M (kg·m² or kg).
    #[serde(default)]
    pub armature: f64,
    /// The joint is locked at its offset (q = 0): the link is merged rigidly into the previous
    /// one and the chain has one joint less (a locked wrist, for example).
    #[serde(default)]
    pub locked: bool,
}

/// A D-H table with inertial data (`chain` inline, or the file `chain_file` names).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChainSection {
    /// D-H convention of the table.
    pub convention: DhConvention,
    /// Gravity in the base frame, m/s².
    #[serde(default = "default_gravity")]
    pub gravity: [f64; 3],
    /// Tool point in the last link's D-H frame (where a payload sits), m.
    #[serde(default)]
    pub tool: [f64; 3],
    /// One entry per link, base to tip.
    pub links: Vec<LinkSection>,
}

/// The largest chain table file a scenario may name, bytes.
pub const MAX_CHAIN_FILE: u64 = 1 << 20;

fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -9.81]
}

impl ChainSection {
    /// Joints that move (links not locked).
    pub fn dof(&self) -> usize {
        self.links.iter().filter(|l| !l.locked).count()
    }

    /// Read a chain table from a TOML file: a regular file of at most [`MAX_CHAIN_FILE`]
    /// bytes. A file that does not parse is named with the line and the parser's words, and
    /// none of its content is quoted (it may be any file).
    pub fn from_file(path: &Path, field: &str) -> Result<ChainSection, ConfigError> {
        use std::io::Read as _;
        let shown = path.display().to_string();
        let bad = |why: String| invalid(field, &shown, why);
        let meta = std::fs::metadata(path).map_err(|e| bad(format!("cannot read it: {e}")))?;
        if !meta.is_file() {
            return Err(bad("is not a regular file".into()));
        }
        if meta.len() > MAX_CHAIN_FILE {
            return Err(bad(format!(
                "is {} bytes, more than a chain table's {MAX_CHAIN_FILE}",
                meta.len()
            )));
        }
        let mut text = String::new();
        std::fs::File::open(path)
            .and_then(|f| f.take(MAX_CHAIN_FILE + 1).read_to_string(&mut text))
            .map_err(|e| bad(format!("cannot read it as text: {e}")))?;
        if text.len() as u64 > MAX_CHAIN_FILE {
            return Err(bad(format!("grew beyond {MAX_CHAIN_FILE} bytes")));
        }
        Self::from_text(&text, field, &shown)
    }

    /// A chain table from its TOML text (`shown` names it in errors: a file, or a table built
    /// into the binary).
    pub fn from_text(text: &str, field: &str, shown: &str) -> Result<ChainSection, ConfigError> {
        let bad = |why: String| invalid(field, shown, why);
        let table = super::parse::table_quiet(text)
            .map_err(|e| bad(format!("not a valid chain table: {e}")))?;
        super::parse::from_table(table).map_err(|e| bad(format!("not a valid chain table: {e}")))
    }
}

/// Which model and its parameters: the fields `[robot]` (the plant) and `[nominal]` (the
/// controller's model) share.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    /// The model's name in the task registry (`double_integrator`, `puma560_3dof`,
    /// `serial_chain`, ...).
    pub model: String,
    /// Inertia per joint (double integrator), kg·m².
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub inertia: Vec<f64>,
    /// The chain table, inline.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chain: Option<ChainSection>,
    /// The chain table in a TOML file, relative to the scenario file (inlined on load).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chain_file: Option<String>,
    /// The model's own sections (`[robot.<key>]` tables config does not know, such as an
    /// experiment's model parameters), kept as written for the model's builder to parse.
    #[serde(skip)]
    pub plugins: PluginSections,
}

impl ModelSpec {
    /// The section's own tables: a `[nominal.<key>]` table of another key is a model's own.
    pub const TABLES: &'static [&'static str] = &["chain"];

    /// Read `chain_file` (relative to `base`) into `chain`.
    pub fn inline_chain_file(&mut self, base: &Path, section: &str) -> Result<(), ConfigError> {
        if let Some(file) = self.chain_file.take() {
            let field = format!("{section}.chain_file");
            let chain =
                ChainSection::from_file(&base.join(&file), &field).map_err(|e| match e {
                    ConfigError::Invalid { field, why, .. } => ConfigError::Invalid {
                        field,
                        value: format!("{file:?}"),
                        why,
                    },
                    e => e,
                })?;
            self.chain = Some(chain);
        }
        Ok(())
    }

    /// Check the fields present against `dof` joints.
    pub fn validate(&self, section: &str, dof: usize) -> Result<(), ConfigError> {
        if self.model.trim().is_empty() {
            return Err(invalid(
                format!("{section}.model"),
                &self.model,
                "must name a model",
            ));
        }
        check_optional_vec(
            &format!("{section}.inertia"),
            &self.inertia,
            dof,
            |v| v > 0.0,
            "> 0",
        )?;
        if self.chain_file.is_some() {
            return Err(invalid(
                format!("{section}.chain_file"),
                &self.chain_file,
                "was not read (load the scenario from its file)",
            ));
        }
        if let Some(chain) = &self.chain {
            if chain.links.is_empty() {
                return Err(invalid(
                    format!("{section}.chain.links"),
                    0,
                    "a chain needs at least one link",
                ));
            }
            if chain.dof() != dof {
                return Err(invalid(
                    format!("{section}.chain.links"),
                    chain.dof(),
                    format!("moving joints must equal robot.dof = {dof} (at most {MAX_DOF})"),
                ));
            }
        }
        Ok(())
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

impl DisturbanceSpec {
    /// True when some amplitude is not zero.
    pub fn acts(&self) -> bool {
        self.eta_amplitude
            .iter()
            .chain(&self.sine_amplitude)
            .chain(&self.step_amplitude)
            .any(|a| *a != 0.0)
    }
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
#[serde(deny_unknown_fields)]
pub struct RobotSection {
    /// The model's name in the task registry.
    pub model: String,
    /// Inertia per joint (double integrator), kg·m².
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub inertia: Vec<f64>,
    /// The chain table, inline.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chain: Option<ChainSection>,
    /// The chain table in a TOML file, relative to the scenario file (inlined on load).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chain_file: Option<String>,
    /// Generalized coordinates n (joints of a rigid arm).
    pub dof: usize,
    /// Actuator inputs m (default: `dof`, a fully actuated arm); fewer for an under-actuated
    /// plant (elastic joints, flexible links), whose model says which coordinates they drive.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inputs: Option<usize>,
    /// Initial positions.
    pub q0: Vec<f64>,
    /// Initial velocities (zeros if absent).
    #[serde(default)]
    pub qd0: Vec<f64>,
    /// Input limit per actuator; commands are saturated to ±tau_max.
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
    /// Point-mass payload at the tool, kg (models with a tool point).
    #[serde(default)]
    pub payload_kg: f64,
    /// Matched disturbances (plant only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub disturbance: Option<DisturbanceSpec>,
    /// Measurement imperfections (plant only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor: Option<SensorSpec>,
    /// The model's own sections (`[robot.<key>]` tables config does not know), as written.
    #[serde(skip)]
    pub plugins: PluginSections,
}

impl RobotSection {
    /// The section's own tables: a `[robot.<key>]` table of another key is a model's own.
    pub const TABLES: &'static [&'static str] =
        &["chain", "friction", "uncertainty", "disturbance", "sensor"];

    /// The model fields, as `[nominal]` holds them.
    pub fn model_spec(&self) -> ModelSpec {
        ModelSpec {
            model: self.model.clone(),
            inertia: self.inertia.clone(),
            chain: self.chain.clone(),
            chain_file: self.chain_file.clone(),
            plugins: self.plugins.clone(),
        }
    }

    /// Actuator inputs m.
    pub fn inputs(&self) -> usize {
        self.inputs.unwrap_or(self.dof)
    }

    /// Read `chain_file` (relative to `base`) into `chain`.
    pub fn inline_chain_file(&mut self, base: &Path) -> Result<(), ConfigError> {
        let mut spec = self.model_spec();
        spec.inline_chain_file(base, "robot")?;
        self.chain = spec.chain;
        self.chain_file = None;
        Ok(())
    }

    /// Check every field; returns (coordinates, inputs).
    pub fn validate(&self) -> Result<(usize, usize), ConfigError> {
        if self.dof == 0 || self.dof > MAX_DOF {
            return Err(invalid(
                "robot.dof",
                self.dof,
                format!("must be in 1..={MAX_DOF} (MAX_DOF, the wire's capacity)"),
            ));
        }
        let n = self.dof;
        let m = self.inputs();
        if m == 0 || m > n {
            return Err(invalid(
                "robot.inputs",
                m,
                format!("must be in 1..=robot.dof ({n})"),
            ));
        }
        self.model_spec().validate("robot", n)?;
        check_vec("robot.q0", &self.q0, n, |_| true, "finite")?;
        check_optional_vec("robot.qd0", &self.qd0, n, |_| true, "finite")?;
        check_vec("robot.tau_max", &self.tau_max, m, |v| v > 0.0, "> 0")?;
        self.validate_limits(n)?;
        if let Some(f) = &self.friction {
            f.validate(n)?;
        }
        self.validate_draws()?;
        if let Some(d) = &self.disturbance {
            d.validate(n)?;
        }
        if let Some(s) = &self.sensor {
            s.validate()?;
        }
        Ok((n, m))
    }

    /// The joint limits, when given: both, finite, each minimum below its maximum.
    fn validate_limits(&self, n: usize) -> Result<(), ConfigError> {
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
        Ok(())
    }

    /// The uncertainty's scale and the payload.
    fn validate_draws(&self) -> Result<(), ConfigError> {
        // Beyond twice the published ranges the draws stop being a plant anyone builds (and a
        // drawn PUMA's inertia may stop being positive definite).
        const MAX_UNCERTAINTY_SCALE: f64 = 2.0;
        if let Some(u) = &self.uncertainty {
            if !(u.scale.is_finite() && (0.0..=MAX_UNCERTAINTY_SCALE).contains(&u.scale)) {
                return Err(invalid(
                    "robot.uncertainty.scale",
                    u.scale,
                    "must be in [0, 2] (a multiple of the published range: up to 1 draws \
                     inside it, beyond 1 outside it, for robustness studies)",
                ));
            }
        }
        if !(self.payload_kg.is_finite() && self.payload_kg >= 0.0) {
            return Err(invalid("robot.payload_kg", self.payload_kg, "must be >= 0"));
        }
        Ok(())
    }
}

impl FrictionSpec {
    fn validate(&self, n: usize) -> Result<(), ConfigError> {
        check_vec(
            "robot.friction.viscous",
            &self.viscous,
            n,
            |v| v >= 0.0,
            ">= 0",
        )?;
        check_vec(
            "robot.friction.coulomb",
            &self.coulomb,
            n,
            |v| v >= 0.0,
            ">= 0",
        )?;
        if !(self.smoothing.is_finite() && self.smoothing > 0.0) {
            return Err(invalid(
                "robot.friction.smoothing",
                self.smoothing,
                "must be > 0",
            ));
        }
        Ok(())
    }
}

impl DisturbanceSpec {
    fn validate(&self, n: usize) -> Result<(), ConfigError> {
        check_optional_vec(
            "robot.disturbance.eta_amplitude",
            &self.eta_amplitude,
            n,
            |x| x >= 0.0,
            ">= 0",
        )?;
        for (field, v) in [
            ("sine_amplitude", &self.sine_amplitude),
            ("step_amplitude", &self.step_amplitude),
        ] {
            check_optional_vec(
                &format!("robot.disturbance.{field}"),
                v,
                n,
                |_| true,
                "finite",
            )?;
        }
        if !(self.sine_frequency_hz.is_finite() && self.sine_frequency_hz >= 0.0) {
            return Err(invalid(
                "robot.disturbance.sine_frequency_hz",
                self.sine_frequency_hz,
                "must be >= 0",
            ));
        }
        if !(self.step_at_s.is_finite() && self.step_at_s >= 0.0) {
            return Err(invalid(
                "robot.disturbance.step_at_s",
                self.step_at_s,
                "must be >= 0",
            ));
        }
        Ok(())
    }
}

impl SensorSpec {
    fn validate(&self) -> Result<(), ConfigError> {
        for (field, v) in [
            ("q_noise_std", self.q_noise_std),
            ("qd_noise_std", self.qd_noise_std),
            ("q_quantum", self.q_quantum),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(format!("robot.sensor.{field}"), v, "must be >= 0"));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(body: Option<&str>, path: &Path) -> String {
        if let Some(b) = body {
            std::fs::write(path, b).unwrap();
        }
        ChainSection::from_file(path, "robot.chain_file")
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn a_chain_file_must_be_a_small_regular_toml_file_and_is_never_quoted() {
        let dir = std::env::temp_dir().join(format!("cadence-chain-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let msg = read(None, Path::new("/dev/zero"));
        assert!(
            msg.contains("robot.chain_file") && msg.contains("not a regular file"),
            "{msg}"
        );
        let msg = read(None, &dir);
        assert!(msg.contains("not a regular file"), "{msg}");
        let f = dir.join("c.toml");
        let msg = read(Some("line one\nsecret = \"hunter2\" oops\n"), &f);
        assert!(
            msg.contains("line 1") && !msg.contains("hunter2") && !msg.contains("line one"),
            "{msg}"
        );
        let msg = read(
            Some("convention = \"standard\"\n[[links]]\njoint = \"revolute\"\na = 0.0\nalpha = 0.0\nmass = 1.0\njiont = 2\n"),
            &f,
        );
        assert!(msg.contains("`links[0].jiont`"), "{msg}");
        std::fs::write(&f, vec![b'#'; (MAX_CHAIN_FILE + 1) as usize]).unwrap();
        let msg = read(None, &f);
        assert!(msg.contains("more than a chain table's"), "{msg}");
        let _ = std::fs::remove_dir_all(dir);
    }
}
