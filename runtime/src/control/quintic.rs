use crate::dims::MAX_DOF;

/// A rest-to-rest quintic move per joint: `q(t) = q0 + (q1 − q0)·s(τ)`, `s = 10τ³ − 15τ⁴ + 6τ⁵`,
/// `τ = (t − t0)/T` clamped to [0, 1]. Zero velocity and acceleration at both ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuinticTrajectory {
    dof: usize,
    q0: [f64; MAX_DOF],
    q1: [f64; MAX_DOF],
    start_s: f64,
    duration_s: f64,
}

impl QuinticTrajectory {
    /// Move from `q0` to `q1` starting at `start_s`, lasting `duration_s` (> 0).
    pub fn new(q0: &[f64], q1: &[f64], start_s: f64, duration_s: f64) -> Self {
        let dof = q0.len().min(q1.len()).min(MAX_DOF);
        let mut a = [0.0; MAX_DOF];
        let mut b = [0.0; MAX_DOF];
        a[..dof].copy_from_slice(&q0[..dof]);
        b[..dof].copy_from_slice(&q1[..dof]);
        QuinticTrajectory {
            dof,
            q0: a,
            q1: b,
            start_s,
            duration_s,
        }
    }

    /// Position, velocity and acceleration of joint `i` at time `t_s`.
    pub fn sample(&self, i: usize, t_s: f64) -> (f64, f64, f64) {
        let d = self.q1[i] - self.q0[i];
        let tau = ((t_s - self.start_s) / self.duration_s).clamp(0.0, 1.0);
        if tau <= 0.0 || tau >= 1.0 {
            let q = if tau >= 1.0 { self.q1[i] } else { self.q0[i] };
            return (q, 0.0, 0.0);
        }
        let (t2, t3) = (tau * tau, tau * tau * tau);
        let s = t3 * (10.0 - 15.0 * tau + 6.0 * t2);
        let sd = 30.0 * t2 * (1.0 - 2.0 * tau + t2) / self.duration_s;
        let sdd = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2) / (self.duration_s * self.duration_s);
        (self.q0[i] + d * s, d * sd, d * sdd)
    }

    /// Joints.
    pub fn dof(&self) -> usize {
        self.dof
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_and_derivatives_match_finite_differences() {
        let tr = QuinticTrajectory::new(&[0.0, 1.0], &[2.0, -1.0], 0.5, 2.0);
        assert_eq!(tr.sample(0, 0.0), (0.0, 0.0, 0.0));
        assert_eq!(tr.sample(0, 3.0), (2.0, 0.0, 0.0));
        let (q, qd, _) = tr.sample(0, 1.5);
        assert!((q - 1.0).abs() < 1e-12, "midpoint {q}");
        assert!((qd - 1.875).abs() < 1e-12, "peak velocity 15/8·Δ/T = {qd}");
        let h = 1e-6;
        for t in [0.7, 1.1, 1.9, 2.3] {
            for i in 0..2 {
                let (q, qd, qdd) = tr.sample(i, t);
                let (qp, qdp, _) = tr.sample(i, t + h);
                let (qm, qdm, _) = tr.sample(i, t - h);
                assert!(((qp - qm) / (2.0 * h) - qd).abs() < 1e-6);
                assert!(((qdp - qdm) / (2.0 * h) - qdd).abs() < 1e-5);
                let _ = q;
            }
        }
    }
}
