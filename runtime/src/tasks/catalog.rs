//! The catalog of plug-ins a scenario may name: models, laws, planners and references, each by
//! name with its constructor, grouped in sets: the runtime's own (`tasks/registry.rs`, which
//! also makes a catalog: [`Catalog::new`] puts its set first)
//! and one per experiment. The task layer knows the entries' shape, not who registered them:
//! whoever builds tasks holds a catalog and hands it in through a [`super::Setup`], so a new
//! experiment's law or model needs no line in this layer.
//!
//! ```
//! use cadence::tasks::Catalog;
//! let c = Catalog::core();
//! assert!(c.law("ism_mpc").is_ok());
//! let err = c.law("lqr").err().map(|e| e.to_string()).unwrap_or_default();
//! assert!(err.contains("fast.law") && err.contains("ism_mpc"));
//! ```

use super::laws::Law;
use super::planners::Planner;
use super::Setup;
use crate::config::{ConfigError, ModelSpec, PluginSections, Scenario};
use crate::control::JointReference;
use crate::model::Model;
use crate::rng::SplitMix64;
use crate::wire::Signal;
use std::any::Any;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Builds a model with its nominal parameters; errors name the section.
pub type ModelBuilder = fn(&ModelSpec, &str) -> Result<Model, ConfigError>;
/// Builds a model with its parameters drawn inside their published ranges (the scale of
/// `robot.uncertainty`, from the seeded generator).
pub type PerturbedBuilder = fn(&ModelSpec, f64, &mut SplitMix64) -> Result<Model, ConfigError>;
/// Checks a plug-in's own section (parsed with its type), named by its full path.
pub type SectionCheck = fn(&PluginSections, &str) -> Result<(), ConfigError>;
/// Checks a scenario that uses a set's plug-ins, from its setup.
pub type SetupCheck = fn(&Setup<'_>) -> Result<(), ConfigError>;

/// A plug-in's own table in the scenario: `[<parent>.<key>]`, parsed by the plug-in alone.
#[derive(Clone, Copy)]
pub struct SectionEntry {
    /// Its key under the parent (`tvlqr` of `[fast.tvlqr]`).
    pub key: &'static str,
    /// Parses and checks it (every section present is checked, used or not).
    pub check: SectionCheck,
}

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
    /// Its parameters' section under `[robot]` / `[nominal]`, if it has one.
    pub section: Option<SectionEntry>,
}

/// A fast-loop law by name (`fast.law`).
pub struct LawEntry {
    /// The name a scenario gives.
    pub name: &'static str,
    /// What it is, in one line.
    pub about: &'static str,
    /// Its constructor (it reads its own section).
    pub build: fn(&Setup<'_>) -> Result<Box<dyn Law>, ConfigError>,
    /// Its section under `[fast]`, when config does not hold it.
    pub section: Option<SectionEntry>,
    /// The signals it publishes on the telemetry channel, in the order of
    /// [`super::LawOutput::signals`]: the recording, the live view and the report name them so.
    pub signals: &'static [Signal],
}

/// A slow-loop planner by name (`slow.planner`).
pub struct PlannerEntry {
    /// The name a scenario gives.
    pub name: &'static str,
    /// What it is, in one line.
    pub about: &'static str,
    /// Its constructor (it reads its own section).
    pub build: fn(&Setup<'_>) -> Result<Box<dyn Planner>, ConfigError>,
    /// Its section under `[slow]`, when config does not hold it.
    pub section: Option<SectionEntry>,
}

/// A reference by name (`slow.reference`): what the slow loop tracks and the report measures
/// tracking error against.
pub struct ReferenceEntry {
    /// The name a scenario gives.
    pub name: &'static str,
    /// What it is, in one line.
    pub about: &'static str,
    /// Its constructor (it reads its own section and checks the start state against it).
    pub build: fn(&Setup<'_>) -> Result<Box<dyn JointReference>, ConfigError>,
    /// Its section under `[slow]`, when config does not hold it.
    pub section: Option<SectionEntry>,
}

/// What an offline planning step made (a schedule, a maneuver): shared by the tasks of one
/// process that need it, downcast by the set that planned it.
pub type Planned = Arc<dyn Any + Send + Sync>;

/// An offline planning step: work that takes seconds, done once before the loops run. The
/// launcher plans into the run directory ([`PlanStep::save`]) so every process reads the same
/// plan; a scenario that names its plan's file is read, not planned again.
pub struct PlanStep {
    /// What it plans, for messages.
    pub what: &'static str,
    /// Whether the scenario needs it.
    pub needed: fn(&Scenario) -> bool,
    /// Plan (or read the file the scenario names).
    pub plan: fn(&Scenario) -> Result<Planned, ConfigError>,
    /// Write the plan into a run directory and point the scenario at the file.
    pub save: fn(&Planned, &mut Scenario, &Path) -> Result<PathBuf, ConfigError>,
}

/// One set of plug-ins: the runtime's own, or an experiment's.
pub struct PluginSet {
    /// Its name (an experiment's folder).
    pub name: &'static str,
    /// Plant models.
    pub models: &'static [ModelEntry],
    /// Fast-loop laws.
    pub laws: &'static [LawEntry],
    /// Slow-loop planners.
    pub planners: &'static [PlannerEntry],
    /// References.
    pub references: &'static [ReferenceEntry],
    /// Checks a scenario that uses one of the set's plug-ins passes, once its tasks build
    /// (its start state on the planned maneuver, ...).
    pub check: Option<SetupCheck>,
    /// Its offline planning step.
    pub plan_step: Option<PlanStep>,
}

impl PluginSet {
    /// A set with nothing in it (to build others from with `..PluginSet::EMPTY`).
    pub const EMPTY: PluginSet = PluginSet {
        name: "",
        models: &[],
        laws: &[],
        planners: &[],
        references: &[],
        check: None,
        plan_step: None,
    };

