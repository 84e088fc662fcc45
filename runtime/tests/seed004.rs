//! Seed 004's parallel manipulator, checked by its own means (the paper's numeric results
//! are withheld): the two forward methods against each other and against the inverse model
//! over a grid of poses, the paper's forward example, and the stiffness example's structure.

use cadence::model::parallel::{
    forward_all, forward_newton, jacobians, nearest, stiffness, Geometry, Material, Pose,
};
use nalgebra::{Matrix6, Vector6};

#[test]
fn inverse_then_forward_returns_every_pose_of_a_grid_and_both_methods_agree() {
    let g = Geometry::new(0.60, 0.40).unwrap();
    let mut poses = 0;
    let mut solutions = 0;
    for a in [-0.4, -0.15, 0.1, 0.35] {
        for l in [-0.5, -0.2, 0.15, 0.45] {
            for z in [1.0, 1.4, 1.8] {
                let pose = Pose {
                    alpha: a,
                    lambda: l,
                    zo: z,
                };
                let legs = g.inverse(&pose).unwrap();
                let found = forward_all(&g, legs).unwrap();
                let k = nearest(&found.solutions, &pose).unwrap();
                let s = found.solutions[k].pose;
                assert!(
                    (s.alpha - a).abs() < 1e-8
                        && (s.lambda - l).abs() < 1e-8
                        && (s.zo - z).abs() < 1e-8,
                    "{pose:?} came back as {s:?}"
                );
                for sol in &found.solutions {
                    assert!(sol.residual <= 1e-9 * 2.5, "{sol:?}");
                    let n = forward_newton(&g, legs, &sol.pose).unwrap();
                    let d = (n.pose.alpha - sol.pose.alpha).abs()
                        + (n.pose.lambda - sol.pose.lambda).abs()
                        + (n.pose.zo - sol.pose.zo).abs();
                    assert!(d < 1e-8, "Newton moved {sol:?} to {n:?}");
                    solutions += 1;
                }
                poses += 1;
            }
        }
    }
    assert_eq!(poses, 48);
    assert!(
        solutions >= 4 * poses,
        "{solutions} solutions over {poses} poses"
    );
}

#[test]
fn the_paper_s_forward_example_has_8_real_roots_and_12_poses_in_mirror_pairs() {
    let g = Geometry::new(0.60, 0.40).unwrap();
    let found = forward_all(&g, [1.65, 1.62, 1.63]).unwrap();
    assert_eq!(found.real_roots.len(), 8);
    assert_eq!(found.real_roots.len() + found.complex_roots.len(), 18);
    assert_eq!(found.solutions.len(), 12);
    let above: Vec<_> = found.solutions.iter().filter(|s| s.pose.zo > 0.0).collect();
    assert_eq!(above.len(), 6);
    for s in &above {
        assert!(found
            .solutions
            .iter()
            .any(|m| (m.pose.alpha + s.pose.alpha).abs() < 1e-9
                && (m.pose.zo + s.pose.zo).abs() < 1e-9
                && (m.pose.lambda - s.pose.lambda).abs() < 1e-12));
    }
    // the working mode nearest the upright home pose
    let k = nearest(
        &found.solutions,
        &Pose {
            alpha: 0.0,
            lambda: 0.0,
            zo: 1.6,
        },
    )
    .unwrap();
    let s = found.solutions[k].pose;
    assert!(
        s.alpha.abs() < 0.05 && s.lambda.abs() < 0.3 && (s.zo - 1.6).abs() < 0.01,
        "{s:?}"
    );
}

#[test]
fn the_stiffness_example_is_symmetric_positive_definite_and_the_constraints_carry_load() {
    let g = Geometry::new(1.2 / 3f64.sqrt(), 0.6 / 3f64.sqrt()).unwrap();
    let pose = Pose {
        alpha: (-18.62f64).to_radians(),
        lambda: 12.4f64.to_radians(),
        zo: 1.36,
    };
    let s = stiffness(&g, &pose, &Material::default()).unwrap();
    assert!((s.stiffness * s.compliance - Matrix6::identity()).norm() < 1e-8);
    let load = Vector6::new(5.0, 10.0, 10.0, 0.0, 0.0, 0.0);
    // the wrench intensities balance the load through J: Jᵀ λ + w = 0
    let lam = s.leg_wrenches(&load);
    assert!((jacobians(&g, &pose).unwrap().j.transpose() * lam + load).norm() < 1e-10);
    // a lateral load is carried by the constraint wrenches, not only by the actuators
    assert!(lam[3].abs() > 1e-3 || lam[4].abs() > 1e-3);
    // work: the load does positive work on the physical displacement
    assert!(load.dot(&s.displacement(&load)) > 0.0);
}
