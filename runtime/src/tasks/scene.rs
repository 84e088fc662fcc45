//! The robot as a 3D scene: the pose of every link frame and the tool at a configuration, from
//! the model's kinematics, for a viewer (the live view's `/tf` and `/scene`).
//!
//! A scene exists where the robot is a serial chain: a `serial_chain` model's own D-H table,
//! and for the closed-form `puma560_3dof` the PUMA 560 AKB table it abbreviates
//! (`config/robots/puma560-akb.toml`, built in: the same geometry, joints 1–3, wrist locked).
//! The other models (double integrators, the elastic-joint arm, the parallel legs, the space
//! robot) have none yet, and say why.

use crate::config::{ChainSection, Scenario};
use crate::model::linalg::{vec_from, JointVec};
use crate::model::serial_chain::SerialChain;
use crate::model::Manipulator;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion};

/// The PUMA 560 AKB chain, the geometry of `puma560_3dof`.
const PUMA560_AKB: &str = include_str!("../../../config/robots/puma560-akb.toml");

/// One frame of the scene: its pose in the base frame `world`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FramePose {
    /// Frame index: 1..=n for the links, n + 1 for the tool.
    pub index: usize,
    /// Origin, m.
    pub translation: [f64; 3],
    /// Orientation as a unit quaternion (x, y, z, w).
    pub rotation: [f64; 4],
}

/// A robot's scene: its chain.
#[derive(Debug, Clone)]
pub struct ArmScene {
    chain: SerialChain,
}

impl ArmScene {
    /// The scene of a scenario's robot, or why it has none.
    pub fn from_scenario(s: &Scenario) -> Result<ArmScene, String> {
        let section = match (&s.robot.chain, s.robot.model.as_str()) {
            (Some(c), _) => c.clone(),
            (None, "puma560_3dof") => {
                ChainSection::from_text(PUMA560_AKB, "robot.chain", "puma560-akb.toml (built in)")
                    .map_err(|e| e.to_string())?
            }
            (None, m) => return Err(format!("model {m} is not a serial chain: no 3D scene")),
        };
        if section.dof() != s.robot.dof {
            return Err(format!(
                "the chain has {} joints, the robot {}",
                section.dof(),
                s.robot.dof
            ));
        }
        let chain = super::builders::chain(&section, "robot").map_err(|e| e.to_string())?;
        Ok(ArmScene { chain })
    }

    /// Joints.
    pub fn dof(&self) -> usize {
        self.chain.dof()
    }

    /// The link frames 1..=n and the tool (n + 1) at `q` (the first `dof` entries used).
    pub fn frames(&self, q: &[f64]) -> Vec<FramePose> {
        let n = self.chain.dof();
        let q: JointVec = vec_from(&q[..n.min(q.len())]);
        let mut out = Vec::with_capacity(n + 1);
        for i in 0..n {
            let (r, p) = self.chain.body_pose(&q, i);
            out.push(FramePose {
                index: i + 1,
                translation: p,
                rotation: quaternion(&r),
            });
        }
        let tool = crate::model::kinematics::tool_pose(&self.chain, &q);
        out.push(FramePose {
            index: n + 1,
            translation: tool.position,
            rotation: quaternion(&tool.rotation),
        });
        out
    }
}

/// The unit quaternion (x, y, z, w) of a rotation given row-major.
fn quaternion(r: &[[f64; 3]; 3]) -> [f64; 4] {
    let m = Matrix3::from_row_slice(&[
        r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2],
    ]);
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m));
    [q.i, q.j, q.k, q.w]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario(file: &str) -> Scenario {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/");
        Scenario::load(&std::path::Path::new(path).join(file)).unwrap()
    }

    #[test]
    fn the_puma_scene_reaches_out_as_its_kinematics_says_and_rotations_round_trip() {
        let s = scenario("default.toml");
        let scene = ArmScene::from_scenario(&s).unwrap();
        assert_eq!(scene.dof(), 3);
        let q = [0.3, -0.4, 0.9];
        let f = scene.frames(&q);
        assert_eq!(f.len(), 4);
        // The tool frame is the chain's tool pose.
        let chain = super::super::builders::chain(
            &ChainSection::from_text(PUMA560_AKB, "robot.chain", "t").unwrap(),
            "robot",
        )
        .unwrap();
        let tool = crate::model::kinematics::tool_pose(&chain, &vec_from(&q));
        for k in 0..3 {
            assert!((f[3].translation[k] - tool.position[k]).abs() < 1e-12);
        }
        // Each quaternion is unit and gives back its rotation.
        for (i, fp) in f.iter().enumerate().take(3) {
            let (r, _) = chain.body_pose(&vec_from(&q), i);
            let [x, y, z, w] = fp.rotation;
            assert!((x * x + y * y + z * z + w * w - 1.0).abs() < 1e-12);
            let back = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z))
                .to_rotation_matrix();
            for a in 0..3 {
                for b in 0..3 {
                    assert!((back[(a, b)] - r[a][b]).abs() < 1e-12, "frame {}", i + 1);
                }
            }
        }
        // Joint 1 turns the arm about the vertical: the tool's height does not change.
        let g = scene.frames(&[1.2, -0.4, 0.9]);
        assert!((g[3].translation[2] - f[3].translation[2]).abs() < 1e-12);
    }

    #[test]
    fn a_model_that_is_not_a_chain_says_so() {
        let s = scenario("double-integrator.toml");
        let e = ArmScene::from_scenario(&s).unwrap_err();
        assert!(e.contains("not a serial chain"), "{e}");
        let prrr = scenario("prrr-pid.toml");
        assert_eq!(ArmScene::from_scenario(&prrr).unwrap().dof(), 4);
    }
}
