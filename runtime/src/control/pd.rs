use super::ReferencePoint;
use crate::model::linalg::{mat_vec, JointMat, JointVec, ZERO_MAT, ZERO_VEC};
use crate::model::{AnyModel, Manipulator};
use crate::wire::MAX_DOF;

/// Computed-torque PD with the reference acceleration as feedforward, through the nominal model:
/// `v = u + K_p (q_ref − q) + K_d (q̇_ref − q̇)`, `τ = M̂(q) v + n̂(q, q̇)`.
/// With an exact model the error obeys `ë + K_d ė + K_p e = 0` on every joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComputedTorquePd {
    dof: usize,
    kp: [f64; MAX_DOF],
    kd: [f64; MAX_DOF],
}

impl ComputedTorquePd {
    /// Gains per joint (equal lengths, at most [`MAX_DOF`]).
    pub fn new(kp: &[f64], kd: &[f64]) -> Self {
        let dof = kp.len().min(kd.len()).min(MAX_DOF);
        let mut s = ComputedTorquePd {
            dof,
            kp: [0.0; MAX_DOF],
            kd: [0.0; MAX_DOF],
        };
        s.kp[..dof].copy_from_slice(&kp[..dof]);
        s.kd[..dof].copy_from_slice(&kd[..dof]);
        s
    }

    /// Outer-loop acceleration v for state (q, q̇).
    pub fn acceleration(&self, r: &ReferencePoint, q: &JointVec, qd: &JointVec, v: &mut JointVec) {
        for i in 0..self.dof {
            v[i] = r.u[i] + self.kp[i] * (r.q[i] - q[i]) + self.kd[i] * (r.qd[i] - qd[i]);
        }
    }
}

/// Inverse dynamics with the nominal model: `τ = M̂(q) v + n̂(q, q̇)`.
pub fn inverse_dynamics_torque(
    model: &AnyModel,
    q: &JointVec,
    qd: &JointVec,
    v: &JointVec,
    tau: &mut JointVec,
) {
    let n = model.dof();
    let mut m: JointMat = ZERO_MAT;
    let mut bias = ZERO_VEC;
    model.mass_matrix(q, &mut m);
    model.bias(q, qd, &mut bias);
    mat_vec(n, &m, v, tau);
    for i in 0..n {
        tau[i] += bias[i];
    }
}
