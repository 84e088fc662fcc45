//! The balancing design: the cart-pole linearised about upright at rest, sampled with a
//! zero-order hold at the fast loop's period, and the discrete LQ gain of that sampled pair
//! from the stabilising solution of its Riccati equation (structure-preserving doubling: it
//! converges quadratically where the plain iteration needs thousands of 1 ms steps).
//! Fixed-size matrices throughout; all of it runs once, at setup.

use super::model::CartPoleParams;
use nalgebra::{SMatrix, SVector};

/// The state `x = (x_cart, θ, ẋ_cart, θ̇)`.
pub type State = SVector<f64, 4>;
/// A 4 × 4 matrix.
pub type Mat4 = SMatrix<f64, 4, 4>;

/// Why the design failed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum DesignError {
    /// The sampling period is not positive.
    #[error("the sampling period must be > 0 s (got {0})")]
    Period(f64),
    /// A matrix the doubling inverts is singular (the weights leave a mode unobserved).
    #[error("the Riccati doubling met a singular matrix at iteration {0}")]
    Singular(usize),
    /// No convergence within the iteration bound.
    #[error(
        "the Riccati doubling did not converge in {iterations} iterations (change {change:e})"
    )]
    NoConvergence {
        /// Iterations run.
        iterations: usize,
        /// Last relative change of the solution.
        change: f64,
    },
}

/// The continuous linearisation about upright at rest: `ẋ = A x + b u`.
pub fn linearised(p: &CartPoleParams) -> (Mat4, State) {
    let (mt, ml) = (p.cart_mass + p.pole_mass, p.pole_mass * p.pole_com);
    let jp = p.pole_inertia + ml * p.pole_com;
    let det = mt * jp - ml * ml;
    let mut a = Mat4::zeros();
    a[(0, 2)] = 1.0;
    a[(1, 3)] = 1.0;
    // M₀ q̈ = −G q + B u with G = ∂g/∂q = [[0, 0], [0, −m g l]] at θ = 0.
    a[(2, 1)] = -ml * ml * p.gravity / det;
    a[(3, 1)] = mt * ml * p.gravity / det;
    let b = State::new(0.0, 0.0, jp / det, -ml / det);
    (a, b)
}

/// `e^X` by scaling and squaring with a Taylor series (X is small and well scaled here).
fn expm<const N: usize>(x: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
    let norm = x.abs().row_sum().max();
    let squarings = if norm > 0.5 {
        (norm / 0.5).log2().ceil() as i32
    } else {
        0
    };
    let scaled = x / 2f64.powi(squarings);
    let mut term = SMatrix::<f64, N, N>::identity();
    let mut sum = term;
    for k in 1..=18 {
        term = term * scaled / k as f64;
        sum += term;
    }
    for _ in 0..squarings {
        sum = sum * sum;
    }
    sum
}

/// The zero-order-hold sampling of `(a, b)` at period `t`: `(e^{A t}, ∫₀ᵗ e^{A s} ds b)`.
pub fn sampled(a: &Mat4, b: &State, t: f64) -> (Mat4, State) {
    let mut aug = SMatrix::<f64, 5, 5>::zeros();
    aug.fixed_view_mut::<4, 4>(0, 0).copy_from(&(a * t));
    aug.fixed_view_mut::<4, 1>(0, 4).copy_from(&(b * t));
    let e = expm(&aug);
    (
        e.fixed_view::<4, 4>(0, 0).into_owned(),
        e.fixed_view::<4, 1>(0, 4).into_owned(),
    )
}

/// The discrete LQ design: `u = −k (x − x_ref)`, and the cost-to-go `x̃ᵀ P x̃`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Balance {
    /// Sampled state matrix.
    pub a: Mat4,
    /// Sampled input vector.
    pub b: State,
    /// Stabilising solution of the discrete algebraic Riccati equation.
    pub p: Mat4,
    /// The gain (N per unit of state).
    pub k: State,
}

impl Balance {
    /// The design for parameters `p` at period `t` with weights `diag(q)` and `r`.
    pub fn design(p: &CartPoleParams, t: f64, q: [f64; 4], r: f64) -> Result<Balance, DesignError> {
        if !(t.is_finite() && t > 0.0) {
            return Err(DesignError::Period(t));
        }
        let (ac, bc) = linearised(p);
        let (a, b) = sampled(&ac, &bc, t);
        let p = dare(&a, &b, &Mat4::from_diagonal(&State::from(q)), r)?;
        let k = (p * b).transpose() * a / (r + (b.transpose() * p * b)[0]);
        Ok(Balance {
            a,
            b,
            p,
            k: k.transpose(),
        })
    }

    /// The input at state error `e = x − x_ref`.
    pub fn input(&self, e: &State) -> f64 {
        -self.k.dot(e)
    }

    /// The cost-to-go `eᵀ P e` of the linear loop at error `e`.
    pub fn cost_to_go(&self, e: &State) -> f64 {
        (e.transpose() * self.p * e)[0]
    }
}

