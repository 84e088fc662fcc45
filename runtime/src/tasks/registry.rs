//! The task registry: which name in a scenario builds which law, planner and model. Adding one
//! is its file, one line here, and its config section.
//!
//! ```
//! use cadence::tasks::registry;
//! assert!(registry::law("ism_mpc").is_ok());
//! let err = registry::law("lqr").err().map(|e| e.to_string()).unwrap_or_default();
//! assert!(err.contains("fast.law") && err.contains("ism_mpc"));
//! ```

use super::laws::{self, Law};
use super::planners::{self, Planner};
use super::{models, FastTask, PlantTask, SlowTask};
use crate::config::{ConfigError, FaultKind, ModelSpec, Scenario};
use crate::model::Model;
use crate::rng::SplitMix64;

/// A fast-loop law by name (`fast.law`).
pub struct LawEntry {
    /// The name a scenario gives.
    pub name: &'static str,
    /// What it is, in one line.
    pub about: &'static str,
    /// Its constructor from the scenario (it reads its own section).
    pub build: fn(&Scenario) -> Result<Box<dyn Law>, ConfigError>,
}

/// A slow-loop planner by name (`slow.planner`).
pub struct PlannerEntry {
    /// The name a scenario gives.
    pub name: &'static str,
    /// What it is, in one line.
    pub about: &'static str,
    /// Its constructor from the scenario (it reads its own section).
    pub build: fn(&Scenario) -> Result<Box<dyn Planner>, ConfigError>,
}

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

/// Every fast-loop law.
pub const LAWS: &[LawEntry] = &[
    LawEntry {
        name: "pd",
        about: "computed-torque PID on the plan ([fast.pd])",
        build: laws::pd::build,
    },
    LawEntry {
        name: "ism_mpc",
        about: "inverse dynamics + integral sliding mode, v = u_MPC + u_ISM ([fast.ism])",
        build: laws::ism_mpc::build,
    },
    LawEntry {
        name: "open_loop",
        about: "torque sinusoids ([fast.open_loop])",
        build: laws::open_loop::build,
    },
];

/// Every slow-loop planner.
pub const PLANNERS: &[PlannerEntry] = &[
    PlannerEntry {
        name: "reference",
        about: "the reference itself ([slow.quintic] or [slow.sinusoid])",
        build: planners::reference::build,
    },
    PlannerEntry {
        name: "quintic",
        about: "the quintic reference itself (older name of reference)",
        build: planners::reference::build,
    },
    PlannerEntry {
        name: "mpc",
        about: "per-joint constrained MPC on Clarabel ([slow.mpc], [constraints])",
        build: planners::mpc::build,
    },
];

/// Every model.
pub const MODELS: &[ModelEntry] = &[
    ModelEntry {
        name: "double_integrator",
        about: "n decoupled double integrators m_i q̈_i = τ_i (inertia)",
        build: models::double_integrator,
        perturbed: None,
    },
    ModelEntry {
        name: "puma560_3dof",
        about: "closed-form PUMA 560, joints 1–3 (AKB)",
        build: models::puma560,
        perturbed: Some(models::puma560_perturbed),
    },
    ModelEntry {
        name: "serial_chain",
        about: "a serial chain from a D-H table, RNEA/CRBA (chain or chain_file)",
        build: models::serial_chain,
        perturbed: Some(models::serial_chain_perturbed),
    },
];

fn unknown(field: String, name: &str, known: &[&str]) -> ConfigError {
    ConfigError::invalid(field, name, format!("unknown; known: {}", known.join(", ")))
}

/// The law `name`, or an error naming `fast.law` and the laws there are.
pub fn law(name: &str) -> Result<&'static LawEntry, ConfigError> {
    LAWS.iter().find(|e| e.name == name).ok_or_else(|| {
        let known: Vec<&str> = LAWS.iter().map(|e| e.name).collect();
        unknown("fast.law".into(), name, &known)
    })
}

/// The planner `name`, or an error naming `slow.planner` and the planners there are.
pub fn planner(name: &str) -> Result<&'static PlannerEntry, ConfigError> {
    PLANNERS.iter().find(|e| e.name == name).ok_or_else(|| {
        let known: Vec<&str> = PLANNERS.iter().map(|e| e.name).collect();
        unknown("slow.planner".into(), name, &known)
    })
}

/// The model `name` of `section`, or an error naming `<section>.model` and the models there
/// are.
pub fn model(name: &str, section: &str) -> Result<&'static ModelEntry, ConfigError> {
    MODELS.iter().find(|e| e.name == name).ok_or_else(|| {
        let known: Vec<&str> = MODELS.iter().map(|e| e.name).collect();
        unknown(format!("{section}.model"), name, &known)
    })
}

/// Build every task of a scenario once, as each process will: the check a launcher makes
/// before it starts any process, so that a scenario naming an unknown law, missing a table a
/// plug-in needs, or with parameters a plug-in rejects stops there, named.
pub fn check(s: &Scenario) -> Result<(), ConfigError> {
    let mut plant = PlantTask::from_scenario(s)?;
    FastTask::from_scenario(s)?;
    SlowTask::from_scenario(s)?;
    for (i, f) in s.faults.iter().enumerate() {
        if f.kind == FaultKind::Payload && !plant.set_payload(s.robot.payload_kg) {
            return Err(ConfigError::invalid(
                format!("faults[{i}].kind"),
                "payload",
                format!(
                    "a payload step needs a plant with a tool point ({} has none; a serial_chain has)",
                    s.robot.model
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> String {
        std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../config/double-integrator.toml"
        ))
        .unwrap()
    }

    fn check_text(text: &str) -> Result<(), ConfigError> {
        check(&Scenario::from_toml(text)?)
    }

    #[test]
    fn every_shipped_scenario_builds_its_tasks() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../config");
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.extension().is_some_and(|x| x == "toml") {
                let s = Scenario::load(&p).unwrap();
                check(&s).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            }
        }
    }

    #[test]
    fn unknown_names_are_errors_that_list_the_known_ones() {
        let msg = check_text(&base().replace("law = \"pd\"", "law = \"lqr\""))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("fast.law") && msg.contains("lqr") && msg.contains("ism_mpc"));
        let msg = check_text(&base().replace("planner = \"quintic\"", "planner = \"rrt\""))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("slow.planner") && msg.contains("rrt"), "{msg}");
        let msg = check_text(&base().replace("model = \"double_integrator\"", "model = \"scara\""))
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("robot.model") && msg.contains("serial_chain"),
            "{msg}"
        );
    }

    #[test]
    fn a_law_without_its_table_is_rejected_naming_the_table() {
        let text = base();
        let start = text.find("[fast.pd]").unwrap();
        let end = start + text[start..].find("\n\n").unwrap();
        let msg = check_text(&format!("{}{}", &text[..start], &text[end..]))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("fast.pd"), "{msg}");
    }

    #[test]
    fn model_capabilities_are_checked_where_the_model_is_built() {
        // The double integrator has neither published parameter ranges nor a tool point.
        let with = |extra: &str| check_text(&format!("{}\n{extra}", base()));
        let msg = with("[robot.uncertainty]\nscale = 0.5\n")
            .unwrap_err()
            .to_string();
        assert!(msg.contains("robot.uncertainty"), "{msg}");
        let msg = with(
            "[[faults]]\nkind = \"payload\"\ntarget = \"plant\"\nat_s = 1.0\nmagnitude = [1.0]\n",
        )
        .unwrap_err()
        .to_string();
        assert!(msg.contains("faults[0].kind"), "{msg}");
    }
}
