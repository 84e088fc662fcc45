//! Integral sliding mode for one joint of the decoupled double integrator.
//!
//! `σ = S (x − x(t0) − ∫_{t0}^{t} [x₂, u]ᵀ dζ)`, `S = [c, 1]`, `u` the outer loop's (MPC's)
//! input. `σ(t0) = 0`, so the sliding mode holds from the first instant; on it, the arm behaves
//! as the disturbance-free integrator `q̈ = u`. The switching term `u_ISM = −U_max sgn(σ)`
//! rejects any matched disturbance with |d| < U_max; in discrete time σ chatters in a band of
//! order U_max·T. The equivalent control (≈ the disturbance) is estimated by the first-order
//! filter `μ ũ̇ + ũ = u_ISM`. A boundary layer `sat(σ/ε)` replaces sgn when ε > 0.

/// ISM state and settings of one joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntegralSlidingMode {
    /// Surface slope c.
    pub c: f64,
    /// Switching gain U_max, rad/s².
    pub gain: f64,
    /// Equivalent-control filter time constant μ, s.
    pub mu: f64,
    /// Boundary-layer width ε (0: pure sign).
    pub boundary_layer: f64,
    start: Option<(f64, f64)>,
    /// ∫ x₂ dζ and ∫ u dζ since t0.
    integral: (f64, f64),
    /// Last σ.
    pub sigma: f64,
    /// Last switching term.
    pub u_ism: f64,
    /// Equivalent-control estimate ũ.
    pub u_eq: f64,
}

impl IntegralSlidingMode {
    /// A joint's ISM; the surface starts at the first [`IntegralSlidingMode::step`].
    pub fn new(c: f64, gain: f64, mu: f64, boundary_layer: f64) -> Self {
        IntegralSlidingMode {
            c,
            gain,
            mu,
            boundary_layer,
            start: None,
            integral: (0.0, 0.0),
            sigma: 0.0,
            u_ism: 0.0,
            u_eq: 0.0,
        }
    }

    /// One period `dt`: measured (q, q̇) now and the outer-loop input `u` that will be applied
    /// with the returned switching term over the coming period. Returns u_ISM.
    #[inline]
    pub fn step(&mut self, q: f64, qd: f64, u: f64, dt: f64) -> f64 {
        let (q0, qd0) = *self.start.get_or_insert((q, qd));
        let sigma = self.c * (q - q0 - self.integral.0) + (qd - qd0 - self.integral.1);
        let s = if self.boundary_layer > 0.0 {
            (sigma / self.boundary_layer).clamp(-1.0, 1.0)
        } else if sigma > 0.0 {
            1.0
        } else if sigma < 0.0 {
            -1.0
        } else {
            0.0
        };
        let u_ism = -self.gain * s;
        // The integral runs over what the ideal system does in the coming period under the
        // held input u: ∫x₂ ≈ q̇·dt + u·dt²/2 (exact for the double integrator), ∫u = u·dt.
        self.integral.0 += qd * dt + 0.5 * u * dt * dt;
        self.integral.1 += u * dt;
        if self.mu > 0.0 {
            self.u_eq += (dt / self.mu).min(1.0) * (u_ism - self.u_eq);
        }
        self.sigma = sigma;
        self.u_ism = u_ism;
        u_ism
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sampled double integrator q̈ = u + u_ISM + d under a constant MPC input and a
    /// disturbance d: with ISM the velocity follows the disturbance-free one within the σ band,
    /// O((U + |d|)·T), the position drifts at most by that band per unit time (the outer loop
    /// corrects it; without ISM it would drift by ½ d t²), and ũ converges to −d.
    #[test]
    fn sliding_rejects_a_matched_disturbance_and_estimates_it() {
        let (dt, gain, d) = (1e-3, 35.0, 20.0);
        let band = 2.0 * (gain + d) * dt;
        let mut ism = IntegralSlidingMode::new(10.0, gain, 0.02, 0.0);
        let (mut q, mut qd) = (0.0, 0.0);
        let (mut q_ideal, mut qd_ideal) = (0.0, 0.0);
        let u = 1.0;
        for k in 0..2000 {
            let sw = ism.step(q, qd, u, dt);
            assert!(ism.sigma.abs() <= band, "step {k}: σ = {}", ism.sigma);
            assert!(
                (qd - qd_ideal).abs() <= band,
                "step {k}: q̇ {qd} vs ideal {qd_ideal}"
            );
            let t = k as f64 * dt;
            assert!(
                (q - q_ideal).abs() <= band * t + 1e-12,
                "step {k}: q {q} vs ideal {q_ideal}"
            );
            let a = u + sw + d;
            q += qd * dt + 0.5 * a * dt * dt;
            qd += a * dt;
            q_ideal += qd_ideal * dt + 0.5 * u * dt * dt;
            qd_ideal += u * dt;
        }
        assert!(
            (ism.u_eq + d).abs() < 2.0,
            "ũ = {} should approach −d = {}",
            ism.u_eq,
            -d
        );
        // Without the switching term the same disturbance moves the arm by ½ d t² = 40 rad.
        assert!(0.5 * d * 4.0 > 100.0 * (q - q_ideal).abs());
    }

    #[test]
    fn sigma_is_zero_at_the_start_and_the_boundary_layer_is_continuous() {
        let mut ism = IntegralSlidingMode::new(10.0, 20.0, 0.01, 0.05);
        assert_eq!(ism.step(0.3, -0.2, 0.0, 1e-3), 0.0);
        assert_eq!(ism.sigma, 0.0);
        let mut ism = IntegralSlidingMode::new(10.0, 20.0, 0.01, 0.05);
        ism.step(0.0, 0.0, 0.0, 1e-3);
        let u = ism.step(0.0, 0.025, 0.0, 1e-3);
        assert!(
            (u + 10.0).abs() < 1.0,
            "half the layer gives half the gain: {u}"
        );
    }
}
