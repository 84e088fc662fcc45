//! The reference trajectory of a scenario: what the slow loop tracks, and what a report
//! measures tracking error against.

use crate::config::ConfigError;
use crate::config::{ReferenceKind, Scenario};
use crate::control::PlatformReference;
use crate::control::{QuinticTrajectory, Reference, Sinusoid};
use crate::model::equilibrium::rest_state;

/// The rest state of the nominal model with its unactuated coordinates at `links`
/// (`[slow.equilibrium]`); errors name the field.
pub fn equilibrium(s: &Scenario, links: &[f64]) -> Result<Vec<f64>, ConfigError> {
    let model = super::models::nominal(s)?;
    let q = rest_state(&*model, links)
        .map_err(|why| ConfigError::invalid("slow.equilibrium.links", format!("{links:?}"), why))?;
    Ok(q[..model.dof()].to_vec())
}

/// The platform reference of a scenario with `reference = "platform"`: the geometry from the
/// nominal model's `[parallel]`; errors name the field. Every pose of the move must have
/// legs and a regular leg-rate Jacobian, and `robot.q0` must be the start pose's legs.
pub fn platform(s: &Scenario) -> Result<PlatformReference, ConfigError> {
    let m = s.slow.platform.as_ref().ok_or_else(|| {
        ConfigError::missing(
            "slow.platform",
            "reference = \"platform\" needs [slow.platform]",
        )
    })?;
    let spec = s.nominal_model();
    let section = if s.nominal.is_some() {
        "nominal"
    } else {
        "robot"
    };
    if spec.parallel.is_none() {
        return Err(ConfigError::invalid(
            "slow.reference",
            "platform",
            format!("needs a parallel manipulator: {section}.model = \"parallel_legs\" with [{section}.parallel]"),
        ));
    }
    let params = super::builders::parallel_params(&spec, section)?;
    let three = |v: &[f64]| [v[0], v[1], v[2]];
    let r = PlatformReference::new(
        params.geometry,
        three(&m.start),
        three(&m.goal),
        m.start_s,
        m.move_s,
    );
    let steps = 200;
    for k in 0..=steps {
        let t = m.start_s + m.move_s * k as f64 / steps as f64;
        let (pose, _, _) = r.pose(t);
        let p = crate::model::parallel::Pose::from_array(pose);
        let j = crate::model::parallel::jacobians(&params.geometry, &p).map_err(|e| {
            ConfigError::invalid(
                "slow.platform",
                format!("pose {pose:?} at t = {t:.3} s"),
                e.to_string(),
            )
        })?;
        let det = j.leg_rates.determinant();
        if det.abs() <= 1e-6 || det.is_nan() {
            return Err(ConfigError::invalid(
                "slow.platform",
                format!("pose {pose:?} at t = {t:.3} s"),
                format!("the leg-rate Jacobian is singular there (det {det:e}): the legs cannot hold the platform"),
            ));
        }
    }
    let legs: Vec<f64> = (0..3).map(|i| r.sample(i, 0.0).0).collect();
    if s.robot.q0.len() != 3 || (0..3).any(|i| (s.robot.q0[i] - legs[i]).abs() > 1e-6) {
        return Err(ConfigError::invalid(
            "robot.q0",
            format!("{:?}", s.robot.q0),
            format!(
                "must be the leg lengths of slow.platform.start {:?}: {legs:?}",
                m.start
            ),
        ));
    }
    Ok(r)
}

/// The reference of a (validated) scenario.
pub fn reference(s: &Scenario) -> Reference {
    if s.slow.reference == ReferenceKind::Maneuver {
        // `check` has planned it before any process starts; a hold at q0 stands in should it
        // fail here.
        return match super::space_robot::schedule_of(s) {
            Ok(m) => Reference::Maneuver(m),
            Err(_) => {
                let zeros = vec![0.0; s.robot.q0.len()];
                Reference::Sinusoid(Sinusoid::new(&zeros, &zeros, &zeros, &s.robot.q0))
            }
        };
    }
    if s.slow.reference == ReferenceKind::Platform {
        // `check` has built it before any process starts; a hold at q0 stands in should it
        // fail here.
        return match platform(s) {
            Ok(p) => Reference::Platform(p),
            Err(_) => {
                let zeros = vec![0.0; s.robot.q0.len()];
                Reference::Sinusoid(Sinusoid::new(&zeros, &zeros, &zeros, &s.robot.q0))
            }
        };
    }
    if let (ReferenceKind::Equilibrium, Some(e)) = (s.slow.reference, &s.slow.equilibrium) {
        // `check` has built the rest state before any process starts; q0 stands in should
        // it fail here.
        let q = equilibrium(s, &e.links).unwrap_or_else(|_| s.robot.q0.clone());
        let zeros = vec![0.0; q.len()];
        return Reference::Sinusoid(Sinusoid::new(&zeros, &zeros, &zeros, &q));
    }
    match (s.slow.reference, &s.slow.sinusoid) {
        (ReferenceKind::Sinusoid, Some(m)) => {
            Reference::Sinusoid(Sinusoid::new(&m.amplitude, &m.omega, &m.phase, &m.offset))
        }
        _ => {
            let m = s.slow.quintic.as_ref();
            let goal = m
                .map(|m| m.goal.clone())
                .unwrap_or_else(|| s.robot.q0.clone());
            let (start, dur) = m.map(|m| (m.start_s, m.move_s)).unwrap_or((0.0, 1.0));
            Reference::Quintic(QuinticTrajectory::new(&s.robot.q0, &goal, start, dur))
        }
    }
}

/// The forward model with the continuity choice: the pose of leg lengths nearest a pose.
pub type PoseOfLegs = dyn Fn(&[f64], [f64; 3]) -> Option<[f64; 3]>;
/// A reference pose at a time.
pub type PoseAt = dyn Fn(f64) -> [f64; 3];

/// For a scenario with `reference = "platform"`: the forward model of its nominal geometry
/// (every root of the t2 polynomial, the solution nearest the given pose) and its reference
/// pose; `None` for another scenario.
pub fn platform_functions(s: &Scenario) -> Option<(Box<PoseOfLegs>, Box<PoseAt>)> {
    if s.slow.reference != ReferenceKind::Platform {
        return None;
    }
    let r = platform(s).ok()?;
    let section = if s.nominal.is_some() {
        "nominal"
    } else {
        "robot"
    };
    let g = super::builders::parallel_params(&s.nominal_model(), section)
        .ok()?
        .geometry;
    let forward = move |legs: &[f64], near: [f64; 3]| {
        let legs: [f64; 3] = legs.get(..3)?.try_into().ok()?;
        let found = crate::model::parallel::forward_all(&g, legs).ok()?;
        let k = crate::model::parallel::nearest(
            &found.solutions,
            &crate::model::parallel::Pose::from_array(near),
        )?;
        Some(found.solutions[k].pose.as_array())
    };
    Some((Box::new(forward), Box::new(move |t| r.pose(t).0)))
}
