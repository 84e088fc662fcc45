//! Seed 001's rigid maneuver: the redundancy of the rigid robot (5 coordinates, 3 task
//! variables) resolved by the global optimisation of eq. 6–11, minimising ∫ q̇ᵀq̇ dt with the
//! payload tip on its path. Euler's equation gives `q̈ = J†(q)(r̈ − J̇ q̇)` (eq. 11, 40) with
//! q(0) given and the natural boundary condition `q̇(t_f) = J†(q(t_f)) ṙ(t_f)` (eq. 41): a
//! two-point boundary-value problem in the unknown initial velocity w = q̇(0), solved by
//! shooting, F(w) = q̇(t_f; w) − J†ṙ(t_f) = 0 (eq. 44a), with the continuation of eq. 43,
//! Γ(α, w) = α F(w) + (1 − α)(w − a) (eq. 44b), followed from α = 0 to 1 by Newton's method
//! with step control. Offline: it allocates its trajectory.

use crate::model::space_robot::rigid::{tip, RIGID_DOF};
use crate::model::space_robot::SpaceRobotParams;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use thiserror::Error;

type Q = SVector<f64, RIGID_DOF>;
type Jac = SMatrix<f64, 3, RIGID_DOF>;
/// A sample of the shooting: t, q, q̇, q̈.
type Sample = (f64, Q, Q, Q);
/// The end state of a shooting and its samples.
type Shot = (Q, Q, Vec<Sample>);

/// The tip's task of eq. 58: x = 7.5 cos(0.2πt) + 7.5, y = −7.5 cos(0.2πt) + 7.5,
/// φ = cos θ3 = √2/2 − 0.2√2 t, t ∈ [0, 5] s: from [15 m, 0] at 45° to [0, 15 m] at 135°.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DockingPath;

impl DockingPath {
    /// Duration, s.
    pub const DURATION: f64 = 5.0;

    /// r, ṙ, r̈ at t (the tip's x, y and φ = cos θ3).
    pub fn sample(&self, t: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let w = 0.2 * std::f64::consts::PI;
        let (s, c) = (w * t).sin_cos();
        let r2 = std::f64::consts::SQRT_2;
        (
            Vector3::new(7.5 * c + 7.5, -7.5 * c + 7.5, r2 / 2.0 - 0.2 * r2 * t),
            Vector3::new(-7.5 * w * s, 7.5 * w * s, -0.2 * r2),
            Vector3::new(-7.5 * w * w * c, 7.5 * w * w * c, 0.0),
        )
    }
}

/// The task map f(q) = [x, y, cos θ3] of eq. 57.
pub fn task(p: &SpaceRobotParams, q: &Q) -> Vector3<f64> {
    let t = tip(p, &[q[0], q[1], q[2], q[3], q[4]]);
    Vector3::new(t[0], t[1], t[2].cos())
}

/// J (eq. 59) and J̇ q̇.
pub fn jacobian(p: &SpaceRobotParams, q: &Q, qd: &Q) -> (Jac, Vector3<f64>) {
    let [l1, l2] = p.arm_length;
    let l3 = p.l3;
    let (s1, c1) = q[2].sin_cos();
    let (s2, c2) = q[3].sin_cos();
    let (s3, c3) = q[4].sin_cos();
    let j = Jac::from_row_slice(&[
        1.0,
        0.0,
        -l1 * s1,
        -l2 * s2,
        -l3 * s3, //
        0.0,
        1.0,
        l1 * c1,
        l2 * c2,
        l3 * c3, //
        0.0,
        0.0,
        0.0,
        0.0,
        -s3,
    ]);
    let (w1, w2, w3) = (qd[2], qd[3], qd[4]);
    let jdot_qd = Vector3::new(
        -l1 * c1 * w1 * w1 - l2 * c2 * w2 * w2 - l3 * c3 * w3 * w3,
        -l1 * s1 * w1 * w1 - l2 * s2 * w2 * w2 - l3 * s3 * w3 * w3,
        -c3 * w3 * w3,
    );
    (j, jdot_qd)
}

/// J† = Jᵀ (J Jᵀ)⁻¹ (eq. 5), or `None` at a singular configuration.
pub fn pseudo_inverse(j: &Jac) -> Option<SMatrix<f64, RIGID_DOF, 3>> {
    let jjt: Matrix3<f64> = j * j.transpose();
    jjt.try_inverse().map(|inv| j.transpose() * inv)
}

