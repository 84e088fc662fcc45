//! Kinematics of serial chains: the tool's pose, the geometric Jacobian, manipulability, and the
//! closed-form inverse kinematics of a lift carrying a planar 3R arm (the seed-003 PRRR).

use super::linalg::JointVec;
use super::serial_chain::{JointKind, SerialChain};
use super::Manipulator;
use nalgebra::{Matrix3, Matrix6xX, Vector3};

/// Position and orientation of the tool in the base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolPose {
    /// Rotation, row-major.
    pub rotation: [[f64; 3]; 3],
    /// Position, m.
    pub position: [f64; 3],
}

/// Forward kinematics: the tool point (`tool` of the chain, in the last link's D-H frame) and
/// the orientation of that D-H frame (the last link's, locked links included), in the base.
pub fn tool_pose(chain: &SerialChain, q: &JointVec) -> ToolPose {
    let n = chain.dof();
    let (r, p) = chain.body_pose(q, n - 1);
    let t = chain.tool_in_last_body();
    let m = |r: &[[f64; 3]; 3]| {
        Matrix3::from_row_slice(&[
            r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2],
        ])
    };
    let rm = m(&r);
    let pos = Vector3::from(p) + rm * Vector3::from(t);
    let tool = rm * m(&chain.tool_rotation_in_last_body());
    ToolPose {
        rotation: [
            [tool[(0, 0)], tool[(0, 1)], tool[(0, 2)]],
            [tool[(1, 0)], tool[(1, 1)], tool[(1, 2)]],
            [tool[(2, 0)], tool[(2, 1)], tool[(2, 2)]],
        ],
        position: pos.into(),
    }
}

/// The 6 × n geometric Jacobian at the tool point: rows (linear; angular) velocity in the base
/// frame; a revolute column is `[z × (p_tool − o); z]`, a prismatic one `[z; 0]`.
pub fn geometric_jacobian(chain: &SerialChain, q: &JointVec) -> Matrix6xX<f64> {
    let n = chain.dof();
    let tool = Vector3::from(tool_pose(chain, q).position);
    let mut j = Matrix6xX::zeros(n);
    for i in 0..n {
        let (r, o) = chain.body_pose(q, i);
        let z = Vector3::new(r[0][2], r[1][2], r[2][2]);
        let o = Vector3::from(o);
        let (lin, ang) = match chain.joint_kind(i) {
            JointKind::Revolute => (z.cross(&(tool - o)), z),
            JointKind::Prismatic => (z, Vector3::zeros()),
        };
        for k in 0..3 {
            j[(k, i)] = lin[k];
            j[(k + 3, i)] = ang[k];
        }
    }
    j
}

/// Yoshikawa's manipulability `√det(J Jᵀ)` of the given rows of the Jacobian (e.g. x, y and
/// the yaw rate for a planar arm): zero at a singular configuration.
pub fn manipulability(j: &Matrix6xX<f64>, rows: &[usize]) -> f64 {
    let sub = nalgebra::DMatrix::from_fn(rows.len(), j.ncols(), |r, c| j[(rows[r], c)]);
    let jj = &sub * sub.transpose();
    jj.determinant().max(0.0).sqrt()
}

/// Kinematics of a chain at one configuration, as `cadence model` prints it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct KinematicsReport {
    /// The tool's 4×4 homogeneous transform in the base frame, row by row.
    pub tool_transform: [[f64; 4]; 4],
    /// The 6×n geometric Jacobian (linear; angular), row by row.
    pub jacobian: Vec<Vec<f64>>,
    /// √det(JᵀJ): zero at a singular configuration.
    pub manipulability: f64,
}

