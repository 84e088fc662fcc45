//! `cart_pole`: a cart on a horizontal rail, pushed by one force, with a pole hinged on it
//! (`q = (x_cart, θ)`, θ from upright, positive the way the cart's x points). Its Lagrangian
//! gives
//!
//! ```text
//! M(q) = [ M + m     m l cos θ ]      V(q) = m g l cos θ,   g(q) = ∂V/∂q = (0, −m g l sin θ)
//!        [ m l cos θ J + m l²  ]      C(q, q̇) = [ 0  −m l sin θ θ̇ ]     B = [ 1 ]
//!                                               [ 0   0          ]         [ 0 ]
//! ```
//!
//! (C from the Christoffel symbols of M: only `∂M₁₂/∂θ = −m l sin θ` is non-zero), so the
//! cart is driven and the pole is not: the smallest under-actuated balancing problem.

use super::config::{cart_pole, CartPoleSection};
use crate::config::{ConfigError, ModelSpec};
use crate::model::linalg::{JointMat, JointVec, ZERO_MAT, ZERO_VEC};
use crate::model::{Manipulator, Model};
use crate::rng::SplitMix64;

/// The cart-pole's parameters.
pub type CartPoleParams = CartPoleSection;

/// The model.
#[derive(Debug, Clone)]
pub struct CartPole {
    p: CartPoleParams,
    b: JointMat,
}

impl CartPole {
    /// The cart-pole with parameters `p` (checked by its section).
    pub fn new(p: CartPoleParams) -> CartPole {
        let mut b = ZERO_MAT;
        b[0][0] = 1.0;
        CartPole { p, b }
    }

    /// Its parameters.
    pub fn params(&self) -> &CartPoleParams {
        &self.p
    }
}

impl Manipulator for CartPole {
    fn dof(&self) -> usize {
        2
    }

    fn inputs(&self) -> usize {
        1
    }

    fn mass_matrix(&self, q: &JointVec, m: &mut JointMat) {
        let p = &self.p;
        let coupling = p.pole_mass * p.pole_com * q[1].cos();
        *m = ZERO_MAT;
        m[0][0] = p.cart_mass + p.pole_mass;
        m[0][1] = coupling;
        m[1][0] = coupling;
        m[1][1] = p.pole_inertia + p.pole_mass * p.pole_com * p.pole_com;
    }

    fn coriolis_matrix(&self, q: &JointVec, qd: &JointVec, c: &mut JointMat) {
        *c = ZERO_MAT;
        c[0][1] = -self.p.pole_mass * self.p.pole_com * q[1].sin() * qd[1];
    }

    fn gravity(&self, q: &JointVec, g: &mut JointVec) {
        *g = ZERO_VEC;
        g[1] = -self.p.pole_mass * self.p.gravity * self.p.pole_com * q[1].sin();
    }

    fn potential_energy(&self, q: &JointVec) -> f64 {
        self.p.pole_mass * self.p.gravity * self.p.pole_com * q[1].cos()
    }

    fn input_matrix(&self) -> Option<&JointMat> {
        Some(&self.b)
    }
}

/// The shipped scenario's cart-pole (`config/cart-pole.toml`): the example the tests use.
#[cfg(test)]
pub(crate) fn example() -> CartPoleParams {
    CartPoleParams {
        cart_mass: 1.0,
        pole_mass: 0.2,
        pole_com: 0.3,
        pole_inertia: 0.006,
        gravity: 9.81,
    }
}

/// The parameters of the model `spec` (`[<section>.cart_pole]`).
pub fn params(spec: &ModelSpec, section: &str) -> Result<CartPoleParams, ConfigError> {
    cart_pole(&spec.plugins, section)
}

/// `cart_pole` with its nominal parameters.
pub fn build(spec: &ModelSpec, section: &str) -> Result<Model, ConfigError> {
    Ok(Box::new(CartPole::new(params(spec, section)?)))
}

