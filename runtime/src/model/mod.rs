//! Robot models: mechanical systems `M(q) q̈ + C(q, q̇) q̇ + g(q) + K q = B u`, evaluated on
//! fixed-capacity stack arrays with no heap in the evaluation path, and the integrator that
//! advances them. Plain numbers in, plain numbers out: no configuration, transport or wire
//! message is known here.
//!
//! A rigid, fully actuated arm is the case `K = 0`, `B = I` (the defaults of [`Manipulator`]).
//! An elastic-joint arm has links that no actuator drives (`B` selects the motor
//! coordinates, `K` couples links and motors); a flexible arm has modal coordinates with
//! stiffness and no input.

pub mod adaptive;
pub mod bounds;
mod double_integrator;
pub mod elastic_joint;
pub mod equilibrium;
pub mod evaluate;
mod integrate;
mod joint_sines;
pub mod kinematics;
pub mod linalg;
pub mod parallel;
pub mod physics;
mod puma560;
pub mod serial_chain;
pub mod space_robot;

pub use double_integrator::DoubleIntegrator;
pub use elastic_joint::{ElasticJoint, ElasticJointParams};
pub use integrate::{rk4_step, rk4_step_fused, rk4_step_with_power, ForwardDynamics};
pub use joint_sines::JointSines;
pub use linalg::{JointMat, JointVec, LinalgError};
pub use puma560::{Puma560, Puma560Params, Uncertain, AKB_UNCERTAINTY};
pub use serial_chain::SerialChain;

use linalg::{mat_vec, solve_spd, ZERO_MAT, ZERO_VEC};

/// A mechanical system `M(q) q̈ + C(q, q̇) q̇ + g(q) + K q = B u` with `dof()` generalized
/// coordinates and `inputs()` actuators. Vectors and matrices use their leading entries;
/// implementations must not allocate.
///
/// ```
/// use cadence::model::{DoubleIntegrator, Manipulator};
/// use cadence::model::linalg::{vec_from, ZERO_VEC};
/// let m = DoubleIntegrator::new(&[2.0, 4.0]);
/// let mut qdd = ZERO_VEC;
/// m.forward_dynamics(&ZERO_VEC, &ZERO_VEC, &vec_from(&[2.0, 2.0]), &mut qdd).unwrap();
/// assert!((qdd[0] - 1.0).abs() < 1e-15 && (qdd[1] - 0.5).abs() < 1e-15);
/// assert_eq!(m.inputs(), 2);
/// ```
pub trait Manipulator {
    /// Generalized coordinates n.
    fn dof(&self) -> usize;
    /// The mass matrix M(q) (symmetric positive definite).
    fn mass_matrix(&self, q: &JointVec, m: &mut JointMat);
    /// Coriolis/centrifugal matrix from the Christoffel symbols of M, so `Ṁ − 2C` is skew.
    fn coriolis_matrix(&self, q: &JointVec, qd: &JointVec, c: &mut JointMat);
    /// Gravity torque g(q) = ∂V/∂q (the torque that holds the arm still).
    fn gravity(&self, q: &JointVec, g: &mut JointVec);
    /// Potential energy of gravity V(q), J (zero reference arbitrary).
    fn potential_energy(&self, q: &JointVec) -> f64;

    /// Actuator inputs m (at most n); n for a fully actuated arm.
    fn inputs(&self) -> usize {
        self.dof()
    }

    /// The constant stiffness K of the elastic coordinates (n × n, symmetric); `None` for a
    /// rigid system (K = 0).
    fn stiffness(&self) -> Option<&JointMat> {
        None
    }

    /// The constant input map B (n × m): which coordinates each input drives; `None` when
    /// B = I (every coordinate actuated, m = n).
    fn input_matrix(&self) -> Option<&JointMat> {
        None
    }

    /// Generalized forces of the inputs at configuration q, `f = B u` (a model whose input
    /// map turns with the bodies, such as a force fixed to a flexible arm, overrides this and
    /// gives its map at q = 0 as [`Manipulator::input_matrix`]).
    fn generalized_force(&self, _q: &JointVec, u: &JointVec, f: &mut JointVec) {
        match self.input_matrix() {
            None => *f = *u,
            Some(b) => {
                let (n, m) = (self.dof(), self.inputs());
                for i in 0..n {
                    f[i] = (0..m).map(|j| b[i][j] * u[j]).sum();
                }
            }
        }
    }

    /// C(q, q̇) q̇.
    fn coriolis_torque(&self, q: &JointVec, qd: &JointVec, out: &mut JointVec) {
        let mut c = ZERO_MAT;
        self.coriolis_matrix(q, qd, &mut c);
        mat_vec(self.dof(), &c, qd, out);
    }

