//! Fast-loop control laws, each a [`Law`] registered by name (`fast.law`) in a catalog's set
//! (the runtime's own in [`super::registry::LAWS`]). A law gets the measured state and the reference point the fast
//! task picked for now (from the plan, or the held point when no plan covers the instant), and
//! writes the actuator inputs.

pub mod ism_mpc;
pub mod open_loop;
pub mod pd;

use super::Task;
use crate::control::ReferencePoint;
use crate::model::linalg::{JointVec, ZERO_VEC};
use crate::wire::LAW_SIGNALS;

/// What a law reads each cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawInput {
    /// Measured positions.
    pub q: JointVec,
    /// Measured velocities.
    pub qd: JointVec,
    /// The reference point for now.
    pub reference: ReferencePoint,
    /// No plan covers now: the reference is the held point and the law runs its fallback.
    pub fallback: bool,
    /// Time since the previous cycle, s (the period on the first).
    pub dt: f64,
    /// The first cycle of the run.
    pub first: bool,
}

/// What a law writes each cycle (zeroed by the fast task before the step).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawOutput {
    /// Actuator inputs (torques or forces).
    pub tau: JointVec,
    /// Commanded acceleration of the decoupled double integrators (0 for a law without one).
    pub v: JointVec,
    /// The law's own signals, in the order its catalog entry declares them
    /// ([`crate::wire::Signal`]); lanes it does not declare stay 0.
    pub signals: [JointVec; LAW_SIGNALS],
    /// `v` with the switching term replaced by its equivalent control (u_MPC + ũ_eq for ISM).
    /// The fast task fills it with NaN before the step and copies `v` into every entry the law
    /// left NaN, so a law without a switching term need not write it.
    pub v_eq: JointVec,
}

impl Default for LawOutput {
    fn default() -> Self {
        LawOutput {
            tau: ZERO_VEC,
            v: ZERO_VEC,
            signals: [ZERO_VEC; LAW_SIGNALS],
            v_eq: ZERO_VEC,
        }
    }
}

/// A fast-loop law: a [`Task`] from the measured state and the reference to actuator inputs.
pub trait Law: Task<Input = LawInput, Output = LawOutput> + Send {}

impl<T: Task<Input = LawInput, Output = LawOutput> + Send> Law for T {}
