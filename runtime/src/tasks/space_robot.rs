//! Seed 001 in a scenario: the flexible space robot's model from `[robot.space_robot]`, the
//! planned maneuver and its TV-LQR schedule (`[fast.tvlqr]`) — planned in-process once per
//! process and kept, or read from the file the launcher planned into the run directory — and
//! the reference the slow loop tracks (the maneuver's rigid coordinates, the modes at 0).

use crate::config::{ConfigError, ModelSpec, Scenario, TvlqrSection};
use crate::control::perturbation::ZeroOrder;
use crate::control::redundancy::{initial_configuration, plan, rigid_forces, ManeuverSettings};
use crate::control::tvlqr::{schedule, Schedule, Weights};
use crate::model::space_robot::{SpaceRobot, SpaceRobotParams};
use crate::model::Model;
use std::sync::Mutex;

/// The schedule file's name in a run directory.
pub const SCHEDULE_FILE: &str = "tvlqr-schedule.bin";

/// The robot's parameters from `spec` (the paper's, with `[space_robot]`'s choices).
pub fn params(spec: &ModelSpec) -> SpaceRobotParams {
    let mut p = SpaceRobotParams::default();
    if let Some(s) = &spec.space_robot {
        p.stations = s.stations;
        p.ei = [s.ei, s.ei];
    }
    p
}

/// `space_robot`: seed 001's flexible space robot (15 coordinates, 5 + 2·stations inputs).
pub fn build(spec: &ModelSpec, section: &str) -> Result<Model, ConfigError> {
    if let Some(s) = &spec.space_robot {
        s.validate(section)?;
    }
    Ok(Box::new(SpaceRobot::new(params(spec))))
}

fn section(s: &Scenario) -> Result<&TvlqrSection, ConfigError> {
    s.fast.tvlqr.as_ref().ok_or_else(|| {
        ConfigError::missing(
            "fast.tvlqr",
            "law = \"tvlqr\" and reference = \"maneuver\" need [fast.tvlqr] with case = 1 or 2",
        )
    })
}

/// The weights of a section.
pub fn weights(t: &TvlqrSection) -> Weights {
    Weights {
        displacement: t.q_displacement,
        rate: t.q_rate,
        input: t.r,
        open_loop: true,
    }
}

type Key = (usize, [u64; 4], usize, u64);

/// Schedules planned in this process, by what they depend on (planning takes seconds), and
/// schedules read, by path: each is made once and lives as long as the process (the slow
/// loop's reference and the fast loop's law hold them by reference).
static PLANNED: Mutex<Vec<(Key, &'static Schedule)>> = Mutex::new(Vec::new());
static READ: Mutex<Vec<(String, &'static Schedule)>> = Mutex::new(Vec::new());

/// Plans the maneuver of `[fast.tvlqr] case` and its schedule for the scenario's robot, at the
/// fast loop's period (the plan's step is half of it); kept for the process's lifetime.
pub fn plan_schedule(s: &Scenario) -> Result<&'static Schedule, ConfigError> {
    let t = section(s)?;
    t.validate()?;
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
    let p = params(&s.robot.model_spec());
    let w = weights(t);
    let key: Key = (
        t.case,
        [
            w.displacement.to_bits(),
            w.rate.to_bits(),
            w.input.to_bits(),
            period_s.to_bits(),
        ],
        p.stations,
        p.ei[0].to_bits(),
    );
    if let Ok(done) = PLANNED.lock() {
        if let Some((_, s)) = done.iter().find(|(k, _)| *k == key) {
            return Ok(*s);
        }
    }
    let q0 = initial_configuration(t.case).ok_or_else(|| {
        ConfigError::invalid("fast.tvlqr.case", t.case, "the paper has cases 1 and 2")
    })?;
    let settings = ManeuverSettings {
        step_s: period_s / 2.0,
        ..ManeuverSettings::default()
    };
    let m = plan(&p, q0, &settings).map_err(|e| {
        ConfigError::invalid("fast.tvlqr.case", t.case, format!("the maneuver: {e}"))
    })?;
    let forces = rigid_forces(&p, &m);
    let zero = ZeroOrder {
        maneuver: &m,
        forces: &forces,
    };
    let sched = schedule(&SpaceRobot::new(p), &zero, &w).map_err(|e| {
        ConfigError::invalid("fast.tvlqr", t.case, format!("the TV-LQR schedule: {e}"))
    })?;
    let sched: &'static Schedule = Box::leak(Box::new(sched));
    if let Ok(mut done) = PLANNED.lock() {
        done.push((key, sched));
    }
    Ok(sched)
}

/// The scenario's schedule: read from `[fast.tvlqr] schedule` when set (checked against the
/// scenario: period, inputs), planned otherwise.
pub fn schedule_of(s: &Scenario) -> Result<&'static Schedule, ConfigError> {
    let t = section(s)?;
    let Some(path) = &t.schedule else {
        return plan_schedule(s);
    };
    let known = READ
        .lock()
        .ok()
        .and_then(|r| r.iter().find(|(p, _)| p == path).map(|(_, s)| *s));
    let sched: &'static Schedule = match known {
        Some(s) => s,
        None => {
            let read = super::schedule_file::read(std::path::Path::new(path))
                .map_err(|e| ConfigError::invalid("fast.tvlqr.schedule", path, e.to_string()))?;
            let leaked: &'static Schedule = Box::leak(Box::new(read));
            if let Ok(mut r) = READ.lock() {
                r.push((path.clone(), leaked));
            }
            leaked
        }
    };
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

