use super::QuinticTrajectory;
use crate::dims::MAX_DOF;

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

/// The reference the slow loop tracks.
// One per slow task; copying it is rare and a box would add an indirection per sample.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reference {
    /// Rest-to-rest quintic move, then hold.
    Quintic(QuinticTrajectory),
    /// Sinusoids.
    Sinusoid(Sinusoid),
}

impl Reference {
    /// Position, velocity, acceleration of joint `i` at `t` (s).
    pub fn sample(&self, i: usize, t: f64) -> (f64, f64, f64) {
        match self {
            Reference::Quintic(q) => q.sample(i, t),
            Reference::Sinusoid(s) => s.sample(i, t),
        }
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
