//! `maneuver`: the planned rigid maneuver as the slow loop's reference (the schedule's samples
//! for the five rigid coordinates, the modal coordinates at 0), then a hold at its last pose.

use super::schedule;
use crate::config::ConfigError;
use crate::control::tvlqr::Schedule;
use crate::control::JointReference;
use crate::model::space_robot::rigid::RIGID_DOF;
use crate::tasks::Setup;
use std::sync::Arc;

/// The maneuver of a setup's schedule.
pub struct ManeuverReference {
    schedule: Arc<Schedule>,
}

impl JointReference for ManeuverReference {
    fn sample(&self, i: usize, t: f64) -> (f64, f64, f64) {
        match (self.schedule.sample_at(t), self.schedule.samples.last()) {
            (Some(x), _) if i < RIGID_DOF => (x.q[i], x.qd[i], x.qdd[i]),
            (None, Some(last)) if i < RIGID_DOF && t > 0.0 => (last.q[i], 0.0, 0.0),
            _ => (0.0, 0.0, 0.0),
        }
    }
}

/// Build from the setup's schedule.
pub fn build(setup: &Setup<'_>) -> Result<Box<dyn JointReference>, ConfigError> {
    Ok(Box::new(ManeuverReference {
        schedule: schedule::of(setup)?,
    }))
}
