//! Seed 001: the flexible space robot docking a payload. Its model (`space_robot`, 15
//! coordinates, `[robot.space_robot]`), its perturbation controller (`tvlqr`, `[fast.tvlqr]`)
//! along the rigid maneuver planned by global optimisation, the maneuver as the reference
//! (`maneuver`), the start-state check, the planning step (the maneuver and its TV-LQR
//! schedule, planned into the run directory), and the report section of Fig. 4's quantities.

pub mod bench;
pub mod command;
pub mod config;
mod law;
mod reference;
pub mod report;
pub mod schedule;
pub mod schedule_file;

use super::{Experiment, RecordedRun};
use crate::config::{ConfigError, ModelSpec};
use crate::model::space_robot::{SpaceRobot as Robot, SpaceRobotParams};
use crate::model::Model;
use crate::section::ExperimentSection;
use crate::tasks::catalog::{LawEntry, ModelEntry, PlanStep, ReferenceEntry, SectionEntry};
use crate::tasks::{PluginSet, Setup};

/// The experiment.
pub struct SpaceRobot;

/// Its plug-ins.
pub const PLUGINS: PluginSet = PluginSet {
    name: "space_robot",
    models: &[ModelEntry {
        name: "space_robot",
        about: "seed 001's flexible space robot, 15 coordinates ([space_robot] stations, ei)",
        build,
        perturbed: None,
        section: Some(SectionEntry {
            key: "space_robot",
            check: config::check_robot_section,
        }),
    }],
    laws: &[LawEntry {
        name: "tvlqr",
        about: "seed 001's perturbation controller, Q0 + u_o − G(t) x along the maneuver ([fast.tvlqr])",
        build: law::build,
        section: Some(SectionEntry {
            key: "tvlqr",
            check: config::check_tvlqr_section,
        }),
        signals: law::SIGNALS,
    }],
    references: &[ReferenceEntry {
        name: "maneuver",
        about: "seed 001's planned rigid maneuver ([fast.tvlqr] case), the modes at 0",
        build: reference::build,
        section: None,
    }],
    check: Some(start_on_the_maneuver),
    plan_step: Some(PlanStep {
        what: "the maneuver and its TV-LQR schedule",
        needed: schedule::needed,
        plan: schedule::plan,
        save: schedule::save,
    }),
    ..PluginSet::EMPTY
};

impl Experiment for SpaceRobot {
    fn name(&self) -> &'static str {
        "space_robot"
    }

    fn about(&self) -> &'static str {
        "seed 001: a flexible space robot docks a payload along a globally optimal maneuver, TV-LQR on its perturbations"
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
        &[command::PLAN, command::FLY]
    }
}

/// The robot's parameters from `spec` (the paper's, with `[space_robot]`'s choices).
pub fn params(spec: &ModelSpec, section: &str) -> Result<SpaceRobotParams, ConfigError> {
    let mut p = SpaceRobotParams::default();
    if let Some(s) = config::present_robot_section(&spec.plugins, section)? {
        p.stations = s.stations;
        p.ei = [s.ei, s.ei];
    }
    Ok(p)
}

/// `space_robot`: seed 001's flexible space robot (15 coordinates, 5 + 2·stations inputs).
pub fn build(spec: &ModelSpec, section: &str) -> Result<Model, ConfigError> {
    Ok(Box::new(Robot::new(params(spec, section)?)))
}

/// A maneuver run starts where the maneuver does: the rigid coordinates at its first sample,
/// the modes at rest.
fn start_on_the_maneuver(setup: &Setup<'_>) -> Result<(), ConfigError> {
    let s = setup.scenario;
    if s.slow.reference != "maneuver" {
        return Ok(());
    }
    let sched = schedule::of(setup)?;
    let first = &sched.samples[0];
    for (field, have, want) in [
        ("robot.q0", s.robot.q0.clone(), first.q),
        ("robot.qd0", s.qd0(), first.qd),
    ] {
        let off = have.len() < 5
            || (0..5).any(|i| (have[i] - want[i]).abs() > 1e-6)
            || have[5..].iter().any(|z| *z != 0.0);
        if off {
            return Err(ConfigError::invalid(
                field,
                format!("{have:?}"),
                format!(
                    "must be the planned maneuver's start, {want:?}, with the modes at rest ({} zeros)",
                    have.len().saturating_sub(5)
                ),
            ));
        }
    }
    Ok(())
}
