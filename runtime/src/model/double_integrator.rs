use super::ForwardDynamics;
use crate::wire::MAX_DOF;

/// n decoupled double integrators `m_i q̈_i = τ_i`: what inverse dynamics turns an ideal arm
/// into, and the smallest plant that exercises the whole runtime.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DoubleIntegrator {
    dof: usize,
    inertia: [f64; MAX_DOF],
}

impl DoubleIntegrator {
    /// A model with these per-joint inertias (all > 0, at most [`MAX_DOF`]).
    pub fn new(inertia: &[f64]) -> Self {
        let mut m = [1.0; MAX_DOF];
        let dof = inertia.len().min(MAX_DOF);
        m[..dof].copy_from_slice(&inertia[..dof]);
        DoubleIntegrator { dof, inertia: m }
    }

    /// Inertia of joint `i`.
    pub fn inertia(&self, i: usize) -> f64 {
        self.inertia[i]
    }

    /// Kinetic energy ½ Σ m_i q̇_i².
    pub fn kinetic_energy(&self, qd: &[f64]) -> f64 {
        (0..self.dof)
            .map(|i| 0.5 * self.inertia[i] * qd[i] * qd[i])
            .sum()
    }
}

impl ForwardDynamics for DoubleIntegrator {
    fn dof(&self) -> usize {
        self.dof
    }
    fn forward_dynamics(&self, _q: &[f64], _qd: &[f64], tau: &[f64], qdd: &mut [f64]) {
        for i in 0..self.dof {
            qdd[i] = tau[i] / self.inertia[i];
        }
    }
}
