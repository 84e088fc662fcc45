use crate::config::{Scenario, SlowPlanner};
use crate::control::QuinticTrajectory;
use crate::wire::{Header, JointState, Plan};

/// The slow loop: publishes a plan over its horizon starting at the state's sample time.
#[derive(Debug, Clone)]
pub struct SlowTask {
    dof: usize,
    steps: usize,
    step_ns: u64,
    trajectory: QuinticTrajectory,
    /// Plans produced.
    pub plans: u64,
}

impl SlowTask {
    /// The slow loop of a (validated) scenario.
    pub fn from_scenario(s: &Scenario) -> Self {
        let trajectory = match s.slow.planner {
            SlowPlanner::Quintic => {
                let m = s.slow.quintic.as_ref();
                let goal = m
                    .map(|m| m.goal.clone())
                    .unwrap_or_else(|| s.robot.q0.clone());
                let (start, dur) = m.map(|m| (m.start_s, m.move_s)).unwrap_or((0.0, 1.0));
                QuinticTrajectory::new(&s.robot.q0, &goal, start, dur)
            }
        };
        SlowTask {
            dof: s.robot.dof,
            steps: s.slow.plan_steps,
            step_ns: s.slow.plan_step_us * 1000,
            trajectory,
            plans: 0,
        }
    }

    /// Plan from a validated state: boundary states sampled from the reference trajectory, with
    /// the input of each step the velocity change over it (so each step is consistent in q̇).
    pub fn step(&mut self, state: &JointState) -> Plan {
        let t0 = state.header.sample_time_ns;
        let mut p = Plan {
            header: Header {
                tick: state.header.tick,
                sample_time_ns: t0,
                ..Default::default()
            },
            dof: self.dof as u32,
            steps: self.steps as u32,
            step_ns: self.step_ns,
            ..Default::default()
        };
        let h = self.step_ns as f64 * 1e-9;
        for j in 0..=self.steps {
            let t = (t0 + j as u64 * self.step_ns) as f64 * 1e-9;
            for i in 0..self.dof {
                let (q, qd, _) = self.trajectory.sample(i, t);
                p.q[j][i] = q;
                p.qd[j][i] = qd;
            }
        }
        for j in 0..self.steps {
            for i in 0..self.dof {
                p.u[j][i] = (p.qd[j + 1][i] - p.qd[j][i]) / h;
            }
        }
        self.plans += 1;
        p
    }
}
