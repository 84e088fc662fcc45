//! `[slow]`: the slow loop, which planner it runs and which reference it tracks (names in the
//! task catalog), and the sections the runtime's own planners and references read.

use super::error::{check_optional_vec, check_vec, invalid, ConfigError};
use super::sections::PluginSections;
use super::timing::LoopTiming;
use crate::dims::MAX_PLAN_STEPS;
use serde::{Deserialize, Serialize};

/// What releases a realtime cycle of the slow loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SlowRelease {
    /// The launcher decides: `arrival` on the side of a split run without the plant (its
    /// host's clock has its own origin), `clock` everywhere else.
    #[default]
    Auto,
    /// The loop's own clock: `phase_us` after every `period_us` from the run epoch.
    Clock,
    /// The arrival of the state of a planning tick (every `period_us` of plant ticks): the
    /// loop polls every `arrival_poll_us` and plans at once, whatever the clocks say.
    Arrival,
}

impl SlowRelease {
    /// The name the file uses.
    pub fn name(self) -> &'static str {
        match self {
            SlowRelease::Auto => "auto",
            SlowRelease::Clock => "clock",
            SlowRelease::Arrival => "arrival",
        }
    }
}

/// `[slow.sinusoid]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SinusoidSection {
    /// Amplitude per joint.
    pub amplitude: Vec<f64>,
    /// Angular frequency per joint, rad/s.
    pub omega: Vec<f64>,
    /// Phase per joint, rad.
    #[serde(default)]
    pub phase: Vec<f64>,
    /// Offset per joint.
    #[serde(default)]
    pub offset: Vec<f64>,
}

/// `[slow.quintic]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuinticMove {
    /// Goal positions.
    pub goal: Vec<f64>,
    /// Duration of the move, s.
    pub move_s: f64,
    /// Start of the move, s.
    #[serde(default)]
    pub start_s: f64,
}

/// `[slow.mpc.solver]`: Clarabel settings of the MPC (the defaults are what was measured, see
/// docs/seed-000.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSection {
    /// Absolute and relative gap and feasibility tolerance.
    #[serde(default = "default_tol")]
    pub tolerance: f64,
    /// Iteration bound.
    #[serde(default = "default_max_iter")]
    pub max_iter: u32,
    /// Time bound per solve, ms (realtime clock only: lockstep runs bound iterations alone,
    /// so their result never depends on the machine's speed).
    #[serde(default = "default_time_limit_ms")]
    pub time_limit_ms: f64,
    /// Ruiz equilibration.
    #[serde(default)]
    pub equilibrate: bool,
    /// Iterative refinement of the KKT solves.
    #[serde(default)]
    pub iterative_refinement: bool,
    /// Try the unconstrained minimiser first: when it keeps every constraint it is the
    /// optimum and Clarabel is not called (see docs/performance.md). Off: Clarabel solves
    /// every problem.
    #[serde(default = "default_shortcut")]
    pub unconstrained_shortcut: bool,
    /// Refine Clarabel's answer on its active set (Newton on the KKT conditions, accepted only
    /// as a verified KKT point): u₀ to rounding instead of to the tolerance's square root.
    #[serde(default = "default_shortcut")]
    pub polish: bool,
}

fn default_shortcut() -> bool {
    true
}

fn default_tol() -> f64 {
    1e-6
}
fn default_max_iter() -> u32 {
    50
}
fn default_time_limit_ms() -> f64 {
    5.0
}

impl Default for SolverSection {
    fn default() -> Self {
        SolverSection {
            tolerance: default_tol(),
            max_iter: default_max_iter(),
            time_limit_ms: default_time_limit_ms(),
            equilibrate: false,
            iterative_refinement: false,
            unconstrained_shortcut: default_shortcut(),
            polish: default_shortcut(),
        }
    }
}

/// `[slow.mpc]`: weights and solver settings of the per-joint MPC.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MpcSection {
    /// Q = diag(q_weight[0], q_weight[1]) on the position and velocity error.
    pub q_weight: [f64; 2],
    /// R on (u − u_ref).
    pub r_weight: f64,
    /// Clarabel settings.
    #[serde(default)]
    pub solver: SolverSection,
}

impl MpcSection {
    /// Check the weights and the solver settings.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(self.q_weight.iter().all(|w| w.is_finite() && *w >= 0.0)
            && self.q_weight.iter().sum::<f64>() > 0.0)
        {
            return Err(invalid(
                "slow.mpc.q_weight",
                self.q_weight,
                "must be >= 0 and not both 0",
            ));
        }
        if !(self.r_weight.is_finite() && self.r_weight > 0.0) {
            return Err(invalid("slow.mpc.r_weight", self.r_weight, "must be > 0"));
        }
        let st = &self.solver;
        if !(st.tolerance.is_finite() && st.tolerance > 0.0 && st.tolerance < 1e-2) {
            return Err(invalid(
                "slow.mpc.solver.tolerance",
                st.tolerance,
                "must be in (0, 1e-2)",
            ));
        }
        if st.max_iter == 0 {
            return Err(invalid("slow.mpc.solver.max_iter", 0, "must be > 0"));
        }
        if st.time_limit_ms.is_nan() || st.time_limit_ms <= 0.0 {
            return Err(invalid(
                "slow.mpc.solver.time_limit_ms",
                st.time_limit_ms,
                "must be > 0",
            ));
        }
        Ok(())
    }
}

