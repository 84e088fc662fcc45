//! The slow task: a plan over its horizon starting at the state's sample time, tracking the
//! scenario's reference, made by the planner `slow.planner` names.

use super::planners::Planner;
use super::{Setup, Tick};
use crate::config::ConfigError;
use crate::control::JointReference;
use crate::stats::MpcReport;
use crate::wire::{JointState, Plan};

/// The slow loop of a scenario. Allocation-free after construction.
pub struct SlowTask {
    dof: usize,
    steps: usize,
    step_ns: u64,
    planner_name: String,
    trajectory: Box<dyn JointReference>,
    planner: Box<dyn Planner>,
    plans: u64,
}

impl core::fmt::Debug for SlowTask {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("SlowTask")
            .field("planner", &self.planner_name)
            .field("dof", &self.dof)
            .field("steps", &self.steps)
            .field("plans", &self.plans)
            .finish_non_exhaustive()
    }
}

impl SlowTask {
    /// The slow loop of a (validated) scenario.
    pub fn new(setup: &Setup<'_>) -> Result<Self, ConfigError> {
        let s = setup.scenario;
        let planner = setup.planner()?;
        Ok(SlowTask {
            dof: s.robot.dof,
            steps: s.slow.plan_steps,
            step_ns: s.slow.plan_step_ns(),
            planner_name: s.slow.planner.clone(),
            trajectory: setup.reference()?,
            planner,
            plans: 0,
        })
    }

    /// The planner's registry name.
    pub fn planner_name(&self) -> &str {
        &self.planner_name
    }

    /// Plans made so far.
    pub fn plans(&self) -> u64 {
        self.plans
    }

    /// The MPC's account, for an MPC planner.
    pub fn mpc_report(&self) -> Option<MpcReport> {
        self.planner.mpc_report()
    }

    /// Plan from a validated state into `p` (zeroed by the caller). The reference is sampled at
    /// the step boundaries with the input of each step the velocity change over it, so it is
    /// exact for the sampled double integrator in velocity. Allocation-free.
    pub fn step(&mut self, state: &JointState, p: &mut Plan) {
        let t0 = state.header.sample_time_ns;
        p.header.tick = state.header.tick;
        p.header.sample_time_ns = t0;
        p.dof = self.dof as u32;
        p.steps = self.steps as u32;
        p.step_ns = self.step_ns;
        p.status = 0;
        p.iterations = 0;
        let h = self.step_ns as f64 * 1e-9;
        for j in 0..=self.steps {
            let t = (t0 + j as u64 * self.step_ns) as f64 * 1e-9;
            for i in 0..self.dof {
                let (q, qd, _) = self.trajectory.sample(i, t);
                p.q_ref[j][i] = q;
                p.qd_ref[j][i] = qd;
            }
        }
        for j in 0..self.steps {
            for i in 0..self.dof {
                p.u_ref[j][i] = (p.qd_ref[j + 1][i] - p.qd_ref[j][i]) / h;
            }
        }
        let tick = Tick {
            k: state.header.tick,
            t_ns: t0,
        };
        self.planner.step(tick, state, p);
        self.plans += 1;
    }

    /// A new plan from a validated state.
    pub fn plan(&mut self, state: &JointState) -> Plan {
        let mut p = Plan::default();
        self.step(state, &mut p);
        p
    }
}
