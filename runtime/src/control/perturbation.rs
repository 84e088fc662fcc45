//! Seed 001's first-order problem (eq. 45–49): the flexible robot's deviation from the rigid
//! maneuver, x = [q1; q̇1] (the rigid coordinates' deviations and the modal coordinates),
//! obeys ẋ = A(t) x + B(t) u + d̄(t) along the zero-order motion (q0(t), q̇0(t), q̈0(t), Q0(t)).
//!
//! Taken from the nonlinear model, not from the appendix (garbled): the residual of the
//! equations of motion r(q, q̇) = M(q) q̈0 + C(q, q̇) q̇ + K q is differentiated by central
//! differences at the zero-order motion, with the planned acceleration q̈0 held:
//! M0 q̈1 + ∂r/∂q̇ q̇1 + ∂r/∂q q1 = B_f(q0) u + d, d = B_f Q0 − r(q0, q̇0). Differentiating the
//! flexible model's M⁻¹(B_f Q0 − …) instead would bring −M⁻¹ (∂M/∂q) M⁻¹ d, the product of
//! the disturbance and the perturbation, both first order: the method drops it, and kept it
//! gives a spurious growth rate of 27 s⁻¹ at t = 0 (docs/seed-001.md).
//! Offline: the first-order model of a maneuver is built once.

use super::redundancy::Maneuver;
use crate::model::linalg::ZERO_MAT;
use crate::model::space_robot::rigid::RIGID_DOF;
use crate::model::space_robot::{SpaceRobot, DOF, INPUTS};
use crate::model::Manipulator;
use nalgebra::{SMatrix, SVector};

/// States: q1 and q̇1.
pub const STATES: usize = 2 * DOF;

/// A first-order state x = [q1; q̇1].
pub type State = SVector<f64, STATES>;
/// A(t).
pub type StateMatrix = SMatrix<f64, STATES, STATES>;
/// B(t) = [0; M0⁻¹ B_f]: columns beyond the robot's inputs are zero.
pub type InputMatrix = SMatrix<f64, STATES, INPUTS>;
/// A vector of generalized forces.
pub type Forces = SVector<f64, DOF>;

/// The zero-order motion: the rigid maneuver and its feedforward, one per sample.
#[derive(Debug, Clone, Copy)]
pub struct ZeroOrder<'a> {
    /// The rigid maneuver.
    pub maneuver: &'a Maneuver,
    /// Q0 (eq. 38), one per maneuver sample.
    pub forces: &'a [[f64; RIGID_DOF]],
}

/// One sample of the zero-order motion, lifted to the flexible robot's coordinates (modes 0).
#[derive(Debug, Clone, Copy)]
pub struct ZeroOrderSample {
    /// q0.
    pub q: [f64; crate::dims::MAX_DOF],
    /// q̇0.
    pub qd: [f64; crate::dims::MAX_DOF],
    /// q̈0.
    pub qdd: [f64; crate::dims::MAX_DOF],
    /// Q0 as inputs (the arms' forces 0).
    pub u: [f64; crate::dims::MAX_DOF],
}

fn lift(x: &[f64; RIGID_DOF]) -> [f64; crate::dims::MAX_DOF] {
    let mut v = [0.0; crate::dims::MAX_DOF];
    v[..RIGID_DOF].copy_from_slice(x);
    v
}

impl ZeroOrder<'_> {
    /// Samples.
    pub fn len(&self) -> usize {
        self.maneuver.t.len().min(self.forces.len())
    }

    /// No samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Sample k (clamped to the last).
    pub fn at(&self, k: usize) -> ZeroOrderSample {
        let m = self.maneuver;
        let k = k.min(self.len().saturating_sub(1));
        ZeroOrderSample {
            q: lift(&m.q[k]),
            qd: lift(&m.qd[k]),
            qdd: lift(&m.qdd[k]),
            u: lift(&self.forces[k]),
        }
    }
}

/// The first-order model at one instant.
#[derive(Debug, Clone, Copy)]
pub struct FirstOrder {
    /// A(t).
    pub a: StateMatrix,
    /// B(t).
    pub b: InputMatrix,
    /// B_f(t) (DOF × inputs).
    pub bf: SMatrix<f64, DOF, INPUTS>,
    /// The persistent disturbance d(t) in generalized forces (eq. 46).
    pub d: Forces,
    /// d̄ = [0; M0⁻¹ d].
    pub dbar: State,
}

/// Why a first-order model could not be built.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum LinearizeError {
    /// M(q0) is singular at the sample.
    #[error("the mass matrix is singular at t = {t_s} s")]
    SingularMass {
        /// The sample's time.
        t_s: f64,
    },
}

/// The first-order model at maneuver sample k.
pub fn linearize(
    robot: &SpaceRobot,
    zero: &ZeroOrder<'_>,
    k: usize,
) -> Result<FirstOrder, LinearizeError> {
    let z = zero.at(k);
    let residual = |q: &[f64; crate::dims::MAX_DOF], qd: &[f64; crate::dims::MAX_DOF]| {
        let mut tau = [0.0; crate::dims::MAX_DOF];
        robot.inverse_dynamics(q, qd, &z.qdd, &mut tau);
        Forces::from_fn(|i, _| tau[i])
    };
    let mut mm = ZERO_MAT;
    robot.mass_matrix(&z.q, &mut mm);
    let m0 = SMatrix::<f64, DOF, DOF>::from_fn(|i, j| mm[i][j]);
    let t_s = zero.maneuver.t[k.min(zero.len().saturating_sub(1))];
    let m_inv = m0
        .try_inverse()
        .ok_or(LinearizeError::SingularMass { t_s })?;
    let mut a = StateMatrix::zeros();
    for j in 0..DOF {
        a[(j, DOF + j)] = 1.0;
    }
    // central differences; r is smooth, and 1e-6 balances truncation (h²) and rounding (ε/h)
    let h = 1e-6;
    for j in 0..DOF {
        let (mut qp, mut qm) = (z.q, z.q);
        qp[j] += h;
        qm[j] -= h;
        let dq = -(m_inv * (residual(&qp, &z.qd) - residual(&qm, &z.qd))) / (2.0 * h);
        let (mut vp, mut vm) = (z.qd, z.qd);
        vp[j] += h;
        vm[j] -= h;
        let dv = -(m_inv * (residual(&z.q, &vp) - residual(&z.q, &vm))) / (2.0 * h);
        for i in 0..DOF {
            a[(DOF + i, j)] = dq[i];
            a[(DOF + i, DOF + j)] = dv[i];
        }
    }
    let mut map = ZERO_MAT;
    robot.input_map(&std::array::from_fn(|i| z.q[i]), &mut map);
    let inputs = robot.inputs();
    let bf = SMatrix::<f64, DOF, INPUTS>::from_fn(|i, j| if j < inputs { map[i][j] } else { 0.0 });
    let mut b = InputMatrix::zeros();
    b.fixed_view_mut::<DOF, INPUTS>(DOF, 0)
        .copy_from(&(m_inv * bf));
    let applied = bf * SVector::<f64, INPUTS>::from_fn(|i, _| z.u[i]);
    let d = applied - residual(&z.q, &z.qd);
    let md = m_inv * d;
    let dbar = State::from_fn(|i, _| if i < DOF { 0.0 } else { md[i - DOF] });
    Ok(FirstOrder { a, b, bf, d, dbar })
}
