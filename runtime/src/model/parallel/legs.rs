//! The mechanism as a plant in its leg coordinates q = (r1, r2, r3), driven by the three leg
//! forces.
//!
//! The model. Each leg is a carriage on a lead screw: its moving mass, with the screw's and
//! motor rotor's inertia reflected to the nut, is one axial mass m_L per leg, kinetic energy
//! ½ m_L ṙ_i². The legs' swing about their base joints and their weight are neglected (the
//! moving parts are light beside the platform; a designer with leg masses adds them here).
//! The platform is a rigid body of mass m_p with its centre of mass at O' and principal
//! inertia diag(I_x, I_y, I_z) in its own frame, kinetic energy ½ m_p |v|² + ½ ωᵀ R I Rᵀ ω
//! with v = J01 θ̇, ω = J02 θ̇, and weight m_p g at O'. With θ̇ = J_θ⁻¹ ṙ the mass matrix in
//! leg coordinates is
//!
//! `M(r) = m_L I + J_θ⁻ᵀ (m_p J01ᵀ J01 + J02ᵀ R I Rᵀ J02) J_θ⁻¹`, `g(r) = J_θ⁻ᵀ (0, 0, m_p g)`,
//!
//! with C from the Christoffel symbols of M: ∂M/∂r_k is the derivative of M(θ) along
//! ∂θ/∂r_k = J_θ⁻¹ e_k, evaluated exactly with dual numbers. θ(r) is the forward position by
//! Newton's method from the home pose, so the plant stays on the assembly mode it starts in.

use super::forward::forward_newton;
use super::geometry::{frame, Geometry, Pose};
use super::vec3::{inverse, mat_mul, mat_t_vec, transpose, M3};
use super::velocity::{decoupling, leg_rate_jacobian};
use crate::ad::{Jet, Scalar};
use crate::model::linalg::{JointMat, JointVec, ZERO_MAT};
use crate::model::Manipulator;

/// The plant's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegPlantParams {
    /// The triangles.
    pub geometry: Geometry,
    /// m_p (kg).
    pub platform_mass: f64,
    /// Principal inertia of the platform about O' in its own frame (kg·m²).
    pub platform_inertia: [f64; 3],
    /// m_L, each leg's axial moving mass with the reflected screw and rotor inertia (kg).
    pub leg_mass: f64,
    /// g (m/s²), along −Z.
    pub gravity: f64,
    /// Where Newton's forward solve starts: the assembly mode the plant lives in.
    pub home: Pose,
}

/// The parallel manipulator in leg coordinates.
///
/// ```
/// use cadence::model::parallel::{Geometry, LegPlantParams, ParallelLegs, Pose};
/// use cadence::model::Manipulator;
/// use cadence::model::linalg::{vec_from, ZERO_MAT};
/// let home = Pose { alpha: 0.0, lambda: 0.0, zo: 1.5 };
/// let g = Geometry::new(0.60, 0.40).unwrap();
/// let plant = ParallelLegs::new(LegPlantParams {
///     geometry: g, platform_mass: 20.0, platform_inertia: [0.4, 0.4, 0.8],
///     leg_mass: 2.0, gravity: 9.81, home,
/// });
/// let q = vec_from(&g.inverse(&home).unwrap());
/// let mut m = ZERO_MAT;
/// plant.mass_matrix(&q, &mut m);
/// assert!(m[0][0] > 2.0 && (m[0][1] - m[1][0]).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParallelLegs {
    p: LegPlantParams,
}

impl ParallelLegs {
    /// The plant.
    pub fn new(p: LegPlantParams) -> Self {
        ParallelLegs { p }
    }

    /// The parameters.
    pub fn params(&self) -> &LegPlantParams {
        &self.p
    }

    /// θ = (α, λ, Z_o) of leg lengths `q`, by Newton from the home pose; NaN where Newton
    /// finds no pose there (legs without an assembly, or across the singular surface), so
    /// that M, C and g are NaN and the plant reports divergence, the fast loop's command is
    /// rejected: never the dynamics of another pose.
    pub fn pose_of(&self, q: &JointVec) -> [f64; 3] {
        match forward_newton(&self.p.geometry, [q[0], q[1], q[2]], &self.p.home) {
            Ok(s) => s.pose.as_array(),
            Err(_) => [f64::NAN; 3],
        }
    }

