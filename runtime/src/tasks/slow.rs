use crate::config::{ConfigError, ReferenceKind, Scenario, SlowPlanner};
use crate::control::lqr::{LqDesign, TerminalLevel};
use crate::control::mpc::{JointBounds, JointMpc, MpcStatus};
use crate::control::{QuinticTrajectory, Reference, Sinusoid};
use crate::wire::{plan_status, Header, JointState, Plan, MAX_PLAN_STEPS};
use serde::Serialize;

/// The MPC's counters, as reported.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct MpcCounters {
    /// Joint solves per status.
    pub status: std::collections::BTreeMap<&'static str, u64>,
    /// Plans with at least one joint on the fallback law.
    pub fallback_plans: u64,
    /// Σ iterations over joint solves.
    pub iterations_total: u64,
    /// Joint solves.
    pub solves: u64,
    /// Most iterations of one solve.
    pub iterations_max: u32,
    /// Terminal level ρ per joint and which bound set it.
    pub terminal_level: Vec<TerminalLevel>,
}

struct MpcPlanner {
    joints: Vec<JointMpc>,
    status: [u64; MpcStatus::ALL.len()],
    fallback_plans: u64,
    iterations_total: u64,
    iterations_max: u32,
    levels: Vec<TerminalLevel>,
}

enum Planner {
    Quintic,
    Mpc(Box<MpcPlanner>),
}

/// The slow loop: a plan over its horizon starting at the state's sample time, tracking the
/// quintic reference — the reference itself (`quintic`), or per-joint constrained MPC (`mpc`).
pub struct SlowTask {
    dof: usize,
    steps: usize,
    step_ns: u64,
    trajectory: Reference,
    planner: Planner,
    /// Plans produced.
    pub plans: u64,
}

impl core::fmt::Debug for SlowTask {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("SlowTask")
            .field("dof", &self.dof)
            .field("steps", &self.steps)
            .field("plans", &self.plans)
            .finish_non_exhaustive()
    }
}

fn mpc_err(field: &str, e: impl std::fmt::Display) -> ConfigError {
    ConfigError::Invalid {
        field: field.into(),
        value: "(as configured)".into(),
        why: e.to_string(),
    }
}

/// The reference trajectory of a (validated) scenario: what the slow loop tracks, and what a
/// report measures tracking error against.
pub fn reference(s: &Scenario) -> Reference {
    match (s.slow.reference, &s.slow.sinusoid) {
        (ReferenceKind::Sinusoid, Some(m)) => {
            Reference::Sinusoid(Sinusoid::new(&m.amplitude, &m.omega, &m.phase, &m.offset))
        }
        _ => {
            let m = s.slow.quintic.as_ref();
            let goal = m
                .map(|m| m.goal.clone())
                .unwrap_or_else(|| s.robot.q0.clone());
            let (start, dur) = m.map(|m| (m.start_s, m.move_s)).unwrap_or((0.0, 1.0));
            Reference::Quintic(QuinticTrajectory::new(&s.robot.q0, &goal, start, dur))
        }
    }
}

