//! The one place experiments are registered: a new one is its folder and one line here.

use super::{Experiment, RecordedRun};
use crate::section::ExperimentSection;
use crate::tasks::Catalog;

/// Every experiment, in the order their report sections appear.
pub const EXPERIMENTS: &[&dyn Experiment] = &[
    &super::space_robot::SpaceRobot,
    &super::elastic_joint::ElasticJoint,
    &super::prrr::Prrr,
    &super::parallel_legs::ParallelLegs,
    &super::cart_pole::CartPoleExperiment,
];

/// The catalog of a run: the runtime's own plug-ins, then every experiment's.
pub fn catalog() -> Catalog {
    Catalog::new(EXPERIMENTS.iter().map(|e| e.plugins()))
}

/// The experiment `name`.
pub fn find(name: &str) -> Option<&'static dyn Experiment> {
    EXPERIMENTS.iter().copied().find(|e| e.name() == name)
}

/// Every experiment's report section of a run: computed by the experiments the run uses,
/// `null` under the key of every other (so a reader finds each key in every report).
pub fn sections(run: &RecordedRun<'_>) -> Vec<ExperimentSection> {
    let s = run.setup.scenario;
    EXPERIMENTS
        .iter()
        .filter_map(|e| {
            let key = e.report_key()?;
            let section = match e.applies(s) {
                true => e.report(run),
                false => None,
            };
            Some(section.unwrap_or_else(|| ExperimentSection::absent(key)))
        })
        .collect()
}
