use super::ReferencePoint;
use crate::wire::MAX_DOF;

/// PD on a reference with its acceleration as feedforward, through a nominal inertia:
/// `τ_i = m̂_i (u_i + k_p,i (q_ref,i − q_i) + k_d,i (q̇_ref,i − q̇_i))`.
/// On a double integrator with exact m̂ the error obeys `ë + k_d ė + k_p e = 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdFeedforward {
    dof: usize,
    kp: [f64; MAX_DOF],
    kd: [f64; MAX_DOF],
    inertia: [f64; MAX_DOF],
}

impl PdFeedforward {
    /// Gains and nominal inertia per joint (equal lengths, at most [`MAX_DOF`]).
    pub fn new(kp: &[f64], kd: &[f64], inertia: &[f64]) -> Self {
        let dof = kp.len().min(kd.len()).min(inertia.len()).min(MAX_DOF);
        let mut s = PdFeedforward {
            dof,
            kp: [0.0; MAX_DOF],
            kd: [0.0; MAX_DOF],
            inertia: [1.0; MAX_DOF],
        };
        s.kp[..dof].copy_from_slice(&kp[..dof]);
        s.kd[..dof].copy_from_slice(&kd[..dof]);
        s.inertia[..dof].copy_from_slice(&inertia[..dof]);
        s
    }

    /// Commanded acceleration v and torque τ for state (q, q̇).
    pub fn control(
        &self,
        r: &ReferencePoint,
        q: &[f64],
        qd: &[f64],
        v: &mut [f64],
        tau: &mut [f64],
    ) {
        for i in 0..self.dof {
            v[i] = r.u[i] + self.kp[i] * (r.q[i] - q[i]) + self.kd[i] * (r.qd[i] - qd[i]);
            tau[i] = self.inertia[i] * v[i];
        }
    }
}
