//! `platform`: the platform moved rest to rest by a quintic in its pose (α, λ, Z_o) from
//! `[slow.platform] start` to `goal`, seen in the three leg lengths the plant has: r(θ(t)),
//! ṙ = J_θ θ̇ and r̈ from the Hessians. Built only when every pose of the move has legs and
//! a regular leg-rate Jacobian, and the run starts on the start pose's legs.

use super::config::platform_move;
use super::model;
use crate::config::ConfigError;
use crate::control::{JointReference, QuinticTrajectory};
use crate::model::parallel::{motion, Geometry, Pose};
use crate::tasks::Setup;
use nalgebra::Vector3;

/// A parallel manipulator's platform moved rest to rest by a quintic in (α, λ, Z_o), seen
/// in its leg lengths: r(θ(t)), ṙ = J_θ θ̇ and r̈ from the Hessians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlatformReference {
    geometry: Geometry,
    pose: QuinticTrajectory,
}

impl PlatformReference {
    /// From pose `start` to `goal` ([α, λ, Z_o]) starting at `start_s`, lasting `move_s`.
    pub fn new(
        geometry: Geometry,
        start: [f64; 3],
        goal: [f64; 3],
        start_s: f64,
        move_s: f64,
    ) -> Self {
        PlatformReference {
            geometry,
            pose: QuinticTrajectory::new(&start, &goal, start_s, move_s),
        }
    }

    /// The pose θ, its rate and its acceleration at `t`.
    pub fn pose(&self, t: f64) -> ([f64; 3], [f64; 3], [f64; 3]) {
        let mut out = ([0.0; 3], [0.0; 3], [0.0; 3]);
        for i in 0..3 {
            let (p, v, a) = self.pose.sample(i, t);
            out.0[i] = p;
            out.1[i] = v;
            out.2[i] = a;
        }
        out
    }

    /// Leg `i`'s length, rate and acceleration at `t` (NaN where the pose has no legs: the
    /// launcher's check samples the whole move before any process starts).
    pub fn sample(&self, i: usize, t: f64) -> (f64, f64, f64) {
        let (p, v, a) = self.pose(t);
        let pose = Pose::from_array(p);
        match (
            self.geometry.inverse(&pose),
            motion(&self.geometry, &pose, &Vector3::from(v), &Vector3::from(a)),
        ) {
            (Ok(r), Ok(m)) => (r[i], m.leg_velocity[i], m.leg_acceleration[i]),
            _ => (f64::NAN, f64::NAN, f64::NAN),
        }
    }
}

impl JointReference for PlatformReference {
    fn sample(&self, i: usize, t: f64) -> (f64, f64, f64) {
        PlatformReference::sample(self, i, t)
    }
}

/// The platform reference of a setup with `reference = "platform"`: the geometry from the
/// nominal model's `[parallel]`; errors name the field. Every pose of the move must have
/// legs and a regular leg-rate Jacobian, and `robot.q0` must be the start pose's legs.
pub fn platform(setup: &Setup<'_>) -> Result<PlatformReference, ConfigError> {
    let s = setup.scenario;
    let m = platform_move(&s.slow.plugins)?;
    let spec = s.nominal_model();
    let section = setup.nominal_section();
    if spec.model != "parallel_legs" || spec.plugins.get("parallel").is_none() {
        return Err(ConfigError::invalid(
            "slow.reference",
            "platform",
            format!("needs a parallel manipulator: {section}.model = \"parallel_legs\" with [{section}.parallel]"),
        ));
    }
    let params = model::params(&spec, section)?;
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

/// Build.
pub fn build(setup: &Setup<'_>) -> Result<Box<dyn JointReference>, ConfigError> {
    Ok(Box::new(platform(setup)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_platform_reference_s_leg_rates_are_the_derivatives_of_its_leg_lengths() {
        let g = Geometry::new(0.6, 0.4).unwrap();
        let r = PlatformReference::new(g, [0.0, 0.0, 1.2], [0.15, -0.1, 1.35], 0.5, 2.0);
        let h = 1e-5;
        // off the move's ends (0.5 s, 2.5 s), where the jerk jumps
        for k in 0..12 {
            let t = 0.33 + 0.2 * k as f64;
            for i in 0..3 {
                let (q, qd, qdd) = r.sample(i, t);
                let (qp, qdp, _) = r.sample(i, t + h);
                let (qm, qdm, _) = r.sample(i, t - h);
                assert!((qd - (qp - qm) / (2.0 * h)).abs() < 1e-8, "leg {i} t {t}");
                assert!(
                    (qdd - (qdp - qdm) / (2.0 * h)).abs() < 1e-6,
                    "leg {i} t {t}: {qdd} vs {}",
                    (qdp - qdm) / (2.0 * h)
                );
                assert!(q > 1.0);
            }
        }
        // at rest before and after the move
        assert_eq!(r.sample(1, 0.0).1, 0.0);
        assert!(r.sample(2, 3.0).1.abs() < 1e-15);
    }
}