    /// The mass matrix at a pose, in any scalar.
    pub fn mass_at<S: Scalar>(&self, theta: [S; 3]) -> M3<S> {
        let p = &self.p;
        let (j01, j02) = decoupling(&p.geometry, theta);
        let rot = frame(&p.geometry, theta).rotation;
        // R I Rᵀ
        let mut inertia = [[S::zero(); 3]; 3];
        for (i, row) in inertia.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                let mut s = S::zero();
                for k in 0..3 {
                    s = s + rot[i][k] * rot[j][k].scale(p.platform_inertia[k]);
                }
                *x = s;
            }
        }
        let lin = mat_mul(&transpose(&j01), &j01);
        let ang = mat_mul(&transpose(&j02), &mat_mul(&inertia, &j02));
        let mut m_theta = lin;
        for i in 0..3 {
            for j in 0..3 {
                m_theta[i][j] = lin[i][j].scale(p.platform_mass) + ang[i][j];
            }
        }
        let jt = leg_rate_jacobian(&p.geometry, theta);
        let inv = match inverse(&jt, 1e-14) {
            Some(inv) => inv,
            None => return [[S::constant(f64::NAN); 3]; 3],
        };
        let mut m = mat_mul(&transpose(&inv), &mat_mul(&m_theta, &inv));
        for (i, row) in m.iter_mut().enumerate() {
            row[i] = row[i] + S::constant(p.leg_mass);
        }
        m
    }

    fn dm_dr(&self, theta: [f64; 3]) -> [M3<f64>; 3] {
        let jt = leg_rate_jacobian(&self.p.geometry, theta);
        let inv = inverse(&jt, 1e-14).unwrap_or([[f64::NAN; 3]; 3]);
        let mut out = [[[0.0; 3]; 3]; 3];
        for (k, d) in out.iter_mut().enumerate() {
            let th = [0, 1, 2].map(|i| Jet::<2> {
                c: [theta[i], inv[i][k]],
            });
            let m = self.mass_at(th);
            for i in 0..3 {
                for j in 0..3 {
                    d[i][j] = m[i][j].c[1];
                }
            }
        }
        out
    }
}

impl Manipulator for ParallelLegs {
    fn dof(&self) -> usize {
        3
    }

    fn mass_matrix(&self, q: &JointVec, m: &mut JointMat) {
        let mm = self.mass_at(self.pose_of(q));
        *m = ZERO_MAT;
        for i in 0..3 {
            m[i][..3].copy_from_slice(&mm[i]);
        }
    }

    fn coriolis_matrix(&self, q: &JointVec, qd: &JointVec, c: &mut JointMat) {
        let d = self.dm_dr(self.pose_of(q));
        *c = ZERO_MAT;
        for i in 0..3 {
            for j in 0..3 {
                c[i][j] = (0..3)
                    .map(|k| 0.5 * (d[k][i][j] + d[j][i][k] - d[i][j][k]) * qd[k])
                    .sum();
            }
        }
    }

    fn gravity(&self, q: &JointVec, g: &mut JointVec) {
        let theta = self.pose_of(q);
        let jt = leg_rate_jacobian(&self.p.geometry, theta);
        let inv = inverse(&jt, 1e-14).unwrap_or([[f64::NAN; 3]; 3]);
        let weight = [0.0, 0.0, self.p.platform_mass * self.p.gravity];
        let gr = mat_t_vec(&inv, weight);
        g[..3].copy_from_slice(&gr);
        for x in g[3..].iter_mut() {
            *x = 0.0;
        }
    }