impl SlowTask {
    /// The slow loop of a (validated) scenario.
    pub fn from_scenario(s: &Scenario) -> Result<Self, ConfigError> {
        let trajectory = reference(s);
        let dof = s.robot.dof;
        let step_ns = s.slow.plan_step_us * 1000;
        let planner = match s.slow.planner {
            SlowPlanner::Quintic | SlowPlanner::Reference => Planner::Quintic,
            SlowPlanner::Mpc => {
                let mpc = s
                    .slow
                    .mpc
                    .as_ref()
                    .ok_or_else(|| mpc_err("slow.mpc", "missing"))?;
                let c = s
                    .constraints
                    .as_ref()
                    .ok_or_else(|| mpc_err("constraints", "missing"))?;
                let t = step_ns as f64 * 1e-9;
                let lq =
                    LqDesign::double_integrator(t, mpc.q_weight[0], mpc.q_weight[1], mpc.r_weight)
                        .map_err(|e| mpc_err("slow.mpc", e))?;
                let mut settings = mpc.solver;
                if s.scenario.clock == crate::config::ClockMode::Lockstep {
                    settings.time_limit_ms = f64::INFINITY;
                }
                let mut joints = Vec::with_capacity(dof);
                let mut levels = Vec::with_capacity(dof);
                for i in 0..dof {
                    // What the reference itself uses of each bound, over the whole run.
                    let (mut q_ref_max, mut qd_ref_max, mut u_ref_max) = (0.0f64, 0.0f64, 0.0f64);
                    let end = s.scenario.duration_s + s.slow.plan_steps as f64 * t;
                    let mut tk = 0.0;
                    while tk <= end {
                        let (q, qd, _) = trajectory.sample(i, tk);
                        let (_, qd1, _) = trajectory.sample(i, tk + t);
                        q_ref_max = q_ref_max.max(q.abs());
                        qd_ref_max = qd_ref_max.max(qd.abs());
                        u_ref_max = u_ref_max.max(((qd1 - qd) / t).abs());
                        tk += 1e-3;
                    }
                    let u_max = s.mpc_input_bound(i);
                    let level = lq.terminal_level(
                        u_max,
                        u_ref_max,
                        c.q_max[i] - q_ref_max,
                        c.qd_max[i] - qd_ref_max,
                    );
                    let bounds = JointBounds {
                        u_max,
                        q_max: c.q_max[i],
                        qd_max: c.qd_max[i],
                        rho: level.rho,
                    };
                    joints.push(
                        JointMpc::new(s.slow.plan_steps, lq, mpc.r_weight, bounds, &settings)
                            .map_err(|e| mpc_err(&format!("slow.mpc (joint {i})"), e))?,
                    );
                    levels.push(level);
                }
                Planner::Mpc(Box::new(MpcPlanner {
                    joints,
                    status: [0; MpcStatus::ALL.len()],
                    fallback_plans: 0,
                    iterations_total: 0,
                    iterations_max: 0,
                    levels,
                }))
            }
        };
        Ok(SlowTask {
            dof,
            steps: s.slow.plan_steps,
            step_ns,
            trajectory,
            planner,
            plans: 0,
        })
    }

    /// The MPC's counters (None for the quintic planner).
    pub fn mpc_counters(&self) -> Option<MpcCounters> {
        match &self.planner {
            Planner::Quintic => None,
            Planner::Mpc(m) => Some(MpcCounters {
                status: MpcStatus::ALL
                    .iter()
                    .zip(m.status.iter())
                    .map(|(s, n)| (s.name(), *n))
                    .collect(),
                fallback_plans: m.fallback_plans,
                iterations_total: m.iterations_total,
                solves: m.status.iter().sum(),
                iterations_max: m.iterations_max,
                terminal_level: m.levels.clone(),
            }),
        }
    }

    /// Plan from a validated state. The reference is sampled at the step boundaries with the
    /// input of each step the velocity change over it, so it is exact for the sampled double
    /// integrator in velocity. Allocation-free.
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
                p.q_ref[j][i] = q;
                p.qd_ref[j][i] = qd;
            }
        }
        for j in 0..self.steps {
            for i in 0..self.dof {
                p.u_ref[j][i] = (p.qd_ref[j + 1][i] - p.qd_ref[j][i]) / h;
            }
        }
        match &mut self.planner {
            Planner::Quintic => {
                p.q = p.q_ref;
                p.qd = p.qd_ref;
                p.u = p.u_ref;
            }
            Planner::Mpc(m) => {
                let n = self.steps;
                let mut any_fallback = false;
                let mut q_ref = [0.0; MAX_PLAN_STEPS + 1];
                let mut qd_ref = [0.0; MAX_PLAN_STEPS + 1];
                let mut u_ref = [0.0; MAX_PLAN_STEPS];
                for i in 0..self.dof {
                    for j in 0..=n {
                        q_ref[j] = p.q_ref[j][i];
                        qd_ref[j] = p.qd_ref[j][i];
                        if j < n {
                            u_ref[j] = p.u_ref[j][i];
                        }
                    }
                    let sol = m.joints[i].solve(state.q[i], state.qd[i], &q_ref, &qd_ref, &u_ref);
                    for j in 0..=n {
                        p.q[j][i] = sol.q[j];
                        p.qd[j][i] = sol.qd[j];
                        if j < n {
                            p.u[j][i] = sol.u[j];
                        }
                    }
                    let idx = MpcStatus::ALL
                        .iter()
                        .position(|s| *s == sol.status)
                        .unwrap_or(0);
                    m.status[idx] += 1;
                    m.iterations_total += sol.iterations as u64;
                    m.iterations_max = m.iterations_max.max(sol.iterations);
                    p.iterations = p.iterations.max(sol.iterations);
                    if sol.fallback {
                        any_fallback = true;
                        if matches!(sol.status, MpcStatus::MaxIterations | MpcStatus::MaxTime) {
                            p.status |= plan_status::LIMIT_HIT;
                        }
                    }
                }
                if any_fallback {
                    p.status |= plan_status::FALLBACK;
                    m.fallback_plans += 1;
                }
            }
        }
        self.plans += 1;
        p
    }
}
