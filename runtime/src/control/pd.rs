use super::ReferencePoint;
use crate::dims::MAX_DOF;
use crate::model::linalg::{mat_vec, JointMat, JointVec, ZERO_MAT, ZERO_VEC};
use crate::model::Manipulator;

/// Computed-torque PID with the reference acceleration as feedforward, through the nominal
/// model: `v = u + K_p e + K_d ė + K_i ∫e`, e = q_ref − q, `τ = M̂(q) v + n̂(q, q̇)`. With an
/// exact model the error obeys `ë + K_d ė + K_p e + K_i ∫e = 0` on every joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComputedTorquePd {
    dof: usize,
    kp: [f64; MAX_DOF],
    kd: [f64; MAX_DOF],
    ki: [f64; MAX_DOF],
    integral: [f64; MAX_DOF],
}

impl ComputedTorquePd {
    /// Gains per joint (kp and kd of equal length, at most [`MAX_DOF`]; ki may be empty).
    pub fn new(kp: &[f64], kd: &[f64], ki: &[f64]) -> Self {
        let dof = kp.len().min(kd.len()).min(MAX_DOF);
        let mut s = ComputedTorquePd {
            dof,
            kp: [0.0; MAX_DOF],
            kd: [0.0; MAX_DOF],
            ki: [0.0; MAX_DOF],
            integral: [0.0; MAX_DOF],
        };
        s.kp[..dof].copy_from_slice(&kp[..dof]);
        s.kd[..dof].copy_from_slice(&kd[..dof]);
        for (d, k) in s.ki.iter_mut().zip(ki.iter()).take(dof) {
            *d = *k;
        }
        s
    }

    /// Outer-loop acceleration v for state (q, q̇); `dt` advances the error integral (0: hold).
    pub fn acceleration(
        &mut self,
        r: &ReferencePoint,
        q: &JointVec,
        qd: &JointVec,
        dt: f64,
        v: &mut JointVec,
    ) {
        for i in 0..self.dof {
            let e = r.q[i] - q[i];
            self.integral[i] += e * dt;
            v[i] = r.u[i]
                + self.kp[i] * e
                + self.kd[i] * (r.qd[i] - qd[i])
                + self.ki[i] * self.integral[i];
        }
    }
}

/// Inverse dynamics with the nominal model: `τ = M̂(q) v + n̂(q, q̇)`.
pub fn inverse_dynamics_torque<M: Manipulator + ?Sized>(
    model: &M,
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
