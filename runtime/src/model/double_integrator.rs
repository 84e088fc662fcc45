use super::linalg::{JointMat, JointVec};
use super::Manipulator;
use crate::dims::MAX_DOF;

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
}

impl Manipulator for DoubleIntegrator {
    fn dof(&self) -> usize {
        self.dof
    }
    fn mass_matrix(&self, _q: &JointVec, m: &mut JointMat) {
        for i in 0..self.dof {
            for j in 0..self.dof {
                m[i][j] = if i == j { self.inertia[i] } else { 0.0 };
            }
        }
    }
    fn coriolis_matrix(&self, _q: &JointVec, _qd: &JointVec, c: &mut JointMat) {
        for row in c.iter_mut().take(self.dof) {
            for x in row.iter_mut().take(self.dof) {
                *x = 0.0;
            }
        }
    }
    fn gravity(&self, _q: &JointVec, g: &mut JointVec) {
        for x in g.iter_mut().take(self.dof) {
            *x = 0.0;
        }
    }
    fn potential_energy(&self, _q: &JointVec) -> f64 {
        0.0
    }
}
