//! What every plug-in is built from: the scenario, the catalog that says which code a name
//! means, and what the scenario's offline planning steps made (a maneuver and its schedule).
//! Whoever builds tasks makes one [`Setup`] and builds them all from it, so a plan is made (or
//! read from the run directory) once per setup and shared by the tasks that need it, and no
//! process keeps a cache of its own.

use super::catalog::{Catalog, LawEntry, Planned, PlannerEntry, ReferenceEntry};
use super::laws::Law;
use super::planners::Planner;
use crate::config::{ConfigError, Scenario};
use crate::control::JointReference;
use std::any::Any;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What the planning steps of a scenario made, by the set that planned each.
#[derive(Clone, Default)]
pub struct Plans(Vec<(&'static str, Planned)>);

impl Plans {
    /// Make (or read) every plan scenario `s` needs.
    pub fn make(s: &Scenario, catalog: &Catalog) -> Result<Plans, ConfigError> {
        let mut planned = Vec::new();
        for set in catalog.sets() {
            if let Some(step) = set.plan_step.as_ref().filter(|p| (p.needed)(s)) {
                planned.push((set.name, (step.plan)(s)?));
            }
        }
        Ok(Plans(planned))
    }

    /// Write every plan into the run directory `dir` and point `resolved` (the scenario the
    /// processes will read) at the files: the launcher's planning step. Returns the files.
    pub fn save(
        &self,
        catalog: &Catalog,
        resolved: &mut Scenario,
        dir: &Path,
    ) -> Result<Vec<PathBuf>, ConfigError> {
        let mut files = Vec::new();
        for (name, plan) in &self.0 {
            let step = catalog
                .sets()
                .iter()
                .find(|s| s.name == *name)
                .and_then(|s| s.plan_step.as_ref());
            if let Some(step) = step {
                files.push((step.save)(plan, resolved, dir)?);
            }
        }
        Ok(files)
    }

    /// What the steps planned, for messages.
    pub fn describe(&self, catalog: &Catalog) -> Vec<&'static str> {
        self.0
            .iter()
            .filter_map(|(name, _)| {
                let set = catalog.sets().iter().find(|s| s.name == *name)?;
                Some(set.plan_step.as_ref()?.what)
            })
            .collect()
    }
}

/// The scenario, the catalog and the plans: the context of every constructor.
pub struct Setup<'a> {
    /// The (validated) scenario.
    pub scenario: &'a Scenario,
    /// The plug-ins names resolve in.
    pub catalog: &'a Catalog,
    plans: Plans,
}

impl core::fmt::Debug for Setup<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Setup")
            .field("scenario", &self.scenario.scenario.name)
            .field("catalog", self.catalog)
            .field(
                "planned",
                &self.plans.0.iter().map(|(n, _)| *n).collect::<Vec<_>>(),
            )
            .finish()
    }
}

impl<'a> Setup<'a> {
    /// Check every plug-in section against the catalog and run the planning steps the
    /// scenario needs (a plan whose file the scenario names is read, not made again).
    pub fn new(scenario: &'a Scenario, catalog: &'a Catalog) -> Result<Setup<'a>, ConfigError> {
        catalog.check_sections(scenario)?;
        let plans = Plans::make(scenario, catalog)?;
        Ok(Setup {
            scenario,
            catalog,
            plans,
        })
    }

    /// A setup of `scenario` with plans made for it already (the same scenario, or one that
    /// differs only where no plan depends on it).
    pub fn with_plans(
        scenario: &'a Scenario,
        catalog: &'a Catalog,
        plans: Plans,
    ) -> Result<Setup<'a>, ConfigError> {
        catalog.check_sections(scenario)?;
        Ok(Setup {
            scenario,
            catalog,
            plans,
        })
    }

    /// The plans.
    pub fn plans(&self) -> &Plans {
        &self.plans
    }

    /// What the planning step of set `set` made, as its own type; `None` when it did not run
    /// (or made another type).
    pub fn planned<T: Any + Send + Sync>(&self, set: &str) -> Option<Arc<T>> {
        self.plans
            .0
            .iter()
            .find(|(n, _)| *n == set)
            .and_then(|(_, p)| p.clone().downcast::<T>().ok())
    }

    /// The law `fast.law` names.
    pub fn law_entry(&self) -> Result<&'static LawEntry, ConfigError> {
        self.catalog.law(&self.scenario.fast.law)
    }

    /// The law `fast.law` names, built.
    pub fn law(&self) -> Result<Box<dyn Law>, ConfigError> {
        (self.law_entry()?.build)(self)
    }

    /// The planner `slow.planner` names.
    pub fn planner_entry(&self) -> Result<&'static PlannerEntry, ConfigError> {
        self.catalog.planner(&self.scenario.slow.planner)
    }

    /// The planner `slow.planner` names, built.
    pub fn planner(&self) -> Result<Box<dyn Planner>, ConfigError> {
        (self.planner_entry()?.build)(self)
    }

    /// The reference `slow.reference` names.
    pub fn reference_entry(&self) -> Result<&'static ReferenceEntry, ConfigError> {
        self.catalog.reference(&self.scenario.slow.reference)
    }

    /// The reference the run tracks, built (checked against the start state where the
    /// reference says where the run must start).
    pub fn reference(&self) -> Result<Box<dyn JointReference>, ConfigError> {
        (self.reference_entry()?.build)(self)
    }

    /// `robot` or `nominal`: the section the controller's nominal model comes from.
    pub fn nominal_section(&self) -> &'static str {
        match self.scenario.nominal.is_some() {
            true => "nominal",
            false => "robot",
        }
    }
}
