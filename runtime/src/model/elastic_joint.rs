//! The two-link elastic-joint arm of seed 002 (Tomei's model, the report's case study):
//! links `q_l` and motors `q_m` coupled by torsional springs `K_e = diag(K1, K2)`,
//! `M1(q_l) q̈_l + M2 q̈_m + C1 q̇_l + K_e (q_l − q_m) + G(q_l) = 0`,
//! `M2ᵀ q̈_l + M3 q̈_m + K_e (q_m − q_l) = τ`.
//!
//! Coordinates `q = (q_l1, q_l2, q_m1, q_m2)`, inputs the two motor torques. The kinetic energy
//! is `½ q̇ᵀ M q̇` with `M1 = diag(p1 + p2 cos² q_l2, p3)`, `M2 = [[0, p4], [0, 0]]` (the rotor
//! of motor 2 rides on link 1), `M3 = diag(p5, p6)`; gravity acts on link 2 with potential
//! `p7 sin q_l2`. Everything here is written over [`Scalar`], so the same equations run in
//! plain numbers (the plant) and in Taylor jets (the backstepping law's derivatives).

use super::linalg::{JointMat, JointVec, ZERO_MAT};
use super::Manipulator;
use crate::ad::Scalar;

/// Coordinates and inputs of the model.
pub const COORDINATES: usize = 4;

/// The report's parameters: `p1..p7` (inertias, kg·m²; gravity torque `p7`, N·m) and the
/// spring constants `K1`, `K2` (N·m/rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElasticJointParams {
    /// p1..p7.
    pub p: [f64; 7],
    /// K1, K2.
    pub k: [f64; 2],
}

impl Default for ElasticJointParams {
    /// The report's case study: p = (1.5, 0.5, 2, 0.2, 1, 1, 50), K = (100, 200).
    fn default() -> Self {
        ElasticJointParams {
            p: [1.5, 0.5, 2.0, 0.2, 1.0, 1.0, 50.0],
            k: [100.0, 200.0],
        }
    }
}

impl ElasticJointParams {
    /// Why these parameters cannot make a mechanical system, or `None`: every inertia and
    /// spring must be positive and finite, and `M` positive definite (`p1·p6 > p4²`).
    pub fn invalid(&self) -> Option<String> {
        let names = ["p1", "p2", "p3", "p4", "p5", "p6", "p7"];
        for (i, v) in self.p.iter().enumerate() {
            // p2 (the cos² part of link 1's inertia), p4 (the coupling) and p7 (gravity) may
            // be zero; the others are inertias on the diagonal.
            let may_be_zero = matches!(i, 1 | 3 | 6);
            if !v.is_finite() || *v < 0.0 || (!may_be_zero && *v == 0.0) {
                return Some(format!("{} = {v} must be finite and positive", names[i]));
            }
        }
        for (i, v) in self.k.iter().enumerate() {
            if !v.is_finite() || *v <= 0.0 {
                return Some(format!("K{} = {v} must be finite and positive", i + 1));
            }
        }
        if self.p[0] * self.p[5] <= self.p[3] * self.p[3] {
            return Some(format!(
                "p1·p6 = {} must exceed p4² = {} for a positive definite mass matrix",
                self.p[0] * self.p[5],
                self.p[3] * self.p[3]
            ));
        }
        None
    }
}

/// The elastic-joint arm.
///
/// ```
/// use cadence::model::{ElasticJoint, ElasticJointParams, Manipulator};
/// use cadence::model::linalg::{vec_from, ZERO_VEC};
/// let arm = ElasticJoint::new(ElasticJointParams::default());
/// // At the equilibrium q_l2 = 0, q_m2 = p7/K2 the spring holds link 2 against gravity.
/// let q = vec_from(&[0.3, 0.0, 0.3, 50.0 / 200.0]);
/// let mut qdd = ZERO_VEC;
/// arm.forward_dynamics(&q, &ZERO_VEC, &vec_from(&[0.0, 50.0]), &mut qdd).unwrap();
/// assert!(qdd[..4].iter().all(|a| a.abs() < 1e-12));
/// ```
#[derive(Debug, Clone)]
pub struct ElasticJoint {
    params: ElasticJointParams,
    stiffness: JointMat,
    input: JointMat,
}