/// How the maneuver is planned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ManeuverSettings {
    /// RK4 step of the shooting integration, s.
    pub step_s: f64,
    /// The continuation's first step in α.
    pub first_step: f64,
    /// Newton's tolerance on |Γ|.
    pub tolerance: f64,
    /// Newton iterations per continuation step before the step is halved.
    pub max_newton: usize,
}

impl Default for ManeuverSettings {
    fn default() -> Self {
        ManeuverSettings {
            step_s: 1e-3,
            first_step: 0.1,
            tolerance: 1e-10,
            max_newton: 12,
        }
    }
}

/// Why no maneuver.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ManeuverError {
    /// The start configuration does not put the tip at the path's start.
    #[error("the initial configuration puts the tip at {found:?}, the path starts at {want:?} (x, y, cos θ3)")]
    StartOffPath {
        /// f(q0).
        found: [f64; 3],
        /// r(0).
        want: [f64; 3],
    },
    /// J lost rank along the shooting.
    #[error("J J^T is singular at t = {t:.3} s (q = {q:?}): the arm is stretched or folded")]
    Singular {
        /// When.
        t: f64,
        /// Where.
        q: [f64; 5],
    },
    /// The continuation could not reach α = 1.
    #[error("the continuation stalled at alpha = {alpha:.4} (step {step:e}, |Γ| = {residual:e})")]
    Stalled {
        /// α reached.
        alpha: f64,
        /// The last step tried.
        step: f64,
        /// The residual there.
        residual: f64,
    },
}

/// A planned rigid maneuver.
#[derive(Debug, Clone)]
pub struct Maneuver {
    /// Sample times, s (every `step_s`).
    pub t: Vec<f64>,
    /// q(t).
    pub q: Vec<[f64; RIGID_DOF]>,
    /// q̇(t).
    pub qd: Vec<[f64; RIGID_DOF]>,
    /// q̈(t).
    pub qdd: Vec<[f64; RIGID_DOF]>,
    /// The initial velocity found.
    pub initial_velocity: [f64; RIGID_DOF],
    /// |F(w)| = |q̇(t_f) − J† ṙ(t_f)| at the solution.
    pub boundary_residual: f64,
    /// max_t |f(q(t)) − r(t)| along the trajectory.
    pub path_error: f64,
    /// ∫ q̇ᵀq̇ dt (eq. 6 with the constraint met).
    pub cost: f64,
    /// Continuation steps taken (accepted).
    pub continuation_steps: usize,
    /// Newton iterations in all.
    pub newton_iterations: usize,
}

fn accel(p: &SpaceRobotParams, path: &DockingPath, t: f64, q: &Q, qd: &Q) -> Option<Q> {
    let (_, _, rdd) = path.sample(t);
    let (j, jdq) = jacobian(p, q, qd);
    let jp = pseudo_inverse(&j)?;
    Some(jp * (rdd - jdq))
}

