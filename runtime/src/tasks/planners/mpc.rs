//! `mpc`: seed 000's per-joint constrained MPC (Clarabel, SOC terminal set) tracking the
//! reference on the decoupled double integrators. Each joint's input bound is its share of the
//! acceleration budget ([`crate::config::rules::mpc_input_bound`]); its terminal level is the
//! largest the bounds allow along the whole reference.

use super::Planner;
use crate::config::{rules, ClockMode, ConfigError};
use crate::control::lqr::{LqDesign, TerminalLevel as Level};
use crate::control::mpc::{JointBounds, JointMpc, MpcSolverSettings, MpcStatus, SolvePath};
use crate::control::JointReference;
use crate::stats::{IterationStats, MpcReport, TerminalLevel};
use crate::tasks::{Setup, Task, Tick};
use crate::wire::{plan_status, JointState, Plan, MAX_PLAN_STEPS};

/// One MPC per joint and the account of their solves.
pub struct MpcPlanner {
    dof: usize,
    steps: usize,
    joints: Vec<JointMpc>,
    status: [u64; MpcStatus::ALL.len()],
    fallback_plans: u64,
    iterations_total: u64,
    iterations_max: u32,
    unconstrained_solves: u64,
    polished_solves: u64,
    levels: Vec<Level>,
}

fn err(field: &str, e: impl std::fmt::Display) -> ConfigError {
    ConfigError::invalid(field, "(as configured)", e.to_string())
}

/// What the reference itself uses of each bound of joint `i` over the run and one horizon
/// beyond: (|q_ref| max, |q̇_ref| max, |u_ref| max with u_ref the velocity change per step).
fn reference_extremes(
    trajectory: &dyn JointReference,
    i: usize,
    end_s: f64,
    t: f64,
) -> (f64, f64, f64) {
    let (mut q_max, mut qd_max, mut u_max) = (0.0f64, 0.0f64, 0.0f64);
    let mut tk = 0.0;
    while tk <= end_s {
        let (q, qd, _) = trajectory.sample(i, tk);
        let (_, qd1, _) = trajectory.sample(i, tk + t);
        q_max = q_max.max(q.abs());
        qd_max = qd_max.max(qd.abs());
        u_max = u_max.max(((qd1 - qd) / t).abs());
        tk += 1e-3;
    }
    (q_max, qd_max, u_max)
}

/// Build from `[slow.mpc]` and `[constraints]`.
pub fn build(setup: &Setup<'_>) -> Result<Box<dyn Planner>, ConfigError> {
    let s = setup.scenario;
    let mpc = s.slow.mpc.as_ref().ok_or_else(|| {
        ConfigError::missing("slow.mpc", "planner = \"mpc\" needs a [slow.mpc] table")
    })?;
    let c = s.constraints.as_ref().ok_or_else(|| {
        ConfigError::missing(
            "constraints",
            "planner = \"mpc\" needs [constraints] (q_max, qd_max, v_max)",
        )
    })?;
    if s.slow.plan_step_us != s.slow.timing.period_us {
        return Err(ConfigError::invalid(
            "slow.plan_step_us",
            s.slow.plan_step_us,
            format!(
                "the MPC's step T must equal slow.period_us ({})",
                s.slow.timing.period_us
            ),
        ));
    }
    let dof = s.robot.dof;
    for i in 0..dof {
        if rules::mpc_input_bound(s, i) <= 0.0 {
            return Err(ConfigError::invalid(
                format!("fast.ism.gain[{i}]"),
                rules::ism_gain(s, i),
                format!(
                    "leaves the MPC no input (constraints.v_max[{i}] = {})",
                    c.v_max[i]
                ),
            ));
        }
    }
    let t = s.slow.plan_step_ns() as f64 * 1e-9;
    let lq = LqDesign::double_integrator(t, mpc.q_weight[0], mpc.q_weight[1], mpc.r_weight)
        .map_err(|e| err("slow.mpc", e))?;
    let st = &mpc.solver;
    let settings = MpcSolverSettings {
        tolerance: st.tolerance,
        max_iter: st.max_iter,
        // Simulated time: a time bound would make the result depend on the machine's speed.
        time_limit_ms: match s.scenario.clock {
            ClockMode::Lockstep => f64::INFINITY,
            ClockMode::Realtime => st.time_limit_ms,
        },
        equilibrate: st.equilibrate,
        iterative_refinement: st.iterative_refinement,
        unconstrained_shortcut: st.unconstrained_shortcut,
        polish: st.polish,
    };
    let trajectory = setup.reference()?;
    let end_s = s.scenario.duration_s + s.slow.plan_steps as f64 * t;
    let mut joints = Vec::with_capacity(dof);
    let mut levels = Vec::with_capacity(dof);
    for i in 0..dof {
        let (q_ref_max, qd_ref_max, u_ref_max) = reference_extremes(&*trajectory, i, end_s, t);
        let u_max = rules::mpc_input_bound(s, i);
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
                .map_err(|e| err(&format!("slow.mpc (joint {i})"), e))?,
        );
        levels.push(level);
    }
    Ok(Box::new(MpcPlanner {
        dof,
        steps: s.slow.plan_steps,
        joints,
        status: [0; MpcStatus::ALL.len()],
        fallback_plans: 0,
        iterations_total: 0,
        iterations_max: 0,
        unconstrained_solves: 0,
        polished_solves: 0,
        levels,
    }))
}

impl Task for MpcPlanner {
    type Input = JointState;
    type Output = Plan;

    /// One solve per joint; a failed solve plans the saturated terminal law and flags the plan.
    /// Allocation-free on the unconstrained path; a Clarabel solve allocates its timer table
    /// once (pinned by a test).
    fn step(&mut self, _tick: Tick, state: &JointState, p: &mut Plan) {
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
            let sol = self.joints[i].solve(state.q[i], state.qd[i], &q_ref, &qd_ref, &u_ref);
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
            self.status[idx] += 1;
            self.iterations_total += sol.iterations as u64;
            self.iterations_max = self.iterations_max.max(sol.iterations);
            self.unconstrained_solves += (sol.path == SolvePath::Unconstrained) as u64;
            self.polished_solves += (sol.path == SolvePath::Polished) as u64;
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
            self.fallback_plans += 1;
        }
    }
}

impl Planner for MpcPlanner {
    fn mpc_report(&self) -> Option<MpcReport> {
        let solves: u64 = self.status.iter().sum();
        Some(MpcReport {
            solve_us: Default::default(),
            iterations: IterationStats {
                mean: self.iterations_total as f64 / solves.max(1) as f64,
                max: self.iterations_max,
            },
            status: MpcStatus::ALL
                .iter()
                .zip(self.status.iter())
                .map(|(s, n)| (s.name().to_string(), *n))
                .collect(),
            fallback_plans: self.fallback_plans,
            solves,
            unconstrained_solves: self.unconstrained_solves,
            interior_point_solves: solves - self.unconstrained_solves,
            polished_solves: self.polished_solves,
            terminal_level: self
                .levels
                .iter()
                .map(|l| TerminalLevel {
                    rho: l.rho,
                    by_input: l.by_input,
                    by_q: l.by_q,
                    by_qd: l.by_qd,
                })
                .collect(),
        })
    }
}