impl ElasticJoint {
    /// The arm with these parameters (check them with [`ElasticJointParams::invalid`]).
    pub fn new(params: ElasticJointParams) -> Self {
        let [k1, k2] = params.k;
        let mut stiffness = ZERO_MAT;
        for (l, m, k) in [(0, 2, k1), (1, 3, k2)] {
            stiffness[l][l] = k;
            stiffness[m][m] = k;
            stiffness[l][m] = -k;
            stiffness[m][l] = -k;
        }
        let mut input = ZERO_MAT;
        input[2][0] = 1.0;
        input[3][1] = 1.0;
        ElasticJoint {
            params,
            stiffness,
            input,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &ElasticJointParams {
        &self.params
    }

    /// The mass matrix over any scalar (only `m11` depends on the state, through `q_l2`).
    #[inline]
    pub fn mass_matrix_of<S: Scalar>(&self, q_l2: S) -> [[S; 4]; 4] {
        let p = &self.params.p;
        let c = q_l2.cos();
        let z = S::zero();
        let k = S::constant;
        [
            [k(p[0]) + (c * c).scale(p[1]), z, z, k(p[3])],
            [z, k(p[2]), z, z],
            [z, z, k(p[4]), z],
            [k(p[3]), z, z, k(p[5])],
        ]
    }

    /// `h = C(q, q̇) q̇ + g(q) + K q` over any scalar: everything but `M q̈` and `B τ`.
    #[inline]
    pub fn bias_of<S: Scalar>(&self, q: &[S; 4], qd: &[S; 4]) -> [S; 4] {
        let p = &self.params.p;
        let [k1, k2] = self.params.k;
        let (s2, _) = q[1].scale(2.0).sin_cos();
        let cl2 = q[1].cos();
        let spring1 = (q[0] - q[2]).scale(k1);
        let spring2 = (q[1] - q[3]).scale(k2);
        [
            // d/dt(m11 q̇_l1) − m11' terms: m11' = −p2 sin 2q_l2.
            -(s2 * qd[0] * qd[1]).scale(p[1]) + spring1,
            (s2 * qd[0] * qd[0]).scale(0.5 * p[1]) + cl2.scale(p[6]) + spring2,
            -spring1,
            -spring2,
        ]
    }

    /// Forward dynamics `q̈ = M⁻¹ (B τ − h)` over any scalar.
    pub fn accelerations_of<S: Scalar>(&self, q: &[S; 4], qd: &[S; 4], tau: &[S; 2]) -> [S; 4] {
        let mut m = self.mass_matrix_of(q[1]);
        let h = self.bias_of(q, qd);
        let mut r = [-h[0], -h[1], tau[0] - h[2], tau[1] - h[3]];
        // Gaussian elimination without pivoting: M is symmetric positive definite.
        for c in 0..4 {
            for row in c + 1..4 {
                let f = m[row][c] / m[c][c];
                for j in c..4 {
                    m[row][j] = m[row][j] - f * m[c][j];
                }
                r[row] = r[row] - f * r[c];
            }
        }
        let mut a = [S::zero(); 4];
        for c in (0..4).rev() {
            let mut s = r[c];
            for j in c + 1..4 {
                s = s - m[c][j] * a[j];
            }
            a[c] = s / m[c][c];
        }
        a
    }
}

impl Manipulator for ElasticJoint {
    fn dof(&self) -> usize {
        COORDINATES
    }

    fn inputs(&self) -> usize {
        2
    }

    fn mass_matrix(&self, q: &JointVec, m: &mut JointMat) {
        *m = ZERO_MAT;
        let mm = self.mass_matrix_of(q[1]);
        for i in 0..4 {
            m[i][..4].copy_from_slice(&mm[i]);
        }
    }

    fn coriolis_matrix(&self, q: &JointVec, qd: &JointVec, c: &mut JointMat) {
        // Christoffel symbols of M: only ∂m11/∂q_l2 = −p2 sin 2q_l2 =: d is non-zero, so
        // Γ₀₀₁ = Γ₀₁₀ = d/2 and Γ₁₀₀ = −d/2.
        *c = ZERO_MAT;
        let d = -self.params.p[1] * (2.0 * q[1]).sin();
        c[0][0] = 0.5 * d * qd[1];
        c[0][1] = 0.5 * d * qd[0];
        c[1][0] = -0.5 * d * qd[0];
    }

    fn gravity(&self, q: &JointVec, g: &mut JointVec) {
        g[..4].fill(0.0);
        g[1] = self.params.p[6] * q[1].cos();
    }

    fn potential_energy(&self, q: &JointVec) -> f64 {
        self.params.p[6] * q[1].sin()
    }

    fn stiffness(&self) -> Option<&JointMat> {
        Some(&self.stiffness)
    }

    fn input_matrix(&self) -> Option<&JointMat> {
        Some(&self.input)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::linalg::{vec_from, ZERO_VEC};

    fn arm() -> ElasticJoint {
        ElasticJoint::new(ElasticJointParams::default())
    }

    #[test]
    fn the_generic_bias_is_the_coriolis_gravity_and_spring_forces_of_the_trait() {
        let a = arm();
        let q = vec_from(&[0.3, -0.7, 0.1, 0.4]);
        let qd = vec_from(&[1.1, -0.6, 0.5, 2.0]);
        let mut n = ZERO_VEC;
        a.bias(&q, &qd, &mut n);
        let mut kq = ZERO_VEC;
        crate::model::linalg::mat_vec(4, a.stiffness().unwrap(), &q, &mut kq);
        let h = a.bias_of(&[q[0], q[1], q[2], q[3]], &[qd[0], qd[1], qd[2], qd[3]]);
        for i in 0..4 {
            assert!((n[i] + kq[i] - h[i]).abs() < 1e-12, "row {i}");
        }
    }

    #[test]
    fn mass_matrix_derivative_minus_twice_coriolis_is_skew() {
        let a = arm();
        let q = vec_from(&[0.3, -0.7, 0.1, 0.4]);
        let qd = vec_from(&[1.1, -0.6, 0.5, 2.0]);
        let mut c = ZERO_MAT;
        a.coriolis_matrix(&q, &qd, &mut c);
        let h = 1e-6;
        let (mut mp, mut mm) = (ZERO_MAT, ZERO_MAT);
        let mut qp = q;
        let mut qm = q;
        for i in 0..4 {
            qp[i] += h * qd[i];
            qm[i] -= h * qd[i];
        }
        a.mass_matrix(&qp, &mut mp);
        a.mass_matrix(&qm, &mut mm);
        for i in 0..4 {
            for j in 0..4 {
                let mdot = (mp[i][j] - mm[i][j]) / (2.0 * h);
                let nij = mdot - 2.0 * c[i][j];
                let mdot_t = (mp[j][i] - mm[j][i]) / (2.0 * h);
                let nji = mdot_t - 2.0 * c[j][i];
                assert!((nij + nji).abs() < 1e-8, "({i},{j})");
            }
        }
    }

    #[test]
    fn parameters_that_make_no_mechanical_system_are_named() {
        let mut p = ElasticJointParams::default();
        p.p[2] = 0.0;
        assert!(p.invalid().unwrap().contains("p3"));
        let mut p = ElasticJointParams::default();
        p.k[1] = f64::NAN;
        assert!(p.invalid().unwrap().contains("K2"));
        let mut p = ElasticJointParams::default();
        p.p[3] = 2.0;
        assert!(p.invalid().unwrap().contains("p4²"));
        assert!(ElasticJointParams::default().invalid().is_none());
    }
}