/// Integrates eq. 40 from (q0, w) over the path with RK4; the samples if `keep`.
fn shoot(p: &SpaceRobotParams, q0: &Q, w: &Q, h: f64, keep: bool) -> Result<Shot, ManeuverError> {
    let path = DockingPath;
    let n = (DockingPath::DURATION / h).round() as usize;
    let (mut q, mut v) = (*q0, *w);
    let mut out = Vec::with_capacity(if keep { n + 1 } else { 0 });
    let sing = |t: f64, q: &Q| ManeuverError::Singular {
        t,
        q: [q[0], q[1], q[2], q[3], q[4]],
    };
    for k in 0..n {
        let t = k as f64 * h;
        let a1 = accel(p, &path, t, &q, &v).ok_or_else(|| sing(t, &q))?;
        if keep {
            out.push((t, q, v, a1));
        }
        let (q2, v2) = (q + v * (h / 2.0), v + a1 * (h / 2.0));
        let a2 = accel(p, &path, t + h / 2.0, &q2, &v2).ok_or_else(|| sing(t, &q2))?;
        let (q3, v3) = (q + v2 * (h / 2.0), v + a2 * (h / 2.0));
        let a3 = accel(p, &path, t + h / 2.0, &q3, &v3).ok_or_else(|| sing(t, &q3))?;
        let (q4, v4) = (q + v3 * h, v + a3 * h);
        let a4 = accel(p, &path, t + h, &q4, &v4).ok_or_else(|| sing(t, &q4))?;
        q += (v + v2 * 2.0 + v3 * 2.0 + v4) * (h / 6.0);
        v += (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (h / 6.0);
    }
    if keep {
        let tf = n as f64 * h;
        let a = accel(p, &path, tf, &q, &v).ok_or_else(|| sing(tf, &q))?;
        out.push((tf, q, v, a));
    }
    Ok((q, v, out))
}

/// F(w) of eq. 44a.
fn boundary(p: &SpaceRobotParams, q0: &Q, w: &Q, h: f64) -> Result<Q, ManeuverError> {
    let (q, v, _) = shoot(p, q0, w, h, false)?;
    let (_, rd, _) = DockingPath.sample(DockingPath::DURATION);
    let (j, _) = jacobian(p, &q, &v);
    let jp = pseudo_inverse(&j).ok_or(ManeuverError::Singular {
        t: DockingPath::DURATION,
        q: [q[0], q[1], q[2], q[3], q[4]],
    })?;
    Ok(v - jp * rd)
}

/// Plans the rigid maneuver from configuration `q0` ([x0, y0, θ1, θ2, θ3]).
///
/// ```no_run
/// use cadence::control::redundancy::{plan, ManeuverSettings};
/// use cadence::model::space_robot::SpaceRobotParams;
/// let q0 = [-6.4142, -3.9142, 0.0, 0.0, std::f64::consts::FRAC_PI_4]; // case 1
/// let m = plan(&SpaceRobotParams::default(), q0, &ManeuverSettings::default()).unwrap();
/// assert!(m.boundary_residual < 1e-8 && m.path_error < 1e-6);
/// ```
pub fn plan(
    p: &SpaceRobotParams,
    q0: [f64; RIGID_DOF],
    s: &ManeuverSettings,
) -> Result<Maneuver, ManeuverError> {
    let q0 = Q::from(q0);
    let (r0, _, _) = DockingPath.sample(0.0);
    let f0 = task(p, &q0);
    if (f0 - r0).norm() > 1e-3 {
        return Err(ManeuverError::StartOffPath {
            found: [f0[0], f0[1], f0[2]],
            want: [r0[0], r0[1], r0[2]],
        });
    }
    let h = s.step_s;
    // a: the minimum-norm initial velocity J†ṙ(0), the homotopy's easy end.
    let (_, rd0, _) = DockingPath.sample(0.0);
    let (j0, _) = jacobian(p, &q0, &Q::zeros());
    let a = pseudo_inverse(&j0).ok_or(ManeuverError::Singular {
        t: 0.0,
        q: [q0[0], q0[1], q0[2], q0[3], q0[4]],
    })? * rd0;
    let gamma = |alpha: f64, w: &Q| -> Result<Q, ManeuverError> {
        Ok(boundary(p, &q0, w, h)? * alpha + (w - a) * (1.0 - alpha))
    };
    let mut w = a;
    let mut alpha = 0.0;
    let mut step = s.first_step;
    let (mut steps, mut iterations) = (0usize, 0usize);
    while alpha < 1.0 {
        let target = (alpha + step).min(1.0);
        // Newton on Γ(target, ·) from the last solution, the Jacobian by central differences.
        let mut trial = w;
        let mut converged = false;
        let mut residual = f64::INFINITY;
        for _ in 0..s.max_newton {
            iterations += 1;
            let g = match gamma(target, &trial) {
                Ok(g) => g,
                Err(_) => break,
            };
            residual = g.norm();
            if residual < s.tolerance {
                converged = true;
                break;
            }
            let mut jac = SMatrix::<f64, RIGID_DOF, RIGID_DOF>::zeros();
            let mut ok = true;
            for k in 0..RIGID_DOF {
                let mut e = Q::zeros();
                e[k] = 1e-6;
                match (gamma(target, &(trial + e)), gamma(target, &(trial - e))) {
                    (Ok(gp), Ok(gm)) => jac.set_column(k, &((gp - gm) / 2e-6)),
                    _ => ok = false,
                }
            }
            let Some(dw) = ok.then(|| jac.lu().solve(&g)).flatten() else {
                break;
            };
            trial -= dw;
        }
        if converged {
            w = trial;
            alpha = target;
            steps += 1;
            step = (step * 1.5).min(1.0);
        } else {
            step *= 0.5;
            if step < 1e-4 {
                return Err(ManeuverError::Stalled {
                    alpha,
                    step,
                    residual,
                });
            }
        }
    }
    let (_, _, samples) = shoot(p, &q0, &w, h, true)?;
    let boundary_residual = boundary(p, &q0, &w, h)?.norm();
    let mut path_error = 0.0f64;
    let mut cost = 0.0;
    for (k, (t, q, v, _)) in samples.iter().enumerate() {
        let (r, _, _) = DockingPath.sample(*t);
        path_error = path_error.max((task(p, q) - r).norm());
        // trapezoidal rule for ∫ q̇ᵀq̇
        let wgt = if k == 0 || k + 1 == samples.len() {
            0.5
        } else {
            1.0
        };
        cost += wgt * h * v.norm_squared();
    }
    let arr = |x: &Q| [x[0], x[1], x[2], x[3], x[4]];
    Ok(Maneuver {
        t: samples.iter().map(|s| s.0).collect(),
        q: samples.iter().map(|s| arr(&s.1)).collect(),
        qd: samples.iter().map(|s| arr(&s.2)).collect(),
        qdd: samples.iter().map(|s| arr(&s.3)).collect(),
        initial_velocity: arr(&w),
        boundary_residual,
        path_error,
        cost,
        continuation_steps: steps,
        newton_iterations: iterations,
    })
}

/// Section VII.A's initial configurations, case 1 (θ1 = θ2 = 0, θ3 = π/4) and case 2 (θ1 = 0,
/// θ2 = θ3 = π/4), with x0, y0 the exact values that put the tip at [15 m, 0] (the paper prints
/// them rounded to 1e-4 m: −6.4142, −3.9142 and −3.4853, −10.9853).
pub fn initial_configuration(case: usize) -> Option<[f64; RIGID_DOF]> {
    let quarter = std::f64::consts::FRAC_PI_4;
    let p = SpaceRobotParams::default();
    let angles = match case {
        1 => [0.0, 0.0, quarter],
        2 => [0.0, quarter, quarter],
        _ => return None,
    };
    let [l1, l2] = p.arm_length;
    let x = l1 * angles[0].cos() + l2 * angles[1].cos() + p.l3 * angles[2].cos();
    let y = p.l0 + l1 * angles[0].sin() + l2 * angles[1].sin() + p.l3 * angles[2].sin();
    Some([15.0 - x, -y, angles[0], angles[1], angles[2]])
}

/// The paper's printed initial configurations (rounded to 1e-4 m).
pub const PRINTED: [[f64; RIGID_DOF]; 2] = [
    [-6.4142, -3.9142, 0.0, 0.0, std::f64::consts::FRAC_PI_4],
    [
        -3.4853,
        -10.9853,
        0.0,
        std::f64::consts::FRAC_PI_4,
        std::f64::consts::FRAC_PI_4,
    ],
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_cases_start_at_the_tip_pose_of_the_path() {
        let p = SpaceRobotParams::default();
        for case in [1, 2] {
            // as printed: within the printing's 1e-4 m
            let t = tip(&p, &PRINTED[case - 1]);
            assert!(
                (t[0] - 15.0).abs() < 1e-4 && t[1].abs() < 1e-4,
                "case {case}: {t:?}"
            );
            assert!((t[2] - std::f64::consts::FRAC_PI_4).abs() < 1e-15);
            // ours: exactly, and within 1e-4 m of the printed values
            let q = initial_configuration(case).unwrap();
            let t = tip(&p, &q);
            assert!(
                (t[0] - 15.0).abs() < 1e-12 && t[1].abs() < 1e-12,
                "case {case}: {t:?}"
            );
            assert!(
                (q[0] - PRINTED[case - 1][0]).abs() < 1e-4
                    && (q[1] - PRINTED[case - 1][1]).abs() < 1e-4
            );
        }
    }

    #[test]
    fn the_jacobian_and_its_rate_match_finite_differences() {
        let p = SpaceRobotParams::default();
        let q = Q::from([0.3, -0.2, 0.4, 0.9, 1.1]);
        let v = Q::from([0.1, 0.2, -0.3, 0.4, 0.5]);
        let (j, jdq) = jacobian(&p, &q, &v);
        let h = 1e-6;
        let fd = (task(&p, &(q + v * h)) - task(&p, &(q - v * h))) / (2.0 * h);
        assert!((j * v - fd).norm() < 1e-8);
        let (jp, _) = jacobian(&p, &(q + v * h), &v);
        let (jm, _) = jacobian(&p, &(q - v * h), &v);
        assert!(((jp - jm) / (2.0 * h) * v - jdq).norm() < 1e-7);
    }

    #[test]
    fn case_1_plans_onto_the_path_and_is_stationary_in_the_null_space() {
        let p = SpaceRobotParams::default();
        let s = ManeuverSettings {
            step_s: 2e-3,
            ..ManeuverSettings::default()
        };
        let m = plan(&p, initial_configuration(1).unwrap(), &s).unwrap();
        assert!(m.boundary_residual < 1e-8, "{}", m.boundary_residual);
        assert!(m.path_error < 1e-6, "{}", m.path_error);
        // the optimum: moving w inside J's null space (the tip's path kept) raises the cost
        // only at second order; both sides are higher.
        let q0 = Q::from(initial_configuration(1).unwrap());
        let (j0, _) = jacobian(&p, &q0, &Q::zeros());
        let cost_of = |w: &Q| {
            let (_, _, samples) = shoot(&p, &q0, w, s.step_s, true).unwrap();
            samples
                .iter()
                .enumerate()
                .map(|(k, x)| {
                    let wgt = if k == 0 || k + 1 == samples.len() {
                        0.5
                    } else {
                        1.0
                    };
                    wgt * s.step_s * x.2.norm_squared()
                })
                .sum::<f64>()
        };
        let w = Q::from(m.initial_velocity);
        let base = cost_of(&w);
        // a null-space direction of J(q0): (I − J†J) applied to a coordinate vector
        let jp = pseudo_inverse(&j0).unwrap();
        let proj = SMatrix::<f64, RIGID_DOF, RIGID_DOF>::identity() - jp * j0;
        for k in [2usize, 3] {
            let mut e = Q::zeros();
            e[k] = 1.0;
            let d = proj * e;
            let d = d / d.norm();
            for eps in [1e-2, -1e-2] {
                let c = cost_of(&(w + d * eps));
                assert!(c > base, "cost {c} at w + {eps}·d{k}, optimum {base}");
            }
        }
    }
}

/// The open-loop forces and torques of the rigid maneuver (eq. 38):
/// Q0 = M0(q) q̈ + C0(q, q̇) q̇ of the rigid robot along the planned motion, one per sample:
/// [F_x0, F_y0, τ1, τ2, τ3].
pub fn rigid_forces(p: &SpaceRobotParams, m: &Maneuver) -> Vec<[f64; RIGID_DOF]> {
    use crate::model::space_robot::rigid::RigidSpaceRobot;
    use crate::model::Manipulator;
    let robot = RigidSpaceRobot { params: *p };
    let lift = |x: &[f64; RIGID_DOF]| {
        let mut v = [0.0; crate::dims::MAX_DOF];
        v[..RIGID_DOF].copy_from_slice(x);
        v
    };
    (0..m.t.len())
        .map(|k| {
            let mut tau = [0.0; crate::dims::MAX_DOF];
            robot.inverse_dynamics(&lift(&m.q[k]), &lift(&m.qd[k]), &lift(&m.qdd[k]), &mut tau);
            std::array::from_fn(|i| tau[i])
        })
        .collect()
}

#[cfg(test)]
mod feedforward_tests {
    use super::*;
    use crate::model::space_robot::rigid::RigidSpaceRobot;
    use crate::model::{rk4_step, ForwardDynamics, Manipulator};

    struct Driven<'a> {
        robot: RigidSpaceRobot,
        force: &'a dyn Fn(f64) -> [f64; RIGID_DOF],
        t: std::cell::Cell<f64>,
    }

    impl ForwardDynamics for Driven<'_> {
        fn dof(&self) -> usize {
            RIGID_DOF
        }
        fn accel(
            &self,
            q: &crate::model::JointVec,
            qd: &crate::model::JointVec,
            _u: &crate::model::JointVec,
            qdd: &mut crate::model::JointVec,
        ) {
            let f = (self.force)(self.t.get());
            let mut u = [0.0; crate::dims::MAX_DOF];
            u[..RIGID_DOF].copy_from_slice(&f);
            self.robot.forward_dynamics(q, qd, &u, qdd).unwrap();
        }
    }

    /// Runs the rigid robot under `force(t)` with RK4 of step h (the force read at each stage's
    /// time), from the plan's start; the largest tip-path error.
    fn tip_error(
        p: &SpaceRobotParams,
        m: &Maneuver,
        h: f64,
        force: &dyn Fn(f64) -> [f64; RIGID_DOF],
        staged: bool,
    ) -> f64 {
        let d = Driven {
            robot: RigidSpaceRobot { params: *p },
            force,
            t: std::cell::Cell::new(0.0),
        };
        let mut q = [0.0; crate::dims::MAX_DOF];
        let mut qd = q;
        q[..RIGID_DOF].copy_from_slice(&m.q[0]);
        qd[..RIGID_DOF].copy_from_slice(&m.qd[0]);
        let n = (DockingPath::DURATION / h).round() as usize;
        let mut worst = 0.0f64;
        for k in 0..n {
            let t = k as f64 * h;
            if staged {
                // RK4 by hand so each stage reads the force at its own time
                let f = |tt: f64, q: &crate::model::JointVec, v: &crate::model::JointVec| {
                    d.t.set(tt);
                    let mut a = [0.0; crate::dims::MAX_DOF];
                    d.accel(q, v, &[0.0; crate::dims::MAX_DOF], &mut a);
                    a
                };
                let add = |a: &crate::model::JointVec,
                           b: &crate::model::JointVec,
                           s: f64|
                 -> crate::model::JointVec {
                    std::array::from_fn(|i| a[i] + s * b[i])
                };
                let a1 = f(t, &q, &qd);
                let (q2, v2) = (add(&q, &qd, h / 2.0), add(&qd, &a1, h / 2.0));
                let a2 = f(t + h / 2.0, &q2, &v2);
                let (q3, v3) = (add(&q, &v2, h / 2.0), add(&qd, &a2, h / 2.0));
                let a3 = f(t + h / 2.0, &q3, &v3);
                let (q4, v4) = (add(&q, &v3, h), add(&qd, &a3, h));
                let a4 = f(t + h, &q4, &v4);
                for i in 0..RIGID_DOF {
                    q[i] += h / 6.0 * (qd[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
                    qd[i] += h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
                }
            } else {
                d.t.set(t);
                rk4_step(&d, &mut q, &mut qd, &[0.0; crate::dims::MAX_DOF], h);
            }
            let (r, _, _) = DockingPath.sample(t + h);
            let qq: Q = Q::from_fn(|i, _| q[i]);
            worst = worst.max((task(p, &qq) - r).norm());
        }
        worst
    }

    #[test]
    fn the_feedforward_reproduces_the_planned_motion_on_the_rigid_robot() {
        let p = SpaceRobotParams::default();
        // plan on a 1 ms grid; simulate at 2 ms so every RK4 stage falls on a plan sample
        let m = plan(
            &p,
            initial_configuration(1).unwrap(),
            &ManeuverSettings::default(),
        )
        .unwrap();
        let q0 = rigid_forces(&p, &m);
        let at = |t: f64| q0[((t / 1e-3).round() as usize).min(q0.len() - 1)];
        let staged = tip_error(&p, &m, 2e-3, &at, true);
        assert!(
            staged < 1e-6,
            "Q0 at every stage: tip-path error {staged} m"
        );
        // held over each 1 ms period (what a 1 kHz loop applies)
        let held = |t: f64| q0[((t / 1e-3).floor() as usize).min(q0.len() - 1)];
        let zoh = tip_error(&p, &m, 1e-3, &held, false);
        println!(
            "tip-path error under Q0: at every stage {staged:e} m; held over each 1 ms {zoh:e} m"
        );
        // open loop, a hold lags by half a period on average and the error integrates twice
        assert!(zoh > staged && zoh < 5e-2, "held: {zoh}");
        // the rigid robot's M and C are the flexible model's with the modes frozen (tested
        // there); here: the torque signs drive the motion (work = kinetic energy gained)
        let robot = RigidSpaceRobot { params: p };
        let ke = |k: usize| {
            let mut q = [0.0; crate::dims::MAX_DOF];
            let mut v = q;
            q[..RIGID_DOF].copy_from_slice(&m.q[k]);
            v[..RIGID_DOF].copy_from_slice(&m.qd[k]);
            robot.energy(&q, &v)
        };
        let mid = m.t.len() / 2;
        let power = |k: usize| (0..RIGID_DOF).map(|i| q0[k][i] * m.qd[k][i]).sum::<f64>();
        let work: f64 = (0..mid)
            .map(|k| 0.5 * (power(k) + power(k + 1)) * 1e-3)
            .sum();
        let gained = ke(mid) - ke(0);
        assert!(
            (work - gained).abs() < 1e-3 * gained.abs().max(1.0),
            "work {work} vs ΔT {gained}"
        );
    }
}
