use crate::config::{ConfigError, FastLaw, Scenario};
use crate::control::ism::IntegralSlidingMode;
use crate::control::lqr::LqDesign;
use crate::control::mpc::terminal_law;
use crate::control::{
    inverse_dynamics_torque, ComputedTorquePd, PlanFollower, ReferencePoint, Sinusoid,
    TrackingStats,
};
use crate::model::build::build_model;
use crate::model::linalg::{vec_from, JointVec, ZERO_VEC};
use crate::model::AnyModel;
use crate::model::Manipulator;
use crate::wire::{command_flags, Header, JointCommand, JointState, Plan, Telemetry, MAX_DOF};
use serde::Serialize;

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

/// Seed 000's inner law: `v = u + u_ISM`, u the plan's input for now (zero-order hold) or, with
/// no valid plan, the saturated terminal LQ law toward the last planned reference.
#[derive(Debug, Clone)]
struct IsmMpcLaw {
    enabled: bool,
    ism: [IntegralSlidingMode; MAX_DOF],
    lq: LqDesign,
    u_bound: JointVec,
}

// One law per process, on the stack of nothing but the task: size is irrelevant, an indirection
// in the 1 kHz path is not.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
enum Law {
    Pd(ComputedTorquePd),
    IsmMpc(IsmMpcLaw),
    OpenLoop(OpenLoopTorque),
}

/// Torque sinusoids, optionally on top of the nominal gravity torque.
#[derive(Debug, Clone, Copy)]
struct OpenLoopTorque {
    torque: Sinusoid,
    gravity_compensation: bool,
}

/// Violation sample counts per joint: |q| > q_max, |q̇| > qd_max, |v| > v_max.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct Violations {
    /// Position.
    pub q: Vec<u64>,
    /// Velocity.
    pub qd: Vec<u64>,
    /// Commanded acceleration.
    pub v: Vec<u64>,
}

/// The fast loop: follows the newest plan with its control law through inverse dynamics of the
/// nominal model; without a plan that covers the current time it runs its fallback law (PD
/// holds the last planned reference; ISM/MPC runs the terminal LQ law toward it).
#[derive(Debug, Clone)]
pub struct FastTask {
    dof: usize,
    law: Law,
    nominal: AnyModel,
    follower: PlanFollower,
    hold: Option<ReferencePoint>,
    period_s: f64,
    last_t: Option<u64>,
    bounds: Option<(JointVec, JointVec, JointVec)>,
    /// Tracking error statistics against the plan's reference.
    pub tracking: TrackingStats,
    /// Σ v² per joint (for the control-effort index E_c = RMS of v).
    effort_sq: JointVec,
    /// Largest |σ| seen per joint after the first cycle.
    pub sigma_abs_max: JointVec,
    violations: [[u64; MAX_DOF]; 3],
    /// Cycles run on the fallback law.
    pub fallback_cycles: u64,
    /// Plans adopted.
    pub plans_adopted: u64,
    /// Cycles run.
    pub cycles: u64,
}

impl FastTask {
    /// The fast loop of a (validated) scenario.
    pub fn from_scenario(s: &Scenario) -> Result<Self, ConfigError> {
        let dof = s.robot.dof;
        let law = match s.fast.law {
            FastLaw::Pd => {
                let (kp, kd, ki) = s
                    .fast
                    .pd
                    .as_ref()
                    .map(|g| (g.kp.clone(), g.kd.clone(), g.ki.clone()))
                    .unwrap_or_else(|| (vec![0.0; dof], vec![0.0; dof], vec![]));
                Law::Pd(ComputedTorquePd::new(&kp, &kd, &ki))
            }
            FastLaw::OpenLoop => {
                let m = s
                    .fast
                    .open_loop
                    .as_ref()
                    .ok_or_else(|| ConfigError::Invalid {
                        field: "fast.open_loop".into(),
                        value: "missing".into(),
                        why: "law = \"open_loop\" needs it".into(),
                    })?;
                Law::OpenLoop(OpenLoopTorque {
                    torque: Sinusoid::new(&m.amplitude, &m.omega, &m.phase, &[]),
                    gravity_compensation: m.gravity_compensation,
                })
            }
            FastLaw::IsmMpc => {
                let m = s.fast.ism.as_ref().ok_or_else(|| ConfigError::Invalid {
                    field: "fast.ism".into(),
                    value: "missing".into(),
                    why: "law = \"ism_mpc\" needs it".into(),
                })?;
                let mpc = s.slow.mpc.as_ref().ok_or_else(|| ConfigError::Invalid {
                    field: "slow.mpc".into(),
                    value: "missing".into(),
                    why: "the terminal law uses the MPC's weights".into(),
                })?;
                let lq = LqDesign::double_integrator(
                    s.slow.timing.period_us as f64 * 1e-6,
                    mpc.q_weight[0],
                    mpc.q_weight[1],
                    mpc.r_weight,
                )
                .map_err(|e| ConfigError::Invalid {
                    field: "slow.mpc".into(),
                    value: format!("{:?}", mpc.q_weight),
                    why: e.to_string(),
                })?;
                let mut ism = [IntegralSlidingMode::new(1.0, 0.0, 1.0, 0.0); MAX_DOF];
                let mut u_bound = ZERO_VEC;
                for i in 0..dof {
                    let eps = m.boundary_layer.get(i).copied().unwrap_or(0.0);
                    ism[i] = IntegralSlidingMode::new(m.c[i], m.gain[i], m.mu[i], eps);
                    u_bound[i] = s.mpc_input_bound(i);
                }
                Law::IsmMpc(IsmMpcLaw {
                    enabled: m.enabled,
                    ism,
                    lq,
                    u_bound,
                })
            }
        };
        Ok(FastTask {
            dof,
            law,
            nominal: build_model(s.nominal_model(), "nominal")?,
            follower: PlanFollower::default(),
            hold: None,
            period_s: s.fast.timing.period_us as f64 * 1e-6,
            last_t: None,
            bounds: s
                .constraints
                .as_ref()
                .map(|c| (vec_from(&c.q_max), vec_from(&c.qd_max), vec_from(&c.v_max))),
            tracking: TrackingStats::new(dof),
            effort_sq: ZERO_VEC,
            sigma_abs_max: ZERO_VEC,
            violations: [[0; MAX_DOF]; 3],
            fallback_cycles: 0,
            plans_adopted: 0,
            cycles: 0,
        })
    }