/// The stabilising solution of `P = Q + AᵀPA − AᵀPb (r + bᵀPb)⁻¹ bᵀPA` by structure-preserving
/// doubling: `A_{k+1} = A_k W A_k`, `G_{k+1} = G_k + A_k W G_k A_kᵀ`,
/// `H_{k+1} = H_k + A_kᵀ H_k W A_k` with `W = (I + G_k H_k)⁻¹`, from `G₀ = b r⁻¹ bᵀ`, `H₀ = Q`;
/// `H_k → P`.
pub fn dare(a: &Mat4, b: &State, q: &Mat4, r: f64) -> Result<Mat4, DesignError> {
    let (mut ak, mut g, mut h) = (*a, b * b.transpose() / r, *q);
    const ITERATIONS: usize = 60;
    let mut change = f64::INFINITY;
    for i in 0..ITERATIONS {
        let w = (Mat4::identity() + g * h)
            .try_inverse()
            .ok_or(DesignError::Singular(i))?;
        let h_next = h + ak.transpose() * h * w * ak;
        let g_next = g + ak * w * g * ak.transpose();
        ak = ak * w * ak;
        change = (h_next - h).abs().max() / h_next.abs().max().max(f64::MIN_POSITIVE);
        h = (h_next + h_next.transpose()) / 2.0;
        g = (g_next + g_next.transpose()) / 2.0;
        if change < 1e-14 {
            return Ok(h);
        }
    }
    Err(DesignError::NoConvergence {
        iterations: ITERATIONS,
        change,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments::cart_pole::model::CartPole;
    use crate::model::linalg::{vec_from, ZERO_VEC};
    use crate::model::Manipulator;

    fn params() -> CartPoleParams {
        crate::experiments::cart_pole::model::example()
    }

    #[test]
    fn the_linearisation_is_the_models_jacobian_at_upright() {
        let p = params();
        let m = CartPole::new(p);
        let (a, b) = linearised(&p);
        let h = 1e-6;
        let qdd = |q: &[f64], u: f64| {
            let mut out = ZERO_VEC;
            m.forward_dynamics(&vec_from(q), &ZERO_VEC, &vec_from(&[u]), &mut out)
                .unwrap();
            [out[0], out[1]]
        };
        let (up, down) = (qdd(&[0.0, h], 0.0), qdd(&[0.0, -h], 0.0));
        for i in 0..2 {
            assert!((a[(2 + i, 1)] - (up[i] - down[i]) / (2.0 * h)).abs() < 1e-6);
        }
        let push = qdd(&[0.0, 0.0], 1.0);
        assert!((b[2] - push[0]).abs() < 1e-12 && (b[3] - push[1]).abs() < 1e-12);
    }

    #[test]
    fn the_sampled_pair_matches_a_fine_integration_of_the_linear_model() {
        let (a, b) = linearised(&params());
        let t = 0.02;
        let (ad, bd) = sampled(&a, &b, t);
        // RK4 of ẋ = A x + b u over one period, u held at 1, from x0.
        let mut x = State::new(0.1, -0.05, 0.3, 0.2);
        let x0 = x;
        let n = 2000;
        let f = |x: &State| a * x + b;
        for _ in 0..n {
            let dt = t / n as f64;
            let k1 = f(&x);
            let k2 = f(&(x + k1 * dt / 2.0));
            let k3 = f(&(x + k2 * dt / 2.0));
            let k4 = f(&(x + k3 * dt));
            x += (k1 + 2.0 * k2 + 2.0 * k3 + k4) * dt / 6.0;
        }
        assert!((ad * x0 + bd - x).abs().max() < 1e-12);
    }

    #[test]
    fn the_gain_solves_the_riccati_equation_and_stabilises_the_sampled_loop() {
        let q = [10.0, 100.0, 1.0, 1.0];
        let r = 0.1;
        let d = Balance::design(&params(), 0.001, q, r).unwrap();
        let qm = Mat4::from_diagonal(&State::from(q));
        let (a, b, p) = (d.a, d.b, d.p);
        let pb = p * b;
        let residual = qm + a.transpose() * p * a
            - a.transpose() * pb * pb.transpose() * a / (r + b.dot(&pb))
            - p;
        assert!(residual.abs().max() < 1e-8 * p.abs().max(), "{residual}");
        assert!((p - p.transpose()).abs().max() == 0.0);
        assert!(p.symmetric_eigenvalues().min() > 0.0);
        let closed = a - b * d.k.transpose();
        let radius = closed
            .complex_eigenvalues()
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max);
        assert!(radius < 1.0, "spectral radius {radius}");
        // The open loop is unstable (the pole falls): the gain is doing the work.
        let open = a
            .complex_eigenvalues()
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max);
        assert!(open > 1.0);
        // A pole leaning forward is caught by driving the cart forward under it.
        assert!(d.input(&State::new(0.0, 0.1, 0.0, 0.0)) > 0.0);
    }

    #[test]
    fn a_bad_period_is_an_error_naming_it() {
        let e = Balance::design(&params(), 0.0, [1.0; 4], 1.0).unwrap_err();
        assert_eq!(e, DesignError::Period(0.0));
    }
}
