//! A model evaluated at one state: M, C q̇, g, τ and the energies, as `cadence model` prints
//! them.

use super::linalg::{vec_from, ZERO_MAT, ZERO_VEC};
use super::{Manipulator, SerialChain};

/// A model evaluated at one state: what `cadence model` prints.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Evaluation {
    /// Joints.
    pub dof: usize,
    /// Positions.
    pub q: Vec<f64>,
    /// Velocities.
    pub qd: Vec<f64>,
    /// Accelerations.
    pub qdd: Vec<f64>,
    /// Mass matrix M(q), row by row.
    #[serde(rename = "M")]
    pub m: Vec<Vec<f64>>,
    /// Coriolis/centrifugal torque C(q, q̇) q̇.
    #[serde(rename = "C_qd")]
    pub c_qd: Vec<f64>,
    /// Gravity torque g(q).
    pub g: Vec<f64>,
    /// Inverse dynamics τ = M q̈ + C q̇ + g.
    pub tau: Vec<f64>,
    /// Potential energy V(q).
    pub potential_energy: f64,
    /// Kinetic + potential energy.
    pub energy: f64,
    /// Tool pose, Jacobian and manipulability (serial chains).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kinematics: Option<super::kinematics::KinematicsReport>,
}

/// Evaluate `model` at (q, q̇, q̈) (slices of its dof; missing entries are zero); `chain`, the
/// same arm as a serial chain when it is one, adds its tool pose, Jacobian and manipulability.
pub fn evaluate(
    model: &dyn Manipulator,
    chain: Option<&SerialChain>,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> Evaluation {
    let n = model.dof();
    let (q, qd, qdd) = (vec_from(q), vec_from(qd), vec_from(qdd));
    let mut m = ZERO_MAT;
    let (mut c, mut g, mut tau) = (ZERO_VEC, ZERO_VEC, ZERO_VEC);
    model.mass_matrix(&q, &mut m);
    model.coriolis_torque(&q, &qd, &mut c);
    model.gravity(&q, &mut g);
    model.inverse_dynamics(&q, &qd, &qdd, &mut tau);
    Evaluation {
        dof: n,
        q: q[..n].to_vec(),
        qd: qd[..n].to_vec(),
        qdd: qdd[..n].to_vec(),
        m: (0..n).map(|i| m[i][..n].to_vec()).collect(),
        c_qd: c[..n].to_vec(),
        g: g[..n].to_vec(),
        tau: tau[..n].to_vec(),
        potential_energy: model.potential_energy(&q),
        energy: model.energy(&q, &qd),
        kinematics: chain.map(|c| super::kinematics::kinematics_report(c, &q)),
    }
}