    /// Adopt a validated plan.
    pub fn on_plan(&mut self, plan: &Plan) {
        self.follower.update(plan);
        self.plans_adopted += 1;
        if let Some(q) = self.follower.terminal_reference() {
            self.hold = Some(ReferencePoint::at_rest(&q));
        }
    }

    /// Control effort E_c per joint: RMS of the commanded acceleration v.
    pub fn control_effort(&self) -> Vec<f64> {
        let n = self.cycles.max(1) as f64;
        (0..self.dof)
            .map(|i| (self.effort_sq[i] / n).sqrt())
            .collect()
    }

    /// Constraint-violation sample counts per joint.
    pub fn violations(&self) -> Violations {
        let take = |k: usize| self.violations[k][..self.dof].to_vec();
        Violations {
            q: take(0),
            qd: take(1),
            v: take(2),
        }
    }

    /// One cycle on a validated state. Allocation-free.
    pub fn step(&mut self, state: &JointState) -> FastOutput {
        let t = state.header.sample_time_ns;
        let dt = match self.last_t {
            Some(prev) if t > prev => (t - prev) as f64 * 1e-9,
            _ => self.period_s,
        };
        let first = self.last_t.is_none();
        self.last_t = Some(t);
        let (reference, fallback) = match self.follower.sample(t) {
            Some(r) => (r, false),
            None => (
                *self.hold.get_or_insert(ReferencePoint::at_rest(&state.q)),
                true,
            ),
        };
        self.fallback_cycles += fallback as u64;
        let (q, qd) = (&state.q, &state.qd);
        let mut v = ZERO_VEC;
        let mut sigma = ZERO_VEC;
        let mut u_ism = ZERO_VEC;
        match &mut self.law {
            Law::Pd(l) => {
                l.acceleration(&reference, q, qd, if fallback { 0.0 } else { dt }, &mut v)
            }
            Law::OpenLoop(_) => {}
            Law::IsmMpc(l) => {
                for i in 0..self.dof {
                    let u = if fallback {
                        terminal_law(
                            &l.lq,
                            l.u_bound[i],
                            q[i] - reference.q_ref[i],
                            qd[i] - reference.qd_ref[i],
                            reference.u_ref[i],
                        )
                    } else {
                        reference.u[i]
                    };
                    if l.enabled {
                        u_ism[i] = l.ism[i].step(q[i], qd[i], u, dt);
                        sigma[i] = l.ism[i].sigma;
                        if !first {
                            self.sigma_abs_max[i] = self.sigma_abs_max[i].max(sigma[i].abs());
                        }
                    }
                    v[i] = u + u_ism[i];
                }
            }
        }
        let mut tau = ZERO_VEC;
        match &self.law {
            Law::OpenLoop(l) => {
                if l.gravity_compensation {
                    self.nominal.gravity(q, &mut tau);
                }
                let ts = t as f64 * 1e-9;
                for i in 0..self.dof {
                    tau[i] += l.torque.sample(i, ts).0;
                }
            }
            _ => inverse_dynamics_torque(&self.nominal, q, qd, &v, &mut tau),
        }
        self.tracking
            .record(&q[..self.dof], &reference.q_ref[..self.dof]);
        self.cycles += 1;
        for i in 0..self.dof {
            self.effort_sq[i] += v[i] * v[i];
        }
        if let Some((q_max, qd_max, v_max)) = &self.bounds {
            for i in 0..self.dof {
                self.violations[0][i] += (q[i].abs() > q_max[i]) as u64;
                self.violations[1][i] += (qd[i].abs() > qd_max[i]) as u64;
                self.violations[2][i] += (v[i].abs() > v_max[i] * (1.0 + 1e-12)) as u64;
            }
        }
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
                q_ref: reference.q_ref,
                qd_ref: reference.qd_ref,
                v,
                aux_a: sigma,
                aux_b: u_ism,
            },
            fallback,
        }
    }
}
