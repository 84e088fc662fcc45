//! The cart-pole: a pole balanced upright on a cart that moves along a rail, the example of
//! an experiment brought to Cadence from outside the seeds. Its model (`cart_pole`,
//! `[robot.cart_pole]`: one force, two coordinates), its law (`cart_pole_lqr`,
//! `[fast.cart_pole_lqr]`: the discrete LQ gain of the linearisation about upright at the
//! fast loop's period), its reference (`cart_move`, `[slow.cart_move]`: a rest-to-rest move
//! of the cart, the pole upright), its start-state check and its report section
//! (`report.json → cart_pole`). The scenario is `config/cart-pole.toml`.
//!
//! ```
//! let catalog = cadence::experiments::catalog();
//! assert!(catalog.law("cart_pole_lqr").is_ok());
//! assert!(catalog.model("cart_pole", "robot").is_ok());
//! ```

pub mod config;
pub mod law;
pub mod lqr;
pub mod model;
pub mod reference;
pub mod report;

use super::{Experiment, RecordedRun};
use crate::config::ConfigError;
use crate::section::ExperimentSection;
use crate::tasks::catalog::{LawEntry, ModelEntry, ReferenceEntry, SectionEntry};
use crate::tasks::{PluginSet, Setup};

/// The experiment.
pub struct CartPoleExperiment;

/// Its plug-ins.
pub const PLUGINS: PluginSet = PluginSet {
    name: "cart_pole",
    models: &[ModelEntry {
        name: "cart_pole",
        about: "a cart on a rail pushed by one force, a pole hinged on it ([cart_pole])",
        build: model::build,
        perturbed: Some(model::perturbed),
        section: Some(SectionEntry {
            key: "cart_pole",
            check: config::check_cart_pole,
        }),
    }],
    laws: &[LawEntry {
        name: "cart_pole_lqr",
        about: "the pole balanced by the discrete LQ gain about upright ([fast.cart_pole_lqr])",
        build: law::build,
        section: Some(SectionEntry {
            key: "cart_pole_lqr",
            check: config::check_lqr,
        }),
        signals: law::SIGNALS,
    }],
    references: &[ReferenceEntry {
        name: "cart_move",
        about: "the cart moved rest to rest to [slow.cart_move] to_m, the pole upright",
        build: reference::build,
        section: Some(SectionEntry {
            key: "cart_move",
            check: config::check_cart_move,
        }),
    }],
    check: Some(check_start),
    ..PluginSet::EMPTY
};

/// A balancing law cannot bring up a pole that starts below the rail's horizontal (that is a
/// swing-up): refused before anything runs.
fn check_start(setup: &Setup<'_>) -> Result<(), ConfigError> {
    let s = setup.scenario;
    if s.fast.law != "cart_pole_lqr" {
        return Ok(());
    }
    match s.robot.q0.get(1) {
        Some(th) if th.abs() < std::f64::consts::FRAC_PI_2 => Ok(()),
        Some(th) => Err(ConfigError::invalid(
            "robot.q0[1]",
            th,
            "the pole starts at or below the horizontal (|θ| ≥ π/2): cart_pole_lqr balances, it does not swing up",
        )),
        None => Err(ConfigError::invalid(
            "robot.q0",
            format!("{:?}", s.robot.q0),
            "the cart-pole needs (x_cart, θ)",
        )),
    }
}

impl Experiment for CartPoleExperiment {
    fn name(&self) -> &'static str {
        "cart_pole"
    }

    fn about(&self) -> &'static str {
        "a cart-pole balanced by discrete LQ while its cart moves along the rail"
    }

    fn plugins(&self) -> &'static PluginSet {
        &PLUGINS
    }

    fn report_key(&self) -> Option<&'static str> {
        Some(report::KEY)
    }

    fn report(&self, run: &RecordedRun<'_>) -> Option<ExperimentSection> {
        report::section(run)
    }
}