/// `[slow]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlowSection {
    /// Timing and placement (the file has its keys at the section's top level).
    pub timing: LoopTiming,
    /// The planner's name in the task registry (`reference`, `quintic`, `mpc`, ...).
    pub planner: String,
    /// Steps of each published plan.
    #[serde(default = "default_plan_steps")]
    pub plan_steps: usize,
    /// Length of one plan step, µs.
    pub plan_step_us: u64,
    /// The quintic reference.
    #[serde(default)]
    pub quintic: Option<QuinticMove>,
    /// MPC settings.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mpc: Option<MpcSection>,
    /// Which reference, by its name in the catalog (default `quintic`, `[slow.quintic]`).
    #[serde(default = "default_reference")]
    pub reference: String,
    /// Sinusoid reference settings.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sinusoid: Option<SinusoidSection>,
    /// What releases a realtime cycle: `auto` (default), `clock` or `arrival` (lockstep
    /// cycles are always released by the plant's ticks).
    #[serde(default)]
    pub release: SlowRelease,
    /// How often a loop released by arrival looks for the state, µs (default 250: a state
    /// waits at most that long, well inside the 20 ms cycle, and the loop wakes 4000 times a
    /// second instead of 50).
    #[serde(default = "default_arrival_poll_us")]
    pub arrival_poll_us: u64,
    /// The sections of references and planners config does not know (`[slow.<key>]`), as
    /// written: each parses its own.
    #[serde(skip)]
    pub plugins: PluginSections,
}

fn default_reference() -> String {
    "quintic".into()
}

fn default_plan_steps() -> usize {
    MAX_PLAN_STEPS
}

fn default_arrival_poll_us() -> u64 {
    250
}

impl SlowSection {
    /// The section's own tables: a `[slow.<key>]` table of another key is a plug-in's own.
    pub const TABLES: &'static [&'static str] = &["timing", "quintic", "mpc", "sinusoid"];

    /// Length of one plan step, ns.
    pub fn plan_step_ns(&self) -> u64 {
        self.plan_step_us * 1000
    }

    /// Time one plan covers, ns.
    pub fn horizon_ns(&self) -> u64 {
        self.plan_step_ns() * self.plan_steps as u64
    }

    /// Check the section for `n` coordinates.
    pub fn validate(&self, n: usize) -> Result<(), ConfigError> {
        self.timing.validate("slow")?;
        if !(10..=self.timing.period_us.max(10)).contains(&self.arrival_poll_us) {
            return Err(invalid(
                "slow.arrival_poll_us",
                self.arrival_poll_us,
                format!("must be in 10..={} (slow.period_us)", self.timing.period_us),
            ));
        }
        if self.planner.trim().is_empty() {
            return Err(invalid(
                "slow.planner",
                &self.planner,
                "must name a planner",
            ));
        }
        if self.plan_steps == 0 || self.plan_steps > MAX_PLAN_STEPS {
            return Err(invalid(
                "slow.plan_steps",
                self.plan_steps,
                format!("must be in 1..={MAX_PLAN_STEPS} (MAX_PLAN_STEPS, the wire's capacity)"),
            ));
        }
        if self.plan_step_us == 0 {
            return Err(invalid(
                "slow.plan_step_us",
                self.plan_step_us,
                "must be > 0",
            ));
        }
        if self.horizon_ns() <= self.timing.period_ns() {
            return Err(invalid(
                "slow.plan_steps",
                self.plan_steps,
                format!(
                    "plan horizon {} µs must exceed slow.period_us ({}) or every plan goes stale before the next",
                    self.horizon_ns() / 1000,
                    self.timing.period_us
                ),
            ));
        }
        if let Some(m) = &self.quintic {
            check_vec("slow.quintic.goal", &m.goal, n, |_| true, "finite")?;
            if !(m.move_s.is_finite() && m.move_s > 0.0) {
                return Err(invalid("slow.quintic.move_s", m.move_s, "must be > 0"));
            }
            if !(m.start_s.is_finite() && m.start_s >= 0.0) {
                return Err(invalid("slow.quintic.start_s", m.start_s, "must be >= 0"));
            }
        }
        if let Some(m) = &self.mpc {
            m.validate()?;
        }
        if let Some(m) = &self.sinusoid {
            check_vec(
                "slow.sinusoid.amplitude",
                &m.amplitude,
                n,
                |_| true,
                "finite",
            )?;
            check_vec("slow.sinusoid.omega", &m.omega, n, |v| v >= 0.0, ">= 0")?;
            check_optional_vec("slow.sinusoid.phase", &m.phase, n, |_| true, "finite")?;
            check_optional_vec("slow.sinusoid.offset", &m.offset, n, |_| true, "finite")?;
        }
        if self.reference.trim().is_empty() {
            return Err(invalid(
                "slow.reference",
                &self.reference,
                "must name a reference",
            ));
        }
        Ok(())
    }
}
