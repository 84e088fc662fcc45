//! The robot regarded as rigid (the zero-order problem of the paper): q = [x0, y0, θ1, θ2, θ3],
//! the tip kinematics of eq. 57 and the mass matrix from the bodies' centres of mass, written
//! independently of the flexible model (which must reduce to it when its arms are stiff).

use super::SpaceRobotParams;
use crate::ad::Scalar;

/// Rigid coordinates.
pub const RIGID_DOF: usize = 5;

/// The payload tip (x, y) and the end effector's angle θ3 (eq. 57, with the shoulder L0 above
/// the platform's centre).
pub fn tip<S: Scalar>(p: &SpaceRobotParams, q: &[S; RIGID_DOF]) -> [S; 3] {
    let (s1, c1) = q[2].sin_cos();
    let (s2, c2) = q[3].sin_cos();
    let (s3, c3) = q[4].sin_cos();
    let [l1, l2] = p.arm_length;
    [
        q[0] + c1.scale(l1) + c2.scale(l2) + c3.scale(p.l3),
        q[1] + S::constant(p.l0) + s1.scale(l1) + s2.scale(l2) + s3.scale(p.l3),
        q[4],
    ]
}

/// The rigid mass matrix Σ m J_cᵀ J_c + I_c eᵀ e over the platform, the two arms (uniform bars)
/// and the end effector (m3, its centre at S3/m3, central inertia I3 − S3²/m3).
pub fn mass_matrix<S: Scalar>(
    p: &SpaceRobotParams,
    q: &[S; RIGID_DOF],
) -> [[S; RIGID_DOF]; RIGID_DOF] {
    let mut m = [[S::zero(); RIGID_DOF]; RIGID_DOF];
    let (s1, c1) = q[2].sin_cos();
    let (s2, c2) = q[3].sin_cos();
    let (s3, c3) = q[4].sin_cos();
    let [l1, l2] = p.arm_length;
    let dir = [(s1, c1), (s2, c2), (s3, c3)];
    // (mass, centre distance, central inertia) of arm 1, arm 2, end effector
    let bodies = [
        (p.arm_mass[0], l1 / 2.0, p.arm_mass[0] * l1 * l1 / 12.0),
        (p.arm_mass[1], l2 / 2.0, p.arm_mass[1] * l2 * l2 / 12.0),
        (p.m3, p.s3 / p.m3, p.i3 - p.s3 * p.s3 / p.m3),
    ];
    let lengths = [l1, l2];
    for i in 0..RIGID_DOF {
        for j in 0..RIGID_DOF {
            if i < 2 && i == j {
                m[i][j] = S::constant(p.m0);
            }
        }
    }
    for (b, &(mass, d, ic)) in bodies.iter().enumerate() {
        // J_c columns: x0, y0 → identity; θ_k (k < b) → L_k (−s_k, c_k); θ_b → d (−s_b, c_b)
        let mut jc = [[S::zero(); RIGID_DOF]; 2];
        jc[0][0] = S::constant(1.0);
        jc[1][1] = S::constant(1.0);
        for k in 0..=b {
            let len = if k < b { lengths[k] } else { d };
            let (s, c) = dir[k];
            jc[0][2 + k] = -s.scale(len);
            jc[1][2 + k] = c.scale(len);
        }
        for i in 0..RIGID_DOF {
            for j in 0..RIGID_DOF {
                m[i][j] = m[i][j] + (jc[0][i] * jc[0][j] + jc[1][i] * jc[1][j]).scale(mass);
            }
        }
        m[2 + b][2 + b] = m[2 + b][2 + b] + S::constant(ic);
    }
    m
}
