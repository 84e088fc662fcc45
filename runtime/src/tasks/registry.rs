//! The task registry: which name in a scenario builds which law, planner and model. Adding a
//! law or a planner is its file, one line here, and its config section; adding a model is its
//! file in `model/`, its builder, and one line in [`MODELS`].
//!
//! ```
//! use cadence::tasks::registry;
//! assert!(registry::law("ism_mpc").is_ok());
//! let err = registry::law("lqr").err().map(|e| e.to_string()).unwrap_or_default();
//! assert!(err.contains("fast.law") && err.contains("ism_mpc"));
//! ```

use super::laws::{self, Law};
use super::planners::{self, Planner};
use crate::config::{ConfigError, Scenario};

pub use super::models::{model, ModelBuilder, ModelEntry, PerturbedBuilder, MODELS};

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
        name: "backstepping",
        about: "backstepping on the elastic-joint arm's chain form ([fast.backstepping])",
        build: laws::backstepping::build,
    },
    LawEntry {
        name: "tvlqr",
        about: "seed 001's perturbation controller, Q0 + u_o − G(t) x along the maneuver ([fast.tvlqr])",
        build: laws::tvlqr::build,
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

/// The law `name`, or an error naming `fast.law` and the laws there are.
pub fn law(name: &str) -> Result<&'static LawEntry, ConfigError> {
    LAWS.iter().find(|e| e.name == name).ok_or_else(|| {
        let known: Vec<&str> = LAWS.iter().map(|e| e.name).collect();
        ConfigError::unknown_name("fast.law", name, &known)
    })
}

/// The planner `name`, or an error naming `slow.planner` and the planners there are.
pub fn planner(name: &str) -> Result<&'static PlannerEntry, ConfigError> {
    PLANNERS.iter().find(|e| e.name == name).ok_or_else(|| {
        let known: Vec<&str> = PLANNERS.iter().map(|e| e.name).collect();
        ConfigError::unknown_name("slow.planner", name, &known)
    })
}
