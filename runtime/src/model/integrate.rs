use super::linalg::JointVec;
use crate::dims::MAX_DOF;

/// Forward dynamics `q̈ = f(q, q̇, τ)` of whatever is integrated (a model plus friction and
/// disturbances in the plant). Must not allocate.
pub trait ForwardDynamics {
    /// Joints.
    fn dof(&self) -> usize;
    /// Joint accelerations for state (q, q̇) under torque τ, written to `qdd`.
    fn accel(&self, q: &JointVec, qd: &JointVec, tau: &JointVec, qdd: &mut JointVec);
}

/// One classical Runge–Kutta step of length `dt` with τ held constant (zero-order hold).
/// Allocation-free: all stages live on the stack.
pub fn rk4_step<M: ForwardDynamics + ?Sized>(
    model: &M,
    q: &mut JointVec,
    qd: &mut JointVec,
    tau: &JointVec,
    dt: f64,
) {
    rk4_step_with_power(model, q, qd, tau, dt, |_, _| [0.0; 2]);
}

/// [`rk4_step`] that also integrates a scalar pair `p(q, q̇)` (e.g. input power and friction
/// power) with the same stages and weights, so work and energy agree to integration accuracy.
/// Returns ∫p dt over the step. The state update is identical to [`rk4_step`].
pub fn rk4_step_with_power<M: ForwardDynamics + ?Sized>(
    model: &M,
    q: &mut JointVec,
    qd: &mut JointVec,
    tau: &JointVec,
    dt: f64,
    power: impl Fn(&JointVec, &JointVec) -> [f64; 2],
) -> [f64; 2] {
    rk4_step_fused(model.dof(), q, qd, dt, |qs, vs, a| {
        let p = power(qs, vs);
        model.accel(qs, vs, tau, a);
        p
    })
}

/// [`rk4_step_with_power`] for a model that returns the powers with its acceleration:
/// `accel_power(q, q̇, q̈) → [p₀, p₁]` at each stage (one evaluation of what both need).
pub fn rk4_step_fused(
    n: usize,
    q: &mut JointVec,
    qd: &mut JointVec,
    dt: f64,
    accel_power: impl Fn(&JointVec, &JointVec, &mut JointVec) -> [f64; 2],
) -> [f64; 2] {
    let mut a = [[0.0; MAX_DOF]; 4];
    let mut v = [[0.0; MAX_DOF]; 4];
    let mut p = [[0.0; 2]; 4];
    let mut qs = *q;
    let mut vs = *qd;
    for stage in 0..4 {
        if stage > 0 {
            let h = if stage == 3 { dt } else { 0.5 * dt };
            for i in 0..n {
                qs[i] = q[i] + h * v[stage - 1][i];
                vs[i] = qd[i] + h * a[stage - 1][i];
            }
        }
        v[stage] = vs;
        p[stage] = accel_power(&qs, &vs, &mut a[stage]);
    }
    for i in 0..n {
        q[i] += dt / 6.0 * (v[0][i] + 2.0 * v[1][i] + 2.0 * v[2][i] + v[3][i]);
        qd[i] += dt / 6.0 * (a[0][i] + 2.0 * a[1][i] + 2.0 * a[2][i] + a[3][i]);
    }
    let w = |k: usize| dt / 6.0 * (p[0][k] + 2.0 * p[1][k] + 2.0 * p[2][k] + p[3][k]);
    [w(0), w(1)]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{DoubleIntegrator, Manipulator};

    struct Free(DoubleIntegrator);
    impl ForwardDynamics for Free {
        fn dof(&self) -> usize {
            Manipulator::dof(&self.0)
        }
        fn accel(&self, q: &JointVec, qd: &JointVec, tau: &JointVec, qdd: &mut JointVec) {
            self.0.forward_dynamics(q, qd, tau, qdd).unwrap();
        }
    }

    /// A harmonic oscillator q̈ = −ω² q: RK4 must be 4th order.
    struct Oscillator(f64);
    impl ForwardDynamics for Oscillator {
        fn dof(&self) -> usize {
            1
        }
        fn accel(&self, q: &JointVec, _qd: &JointVec, _tau: &JointVec, qdd: &mut JointVec) {
            qdd[0] = -self.0 * self.0 * q[0];
        }
    }

    fn oscillator_error(dt: f64) -> f64 {
        let m = Oscillator(2.0);
        let (mut q, mut qd) = ([0.0; MAX_DOF], [0.0; MAX_DOF]);
        q[0] = 1.0;
        let steps = (1.0 / dt).round() as usize;
        for _ in 0..steps {
            rk4_step(&m, &mut q, &mut qd, &[0.0; MAX_DOF], dt);
        }
        (q[0] - (2.0f64).cos()).abs()
    }

    #[test]
    fn rk4_converges_at_fourth_order() {
        let ratio = oscillator_error(0.02) / oscillator_error(0.01);
        assert!((ratio - 16.0).abs() < 1.0, "error ratio {ratio}");
    }

    #[test]
    fn constant_torque_on_a_double_integrator_is_exact() {
        let m = Free(DoubleIntegrator::new(&[2.0]));
        let (mut q, mut qd) = ([0.0; MAX_DOF], [0.0; MAX_DOF]);
        let mut tau = [0.0; MAX_DOF];
        tau[0] = 4.0; // q̈ = 2
        for _ in 0..1000 {
            rk4_step(&m, &mut q, &mut qd, &tau, 1e-3);
        }
        assert!((q[0] - 1.0).abs() < 1e-12, "{}", q[0]);
        assert!((qd[0] - 2.0).abs() < 1e-12);
    }
}
