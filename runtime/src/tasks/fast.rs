use crate::config::{ConfigError, FastLaw, Scenario};
use crate::control::{
    inverse_dynamics_torque, ComputedTorquePd, PlanFollower, ReferencePoint, TrackingStats,
};
use crate::model::build::build_model;
use crate::model::AnyModel;
use crate::wire::{command_flags, Header, JointCommand, JointState, Plan, Telemetry, MAX_DOF};

/// What one fast-loop step produces.
#[derive(Debug, Clone, Copy)]
pub struct FastOutput {
    /// Torque command for the plant.
    pub command: JointCommand,
    /// What the controller did, for the logger.
    pub telemetry: Telemetry,
    /// The fallback law ran (no valid plan covering this instant).
    pub fallback: bool,
}

/// The fast loop: follows the newest plan with its control law; without a plan that covers the
/// current time it holds the last planned terminal state (or the first state it saw).
#[derive(Debug, Clone)]
pub struct FastTask {
    dof: usize,
    law: ComputedTorquePd,
    nominal: AnyModel,
    follower: PlanFollower,
    hold: Option<ReferencePoint>,
    /// Tracking error statistics against the reference used.
    pub tracking: TrackingStats,
    /// Cycles run on the fallback law.
    pub fallback_cycles: u64,
    /// Plans adopted.
    pub plans_adopted: u64,
}

impl FastTask {
    /// The fast loop of a (validated) scenario.
    pub fn from_scenario(s: &Scenario) -> Result<Self, ConfigError> {
        let dof = s.robot.dof;
        let law = match s.fast.law {
            FastLaw::Pd => {
                let (kp, kd) = s
                    .fast
                    .pd
                    .as_ref()
                    .map(|g| (g.kp.clone(), g.kd.clone()))
                    .unwrap_or_else(|| (vec![0.0; dof], vec![0.0; dof]));
                ComputedTorquePd::new(&kp, &kd)
            }
        };
        Ok(FastTask {
            dof,
            law,
            nominal: build_model(s.nominal_model(), "nominal")?,
            follower: PlanFollower::default(),
            hold: None,
            tracking: TrackingStats::new(dof),
            fallback_cycles: 0,
            plans_adopted: 0,
        })
    }

    /// Adopt a validated plan.
    pub fn on_plan(&mut self, plan: &Plan) {
        self.follower.update(plan);
        self.plans_adopted += 1;
        if let Some((q, _)) = self.follower.terminal_state() {
            self.hold = Some(ReferencePoint {
                q,
                qd: [0.0; MAX_DOF],
                u: [0.0; MAX_DOF],
            });
        }
    }

    /// One cycle on a validated state.
    pub fn step(&mut self, state: &JointState) -> FastOutput {
        let t = state.header.sample_time_ns;
        let (reference, fallback) = match self.follower.sample(t) {
            Some(r) => (r, false),
            None => {
                let hold = *self.hold.get_or_insert(ReferencePoint {
                    q: state.q,
                    qd: [0.0; MAX_DOF],
                    u: [0.0; MAX_DOF],
                });
                (hold, true)
            }
        };
        self.fallback_cycles += fallback as u64;
        let mut v = [0.0; MAX_DOF];
        let mut tau = [0.0; MAX_DOF];
        self.law
            .acceleration(&reference, &state.q, &state.qd, &mut v);
        inverse_dynamics_torque(&self.nominal, &state.q, &state.qd, &v, &mut tau);
        self.tracking
            .record(&state.q[..self.dof], &reference.q[..self.dof]);
        let header = Header {
            tick: state.header.tick,
            sample_time_ns: t,
            ..Default::default()
        };
        let flags = if fallback {
            command_flags::FALLBACK_LAW
        } else {
            0
        };
        FastOutput {
            command: JointCommand {
                header,
                dof: self.dof as u32,
                flags,
                state_seq: state.header.seq,
                tau,
            },
            telemetry: Telemetry {
                header,
                dof: self.dof as u32,
                flags,
                q_ref: reference.q,
                qd_ref: reference.qd,
                v,
                aux_a: [0.0; MAX_DOF],
                aux_b: [0.0; MAX_DOF],
            },
            fallback,
        }
    }
}
