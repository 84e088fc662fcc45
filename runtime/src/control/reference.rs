//! References a run tracks: what the slow loop samples over its horizon and the report
//! measures tracking error against. The runtime's own are the quintic and the sinusoid; an
//! experiment brings others (a platform pose in leg lengths, a planned maneuver) behind the same
//! trait.

use super::QuinticTrajectory;
use crate::dims::MAX_DOF;

/// A reference trajectory in the plant's coordinates: position, velocity and acceleration of
/// coordinate `i` at `t` (s). Sampled at every plan step of every coordinate, so it allocates
/// nothing and takes no lock.
pub trait JointReference: Send + Sync {
    /// Position, velocity, acceleration of coordinate `i` at `t` (s).
    fn sample(&self, i: usize, t: f64) -> (f64, f64, f64);
}

impl JointReference for QuinticTrajectory {
    fn sample(&self, i: usize, t: f64) -> (f64, f64, f64) {
        QuinticTrajectory::sample(self, i, t)
    }
}

impl JointReference for Sinusoid {
    fn sample(&self, i: usize, t: f64) -> (f64, f64, f64) {
        Sinusoid::sample(self, i, t)
    }
}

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

    /// A hold at `q` (every amplitude 0).
    pub fn hold(q: &[f64]) -> Self {
        let zeros = vec![0.0; q.len()];
        Sinusoid::new(&zeros, &zeros, &zeros, q)
    }

    /// Position, velocity, acceleration of joint `i` at `t` (s).
    pub fn sample(&self, i: usize, t: f64) -> (f64, f64, f64) {
        let (a, w) = (self.amplitude[i], self.omega[i]);
        let (s, c) = (w * t + self.phase[i]).sin_cos();
        (self.offset[i] + a * s, a * w * c, -a * w * w * s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