/// Forward kinematics, Jacobian and manipulability at `q`.
pub fn kinematics_report(chain: &SerialChain, q: &JointVec) -> KinematicsReport {
    let pose = tool_pose(chain, q);
    let mut t = [[0.0; 4]; 4];
    for r in 0..3 {
        t[r][..3].copy_from_slice(&pose.rotation[r]);
        t[r][3] = pose.position[r];
    }
    t[3][3] = 1.0;
    let j = geometric_jacobian(chain, q);
    let jtj = j.transpose() * &j;
    KinematicsReport {
        tool_transform: t,
        jacobian: (0..6)
            .map(|r| (0..j.ncols()).map(|c| j[(r, c)]).collect())
            .collect(),
        manipulability: jtj.determinant().max(0.0).sqrt(),
    }
}

impl LiftPlanar3rIk {
    /// The IK of a D-H table if it is a lift (prismatic, α = 0) carrying three revolute joints
    /// about parallel axes (α = 0), standard D-H; `None` otherwise.
    pub fn from_table(
        convention: super::serial_chain::DhConvention,
        links: &[super::serial_chain::LinkSpec],
    ) -> Option<Self> {
        use super::serial_chain::DhConvention;
        let moving: Vec<_> = links.iter().filter(|x| !x.locked).collect();
        let shape = convention == DhConvention::Standard
            && moving.len() == 4
            && moving[0].joint == JointKind::Prismatic
            && moving.iter().all(|x| x.alpha == 0.0)
            && moving[1..].iter().all(|x| x.joint == JointKind::Revolute)
            && moving[0].a == 0.0;
        shape.then(|| LiftPlanar3rIk {
            l: [moving[1].a, moving[2].a, moving[3].a],
        })
    }
}

/// A target the arm cannot reach.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum IkError {
    /// The wrist point lies outside the annulus the two inner links can reach.
    #[error("target ({x:.4}, {y:.4}) with tool angle {phi:.4} rad is out of reach: wrist at distance {distance:.4} m, reach [{min_reach:.4}, {max_reach:.4}] m")]
    Unreachable {
        /// Target x.
        x: f64,
        /// Target y.
        y: f64,
        /// Tool angle.
        phi: f64,
        /// Distance of the wrist point from the first revolute axis.
        distance: f64,
        /// Inner reach |l1 − l2|.
        min_reach: f64,
        /// Outer reach l1 + l2.
        max_reach: f64,
    },
    /// A coordinate is not finite.
    #[error("target coordinate {name} = {value} is not finite")]
    NotFinite {
        /// Which.
        name: &'static str,
        /// Value.
        value: f64,
    },
}

/// Elbow branch of the planar 3R solution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Elbow {
    /// θ2 ≥ 0.
    Up,
    /// θ2 ≤ 0.
    Down,
}

/// Inverse kinematics of a vertical lift (d1 = z) carrying a planar 3R arm with link lengths
/// l1, l2, l3 (the seed-003 PRRR): position plus tool angle φ = θ1 + θ2 + θ3, both elbow
/// branches, in closed form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiftPlanar3rIk {
    /// Link lengths, m.
    pub l: [f64; 3],
}

