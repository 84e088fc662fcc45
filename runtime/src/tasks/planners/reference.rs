//! `reference` (and its older name `quintic`): the plan is the reference itself.

use super::Planner;
use crate::config::ConfigError;
use crate::tasks::{Setup, Task, Tick};
use crate::wire::{JointState, Plan};

/// Publishes the reference as the plan.
#[derive(Debug, Clone, Copy, Default)]
pub struct ReferencePlanner;

/// Build (it needs nothing beyond the reference).
pub fn build(_setup: &Setup<'_>) -> Result<Box<dyn Planner>, ConfigError> {
    Ok(Box::new(ReferencePlanner))
}

impl Task for ReferencePlanner {
    type Input = JointState;
    type Output = Plan;

    fn step(&mut self, _tick: Tick, _state: &JointState, plan: &mut Plan) {
        plan.q = plan.q_ref;
        plan.qd = plan.qd_ref;
        plan.u = plan.u_ref;
    }
}

impl Planner for ReferencePlanner {}
