//! Seed 002: the two-link arm with elastic joints under backstepping. Its model
//! (`elastic_joint`, `[robot.elastic]`), its law (`backstepping`, `[fast.backstepping]`), the
//! equilibrium it regulates to (`equilibrium`, `[slow.equilibrium]`) and the report section of
//! how the arm converged, with the law's Lyapunov function along the run.

pub mod bench;
pub mod command;
pub mod config;
pub mod law;
pub mod model;
pub mod reference;
pub mod report;

use super::{Experiment, RecordedRun};
use crate::section::ExperimentSection;
use crate::tasks::catalog::{LawEntry, ModelEntry, ReferenceEntry, SectionEntry};
use crate::tasks::PluginSet;

/// The experiment.
pub struct ElasticJoint;

/// Its plug-ins.
pub const PLUGINS: PluginSet = PluginSet {
    name: "elastic_joint",
    models: &[ModelEntry {
        name: "elastic_joint",
        about: "two-link arm with elastic joints, links and motors ([elastic] p1..p7, K1, K2)",
        build: model::build,
        perturbed: Some(model::perturbed),
        section: Some(SectionEntry {
            key: "elastic",
            check: model::check_elastic,
        }),
    }],
    laws: &[LawEntry {
        name: "backstepping",
        about: "backstepping on the elastic-joint arm's chain form ([fast.backstepping])",
        build: law::build,
        section: Some(SectionEntry {
            key: "backstepping",
            check: config::check_backstepping,
        }),
        signals: law::SIGNALS,
    }],
    references: &[ReferenceEntry {
        name: "equilibrium",
        about: "the rest state with the links at [slow.equilibrium] links, held",
        build: reference::build,
        section: Some(SectionEntry {
            key: "equilibrium",
            check: config::check_equilibrium,
        }),
    }],
    ..PluginSet::EMPTY
};

impl Experiment for ElasticJoint {
    fn name(&self) -> &'static str {
        "elastic_joint"
    }

    fn about(&self) -> &'static str {
        "seed 002: a two-link arm with elastic joints brought to rest by backstepping"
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

    fn benches(&self) -> &'static [super::bench::BenchEntry] {
        bench::BENCHES
    }

    fn commands(&self) -> &'static [super::command::CommandEntry] {
        &[command::COMMAND]
    }
}