/// Plans the schedule of a `tvlqr` scenario into `dir` and points `[fast.tvlqr] schedule` at
/// it; `Ok(false)` for another scenario or one whose schedule is given.
pub fn plan_into(s: &mut Scenario, dir: &std::path::Path) -> Result<bool, ConfigError> {
    if s.fast.tvlqr.as_ref().is_none_or(|t| t.schedule.is_some()) {
        return Ok(false);
    }
    let sched = plan_schedule(s)?;
    let path = dir.join(SCHEDULE_FILE);
    super::schedule_file::write(&path, sched)
        .map_err(|e| ConfigError::invalid("fast.tvlqr.schedule", path.display(), e.to_string()))?;
    if let Some(t) = s.fast.tvlqr.as_mut() {
        t.schedule = Some(path.display().to_string());
    }
    Ok(true)
}

/// Per recorded state (t, q): the deviation of the flexible robot from the maneuver — the
/// platform's translation (m), θ1, θ2, θ3 (rad), the arms' tip elastic displacements (m) —
/// and the payload tip's distance from the docking path (m); `None` past the schedule.
pub type DeviationFn = dyn Fn(f64, &[f64]) -> Option<[f64; 7]>;

/// The deviations of a `reference = "maneuver"` scenario; `None` for another scenario or one
/// whose schedule cannot be had.
pub fn deviations_fn(s: &Scenario) -> Option<Box<DeviationFn>> {
    if s.slow.reference != crate::config::ReferenceKind::Maneuver {
        return None;
    }
    let sched = schedule_of(s).ok()?;
    let robot = SpaceRobot::new(params(&s.robot.model_spec()));
    Some(Box::new(move |t: f64, q: &[f64]| {
        use crate::model::space_robot::{modes::MODES, DOF};
        let z = sched.sample_at(t)?;
        let q: [f64; DOF] = q.get(..DOF)?.try_into().ok()?;
        let (tip, _) = robot.tip(&q);
        let (r, _, _) = crate::control::redundancy::DockingPath.sample(t);
        let elastic = |arm: usize| -> f64 {
            let a = robot.arm(arm);
            (0..MODES).map(|k| a.tip[k] * q[5 + arm * MODES + k]).sum()
        };
        Some([
            (q[0] - z.q[0]).hypot(q[1] - z.q[1]),
            q[2] - z.q[2],
            q[3] - z.q[3],
            q[4] - z.q[4],
            elastic(0),
            elastic(1),
            (tip[0] - r[0]).hypot(tip[1] - r[1]),
        ])
    }))
}