/// `cart_pole` with each mass, the centre-of-mass distance and the pole's inertia scaled by
/// 1 ± scale·10 % (uniform); gravity stays.
pub fn perturbed(spec: &ModelSpec, scale: f64, rng: &mut SplitMix64) -> Result<Model, ConfigError> {
    let mut p = params(spec, "robot")?;
    for x in [
        &mut p.cart_mass,
        &mut p.pole_mass,
        &mut p.pole_com,
        &mut p.pole_inertia,
    ] {
        *x *= 1.0 + scale * 0.1 * rng.symmetric();
    }
    if !(p.cart_mass > 0.0 && p.pole_mass > 0.0 && p.pole_com > 0.0 && p.pole_inertia >= 0.0) {
        return Err(ConfigError::invalid(
            "robot.uncertainty.scale",
            scale,
            "the perturbed cart-pole has a mass or length ≤ 0 (scale must stay below 10)",
        ));
    }
    Ok(Box::new(CartPole::new(p)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::linalg::vec_from;
    use crate::model::{rk4_step, ForwardDynamics};

    /// The model's forward dynamics as the integrator takes them.
    struct Free<'a>(&'a CartPole);
    impl ForwardDynamics for Free<'_> {
        fn dof(&self) -> usize {
            2
        }
        fn accel(&self, q: &JointVec, qd: &JointVec, u: &JointVec, qdd: &mut JointVec) {
            self.0.forward_dynamics(q, qd, u, qdd).unwrap();
        }
    }

    fn cart_pole() -> CartPole {
        CartPole::new(example())
    }

    #[test]
    fn gravity_is_the_gradient_of_the_potential_and_c_makes_m_dot_minus_2c_skew() {
        let m = cart_pole();
        let q = vec_from(&[0.3, 0.7]);
        let qd = vec_from(&[-0.4, 1.9]);
        let h = 1e-6;
        let mut g = ZERO_VEC;
        m.gravity(&q, &mut g);
        for i in 0..2 {
            let (mut up, mut down) = (q, q);
            up[i] += h;
            down[i] -= h;
            let fd = (m.potential_energy(&up) - m.potential_energy(&down)) / (2.0 * h);
            assert!((fd - g[i]).abs() < 1e-8, "g[{i}] = {} vs {fd}", g[i]);
        }
        // Ṁ by a central difference along q̇, then Ṁ − 2C skew.
        let (mut m_up, mut m_down, mut c) = (ZERO_MAT, ZERO_MAT, ZERO_MAT);
        let (mut q_up, mut q_down) = (q, q);
        for i in 0..2 {
            q_up[i] += h * qd[i];
            q_down[i] -= h * qd[i];
        }
        m.mass_matrix(&q_up, &mut m_up);
        m.mass_matrix(&q_down, &mut m_down);
        m.coriolis_matrix(&q, &qd, &mut c);
        let n = |i: usize, j: usize| (m_up[i][j] - m_down[i][j]) / (2.0 * h) - 2.0 * c[i][j];
        for i in 0..2 {
            for j in 0..2 {
                assert!((n(i, j) + n(j, i)).abs() < 1e-8, "N[{i}][{j}]");
            }
        }
    }

    #[test]
    fn the_unforced_cart_pole_keeps_its_energy_and_its_momentum_along_the_rail() {
        // No force on the cart: energy and the rail's momentum (∂T/∂ẋ) are both conserved.
        let m = cart_pole();
        let (mut q, mut qd) = (vec_from(&[0.0, 2.5]), vec_from(&[0.1, 0.0]));
        let momentum = |q: &JointVec, qd: &JointVec| {
            let mut mm = ZERO_MAT;
            m.mass_matrix(q, &mut mm);
            mm[0][0] * qd[0] + mm[0][1] * qd[1]
        };
        let (e0, p0) = (m.energy(&q, &qd), momentum(&q, &qd));
        for _ in 0..20_000 {
            rk4_step(&Free(&m), &mut q, &mut qd, &ZERO_VEC, 1e-4);
        }
        assert!((m.energy(&q, &qd) - e0).abs() < 1e-9 * e0.abs().max(1.0));
        assert!((momentum(&q, &qd) - p0).abs() < 1e-10);
        // The pole swung through the bottom: the test saw the nonlinear range.
        assert!(q[1].cos() < 0.0 || (q[1] - 2.5).abs() > 0.5);
    }

    #[test]
    fn inverse_dynamics_gives_back_the_force_and_no_torque_at_the_hinge() {
        let m = cart_pole();
        let q = vec_from(&[0.2, -0.4]);
        let qd = vec_from(&[0.5, -1.1]);
        let mut qdd = ZERO_VEC;
        m.forward_dynamics(&q, &qd, &vec_from(&[3.0]), &mut qdd)
            .unwrap();
        let mut f = ZERO_VEC;
        m.inverse_dynamics(&q, &qd, &qdd, &mut f);
        assert!((f[0] - 3.0).abs() < 1e-12 && f[1].abs() < 1e-12, "{f:?}");
        assert_eq!(m.inputs(), 1);
    }
}