    /// Whether scenario `s` names one of the set's plug-ins.
    pub fn used_by(&self, s: &Scenario) -> bool {
        let nominal = s.nominal.as_ref().map(|n| n.model.as_str());
        self.models
            .iter()
            .any(|m| m.name == s.robot.model || Some(m.name) == nominal)
            || self.laws.iter().any(|l| l.name == s.fast.law)
            || self.planners.iter().any(|p| p.name == s.slow.planner)
            || self.references.iter().any(|r| r.name == s.slow.reference)
    }
}

/// The plug-ins a run may name, set by set; a name is looked up in order, the first set that
/// has it wins (the runtime's own set comes first, so an experiment cannot shadow it).
pub struct Catalog {
    pub(super) sets: Vec<&'static PluginSet>,
}

impl core::fmt::Debug for Catalog {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_list()
            .entries(self.sets.iter().map(|s| s.name))
            .finish()
    }
}

fn find<'a, T>(
    sets: &'a [&'static PluginSet],
    of: fn(&'static PluginSet) -> &'static [T],
    name: &str,
    field: &str,
    name_of: fn(&T) -> &'static str,
) -> Result<&'static T, ConfigError> {
    sets.iter()
        .flat_map(|s| of(s).iter())
        .find(|e| name_of(e) == name)
        .ok_or_else(|| {
            let known: Vec<&str> = sets
                .iter()
                .flat_map(|s| of(s).iter())
                .map(name_of)
                .collect();
            ConfigError::unknown_name(field, name, &known)
        })
}

impl Catalog {
    /// The sets, in lookup order.
    pub fn sets(&self) -> &[&'static PluginSet] {
        &self.sets
    }

    /// The sets scenario `s` uses.
    pub fn used_by<'a>(&'a self, s: &'a Scenario) -> impl Iterator<Item = &'static PluginSet> + 'a {
        self.sets.iter().copied().filter(move |set| set.used_by(s))
    }

    /// The law `name`, or an error naming `fast.law` and the laws there are.
    pub fn law(&self, name: &str) -> Result<&'static LawEntry, ConfigError> {
        find(&self.sets, |s| s.laws, name, "fast.law", |e| e.name)
    }

    /// The planner `name`, or an error naming `slow.planner` and the planners there are.
    pub fn planner(&self, name: &str) -> Result<&'static PlannerEntry, ConfigError> {
        find(&self.sets, |s| s.planners, name, "slow.planner", |e| e.name)
    }

    /// The reference `name`, or an error naming `slow.reference` and the references there are.
    pub fn reference(&self, name: &str) -> Result<&'static ReferenceEntry, ConfigError> {
        find(
            &self.sets,
            |s| s.references,
            name,
            "slow.reference",
            |e| e.name,
        )
    }

    /// The model `name` of `section` (`robot`, `nominal`), or an error naming
    /// `<section>.model` and the models there are.
    pub fn model(&self, name: &str, section: &str) -> Result<&'static ModelEntry, ConfigError> {
        find(
            &self.sets,
            |s| s.models,
            name,
            &format!("{section}.model"),
            |e| e.name,
        )
    }

    /// Every plug-in section of `s` parsed by the plug-in that owns it; a section no plug-in
    /// of the catalog reads is an unknown key, named with the sections there are.
    pub fn check_sections(&self, s: &Scenario) -> Result<(), ConfigError> {
        let models: Vec<SectionEntry> = self
            .sets
            .iter()
            .flat_map(|set| set.models.iter().filter_map(|m| m.section))
            .collect();
        let laws: Vec<SectionEntry> = self
            .sets
            .iter()
            .flat_map(|set| set.laws.iter().filter_map(|m| m.section))
            .collect();
        let references: Vec<SectionEntry> = self
            .sets
            .iter()
            .flat_map(|set| {
                let planners = set.planners.iter().filter_map(|p| p.section);
                set.references
                    .iter()
                    .filter_map(|r| r.section)
                    .chain(planners)
            })
            .collect();
        let mut places = vec![
            (
                "robot",
                &s.robot.plugins,
                &models,
                crate::config::RobotSection::TABLES,
            ),
            (
                "fast",
                &s.fast.plugins,
                &laws,
                crate::config::FastSection::TABLES,
            ),
            (
                "slow",
                &s.slow.plugins,
                &references,
                crate::config::SlowSection::TABLES,
            ),
        ];
        if let Some(n) = &s.nominal {
            places.push((
                "nominal",
                &n.plugins,
                &models,
                crate::config::ModelSpec::TABLES,
            ));
        }
        for (parent, present, owners, own) in places {
            for key in present.keys() {
                let owner = owners.iter().find(|o| o.key == key).ok_or_else(|| {
                    let mut known: Vec<String> = own
                        .iter()
                        .filter(|k| **k != "timing")
                        .chain(owners.iter().map(|o| &o.key))
                        .map(|k| format!("`{k}`"))
                        .collect();
                    known.dedup();
                    ConfigError::Unknown {
                        keys: vec![format!("{parent}.{key}")],
                        known: format!("the tables {}", known.join(", ")),
                        missing: Vec::new(),
                    }
                })?;
                (owner.check)(present, parent)?;
            }
        }
        Ok(())
    }
}
