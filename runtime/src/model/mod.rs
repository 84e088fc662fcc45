//! Robot models: forward dynamics for the plant, and the integrator that advances them.

mod double_integrator;
mod integrate;

pub use double_integrator::DoubleIntegrator;
pub use integrate::{rk4_step, JointVec};

/// Forward dynamics `q̈ = f(q, q̇, τ)` of a mechanical system with `dof()` joints. Slices have
/// at least `dof()` entries; implementations must not allocate.
pub trait ForwardDynamics {
    /// Joints.
    fn dof(&self) -> usize;
    /// Joint accelerations for state (q, q̇) under torque τ, written to `qdd`.
    fn forward_dynamics(&self, q: &[f64], qd: &[f64], tau: &[f64], qdd: &mut [f64]);
}
