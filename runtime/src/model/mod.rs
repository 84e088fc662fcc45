//! Robot models: `M(q) q̈ + C(q, q̇) q̇ + g(q) = τ`, evaluated on fixed-capacity stack arrays with
//! no heap in the evaluation path, and the integrator that advances them.

pub mod build;
mod double_integrator;
mod integrate;
pub mod kinematics;
pub mod linalg;
pub mod physics;
mod puma560;
pub mod serial_chain;

pub use double_integrator::DoubleIntegrator;
pub use integrate::{rk4_step, rk4_step_with_power, ForwardDynamics};
pub use linalg::{JointMat, JointVec, LinalgError};
pub use puma560::{Puma560, Puma560Params, Uncertain, AKB_UNCERTAINTY};
pub use serial_chain::SerialChain;

use linalg::{mat_vec, solve_spd, ZERO_MAT, ZERO_VEC};

/// A rigid manipulator `M(q) q̈ + C(q, q̇) q̇ + g(q) = τ`. Vectors and matrices use their
/// leading `dof()` entries; implementations must not allocate.
pub trait Manipulator {
    /// Joints.
    fn dof(&self) -> usize;
    /// The mass matrix M(q) (symmetric positive definite).
    fn mass_matrix(&self, q: &JointVec, m: &mut JointMat);
    /// Coriolis/centrifugal matrix from the Christoffel symbols of M, so `Ṁ − 2C` is skew.
    fn coriolis_matrix(&self, q: &JointVec, qd: &JointVec, c: &mut JointMat);
    /// Gravity torque g(q) = ∂V/∂q (the torque that holds the arm still).
    fn gravity(&self, q: &JointVec, g: &mut JointVec);
    /// Potential energy V(q), J (zero reference arbitrary).
    fn potential_energy(&self, q: &JointVec) -> f64;

    /// C(q, q̇) q̇.
    fn coriolis_torque(&self, q: &JointVec, qd: &JointVec, out: &mut JointVec) {
        let mut c = ZERO_MAT;
        self.coriolis_matrix(q, qd, &mut c);
        mat_vec(self.dof(), &c, qd, out);
    }

    /// Bias forces n(q, q̇) = C q̇ + g.
    fn bias(&self, q: &JointVec, qd: &JointVec, n: &mut JointVec) {
        let mut g = ZERO_VEC;
        self.coriolis_torque(q, qd, n);
        self.gravity(q, &mut g);
        for i in 0..self.dof() {
            n[i] += g[i];
        }
    }

    /// Inverse dynamics τ = M q̈ + C q̇ + g.
    fn inverse_dynamics(&self, q: &JointVec, qd: &JointVec, qdd: &JointVec, tau: &mut JointVec) {
        let mut m = ZERO_MAT;
        let mut n = ZERO_VEC;
        self.mass_matrix(q, &mut m);
        self.bias(q, qd, &mut n);
        mat_vec(self.dof(), &m, qdd, tau);
        for i in 0..self.dof() {
            tau[i] += n[i];
        }
    }

    /// Forward dynamics q̈ = M⁻¹ (τ − C q̇ − g).
    fn forward_dynamics(
        &self,
        q: &JointVec,
        qd: &JointVec,
        tau: &JointVec,
        qdd: &mut JointVec,
    ) -> Result<(), LinalgError> {
        let mut m = ZERO_MAT;
        let mut n = ZERO_VEC;
        self.mass_matrix(q, &mut m);
        self.bias(q, qd, &mut n);
        for i in 0..self.dof() {
            qdd[i] = tau[i] - n[i];
        }
        solve_spd(self.dof(), &m, qdd)
    }

    /// Total mechanical energy ½ q̇ᵀ M q̇ + V.
    fn energy(&self, q: &JointVec, qd: &JointVec) -> f64 {
        let mut m = ZERO_MAT;
        let mut mq = ZERO_VEC;
        self.mass_matrix(q, &mut m);
        mat_vec(self.dof(), &m, qd, &mut mq);
        let ke: f64 = (0..self.dof()).map(|i| 0.5 * qd[i] * mq[i]).sum();
        ke + self.potential_energy(q)
    }
}

/// Every model a config can name, behind one type (no dynamic dispatch, no heap per call).
#[derive(Debug, Clone)]
pub enum AnyModel {
    /// Decoupled double integrators.
    DoubleIntegrator(DoubleIntegrator),
    /// Closed-form PUMA 560, joints 1–3.
    Puma560(Puma560),
    /// A serial chain from a D-H table.
    SerialChain(Box<SerialChain>),
}

macro_rules! dispatch {
    ($self:ident, $m:ident => $e:expr) => {
        match $self {
            AnyModel::DoubleIntegrator($m) => $e,
            AnyModel::Puma560($m) => $e,
            AnyModel::SerialChain($m) => $e,
        }
    };
}

impl Manipulator for AnyModel {
    fn dof(&self) -> usize {
        dispatch!(self, m => m.dof())
    }
    fn mass_matrix(&self, q: &JointVec, out: &mut JointMat) {
        dispatch!(self, m => m.mass_matrix(q, out))
    }
    fn coriolis_matrix(&self, q: &JointVec, qd: &JointVec, out: &mut JointMat) {
        dispatch!(self, m => m.coriolis_matrix(q, qd, out))
    }
    fn gravity(&self, q: &JointVec, out: &mut JointVec) {
        dispatch!(self, m => m.gravity(q, out))
    }
    fn potential_energy(&self, q: &JointVec) -> f64 {
        dispatch!(self, m => m.potential_energy(q))
    }
    fn coriolis_torque(&self, q: &JointVec, qd: &JointVec, out: &mut JointVec) {
        dispatch!(self, m => m.coriolis_torque(q, qd, out))
    }
    fn bias(&self, q: &JointVec, qd: &JointVec, out: &mut JointVec) {
        dispatch!(self, m => m.bias(q, qd, out))
    }
    fn inverse_dynamics(&self, q: &JointVec, qd: &JointVec, qdd: &JointVec, tau: &mut JointVec) {
        dispatch!(self, m => m.inverse_dynamics(q, qd, qdd, tau))
    }
}

#[cfg(test)]
mod properties;
