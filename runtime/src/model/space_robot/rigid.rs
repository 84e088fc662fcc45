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

/// The rigid robot as a [`crate::model::Manipulator`]: M from [`mass_matrix`], C q̇ from its
/// derivatives by dual numbers (Ṁ q̇ along q̇, the gradient of q̇ᵀMq̇ one coordinate at a
/// time), no gravity, every coordinate actuated (F_x0, F_y0, τ1, τ2, τ3, eq. 34 with the
/// modes frozen).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidSpaceRobot {
    /// The parameters.
    pub params: SpaceRobotParams,
}

impl RigidSpaceRobot {
    fn q_of(q: &crate::model::JointVec) -> [f64; RIGID_DOF] {
        std::array::from_fn(|i| q[i])
    }
}

impl crate::model::Manipulator for RigidSpaceRobot {
    fn dof(&self) -> usize {
        RIGID_DOF
    }

    fn mass_matrix(&self, q: &crate::model::JointVec, m: &mut crate::model::JointMat) {
        let mm = mass_matrix(&self.params, &Self::q_of(q));
        *m = crate::model::linalg::ZERO_MAT;
        for i in 0..RIGID_DOF {
            m[i][..RIGID_DOF].copy_from_slice(&mm[i]);
        }
    }

    fn coriolis_matrix(
        &self,
        q: &crate::model::JointVec,
        qd: &crate::model::JointVec,
        c: &mut crate::model::JointMat,
    ) {
        use crate::ad::Jet;
        let q0 = Self::q_of(q);
        let mut dm = [[[0.0; RIGID_DOF]; RIGID_DOF]; RIGID_DOF];
        for (k, d) in dm.iter_mut().enumerate() {
            let qj: [Jet<2>; RIGID_DOF] = std::array::from_fn(|i| Jet {
                c: [q0[i], if i == k { 1.0 } else { 0.0 }],
            });
            let mj = mass_matrix(&self.params, &qj);
            for i in 0..RIGID_DOF {
                for j in 0..RIGID_DOF {
                    d[i][j] = mj[i][j].c[1];
                }
            }
        }
        *c = crate::model::linalg::ZERO_MAT;
        for i in 0..RIGID_DOF {
            for j in 0..RIGID_DOF {
                c[i][j] = (0..RIGID_DOF)
                    .map(|k| 0.5 * (dm[k][i][j] + dm[j][i][k] - dm[i][j][k]) * qd[k])
                    .sum();
            }
        }
    }

    fn gravity(&self, _q: &crate::model::JointVec, g: &mut crate::model::JointVec) {
        *g = [0.0; crate::dims::MAX_DOF];
    }

    fn potential_energy(&self, _q: &crate::model::JointVec) -> f64 {
        0.0
    }
}