    fn potential_energy(&self, q: &JointVec) -> f64 {
        self.p.platform_mass * self.p.gravity * self.pose_of(q)[2]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::linalg::{vec_from, ZERO_VEC};
    use crate::model::{rk4_step, ForwardDynamics};

    struct Free(ParallelLegs);
    impl ForwardDynamics for Free {
        fn dof(&self) -> usize {
            3
        }
        fn accel(&self, q: &JointVec, qd: &JointVec, u: &JointVec, qdd: &mut JointVec) {
            self.0.forward_dynamics(q, qd, u, qdd).unwrap();
        }
    }

    fn plant() -> ParallelLegs {
        ParallelLegs::new(LegPlantParams {
            geometry: Geometry::new(0.60, 0.40).unwrap(),
            platform_mass: 20.0,
            platform_inertia: [0.4, 0.5, 0.8],
            leg_mass: 2.0,
            gravity: 9.81,
            home: Pose {
                alpha: 0.0,
                lambda: 0.0,
                zo: 1.5,
            },
        })
    }

    fn legs(p: &ParallelLegs, pose: [f64; 3]) -> JointVec {
        vec_from(
            &p.params()
                .geometry
                .inverse(&Pose::from_array(pose))
                .unwrap(),
        )
    }

    #[test]
    fn kinetic_energy_in_leg_coordinates_equals_the_platform_s_and_the_legs() {
        let p = plant();
        let pose = Pose {
            alpha: 0.15,
            lambda: -0.1,
            zo: 1.55,
        };
        let q = legs(&p, pose.as_array());
        let rates = nalgebra::Vector3::new(0.2, -0.3, 0.1);
        let m = super::super::velocity::motion(
            &p.params().geometry,
            &pose,
            &rates,
            &nalgebra::Vector3::zeros(),
        )
        .unwrap();
        let qd = vec_from(m.leg_velocity.as_slice());
        let mut mm = ZERO_MAT;
        p.mass_matrix(&q, &mut mm);
        let ke: f64 = (0..3)
            .map(|i| (0..3).map(|j| 0.5 * qd[i] * mm[i][j] * qd[j]).sum::<f64>())
            .sum();
        let rot = frame(&p.params().geometry, pose.as_array()).rotation;
        let wb: Vec<f64> = (0..3)
            .map(|k| (0..3).map(|i| rot[i][k] * m.omega[i]).sum())
            .collect();
        let want = 0.5 * 20.0 * m.v.norm_squared()
            + 0.5 * (0.4 * wb[0] * wb[0] + 0.5 * wb[1] * wb[1] + 0.8 * wb[2] * wb[2])
            + 0.5 * 2.0 * m.leg_velocity.norm_squared();
        assert!((ke - want).abs() < 1e-12 * want, "{ke} vs {want}");
    }

    #[test]
    fn m_dot_minus_2c_is_skew_and_gravity_is_the_gradient_of_the_potential() {
        let p = plant();
        let q = legs(&p, [0.1, 0.2, 1.45]);
        let qd = vec_from(&[0.05, -0.03, 0.02]);
        let h = 1e-6;
        let mut mp = ZERO_MAT;
        let mut mm = ZERO_MAT;
        let mut qp = q;
        let mut qm = q;
        for i in 0..3 {
            qp[i] += h * qd[i];
            qm[i] -= h * qd[i];
        }
        p.mass_matrix(&qp, &mut mp);
        p.mass_matrix(&qm, &mut mm);
        let mut c = ZERO_MAT;
        p.coriolis_matrix(&q, &qd, &mut c);
        for i in 0..3 {
            for j in 0..3 {
                let mdot = |i: usize, j: usize| (mp[i][j] - mm[i][j]) / (2.0 * h);
                let n = mdot(i, j) - 2.0 * c[i][j];
                let nt = mdot(j, i) - 2.0 * c[j][i];
                let scale = mdot(i, j).abs() + mdot(j, i).abs() + 1.0;
                assert!((n + nt).abs() < 1e-6 * scale, "({i},{j}): {n} + {nt}");
            }
        }
        let mut g = ZERO_VEC;
        p.gravity(&q, &mut g);
        for i in 0..3 {
            let mut a = q;
            let mut b = q;
            a[i] += 1e-6;
            b[i] -= 1e-6;
            let fd = (p.potential_energy(&a) - p.potential_energy(&b)) / 2e-6;
            assert!(
                (fd - g[i]).abs() < 1e-6 * g[i].abs().max(1.0),
                "g[{i}] {} vs {fd}",
                g[i]
            );
        }
    }

    #[test]
    fn legs_without_an_assembly_give_nan_dynamics_not_another_pose_s() {
        let p = plant();
        let q = vec_from(&[0.1, 3.0, 0.1]);
        assert!(p.pose_of(&q).iter().all(|x| x.is_nan()));
        let mut m = ZERO_MAT;
        p.mass_matrix(&q, &mut m);
        assert!(m[0][0].is_nan());
        let mut qdd = ZERO_VEC;
        assert!(
            p.forward_dynamics(&q, &ZERO_VEC, &ZERO_VEC, &mut qdd)
                .is_err()
                || qdd[0].is_nan()
        );
    }

    #[test]
    fn an_unforced_swing_conserves_energy_to_the_integrator_s_order() {
        let p = plant();
        let mut q = legs(&p, [0.1, -0.1, 1.5]);
        let mut qd = vec_from(&[0.02, -0.01, 0.015]);
        let e0 = p.energy(&q, &qd);
        let u = ZERO_VEC;
        let dt = 1e-3;
        for _ in 0..500 {
            rk4_step(&Free(p), &mut q, &mut qd, &u, dt);
        }
        let e1 = p.energy(&q, &qd);
        assert!((e1 - e0).abs() < 1e-8 * e0.abs(), "{e0} → {e1}");
    }
}
