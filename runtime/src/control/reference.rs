use super::QuinticTrajectory;
use crate::dims::MAX_DOF;
use crate::model::parallel::{motion, Geometry, Pose};
use nalgebra::Vector3;

/// A per-joint sinusoid `q = offset + A sin(ω t + φ)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sinusoid {
    dof: usize,
    amplitude: [f64; MAX_DOF],
    omega: [f64; MAX_DOF],
    phase: [f64; MAX_DOF],
    offset: [f64; MAX_DOF],
}

impl Sinusoid {
    /// From per-joint amplitude, angular frequency (rad/s), phase (rad) and offset.
    pub fn new(amplitude: &[f64], omega: &[f64], phase: &[f64], offset: &[f64]) -> Self {
        let dof = amplitude.len().min(MAX_DOF);
        let mut s = Sinusoid {
            dof,
            amplitude: [0.0; MAX_DOF],
            omega: [0.0; MAX_DOF],
            phase: [0.0; MAX_DOF],
            offset: [0.0; MAX_DOF],
        };
        for i in 0..dof {
            s.amplitude[i] = amplitude[i];
            s.omega[i] = omega.get(i).copied().unwrap_or(0.0);
            s.phase[i] = phase.get(i).copied().unwrap_or(0.0);
            s.offset[i] = offset.get(i).copied().unwrap_or(0.0);
        }
        s
    }

    /// Position, velocity, acceleration of joint `i` at `t` (s).
    pub fn sample(&self, i: usize, t: f64) -> (f64, f64, f64) {
        let (a, w) = (self.amplitude[i], self.omega[i]);
        let (s, c) = (w * t + self.phase[i]).sin_cos();
        (self.offset[i] + a * s, a * w * c, -a * w * w * s)
    }
}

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

/// The reference the slow loop tracks.
// One per slow task; copying it is rare and a box would add an indirection per sample.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reference {
    /// Rest-to-rest quintic move, then hold.
    Quintic(QuinticTrajectory),
    /// Sinusoids.
    Sinusoid(Sinusoid),
    /// A parallel manipulator's platform pose, in leg lengths.
    Platform(PlatformReference),
    /// Seed 001's planned rigid maneuver (the schedule's samples; the modal coordinates at 0),
    /// then a hold at its last pose.
    Maneuver(&'static super::tvlqr::Schedule),
}

impl Reference {
    /// Position, velocity, acceleration of joint `i` at `t` (s).
    pub fn sample(&self, i: usize, t: f64) -> (f64, f64, f64) {
        match self {
            Reference::Quintic(q) => q.sample(i, t),
            Reference::Sinusoid(s) => s.sample(i, t),
            Reference::Platform(p) => p.sample(i, t),
            Reference::Maneuver(s) => {
                let rigid = crate::model::space_robot::rigid::RIGID_DOF;
                match (s.sample_at(t), s.samples.last()) {
                    (Some(x), _) if i < rigid => (x.q[i], x.qd[i], x.qdd[i]),
                    (None, Some(last)) if i < rigid && t > 0.0 => (last.q[i], 0.0, 0.0),
                    _ => (0.0, 0.0, 0.0),
                }
            }
        }
    }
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

    #[test]
    fn the_seed_003_reference_and_its_derivatives() {
        let h = std::f64::consts::FRAC_PI_2;
        let s = Sinusoid::new(
            &[0.5, 0.2, 0.3, 0.4],
            &[1.0; 4],
            &[0.0, 0.0, h, 0.0],
            &[0.0; 4],
        );
        for t in [0.0, 0.7, 2.1] {
            let (q, qd, qdd) = s.sample(2, t);
            assert!((q - 0.3 * f64::cos(t)).abs() < 1e-12);
            assert!((qd + 0.3 * f64::sin(t)).abs() < 1e-12);
            assert!((qdd + 0.3 * f64::cos(t)).abs() < 1e-12);
            assert!((s.sample(0, t).0 - 0.5 * f64::sin(t)).abs() < 1e-12);
        }
    }
}