impl LiftPlanar3rIk {
    /// Joint values [d1, θ1, θ2, θ3] placing the tool at (x, y, z) with tool angle φ.
    pub fn solve(
        &self,
        x: f64,
        y: f64,
        z: f64,
        phi: f64,
        elbow: Elbow,
    ) -> Result<[f64; 4], IkError> {
        for (name, value) in [("x", x), ("y", y), ("z", z), ("phi", phi)] {
            if !value.is_finite() {
                return Err(IkError::NotFinite { name, value });
            }
        }
        let [l1, l2, l3] = self.l;
        let (wx, wy) = (x - l3 * phi.cos(), y - l3 * phi.sin());
        let r2 = wx * wx + wy * wy;
        let c2 = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
        if !(-1.0 - 1e-12..=1.0 + 1e-12).contains(&c2) {
            return Err(IkError::Unreachable {
                x,
                y,
                phi,
                distance: r2.sqrt(),
                min_reach: (l1 - l2).abs(),
                max_reach: l1 + l2,
            });
        }
        let c2 = c2.clamp(-1.0, 1.0);
        let s2 = match elbow {
            Elbow::Up => (1.0 - c2 * c2).sqrt(),
            Elbow::Down => -(1.0 - c2 * c2).sqrt(),
        };
        let t2 = s2.atan2(c2);
        let t1 = wy.atan2(wx) - (l2 * s2).atan2(l1 + l2 * c2);
        let t3 = phi - t1 - t2;
        let wrap = |a: f64| {
            (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
        };
        Ok([z, wrap(t1), t2, wrap(t3)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::linalg::vec_from;
    use crate::model::serial_chain::{DhConvention, LinkSpec};
    use crate::rng::SplitMix64;

    /// Seed 003's PRRR arm as `config/robots/prrr.toml` has it (standard D-H).
    fn prrr_table() -> Vec<LinkSpec> {
        let link = |joint, a: f64, mass: f64, izz: f64| LinkSpec {
            joint,
            a,
            alpha: 0.0,
            d: 0.0,
            theta: 0.0,
            mass,
            com: [-a / 2.0, 0.0, 0.0],
            inertia: [0.0, 0.0, izz, 0.0, 0.0, 0.0],
            armature: 0.0,
            locked: false,
        };
        vec![
            link(JointKind::Prismatic, 0.0, 1.0, 0.0),
            link(JointKind::Revolute, 0.8, 1.2, 0.256),
            link(JointKind::Revolute, 0.8, 1.0, 0.213),
            link(JointKind::Revolute, 0.5, 0.6, 0.05),
        ]
    }

    fn prrr() -> SerialChain {
        SerialChain::new(
            DhConvention::Standard,
            &prrr_table(),
            [0.0, 0.0, -9.81],
            [0.0; 3],
        )
        .unwrap()
    }

    #[test]
    fn the_lift_planar_3r_shape_is_recognised_and_others_are_not() {
        let ik = LiftPlanar3rIk::from_table(DhConvention::Standard, &prrr_table()).unwrap();
        assert_eq!(ik.l, [0.8, 0.8, 0.5]);
        assert!(LiftPlanar3rIk::from_table(DhConvention::Modified, &prrr_table()).is_none());
        let mut twisted = prrr_table();
        twisted[2].alpha = 0.3;
        assert!(LiftPlanar3rIk::from_table(DhConvention::Standard, &twisted).is_none());
    }

    #[test]
    fn forward_kinematics_matches_the_seed_closed_form() {
        let c = prrr();
        let mut rng = SplitMix64::new(1, 0);
        for _ in 0..100 {
            let q = [
                0.5 * rng.symmetric(),
                3.0 * rng.symmetric(),
                3.0 * rng.symmetric(),
                3.0 * rng.symmetric(),
            ];
            let p = tool_pose(&c, &vec_from(&q)).position;
            let (t1, t12, t123) = (q[1], q[1] + q[2], q[1] + q[2] + q[3]);
            let x = 0.8 * t1.cos() + 0.8 * t12.cos() + 0.5 * t123.cos();
            let y = 0.8 * t1.sin() + 0.8 * t12.sin() + 0.5 * t123.sin();
            assert!(
                (p[0] - x).abs() < 1e-12 && (p[1] - y).abs() < 1e-12 && (p[2] - q[0]).abs() < 1e-12,
                "{p:?} vs ({x}, {y}, {})",
                q[0]
            );
        }
    }

    #[test]
    fn fk_after_ik_returns_the_target_on_both_branches_to_1e_9() {
        let c = prrr();
        let ik = LiftPlanar3rIk { l: [0.8, 0.8, 0.5] };
        let mut rng = SplitMix64::new(2, 0);
        let mut tested = 0;
        while tested < 500 {
            // Targets from random configurations cover the workspace, including near-stretched.
            let q = [
                0.5 * rng.symmetric(),
                3.1 * rng.symmetric(),
                3.1 * rng.symmetric(),
                3.1 * rng.symmetric(),
            ];
            let pose = tool_pose(&c, &vec_from(&q)).position;
            let phi = q[1] + q[2] + q[3];
            for elbow in [Elbow::Up, Elbow::Down] {
                let sol = ik.solve(pose[0], pose[1], pose[2], phi, elbow).unwrap();
                let back = tool_pose(&c, &vec_from(&sol)).position;
                for k in 0..3 {
                    assert!(
                        (back[k] - pose[k]).abs() < 1e-9,
                        "{elbow:?}: {back:?} vs {pose:?}"
                    );
                }
                let dphi = (sol[1] + sol[2] + sol[3] - phi).rem_euclid(std::f64::consts::TAU);
                assert!(
                    dphi < 1e-9 || (std::f64::consts::TAU - dphi) < 1e-9,
                    "tool angle {dphi}"
                );
                assert!(if elbow == Elbow::Up {
                    sol[2] >= -1e-12
                } else {
                    sol[2] <= 1e-12
                });
            }
            tested += 1;
        }
    }

    #[test]
    fn an_unreachable_target_is_a_typed_error_naming_target_and_reach() {
        let ik = LiftPlanar3rIk { l: [0.8, 0.8, 0.5] };
        let e = ik.solve(3.0, 0.0, 0.2, 0.0, Elbow::Up).unwrap_err();
        match e {
            IkError::Unreachable {
                distance,
                max_reach,
                ..
            } => {
                assert!((distance - 2.5).abs() < 1e-12);
                assert_eq!(max_reach, 1.6);
            }
            _ => panic!("{e}"),
        }
        let msg = e.to_string();
        assert!(msg.contains("3.0000") && msg.contains("1.6000"), "{msg}");
        assert!(matches!(
            ik.solve(f64::NAN, 0.0, 0.0, 0.0, Elbow::Up),
            Err(IkError::NotFinite { name: "x", .. })
        ));
    }

    #[test]
    fn the_jacobian_matches_finite_differences_of_fk() {
        let c = prrr();
        let mut rng = SplitMix64::new(3, 0);
        for _ in 0..50 {
            let q = vec_from(&[
                0.5 * rng.symmetric(),
                3.0 * rng.symmetric(),
                3.0 * rng.symmetric(),
                3.0 * rng.symmetric(),
            ]);
            let j = geometric_jacobian(&c, &q);
            let h = 1e-6;
            for i in 0..4 {
                let (mut qp, mut qm) = (q, q);
                qp[i] += h;
                qm[i] -= h;
                let (pp, pm) = (tool_pose(&c, &qp), tool_pose(&c, &qm));
                for k in 0..3 {
                    let fd = (pp.position[k] - pm.position[k]) / (2.0 * h);
                    assert!(
                        (fd - j[(k, i)]).abs() < 1e-7,
                        "J[{k}][{i}] {} vs {fd}",
                        j[(k, i)]
                    );
                }
                // Angular rows: the yaw rate of every joint but the lift is 1 (parallel axes).
                let want = if i == 0 { 0.0 } else { 1.0 };
                assert!((j[(5, i)] - want).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn a_stretched_or_folded_elbow_is_singular() {
        let c = prrr();
        // Rows x, y and yaw rate of the planar part (the lift's column is separate).
        let w = |q: [f64; 4]| manipulability(&geometric_jacobian(&c, &vec_from(&q)), &[0, 1, 5]);
        assert!(
            w([0.0, 0.3, 0.0, 0.5]) < 1e-6,
            "stretched elbow: {}",
            w([0.0, 0.3, 0.0, 0.5])
        );
        assert!(
            w([0.0, 0.3, std::f64::consts::PI, 0.5]) < 1e-6,
            "folded elbow"
        );
        // Away from it: w = l1 l2 |sin θ2| for this arm (the tool angle row adds nothing).
        let w0 = w([0.0, 0.3, 1.0, 0.5]);
        assert!((w0 - 0.64 * 1.0f64.sin()).abs() < 1e-9, "{w0}");
    }
}
