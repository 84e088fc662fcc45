//! Experiments: what a robot or a study brings beyond the runtime's own plug-ins, one folder
//! each, behind one trait ([`Experiment`]) and registered in one place ([`EXPERIMENTS`]).
//!
//! An experiment's folder holds everything of it: its models, laws and references (a
//! [`PluginSet`] the task layer resolves names in), their config sections (parsed by the
//! plug-in that owns them), its start-state and reference checks, its offline planning step,
//! its report section (value, markdown table and plots, from the recording), its commands and
//! its bench entries. Nothing outside its folder names it: the launcher, the command line, the
//! benchmarks and the report reach it through the registry alone, and it may use the task
//! layer, the numeric kernels, config and the contracts, never a shell, the platform or another
//! experiment (`runtime/tests/layers.rs` holds both).
//!
//! ```
//! let catalog = cadence::experiments::catalog();
//! // seed 002's law and seed 004's model resolve like the runtime's own
//! assert!(catalog.law("backstepping").is_ok());
//! assert!(catalog.model("parallel_legs", "robot").is_ok());
//! ```

pub mod bench;
pub mod cart_pole;
pub mod command;
pub mod elastic_joint;
pub mod parallel_legs;
pub mod prrr;
mod registry;
pub mod space_robot;

pub use registry::{catalog, find, sections, EXPERIMENTS};

use crate::config::Scenario;
use crate::control::JointReference;
use crate::samples::{StateSample, TelemetrySample};
use crate::section::ExperimentSection;
use crate::tasks::{PluginSet, Setup};

/// A recorded run as an experiment's report section reads it: the setup it ran from, its
/// plant states and fast-loop telemetry, and the reference it tracked.
pub struct RecordedRun<'a> {
    /// The run's scenario, catalog and plans.
    pub setup: &'a Setup<'a>,
    /// Every recorded plant state, in order.
    pub states: &'a [StateSample],
    /// Every recorded fast-loop cycle, in order.
    pub telemetry: &'a [TelemetrySample],
    /// The reference the run tracked.
    pub reference: &'a dyn JointReference,
}

/// One experiment: its plug-ins and what it adds to a run's report, its commands and its
/// bench entries.
pub trait Experiment: Sync {
    /// Its name: its folder's.
    fn name(&self) -> &'static str;
    /// What it is, in one line (the seed it reproduces).
    fn about(&self) -> &'static str;
    /// Its models, laws, references, checks and planning step.
    fn plugins(&self) -> &'static PluginSet;
    /// Whether scenario `s` is one of this experiment's (by default: it names one of the
    /// experiment's plug-ins).
    fn applies(&self, s: &Scenario) -> bool {
        self.plugins().used_by(s)
    }
    /// The key of its section in `report.json` (stable), if it adds one.
    fn report_key(&self) -> Option<&'static str> {
        None
    }
    /// Its report section of a run that uses its plug-ins, from the recording (`None`: it adds
    /// none to this run).
    fn report(&self, _run: &RecordedRun<'_>) -> Option<ExperimentSection> {
        None
    }
    /// Its subcommands of the `cadence` command line.
    fn commands(&self) -> &'static [command::CommandEntry] {
        &[]
    }
    /// Its benchmarks.
    fn benches(&self) -> &'static [bench::BenchEntry] {
        &[]
    }
}
