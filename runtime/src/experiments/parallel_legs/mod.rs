//! Seed 004: the RPU+UPU+SPU parallel manipulator. Its model (`parallel_legs`, the plant in
//! its three leg lengths, `[robot.parallel]`), the platform's move as the reference
//! (`platform`, `[slow.platform]`, checked over the whole move before any process starts), and
//! the report section of the platform's pose from the recorded legs through the forward model.

pub mod bench;
pub mod command;
pub mod config;
pub mod model;
pub mod reference;
pub mod report;

use super::{Experiment, RecordedRun};
use crate::section::ExperimentSection;
use crate::tasks::catalog::{ModelEntry, ReferenceEntry, SectionEntry};
use crate::tasks::PluginSet;

/// The experiment.
pub struct ParallelLegs;

/// Its plug-ins.
pub const PLUGINS: PluginSet = PluginSet {
    name: "parallel_legs",
    models: &[ModelEntry {
        name: "parallel_legs",
        about: "seed 004's RPU+UPU+SPU parallel manipulator in its leg lengths ([parallel])",
        build: model::build,
        perturbed: Some(model::perturbed),
        section: Some(SectionEntry {
            key: "parallel",
            check: model::check_parallel,
        }),
    }],
    references: &[ReferenceEntry {
        name: "platform",
        about: "the platform moved rest to rest in (α, λ, Z_o), in leg lengths ([slow.platform])",
        build: reference::build,
        section: Some(SectionEntry {
            key: "platform",
            check: config::check_platform_move,
        }),
    }],
    ..PluginSet::EMPTY
};

impl Experiment for ParallelLegs {
    fn name(&self) -> &'static str {
        "parallel_legs"
    }

    fn about(&self) -> &'static str {
        "seed 004: a 3-DOF parallel manipulator (RPU+UPU+SPU), its kinematics, stiffness and platform pose"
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