    /// Bias forces n(q, q̇) = C q̇ + g (without the elastic forces).
    fn bias(&self, q: &JointVec, qd: &JointVec, n: &mut JointVec) {
        let mut g = ZERO_VEC;
        self.coriolis_torque(q, qd, n);
        self.gravity(q, &mut g);
        for i in 0..self.dof() {
            n[i] += g[i];
        }
    }

    /// Subtract the elastic forces K q from `f` (nothing for a rigid system).
    fn subtract_elastic(&self, q: &JointVec, f: &mut JointVec) {
        if let Some(k) = self.stiffness() {
            let n = self.dof();
            let mut kq = ZERO_VEC;
            mat_vec(n, k, q, &mut kq);
            for i in 0..n {
                f[i] -= kq[i];
            }
        }
    }

    /// Inverse dynamics: the generalized forces `M q̈ + C q̇ + g + K q` of a motion.
    fn inverse_dynamics(&self, q: &JointVec, qd: &JointVec, qdd: &JointVec, tau: &mut JointVec) {
        let mut m = ZERO_MAT;
        let mut n = ZERO_VEC;
        self.mass_matrix(q, &mut m);
        self.bias(q, qd, &mut n);
        mat_vec(self.dof(), &m, qdd, tau);
        for i in 0..self.dof() {
            tau[i] += n[i];
        }
        if let Some(k) = self.stiffness() {
            let mut kq = ZERO_VEC;
            mat_vec(self.dof(), k, q, &mut kq);
            for i in 0..self.dof() {
                tau[i] += kq[i];
            }
        }
    }

    /// Forward dynamics under generalized forces f: `q̈ = M⁻¹ (f − C q̇ − g − K q)`.
    fn forward_dynamics_generalized(
        &self,
        q: &JointVec,
        qd: &JointVec,
        f: &JointVec,
        qdd: &mut JointVec,
    ) -> Result<(), LinalgError> {
        let mut m = ZERO_MAT;
        let mut n = ZERO_VEC;
        self.mass_matrix(q, &mut m);
        self.bias(q, qd, &mut n);
        for i in 0..self.dof() {
            qdd[i] = f[i] - n[i];
        }
        self.subtract_elastic(q, qdd);
        solve_spd(self.dof(), &m, qdd)
    }

    /// [`Manipulator::forward_dynamics_generalized`], keeping in `sines` the sines of the joint
    /// angles the evaluation computed, so that other terms of the same evaluation (the plant's
    /// disturbance) need not compute them again. A model keeps none unless it overrides this.
    fn forward_dynamics_generalized_keeping_sines(
        &self,
        q: &JointVec,
        qd: &JointVec,
        f: &JointVec,
        qdd: &mut JointVec,
        _sines: &mut JointSines,
    ) -> Result<(), LinalgError> {
        self.forward_dynamics_generalized(q, qd, f, qdd)
    }

    /// Forward dynamics under inputs u: `q̈ = M⁻¹ (B u − C q̇ − g − K q)`.
    fn forward_dynamics(
        &self,
        q: &JointVec,
        qd: &JointVec,
        u: &JointVec,
        qdd: &mut JointVec,
    ) -> Result<(), LinalgError> {
        let mut f = ZERO_VEC;
        self.generalized_force(q, u, &mut f);
        self.forward_dynamics_generalized(q, qd, &f, qdd)
    }

    /// Elastic energy ½ qᵀ K q (0 for a rigid system).
    fn elastic_energy(&self, q: &JointVec) -> f64 {
        match self.stiffness() {
            None => 0.0,
            Some(k) => {
                let mut kq = ZERO_VEC;
                mat_vec(self.dof(), k, q, &mut kq);
                (0..self.dof()).map(|i| 0.5 * q[i] * kq[i]).sum()
            }
        }
    }

    /// Total mechanical energy ½ q̇ᵀ M q̇ + V + ½ qᵀ K q.
    fn energy(&self, q: &JointVec, qd: &JointVec) -> f64 {
        let mut m = ZERO_MAT;
        let mut mq = ZERO_VEC;
        self.mass_matrix(q, &mut m);
        mat_vec(self.dof(), &m, qd, &mut mq);
        let ke: f64 = (0..self.dof()).map(|i| 0.5 * qd[i] * mq[i]).sum();
        let elastic = if self.stiffness().is_some() {
            self.elastic_energy(q)
        } else {
            0.0
        };
        ke + self.potential_energy(q) + elastic
    }

