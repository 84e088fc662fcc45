//! Seed 001's perturbation controller (eq. 50–56) on the first-order model of
//! [`super::perturbation`]: u = Q0 + u_o + u_c, with u_o = −B_f† d cancelling what the inputs
//! can of the persistent disturbance (eq. 51) and u_c = −R⁻¹ Bᵀ K(t) x the time-varying LQR
//! (eq. 55), K(t) from the Riccati differential equation integrated backwards from
//! K(t_f) = H_f = 0 (eq. 56).
//!
//! [`schedule`] is offline (it allocates its samples); [`Schedule::input`] is the fast loop's
//! step: fixed-size arithmetic, no heap.
//!
//! ```no_run
//! use cadence::control::redundancy::{initial_configuration, plan, rigid_forces, ManeuverSettings};
//! use cadence::control::perturbation::ZeroOrder;
//! use cadence::control::tvlqr::{schedule, Weights};
//! use cadence::model::space_robot::{SpaceRobot, SpaceRobotParams};
//! let p = SpaceRobotParams::default();
//! let settings = ManeuverSettings { step_s: 5e-4, ..ManeuverSettings::default() };
//! let m = plan(&p, initial_configuration(1).unwrap(), &settings).unwrap();
//! let q0 = rigid_forces(&p, &m);
//! let s = schedule(&SpaceRobot::new(p), &ZeroOrder { maneuver: &m, forces: &q0 }, &Weights::default()).unwrap();
//! assert_eq!(s.period_s, 1e-3);
//! ```

use super::perturbation::{
    linearize, FirstOrder, LinearizeError, State, StateMatrix, ZeroOrder, STATES,
};
use crate::model::linalg::JointVec;
use crate::model::space_robot::rigid::RIGID_DOF;
use crate::model::space_robot::{SpaceRobot, DOF, INPUTS};
use crate::model::Manipulator;
use nalgebra::{SMatrix, SVector};

/// A gain: u_c = −G x.
pub type Gain = SMatrix<f64, INPUTS, STATES>;

/// The weights of eq. 54 (diagonal Q, R = r I, H_f = 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    /// Q on the displacement states q1.
    pub displacement: f64,
    /// Q on the rate states q̇1.
    pub rate: f64,
    /// R = r I on the inputs.
    pub input: f64,
    /// Apply u_o = −B_f† d (eq. 51).
    pub open_loop: bool,
}

impl Default for Weights {
    /// Section VII.B: Q = diag(10³ … 10³, 0 … 0), R = I, with eq. 51's open-loop part.
    fn default() -> Self {
        Weights {
            displacement: 1e3,
            rate: 0.0,
            input: 1.0,
            open_loop: true,
        }
    }
}

/// One sample of the schedule: what the fast loop applies at t.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScheduleSample {
    /// Time since the maneuver's start, s.
    pub t_s: f64,
    /// The rigid maneuver: q0.
    pub q: [f64; RIGID_DOF],
    /// q̇0.
    pub qd: [f64; RIGID_DOF],
    /// q̈0.
    pub qdd: [f64; RIGID_DOF],
    /// The feedforward Q0 (eq. 38) on the rigid inputs.
    pub force: [f64; RIGID_DOF],
    /// u_o (eq. 51) on every input.
    pub open_loop: [f64; INPUTS],
    /// G = R⁻¹ Bᵀ K.
    pub gain: Gain,
}

/// The controller's schedule along the maneuver, one sample per control period.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    /// The control period, s (twice the maneuver's step: RK4's middle stage is a sample).
    pub period_s: f64,
    /// The robot's inputs (the rest of each sample's columns are 0).
    pub inputs: usize,
    /// The samples, every `period_s` from 0.
    pub samples: Vec<ScheduleSample>,
}

/// Why no schedule.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ScheduleError {
    /// The first-order model failed.
    #[error(transparent)]
    Linearize(#[from] LinearizeError),
    /// Fewer than three maneuver samples, or an even number of them.
    #[error("the maneuver has {samples} samples: the Riccati sweep needs an odd number ≥ 3")]
    Samples {
        /// How many.
        samples: usize,
    },
    /// The Riccati solution stopped being finite (too long a step for the stiff modes).
    #[error("the Riccati solution is not finite at t = {t_s} s")]
    NotFinite {
        /// Where.
        t_s: f64,
    },
    /// A weight is negative or not finite (R must be positive).
    #[error("weight {field} = {value} (Q ≥ 0, R > 0)")]
    Weight {
        /// Which.
        field: &'static str,
        /// Its value.
        value: f64,
    },
}

impl Weights {
    fn check(&self) -> Result<(), ScheduleError> {
        for (field, value, strict) in [
            ("displacement", self.displacement, false),
            ("rate", self.rate, false),
            ("input", self.input, true),
        ] {
            if !value.is_finite() || value < 0.0 || (strict && value == 0.0) {
                return Err(ScheduleError::Weight { field, value });
            }
        }
        Ok(())
    }
}

