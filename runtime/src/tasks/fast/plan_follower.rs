use crate::control::ReferencePoint;
use crate::wire::{Plan, MAX_DOF};

/// Holds the newest plan and picks the element for the current time. Within step j the reference
/// is the exact double-integrator motion from the plan's boundary state under the held input
/// `u[j]`, so the reference is continuous in velocity between plan boundaries.
#[derive(Debug, Clone, Default)]
pub struct PlanFollower {
    plan: Option<Plan>,
}

impl PlanFollower {
    /// Adopt a (validated) plan if it starts no earlier than the one held.
    pub fn update(&mut self, plan: &Plan) {
        match &self.plan {
            Some(p) if p.header.sample_time_ns > plan.header.sample_time_ns => {}
            _ => self.plan = Some(*plan),
        }
    }

    /// The plan held, if any.
    pub fn plan(&self) -> Option<&Plan> {
        self.plan.as_ref()
    }

    /// The reference at simulated time `t_ns`, or `None` when there is no plan, or `t_ns` lies
    /// before its start or at or past its horizon (the plan is stale).
    pub fn sample(&self, t_ns: u64) -> Option<ReferencePoint> {
        let p = self.plan.as_ref()?;
        let start = p.header.sample_time_ns;
        if t_ns < start || t_ns - start >= p.horizon_ns() {
            return None;
        }
        let dt = t_ns - start;
        let j = (dt / p.step_ns) as usize;
        let tau = (dt - j as u64 * p.step_ns) as f64 * 1e-9;
        let mut r = ReferencePoint::at_rest(&[0.0; MAX_DOF]);
        for i in 0..p.dof as usize {
            let u = p.u[j][i];
            r.u[i] = u;
            r.qd[i] = p.qd[j][i] + u * tau;
            r.q[i] = p.q[j][i] + p.qd[j][i] * tau + 0.5 * u * tau * tau;
            let ur = p.u_ref[j][i];
            r.u_ref[i] = ur;
            r.qd_ref[i] = p.qd_ref[j][i] + ur * tau;
            r.q_ref[i] = p.q_ref[j][i] + p.qd_ref[j][i] * tau + 0.5 * ur * tau * tau;
        }
        Some(r)
    }

    /// The plan's last reference position (where the arm should come to rest if plans stop).
    pub fn terminal_reference(&self) -> Option<[f64; MAX_DOF]> {
        let p = self.plan.as_ref()?;
        Some(p.q_ref[p.steps as usize])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(start_ns: u64) -> Plan {
        let mut p = Plan {
            dof: 1,
            steps: 2,
            step_ns: 10_000_000,
            ..Default::default()
        };
        p.header.sample_time_ns = start_ns;
        // Step 0: from rest, u = 2 for 10 ms; step 1: u = 0.
        p.u[0][0] = 2.0;
        p.q[1][0] = 0.5 * 2.0 * 0.01f64.powi(2);
        p.qd[1][0] = 0.02;
        p.q[2][0] = p.q[1][0] + 0.02 * 0.01;
        p.qd[2][0] = 0.02;
        p.q_ref = p.q;
        p.qd_ref = p.qd;
        p.u_ref[0][0] = 2.0;
        p
    }

    #[test]
    fn samples_follow_the_held_input_inside_a_step_and_go_stale_at_the_horizon() {
        let mut f = PlanFollower::default();
        assert!(f.sample(0).is_none());
        f.update(&plan(1_000_000));
        assert!(f.sample(999_999).is_none(), "before start");
        let r = f.sample(1_000_000 + 5_000_000).unwrap();
        assert!((r.qd[0] - 0.01).abs() < 1e-15);
        assert_eq!(
            (r.q_ref[0], r.qd_ref[0], r.u_ref[0]),
            (r.q[0], r.qd[0], r.u[0])
        );
        assert!((r.q[0] - 0.5 * 2.0 * 0.005f64.powi(2)).abs() < 1e-15);
        let r = f.sample(1_000_000 + 15_000_000).unwrap();
        assert_eq!(r.u[0], 0.0);
        assert!((r.qd[0] - 0.02).abs() < 1e-15);
        assert!(f.sample(1_000_000 + 20_000_000).is_none(), "at the horizon");
    }

    #[test]
    fn an_older_plan_never_replaces_a_newer_one() {
        let mut f = PlanFollower::default();
        f.update(&plan(40_000_000));
        f.update(&plan(20_000_000));
        assert_eq!(f.plan().unwrap().header.sample_time_ns, 40_000_000);
    }
}
