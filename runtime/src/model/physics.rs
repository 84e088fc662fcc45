//! The plant's physics beyond its mechanical model: friction on each coordinate and matched
//! disturbances.

use super::integrate::ForwardDynamics;
use super::linalg::{JointVec, ZERO_VEC};
use super::{JointSines, Model};
use crate::dims::MAX_DOF;
use crate::rng::SplitMix64;

/// Viscous + Coulomb friction with a smooth sign: `τ_f = F_v q̇ + F_c tanh(q̇/ε)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Friction {
    viscous: JointVec,
    coulomb: JointVec,
    smoothing: f64,
}

impl Friction {
    /// Viscous coefficients, Coulomb levels (per coordinate) and the velocity scale ε of the
    /// smooth sign.
    pub fn new(viscous: &[f64], coulomb: &[f64], smoothing: f64) -> Self {
        let mut f = Friction {
            viscous: ZERO_VEC,
            coulomb: ZERO_VEC,
            smoothing,
        };
        for (i, (v, c)) in viscous.iter().zip(coulomb).enumerate().take(MAX_DOF) {
            f.viscous[i] = *v;
            f.coulomb[i] = *c;
        }
        f
    }

    /// Friction torque of joint `i` at velocity `qd` (opposes motion when subtracted).
    #[inline]
    pub fn torque(&self, i: usize, qd: f64) -> f64 {
        self.viscous[i] * qd + self.coulomb[i] * (qd / self.smoothing).tanh()
    }
}

/// The disturbances a plant is given, per coordinate (rad/s²; empty slices are zero).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DisturbanceProfile<'a> {
    /// Seed-000 η amplitude a_i: η_i = 0.5 a sin q + 0.2 a clamp(q̇, −1, 1) + 0.3 a w.
    pub eta_amplitude: &'a [f64],
    /// Sinusoid amplitude.
    pub sine_amplitude: &'a [f64],
    /// Sinusoid frequency, Hz.
    pub sine_frequency_hz: f64,
    /// Step amplitude.
    pub step_amplitude: &'a [f64],
    /// Step time, s.
    pub step_at_s: f64,
}

/// Matched disturbances on q̈: the seed-000 η, a sinusoid and a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disturbance {
    eta: JointVec,
    sine: JointVec,
    sine_omega: f64,
    step: JointVec,
    step_at: f64,
    /// A disturbance of the fault plan: amplitude, ω (0: step), active over [from, to) s.
    fault: (JointVec, f64, f64, f64),
    /// The η noise w_i, held over one plant period.
    w: JointVec,
    rng: SplitMix64,
}

impl Disturbance {
    /// The disturbances of `profile` (none for `None`), the η noise drawn from `(seed, stream)`.
    pub fn new(profile: Option<&DisturbanceProfile<'_>>, seed: u64, stream: u64) -> Self {
        let mut d = Disturbance {
            eta: ZERO_VEC,
            sine: ZERO_VEC,
            sine_omega: 0.0,
            step: ZERO_VEC,
            step_at: 0.0,
            fault: (ZERO_VEC, 0.0, f64::INFINITY, f64::INFINITY),
            w: ZERO_VEC,
            rng: SplitMix64::new(seed, stream),
        };
        if let Some(s) = profile {
            for (dst, src) in [
                (&mut d.eta, s.eta_amplitude),
                (&mut d.sine, s.sine_amplitude),
                (&mut d.step, s.step_amplitude),
            ] {
                for (a, b) in dst.iter_mut().zip(src.iter()) {
                    *a = *b;
                }
            }
            d.sine_omega = core::f64::consts::TAU * s.sine_frequency_hz;
            d.step_at = s.step_at_s;
        }
        d
    }

    /// Draw the η noise for the next period (w uniform in [−1, 1] per joint).
    pub fn resample(&mut self, dof: usize) {
        for i in 0..dof {
            self.w[i] = self.rng.symmetric();
        }
    }

    /// A fault-plan disturbance: `amplitude` per joint, a step (`frequency_hz` = 0) or a
    /// sinusoid starting at phase 0, acting over [`from_s`, `to_s`).
    pub fn set_fault(&mut self, amplitude: &[f64], frequency_hz: f64, from_s: f64, to_s: f64) {
        let mut a = ZERO_VEC;
        for (d, s) in a.iter_mut().zip(amplitude) {
            *d = *s;
        }
        self.fault = (a, core::f64::consts::TAU * frequency_hz, from_s, to_s);
    }

    /// The disturbance of joint `i` at time `t` (s), state (q, q̇), rad/s².
    #[inline]
    pub fn accel(&self, i: usize, t: f64, q: f64, qd: f64) -> f64 {
        self.accel_with_sines(i, t, q, qd, &JointSines::default())
    }

