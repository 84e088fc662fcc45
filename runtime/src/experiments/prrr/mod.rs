//! Seed 003: the 4-DOF PRRR table robot, a lift carrying a planar 3R arm
//! (`config/robots/prrr.toml`), under computed-torque PID, a quintic, open-loop torques and
//! seed 000's controller. Its plug-ins are the runtime's own (a serial chain, `pd`,
//! `open_loop`, `ism_mpc`); what it adds is where the tool went: the report section of the
//! tool's path in task space, from the recorded joints through the arm's forward kinematics,
//! against the reference's. A scenario is one of this experiment's when its robot is a lift
//! carrying a planar 3R arm (the kinematic class whose closed-form inverse `cadence model
//! --ik` solves).

pub mod report;

use super::{Experiment, RecordedRun};
use crate::config::Scenario;
use crate::model::kinematics::LiftPlanar3rIk;
use crate::section::ExperimentSection;
use crate::tasks::{builders, PluginSet};

/// The experiment.
pub struct Prrr;

/// Its plug-ins: none of its own.
pub const PLUGINS: PluginSet = PluginSet {
    name: "prrr",
    ..PluginSet::EMPTY
};

/// Whether a scenario's robot is a lift carrying a planar 3R arm.
pub fn is_lift_planar_3r(s: &Scenario) -> bool {
    s.robot.chain.as_ref().is_some_and(|c| {
        let (convention, links) = builders::chain_table(c);
        LiftPlanar3rIk::from_table(convention, &links).is_some()
    })
}

impl Experiment for Prrr {
    fn name(&self) -> &'static str {
        "prrr"
    }

    fn about(&self) -> &'static str {
        "seed 003: a 4-DOF PRRR table robot (a lift carrying a planar 3R arm), its tool's path in task space"
    }

    fn plugins(&self) -> &'static PluginSet {
        &PLUGINS
    }

    fn applies(&self, s: &Scenario) -> bool {
        is_lift_planar_3r(s)
    }

    fn report_key(&self) -> Option<&'static str> {
        Some(report::KEY)
    }

    fn report(&self, run: &RecordedRun<'_>) -> Option<ExperimentSection> {
        report::section(run)
    }
}
