//! The planning step of seed 001: the rigid maneuver of `[fast.tvlqr] case` and its TV-LQR
//! schedule, at the fast loop's period (the plan's step is half of it). Planning takes seconds,
//! so it is done once per [`Setup`] and shared by the tasks that need it (the fast loop's law,
//! the slow loop's reference, the report); the launcher plans it into the run directory
//! ([`SCHEDULE_FILE`]) and every process reads that file instead of planning again.

use super::config::{tvlqr_section, TvlqrSection};
use super::schedule_file;
use crate::config::{ConfigError, Scenario};
use crate::control::perturbation::ZeroOrder;
use crate::control::redundancy::ManeuverSettings;
use crate::control::redundancy::{initial_configuration, plan as plan_maneuver, rigid_forces};
use crate::control::tvlqr::{schedule, Schedule, Weights};
use crate::model::space_robot::SpaceRobot;
use crate::tasks::catalog::Planned;
use crate::tasks::Setup;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The schedule file's name in a run directory.
pub const SCHEDULE_FILE: &str = "tvlqr-schedule.bin";

/// The weights of a section.
pub fn weights(t: &TvlqrSection) -> Weights {
    Weights {
        displacement: t.q_displacement,
        rate: t.q_rate,
        input: t.r,
        open_loop: true,
    }
}

/// Whether a scenario needs the schedule: it runs the TV-LQR or tracks the maneuver.
pub fn needed(s: &Scenario) -> bool {
    s.fast.law == "tvlqr" || s.slow.reference == "maneuver"
}

/// The schedule of `s`: read from `[fast.tvlqr] schedule` when set (checked against the
/// scenario: period, inputs), planned otherwise.
pub fn plan(s: &Scenario) -> Result<Planned, ConfigError> {
    let t = tvlqr_section(&s.fast.plugins)?;
    let sched = match &t.schedule {
        Some(path) => read(s, path)?,
        None => plan_schedule(s, &t)?,
    };
    Ok(Arc::new(sched))
}

/// Write the schedule into `dir` and point `[fast.tvlqr] schedule` of `s` at it.
pub fn save(planned: &Planned, s: &mut Scenario, dir: &Path) -> Result<PathBuf, ConfigError> {
    let sched = planned.downcast_ref::<Schedule>().ok_or_else(|| {
        ConfigError::invalid(
            "fast.tvlqr.schedule",
            "",
            "the plan is not a TV-LQR schedule",
        )
    })?;
    let path = dir.join(SCHEDULE_FILE);
    schedule_file::write(&path, sched)
        .map_err(|e| ConfigError::invalid("fast.tvlqr.schedule", path.display(), e.to_string()))?;
    let mut t = tvlqr_section(&s.fast.plugins)?;
    t.schedule = Some(path.display().to_string());
    s.fast.plugins.set("tvlqr", &t)?;
    Ok(path)
}

/// The schedule of a setup (made once by the planning step).
pub fn of(setup: &Setup<'_>) -> Result<Arc<Schedule>, ConfigError> {
    setup.planned::<Schedule>("space_robot").ok_or_else(|| {
        ConfigError::missing(
            "fast.tvlqr",
            "the maneuver and its schedule are planned from [fast.tvlqr] (law = \"tvlqr\" or reference = \"maneuver\")",
        )
    })
}

/// Plans the maneuver of `t.case` and its schedule for the scenario's robot.
fn plan_schedule(s: &Scenario, t: &TvlqrSection) -> Result<Schedule, ConfigError> {
    if s.robot.model != "space_robot" {
        return Err(ConfigError::invalid(
            "robot.model",
            &s.robot.model,
            "the maneuver and its TV-LQR schedule are seed 001's: model = \"space_robot\"",
        ));
    }
    let period_s = s.fast.timing.period_ns() as f64 * 1e-9;
    if !(2e-4..=2e-3).contains(&period_s) {
        return Err(ConfigError::invalid(
            "fast.period_us",
            s.fast.timing.period_us,
            "the schedule's RK4 sweep is stable for the arms' 824 rad/s mode up to 2 ms (200..=2000 µs)",
        ));
    }
    let p = super::params(&s.robot.model_spec(), "robot")?;
    let q0 = initial_configuration(t.case).ok_or_else(|| {
        ConfigError::invalid("fast.tvlqr.case", t.case, "the paper has cases 1 and 2")
    })?;
    let settings = ManeuverSettings {
        step_s: period_s / 2.0,
        ..ManeuverSettings::default()
    };
    let m = plan_maneuver(&p, q0, &settings).map_err(|e| {
        ConfigError::invalid("fast.tvlqr.case", t.case, format!("the maneuver: {e}"))
    })?;
    let forces = rigid_forces(&p, &m);
    let zero = ZeroOrder {
        maneuver: &m,
        forces: &forces,
    };
    schedule(&SpaceRobot::new(p), &zero, &weights(t)).map_err(|e| {
        ConfigError::invalid("fast.tvlqr", t.case, format!("the TV-LQR schedule: {e}"))
    })
}

/// Reads the schedule file `path`, checked against the scenario (period, inputs).
fn read(s: &Scenario, path: &str) -> Result<Schedule, ConfigError> {
    let sched = schedule_file::read(Path::new(path))
        .map_err(|e| ConfigError::invalid("fast.tvlqr.schedule", path, e.to_string()))?;
    let period_s = s.fast.timing.period_ns() as f64 * 1e-9;
    if (sched.period_s - period_s).abs() > 1e-12 {
        return Err(ConfigError::invalid(
            "fast.tvlqr.schedule",
            path,
            format!(
                "its period is {} s, the fast loop's {period_s} s",
                sched.period_s
            ),
        ));
    }
    if sched.inputs != s.robot.inputs() {
        return Err(ConfigError::invalid(
            "fast.tvlqr.schedule",
            path,
            format!(
                "it drives {} inputs, robot.inputs = {}",
                sched.inputs,
                s.robot.inputs()
            ),
        ));
    }
    Ok(sched)
}