/// −B_f† d by the SVD (B_f has rank = inputs; with an actuator per mode on each arm, B_f is
/// square and u_o cancels d exactly).
fn open_loop(fo: &FirstOrder) -> SVector<f64, INPUTS> {
    let scale = fo.bf.amax().max(1.0);
    match fo.bf.pseudo_inverse(1e-10 * scale) {
        Ok(p) => -(p * fo.d),
        Err(_) => SVector::zeros(),
    }
}

/// The schedule along `zero`: the first-order model at every maneuver sample, the Riccati
/// equation integrated backwards from K(t_f) = 0 by RK4 over pairs of samples, G and u_o kept
/// at every other sample.
pub fn schedule(
    robot: &SpaceRobot,
    zero: &ZeroOrder<'_>,
    w: &Weights,
) -> Result<Schedule, ScheduleError> {
    w.check()?;
    let n = zero.len();
    if n < 3 || n.is_multiple_of(2) {
        return Err(ScheduleError::Samples { samples: n });
    }
    let lin: Vec<FirstOrder> = (0..n)
        .map(|k| linearize(robot, zero, k))
        .collect::<Result<_, _>>()?;
    let q = StateMatrix::from_diagonal(&State::from_fn(|i, _| {
        if i < DOF {
            w.displacement
        } else {
            w.rate
        }
    }));
    let r_inv = 1.0 / w.input;
    // backwards in σ = t_f − t: dK/dσ = K A + Aᵀ K + Q − K B R⁻¹ Bᵀ K
    let rhs = |k: usize, kk: &StateMatrix| -> StateMatrix {
        let (a, b) = (&lin[k].a, &lin[k].b);
        let kb = kk * b;
        kk * a + a.transpose() * kk + q - kb * kb.transpose() * r_inv
    };
    let h = zero.maneuver.t[2] - zero.maneuver.t[0];
    let mut samples = Vec::with_capacity(n / 2 + 1);
    let sample = |k: usize, kk: &StateMatrix| {
        let z = zero.at(k);
        let uo = if w.open_loop {
            open_loop(&lin[k])
        } else {
            SVector::zeros()
        };
        ScheduleSample {
            t_s: zero.maneuver.t[k] - zero.maneuver.t[0],
            q: std::array::from_fn(|i| z.q[i]),
            qd: std::array::from_fn(|i| z.qd[i]),
            qdd: std::array::from_fn(|i| z.qdd[i]),
            force: std::array::from_fn(|i| z.u[i]),
            open_loop: std::array::from_fn(|i| uo[i]),
            gain: lin[k].b.transpose() * kk * r_inv,
        }
    };
    let mut k_mat = StateMatrix::zeros();
    let mut k = n - 1;
    samples.push(sample(k, &k_mat));
    while k >= 2 {
        let k1 = rhs(k, &k_mat);
        let k2 = rhs(k - 1, &(k_mat + k1 * (h / 2.0)));
        let k3 = rhs(k - 1, &(k_mat + k2 * (h / 2.0)));
        let k4 = rhs(k - 2, &(k_mat + k3 * h));
        k_mat += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        k_mat = (k_mat + k_mat.transpose()) * 0.5;
        k -= 2;
        if !k_mat.iter().all(|v| v.is_finite()) {
            return Err(ScheduleError::NotFinite {
                t_s: zero.maneuver.t[k],
            });
        }
        samples.push(sample(k, &k_mat));
    }
    samples.reverse();
    Ok(Schedule {
        period_s: h,
        inputs: robot.inputs(),
        samples,
    })
}

impl Schedule {
    /// The sample that covers time `t_s` since the maneuver's start (the latest at or before
    /// it), or `None` past the last.
    pub fn sample_at(&self, t_s: f64) -> Option<&ScheduleSample> {
        if !t_s.is_finite() || t_s < 0.0 {
            return None;
        }
        // a small tolerance: the fast loop's ticks are k·T exactly, t_s may carry rounding
        let k = (t_s / self.period_s + 1e-9).floor() as usize;
        self.samples.get(k)
    }

    /// The inputs at sample `s` for the measured state (q, q̇) of the flexible robot:
    /// u = Q0 + u_o − G x, x = [q − q0; q̇ − q̇0] (the modal coordinates' zero-order values are
    /// 0). Allocation-free.
    pub fn input(&self, s: &ScheduleSample, q: &JointVec, qd: &JointVec, u: &mut JointVec) {
        let x = State::from_fn(|i, _| {
            if i < DOF {
                q[i] - if i < RIGID_DOF { s.q[i] } else { 0.0 }
            } else {
                let c = i - DOF;
                qd[c] - if c < RIGID_DOF { s.qd[c] } else { 0.0 }
            }
        });
        let uc = s.gain * x;
        *u = [0.0; crate::dims::MAX_DOF];
        for (i, ui) in u.iter_mut().enumerate().take(self.inputs) {
            let ff = if i < RIGID_DOF { s.force[i] } else { 0.0 };
            *ui = ff + s.open_loop[i] - uc[i];
        }
    }
}

#[cfg(test)]
mod tests;