    /// [`Disturbance::accel`], with the sines of the joint angles the model's evaluation at
    /// this state already computed.
    #[inline]
    pub fn accel_with_sines(&self, i: usize, t: f64, q: f64, qd: f64, sines: &JointSines) -> f64 {
        let a = self.eta[i];
        let eta = if a != 0.0 {
            0.5 * a * sines.sin(i, q) + 0.2 * a * qd.clamp(-1.0, 1.0) + 0.3 * a * self.w[i]
        } else {
            0.0
        };
        let sine = if self.sine[i] != 0.0 {
            self.sine[i] * (self.sine_omega * t).sin()
        } else {
            0.0
        };
        let step = if t >= self.step_at { self.step[i] } else { 0.0 };
        let (fa, fw, from, to) = &self.fault;
        let fault = if t >= *from && t < *to {
            if *fw > 0.0 {
                fa[i] * (fw * (t - from)).sin()
            } else {
                fa[i]
            }
        } else {
            0.0
        };
        eta + sine + step + fault
    }
}

/// What the plant integrates: `q̈ = M⁻¹(B u − n − K q − τ_f) + d(t, q, q̇)`.
pub struct PlantPhysics {
    /// The (perturbed) mechanical model.
    pub model: Model,
    /// Joint friction, if any.
    pub friction: Option<Friction>,
    /// Matched disturbances.
    pub disturbance: Disturbance,
    /// Time at the start of the current sub-step, s (the disturbance is evaluated at it).
    pub t: f64,
}

impl ForwardDynamics for PlantPhysics {
    fn dof(&self) -> usize {
        self.model.dof()
    }

    fn accel(&self, q: &JointVec, qd: &JointVec, u: &JointVec, qdd: &mut JointVec) {
        self.accel_and_power(q, qd, u, qdd);
    }
}

impl PlantPhysics {
    /// [`ForwardDynamics::accel`], returning also the input power (B u)·q̇ and the friction
    /// power τ_f·q̇ at the same state: the input map and the friction are evaluated once for
    /// both.
    pub fn accel_and_power(
        &self,
        q: &JointVec,
        qd: &JointVec,
        u: &JointVec,
        qdd: &mut JointVec,
    ) -> [f64; 2] {
        let n = self.model.dof();
        let mut f_net = ZERO_VEC;
        self.model.generalized_force(q, u, &mut f_net);
        let (mut p_in, mut p_f) = (0.0, 0.0);
        for i in 0..n {
            p_in += f_net[i] * qd[i];
            if let Some(f) = &self.friction {
                let t = f.torque(i, qd[i]);
                p_f += t * qd[i];
                f_net[i] -= t;
            }
        }
        let mut sines = JointSines::default();
        if self
            .model
            .forward_dynamics_generalized_keeping_sines(q, qd, &f_net, qdd, &mut sines)
            .is_err()
        {
            // M not positive definite: the state is meaningless; the plant reports divergence.
            for x in qdd.iter_mut().take(n) {
                *x = f64::NAN;
            }
            return [p_in, p_f];
        }
        for i in 0..n {
            qdd[i] += self
                .disturbance
                .accel_with_sines(i, self.t, q[i], qd[i], &sines);
        }
        [p_in, p_f]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Puma560, Puma560Params};

    /// The plant's evaluation reads the PUMA's sin q₂, sin q₃ for η instead of computing them:
    /// q̈ must be what the model and the disturbance give when each computes its own sines.
    #[test]
    fn sharing_the_models_sines_with_eta_changes_no_bit() {
        let eta = [16.0, 28.0, 68.0];
        let profile = DisturbanceProfile {
            eta_amplitude: &eta,
            ..DisturbanceProfile::default()
        };
        let mut physics = PlantPhysics {
            model: Box::new(Puma560::new(Puma560Params::default())),
            friction: Some(Friction::new(&[0.5, 0.4, 0.3], &[1.0, 0.8, 0.6], 0.01)),
            disturbance: Disturbance::new(Some(&profile), 3, 0),
            t: 0.25,
        };
        let mut rng = crate::rng::SplitMix64::new(5, 1);
        for _ in 0..2_000 {
            physics.disturbance.resample(3);
            let (mut q, mut qd, mut u) = (ZERO_VEC, ZERO_VEC, ZERO_VEC);
            for i in 0..3 {
                q[i] = 3.0 * rng.symmetric();
                qd[i] = 4.0 * rng.symmetric();
                u[i] = 100.0 * rng.symmetric();
            }
            let mut got = ZERO_VEC;
            physics.accel_and_power(&q, &qd, &u, &mut got);

            let mut f = ZERO_VEC;
            physics.model.generalized_force(&q, &u, &mut f);
            if let Some(fr) = &physics.friction {
                for i in 0..3 {
                    f[i] -= fr.torque(i, qd[i]);
                }
            }
            let mut want = ZERO_VEC;
            physics
                .model
                .forward_dynamics_generalized(&q, &qd, &f, &mut want)
                .unwrap();
            for i in 0..3 {
                want[i] += physics.disturbance.accel(i, physics.t, q[i], qd[i]);
                assert_eq!(got[i].to_bits(), want[i].to_bits(), "q̈[{i}] at q {q:?}");
            }
        }
    }
}