    /// Carry a point-mass payload of `kg` at the tool; false (and nothing changes) for a model
    /// without a tool point.
    fn set_payload(&mut self, _kg: f64) -> bool {
        false
    }
}

/// A model chosen at run time (by name, from the task registry).
pub type Model = Box<dyn Manipulator + Send>;

#[cfg(test)]
mod tests {
    use super::linalg::{vec_from, ZERO_MAT, ZERO_VEC};
    use super::*;

    /// A motor and a link of unit inertia joined by a spring of stiffness k, only the motor
    /// driven: the smallest under-actuated system.
    struct TwoMassSpring {
        k: JointMat,
        b: JointMat,
    }

    impl TwoMassSpring {
        fn new(k: f64) -> Self {
            let mut km = ZERO_MAT;
            km[0][0] = k;
            km[1][1] = k;
            km[0][1] = -k;
            km[1][0] = -k;
            let mut b = ZERO_MAT;
            b[0][0] = 1.0;
            TwoMassSpring { k: km, b }
        }
    }

    impl Manipulator for TwoMassSpring {
        fn dof(&self) -> usize {
            2
        }
        fn inputs(&self) -> usize {
            1
        }
        fn mass_matrix(&self, _q: &JointVec, m: &mut JointMat) {
            *m = ZERO_MAT;
            m[0][0] = 1.0;
            m[1][1] = 1.0;
        }
        fn coriolis_matrix(&self, _q: &JointVec, _qd: &JointVec, c: &mut JointMat) {
            *c = ZERO_MAT;
        }
        fn gravity(&self, _q: &JointVec, g: &mut JointVec) {
            *g = ZERO_VEC;
        }
        fn potential_energy(&self, _q: &JointVec) -> f64 {
            0.0
        }
        fn stiffness(&self) -> Option<&JointMat> {
            Some(&self.k)
        }
        fn input_matrix(&self) -> Option<&JointMat> {
            Some(&self.b)
        }
    }

    #[test]
    fn the_input_drives_only_the_actuated_coordinate_and_the_spring_couples_the_rest() {
        let s = TwoMassSpring::new(100.0);
        let mut qdd = ZERO_VEC;
        // At rest with the spring relaxed, an input accelerates the motor alone.
        s.forward_dynamics(&ZERO_VEC, &ZERO_VEC, &vec_from(&[3.0]), &mut qdd)
            .unwrap();
        assert_eq!(&qdd[..2], &[3.0, 0.0]);
        // A wound spring pulls the link towards the motor and the motor back.
        let q = vec_from(&[0.1, 0.0]);
        s.forward_dynamics(&q, &ZERO_VEC, &ZERO_VEC, &mut qdd)
            .unwrap();
        assert!((qdd[0] + 10.0).abs() < 1e-12 && (qdd[1] - 10.0).abs() < 1e-12);
        // Inverse dynamics gives back the generalized forces, elastic part included.
        let mut f = ZERO_VEC;
        s.inverse_dynamics(&q, &ZERO_VEC, &qdd, &mut f);
        assert!(f[0].abs() < 1e-12 && f[1].abs() < 1e-12);
        assert!((s.energy(&q, &ZERO_VEC) - 0.5 * 100.0 * 0.01).abs() < 1e-12);
    }

    #[test]
    fn integrating_the_free_spring_conserves_energy_and_the_input_work_closes_the_books() {
        let s = TwoMassSpring::new(100.0);
        let mut q = vec_from(&[0.1, -0.05]);
        let mut qd = vec_from(&[0.0, 0.3]);
        let e0 = s.energy(&q, &qd);
        let u = vec_from(&[0.7]);
        let mut work = 0.0;
        let dt = 1e-4;
        for _ in 0..20_000 {
            let w = rk4_step_with_power(&Free(&s), &mut q, &mut qd, &u, dt, |_, v| {
                [u[0] * v[0], 0.0]
            });
            work += w[0];
        }
        let e1 = s.energy(&q, &qd);
        assert!(
            ((e1 - e0) - work).abs() < 1e-9 * e0.max(1.0),
            "ΔE = {}, work = {work}",
            e1 - e0
        );
    }

    struct Free<'a>(&'a TwoMassSpring);
    impl ForwardDynamics for Free<'_> {
        fn dof(&self) -> usize {
            2
        }
        fn accel(&self, q: &JointVec, qd: &JointVec, u: &JointVec, qdd: &mut JointVec) {
            self.0.forward_dynamics(q, qd, u, qdd).unwrap();
        }
    }
}
