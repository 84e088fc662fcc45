//! Slow-loop planners, each a [`Planner`] registered by name (`slow.planner`) in
//! [`super::registry::PLANNERS`]. The slow task writes the reference over the horizon into the
//! plan (`q_ref`, `qd_ref`, `u_ref` at the step boundaries); the planner writes the planned
//! motion (`q`, `qd`, `u`) and its status.

pub mod mpc;
pub mod reference;

use super::Task;
use crate::stats::MpcReport;
use crate::wire::{JointState, Plan};

/// A slow-loop planner: a [`Task`] from the measured state (and the reference already in the
/// plan) to the planned motion.
pub trait Planner: Task<Input = JointState, Output = Plan> + Send {
    /// The MPC's account of the run, for a planner that solves one (its `solve_us` is the
    /// process's measurement, left at zero here).
    fn mpc_report(&self) -> Option<MpcReport> {
        None
    }
}
