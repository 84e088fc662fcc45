//! Scenario configuration: TOML, every field checked before any process starts.
//!
//! Unknown keys are errors (a typo must not silently fall back to a default). Every check names
//! the field by its TOML path and the offending value.
//!
//! ```
//! let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../config/double-integrator.toml")).unwrap();
//! let s = cadence::config::Scenario::from_toml(&text).unwrap();
//! assert_eq!(s.robot.dof, 3);
//! let bad = text.replacen("period_us = 1000", "period_us = 0", 1);
//! let err = cadence::config::Scenario::from_toml(&bad).unwrap_err();
//! assert!(err.to_string().contains("plant.period_us"));
//! ```

mod faults;
mod robot;

pub use faults::*;
pub use robot::*;

use crate::wire::MAX_PLAN_STEPS;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// How simulated time advances.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClockMode {
    /// Wall-clock paced on CLOCK_MONOTONIC: timing is measured.
    Realtime,
    /// Simulated time, as fast as possible, deterministic: each tick waits for its inputs.
    Lockstep,
}

impl ClockMode {
    /// Name as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            ClockMode::Realtime => "realtime",
            ClockMode::Lockstep => "lockstep",
        }
    }

    /// Parse a command-line name.
    pub fn from_name(s: &str) -> Option<ClockMode> {
        match s {
            "realtime" => Some(ClockMode::Realtime),
            "lockstep" => Some(ClockMode::Lockstep),
            _ => None,
        }
    }
}

/// A whole scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name, description, duration, default clock.
    pub scenario: ScenarioSection,
    /// The robot (plant model and its initial state).
    pub robot: RobotSection,
    /// The controller's nominal model (default: the robot's model with nominal parameters,
    /// without friction, disturbance or payload).
    #[serde(default)]
    pub nominal: Option<ModelSpec>,
    /// The plant loop.
    pub plant: PlantSection,
    /// The fast loop.
    pub fast: FastSection,
    /// The slow loop.
    pub slow: SlowSection,
    /// The logger loop.
    #[serde(default)]
    pub logger: LoggerSection,
    /// Operating constraints the controllers keep and the report counts violations of.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub constraints: Option<ConstraintsSection>,
    /// Real-time requests (used in the realtime clock only).
    #[serde(default)]
    pub realtime: RealtimeSection,
    /// Lockstep settings.
    #[serde(default)]
    pub lockstep: LockstepSection,
    /// The fault plan (empty: a clean run).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<FaultSpec>,
}

/// `[scenario]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSection {
    /// Short name, used in reports.
    pub name: String,
    /// One line for people.
    #[serde(default)]
    pub description: String,
    /// Simulated duration, s.
    pub duration_s: f64,
    /// Clock when the command line does not choose one.
    #[serde(default = "default_clock")]
    pub clock: ClockMode,
    /// Seed of every random choice in the scenario.
    #[serde(default)]
    pub seed: u64,
}

fn default_clock() -> ClockMode {
    ClockMode::Lockstep
}

/// Placement and timing shared by every loop section.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoopTiming {
    /// Period, µs.
    pub period_us: u64,
    /// Release offset from the epoch, µs (< period).
    #[serde(default)]
    pub phase_us: u64,
    /// Relative deadline, µs (default: the period).
    #[serde(default)]
    pub deadline_us: Option<u64>,
    /// Core to pin to (realtime clock).
    #[serde(default)]
    pub core: Option<usize>,
    /// SCHED_FIFO priority 1..=99 (realtime clock, when granted); absent: normal policy.
    #[serde(default)]
    pub priority: Option<i32>,
}

impl LoopTiming {
    /// Period, ns.
    pub fn period_ns(&self) -> u64 {
        self.period_us * 1000
    }
    /// Phase, ns.
    pub fn phase_ns(&self) -> u64 {
        self.phase_us * 1000
    }
    /// Deadline, ns.
    pub fn deadline_ns(&self) -> u64 {
        self.deadline_us.unwrap_or(self.period_us) * 1000
    }
}

/// `[plant]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantSection {
    /// Timing and placement.
    #[serde(flatten)]
    pub timing: LoopTiming,
    /// RK4 sub-steps per period.
    #[serde(default = "default_substeps")]
    pub substeps: u32,
    /// No fresh command for this long → safe torque (nominal gravity compensation + damping).
    #[serde(default = "default_watchdog_ms")]
    pub watchdog_ms: f64,
    /// Joint damping of the safe torque, N·m·s/rad (default 10 per joint).
    #[serde(default)]
    pub safe_damping: Vec<f64>,
}

fn default_watchdog_ms() -> f64 {
    5.0
}

fn default_substeps() -> u32 {
    10
}

/// `[constraints]`: per joint, |q| ≤ q_max, |q̇| ≤ qd_max, |v| ≤ v_max (v the commanded
/// acceleration of the decoupled double integrators).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstraintsSection {
    /// Position bound, rad.
    pub q_max: Vec<f64>,
    /// Velocity bound, rad/s.
    pub qd_max: Vec<f64>,
    /// Acceleration-input bound, rad/s².
    pub v_max: Vec<f64>,
}

/// Fast-loop control laws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FastLaw {
    /// Computed-torque PD on the plan with its acceleration as feedforward.
    Pd,
    /// Inverse dynamics with the nominal model, v = u_MPC + u_ISM (seed 000).
    IsmMpc,
    /// Open-loop torque sinusoids (`[fast.open_loop]`).
    OpenLoop,
}

/// `[fast.ism]`: the integral sliding mode of seed 000.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IsmSection {
    /// false: v = u_MPC alone (the comparison's "MPC alone").
    #[serde(default = "yes_ism")]
    pub enabled: bool,
    /// Surface slope c per joint, 1/s.
    pub c: Vec<f64>,
    /// Switching gain U_max per joint, rad/s².
    pub gain: Vec<f64>,
    /// Equivalent-control filter time constant μ per joint, s.
    pub mu: Vec<f64>,
    /// Boundary layer ε per joint (0 or absent: pure sign, the seed's law).
    #[serde(default)]
    pub boundary_layer: Vec<f64>,
}

fn yes_ism() -> bool {
    true
}

/// `[fast.pd]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PdGains {
    /// Position gain per joint, 1/s².
    pub kp: Vec<f64>,
    /// Velocity gain per joint, 1/s.
    pub kd: Vec<f64>,
    /// Integral gain per joint, 1/s³ (absent: PD).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ki: Vec<f64>,
}

/// `[fast]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FastSection {
    /// Timing and placement.
    #[serde(flatten)]
    pub timing: LoopTiming,
    /// Which law.
    pub law: FastLaw,
    /// Gains of the PD law.
    #[serde(default)]
    pub pd: Option<PdGains>,
    /// The sliding mode of the ISM/MPC law.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ism: Option<IsmSection>,
    /// The open-loop torque.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub open_loop: Option<OpenLoopSection>,
}

/// Slow-loop planners.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SlowPlanner {
    /// Publish the reference itself (`reference` selects it).
    Reference,
    /// The same as `reference` with the quintic (kept for older scenario files).
    Quintic,
    /// Per-joint constrained MPC tracking the reference (seed 000).
    Mpc,
}

/// Which reference the slow loop tracks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ReferenceKind {
    /// `[slow.quintic]`: a rest-to-rest move from `robot.q0` to `goal`, then hold.
    #[default]
    Quintic,
    /// `[slow.sinusoid]`: `offset + amplitude sin(omega t + phase)` per joint.
    Sinusoid,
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

/// `[fast.open_loop]`: τ = amplitude · sin(omega t + phase) (+ ĝ(q) with gravity compensation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpenLoopSection {
    /// Torque amplitude per joint.
    pub amplitude: Vec<f64>,
    /// Angular frequency per joint, rad/s.
    pub omega: Vec<f64>,
    /// Phase per joint, rad.
    #[serde(default)]
    pub phase: Vec<f64>,
    /// Add the nominal gravity torque (so a lift does not fall).
    #[serde(default)]
    pub gravity_compensation: bool,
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
    pub solver: crate::control::mpc::MpcSolverSettings,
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

/// `[slow]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlowSection {
    /// Timing and placement.
    #[serde(flatten)]
    pub timing: LoopTiming,
    /// Which planner.
    pub planner: SlowPlanner,
    /// Steps of each published plan.
    #[serde(default = "default_plan_steps")]
    pub plan_steps: usize,
    /// Length of one plan step, µs.
    pub plan_step_us: u64,
    /// Quintic planner settings (for `mpc`: the reference it tracks).
    #[serde(default)]
    pub quintic: Option<QuinticMove>,
    /// MPC settings.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mpc: Option<MpcSection>,
    /// Which reference (default: the quintic).
    #[serde(default)]
    pub reference: ReferenceKind,
    /// Sinusoid reference settings.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sinusoid: Option<SinusoidSection>,
}

fn default_plan_steps() -> usize {
    MAX_PLAN_STEPS
}

/// `[logger]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoggerSection {
    /// Timing and placement.
    #[serde(flatten)]
    pub timing: LoopTiming,
}

impl Default for LoggerSection {
    fn default() -> Self {
        LoggerSection {
            timing: LoopTiming {
                period_us: 10_000,
                phase_us: 0,
                deadline_us: None,
                core: None,
                priority: None,
            },
        }
    }
}

/// `[realtime]`
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RealtimeSection {
    /// Ask for SCHED_FIFO at each loop's `priority`.
    #[serde(default = "yes")]
    pub sched_fifo: bool,
    /// Ask for mlockall.
    #[serde(default = "yes")]
    pub mlockall: bool,
    /// Hold /dev/cpu_dma_latency at 0.
    #[serde(default = "yes")]
    pub cpu_dma_latency: bool,
    /// Busy-spin before each release, µs (0: sleep only).
    #[serde(default)]
    pub spin_us: u64,
    /// Timer slack, ns.
    #[serde(default = "one")]
    pub timer_slack_ns: u64,
}

fn yes() -> bool {
    true
}
fn one() -> u64 {
    1
}

impl Default for RealtimeSection {
    fn default() -> Self {
        RealtimeSection {
            sched_fifo: true,
            mlockall: true,
            cpu_dma_latency: true,
            spin_us: 0,
            timer_slack_ns: 1,
        }
    }
}

/// `[lockstep]`
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LockstepSection {
    /// How long a tick waits for an input before the peer is declared dead, ms (wall clock).
    #[serde(default = "default_timeout_ms")]
    pub timeout_ms: u64,
}

fn default_timeout_ms() -> u64 {
    3000
}

impl Default for LockstepSection {
    fn default() -> Self {
        LockstepSection {
            timeout_ms: default_timeout_ms(),
        }
    }
}

/// A configuration error: which field, which value, what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config {path}: {reason}")]
    Read {
        /// Path.
        path: String,
        /// OS reason.
        reason: String,
    },
    /// Not valid TOML, a missing or unknown key, or a wrong type (the message names the key).
    #[error("config is not a valid scenario: {0}")]
    Parse(String),
    /// A value outside its allowed range.
    #[error("config field `{field}` = {value}: {why}")]
    Invalid {
        /// TOML path of the field.
        field: String,
        /// The value as written.
        value: String,
        /// What is allowed.
        why: String,
    },
}

fn invalid(
    field: impl Into<String>,
    value: impl core::fmt::Debug,
    why: impl Into<String>,
) -> ConfigError {
    ConfigError::Invalid {
        field: field.into(),
        value: format!("{value:?}"),
        why: why.into(),
    }
}

impl Scenario {
    /// Parse and validate TOML text.
    pub fn from_toml(text: &str) -> Result<Scenario, ConfigError> {
        let mut s: Scenario =
            toml::from_str(text).map_err(|e| ConfigError::Parse(e.to_string()))?;
        s.validate()?;
        resolve_fault_times(&mut s.faults, s.scenario.seed);
        Ok(s)
    }

    /// Read, parse and validate a file. A `chain_file` is read relative to the scenario file
    /// and inlined, so the resolved scenario is self-contained.
    pub fn load(path: &Path) -> Result<Scenario, ConfigError> {
        Scenario::load_with(path, &[])
    }

    /// [`Scenario::load`] with overrides `dotted.key=value` (value in TOML syntax, e.g.
    /// `fast.ism.boundary_layer=[0.05, 0.05, 0.05]` or `scenario.seed=7`), applied before
    /// validation, so an override is checked like the file.
    pub fn load_with(path: &Path, overrides: &[String]) -> Result<Scenario, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Read {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        let mut table: toml::Table =
            toml::from_str(&text).map_err(|e| ConfigError::Parse(e.to_string()))?;
        for o in overrides {
            apply_override(&mut table, o)?;
        }
        let mut s: Scenario = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| ConfigError::Parse(e.to_string()))?;
        let base = path.parent().unwrap_or(Path::new("."));
        s.robot.model.inline_chain_file(base, "robot")?;
        if let Some(n) = &mut s.nominal {
            n.inline_chain_file(base, "nominal")?;
        }
        s.validate()?;
        // Fault times drawn in a window are fixed here, from the seed, wherever the scenario
        // is loaded, so every process and the report agree on them.
        resolve_fault_times(&mut s.faults, s.scenario.seed);
        Ok(s)
    }

    /// The resolved scenario as TOML (what a run directory records).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot serialise: {e}\n"))
    }

    /// Plant ticks in the run: states 0..=ticks are produced.
    pub fn ticks(&self) -> u64 {
        (self.scenario.duration_s * 1e6 / self.plant.timing.period_us as f64).round() as u64
    }

    /// Plant ticks per slow-loop period.
    pub fn slow_ratio(&self) -> u64 {
        self.slow.timing.period_us / self.plant.timing.period_us
    }

    /// The controller's nominal model spec: `[nominal]` or the robot's own model.
    pub fn nominal_model(&self) -> &ModelSpec {
        self.nominal.as_ref().unwrap_or(&self.robot.model)
    }

    /// Joint damping of the plant's safe torque.
    pub fn safe_damping(&self) -> Vec<f64> {
        if self.plant.safe_damping.is_empty() {
            vec![10.0; self.robot.dof]
        } else {
            self.plant.safe_damping.clone()
        }
    }

    /// The ISM's switching gain U_max of joint `i` (0 without ISM settings).
    pub fn ism_gain(&self, i: usize) -> f64 {
        self.fast
            .ism
            .as_ref()
            .and_then(|m| m.gain.get(i).copied())
            .unwrap_or(0.0)
    }

    /// The MPC's input bound of joint `i`: v_max − U_max, the ISM keeps the rest. The same
    /// bound with ISM switched off, so the comparison changes one thing only.
    pub fn mpc_input_bound(&self, i: usize) -> f64 {
        let v = self
            .constraints
            .as_ref()
            .and_then(|c| c.v_max.get(i).copied())
            .unwrap_or(f64::INFINITY);
        v - self.ism_gain(i)
    }

    /// Initial velocities, with zeros where absent.
    pub fn qd0(&self) -> Vec<f64> {
        if self.robot.qd0.is_empty() {
            vec![0.0; self.robot.dof]
        } else {
            self.robot.qd0.clone()
        }
    }

    /// Check every field; the first problem found is returned.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let sc = &self.scenario;
        if sc.name.trim().is_empty() {
            return Err(invalid("scenario.name", &sc.name, "must not be empty"));
        }
        if !(sc.duration_s.is_finite() && sc.duration_s > 0.0 && sc.duration_s <= 86_400.0) {
            return Err(invalid(
                "scenario.duration_s",
                sc.duration_s,
                "must be in (0, 86400] s",
            ));
        }

        let n = self.robot.validate()?;
        if let Some(nominal) = &self.nominal {
            nominal.validate("nominal", n)?;
        }
        check_timing("plant", &self.plant.timing)?;
        check_timing("fast", &self.fast.timing)?;
        check_timing("slow", &self.slow.timing)?;
        check_timing("logger", &self.logger.timing)?;
        let w = self.plant.watchdog_ms;
        if !(w.is_finite() && w > 0.0) {
            return Err(invalid("plant.watchdog_ms", w, "must be > 0"));
        }
        if !self.plant.safe_damping.is_empty() {
            check_vec(
                "plant.safe_damping",
                &self.plant.safe_damping,
                n,
                |v| v >= 0.0,
                ">= 0",
            )?;
        }
        if self.plant.substeps == 0 || self.plant.substeps > 1000 {
            return Err(invalid(
                "plant.substeps",
                self.plant.substeps,
                "must be in 1..=1000",
            ));
        }
        if self.fast.timing.period_us != self.plant.timing.period_us {
            return Err(invalid(
                "fast.period_us",
                self.fast.timing.period_us,
                format!(
                    "must equal plant.period_us ({})",
                    self.plant.timing.period_us
                ),
            ));
        }
        if !self
            .slow
            .timing
            .period_us
            .is_multiple_of(self.plant.timing.period_us)
        {
            return Err(invalid(
                "slow.period_us",
                self.slow.timing.period_us,
                format!(
                    "must be a multiple of plant.period_us ({})",
                    self.plant.timing.period_us
                ),
            ));
        }
        if self.ticks() == 0 {
            return Err(invalid(
                "scenario.duration_s",
                sc.duration_s,
                "is shorter than one plant period",
            ));
        }

        if let Some(c) = &self.constraints {
            check_vec("constraints.q_max", &c.q_max, n, |v| v > 0.0, "> 0")?;
            check_vec("constraints.qd_max", &c.qd_max, n, |v| v > 0.0, "> 0")?;
            check_vec("constraints.v_max", &c.v_max, n, |v| v > 0.0, "> 0")?;
        }
        match self.fast.law {
            FastLaw::Pd => {
                let g = self.fast.pd.as_ref().ok_or_else(|| {
                    invalid("fast.pd", "missing", "law = \"pd\" needs a [fast.pd] table")
                })?;
                check_vec("fast.pd.kp", &g.kp, n, |v| v >= 0.0, ">= 0")?;
                check_vec("fast.pd.kd", &g.kd, n, |v| v >= 0.0, ">= 0")?;
                if !g.ki.is_empty() {
                    check_vec("fast.pd.ki", &g.ki, n, |v| v >= 0.0, ">= 0")?;
                }
            }
            FastLaw::OpenLoop => {
                let m = self.fast.open_loop.as_ref().ok_or_else(|| {
                    invalid(
                        "fast.open_loop",
                        "missing",
                        "law = \"open_loop\" needs a [fast.open_loop] table",
                    )
                })?;
                check_vec(
                    "fast.open_loop.amplitude",
                    &m.amplitude,
                    n,
                    |_| true,
                    "finite",
                )?;
                check_vec("fast.open_loop.omega", &m.omega, n, |v| v >= 0.0, ">= 0")?;
                if !m.phase.is_empty() {
                    check_vec("fast.open_loop.phase", &m.phase, n, |_| true, "finite")?;
                }
            }
            FastLaw::IsmMpc => {
                let m = self.fast.ism.as_ref().ok_or_else(|| {
                    invalid(
                        "fast.ism",
                        "missing",
                        "law = \"ism_mpc\" needs a [fast.ism] table",
                    )
                })?;
                check_vec("fast.ism.c", &m.c, n, |v| v > 0.0, "> 0")?;
                check_vec("fast.ism.gain", &m.gain, n, |v| v >= 0.0, ">= 0")?;
                check_vec("fast.ism.mu", &m.mu, n, |v| v > 0.0, "> 0")?;
                if !m.boundary_layer.is_empty() {
                    check_vec(
                        "fast.ism.boundary_layer",
                        &m.boundary_layer,
                        n,
                        |v| v >= 0.0,
                        ">= 0",
                    )?;
                }
                if self.slow.planner != SlowPlanner::Mpc {
                    return Err(invalid(
                        "fast.law",
                        "ism_mpc",
                        "needs slow.planner = \"mpc\"",
                    ));
                }
            }
        }

        let s = &self.slow;
        if s.plan_steps == 0 || s.plan_steps > MAX_PLAN_STEPS {
            return Err(invalid(
                "slow.plan_steps",
                s.plan_steps,
                format!("must be in 1..={MAX_PLAN_STEPS}"),
            ));
        }
        if s.plan_step_us == 0 {
            return Err(invalid("slow.plan_step_us", s.plan_step_us, "must be > 0"));
        }
        if s.plan_step_us * s.plan_steps as u64 <= s.timing.period_us {
            return Err(invalid(
                "slow.plan_steps",
                s.plan_steps,
                format!(
                    "plan horizon {} µs must exceed slow.period_us ({}) or every plan goes stale before the next",
                    s.plan_step_us * s.plan_steps as u64,
                    s.timing.period_us
                ),
            ));
        }
        if s.planner == SlowPlanner::Quintic && s.reference != ReferenceKind::Quintic {
            return Err(invalid(
                "slow.reference",
                s.reference,
                "planner = \"quintic\" publishes the quintic; use planner = \"reference\"",
            ));
        }
        match s.reference {
            ReferenceKind::Quintic => {
                let m = s.quintic.as_ref().ok_or_else(|| {
                    invalid(
                        "slow.quintic",
                        "missing",
                        "the reference is the quintic: add a [slow.quintic] table",
                    )
                })?;
                check_vec("slow.quintic.goal", &m.goal, n, |_| true, "finite")?;
                if !(m.move_s.is_finite() && m.move_s > 0.0) {
                    return Err(invalid("slow.quintic.move_s", m.move_s, "must be > 0"));
                }
                if !(m.start_s.is_finite() && m.start_s >= 0.0) {
                    return Err(invalid("slow.quintic.start_s", m.start_s, "must be >= 0"));
                }
            }
            ReferenceKind::Sinusoid => {
                let m = s.sinusoid.as_ref().ok_or_else(|| {
                    invalid(
                        "slow.sinusoid",
                        "missing",
                        "reference = \"sinusoid\" needs a [slow.sinusoid] table",
                    )
                })?;
                check_vec(
                    "slow.sinusoid.amplitude",
                    &m.amplitude,
                    n,
                    |_| true,
                    "finite",
                )?;
                check_vec("slow.sinusoid.omega", &m.omega, n, |v| v >= 0.0, ">= 0")?;
                if !m.phase.is_empty() {
                    check_vec("slow.sinusoid.phase", &m.phase, n, |_| true, "finite")?;
                }
                if !m.offset.is_empty() {
                    check_vec("slow.sinusoid.offset", &m.offset, n, |_| true, "finite")?;
                }
            }
        }

        if s.planner == SlowPlanner::Mpc {
            let m = s.mpc.as_ref().ok_or_else(|| {
                invalid(
                    "slow.mpc",
                    "missing",
                    "planner = \"mpc\" needs a [slow.mpc] table",
                )
            })?;
            let c = self.constraints.as_ref().ok_or_else(|| {
                invalid(
                    "constraints",
                    "missing",
                    "planner = \"mpc\" needs [constraints] (q_max, qd_max, v_max)",
                )
            })?;
            if s.quintic.is_none() {
                return Err(invalid(
                    "slow.quintic",
                    "missing",
                    "planner = \"mpc\" tracks a [slow.quintic] reference",
                ));
            }
            if s.plan_step_us != s.timing.period_us {
                return Err(invalid(
                    "slow.plan_step_us",
                    s.plan_step_us,
                    format!(
                        "the MPC's step T must equal slow.period_us ({})",
                        s.timing.period_us
                    ),
                ));
            }
            if !(m.q_weight.iter().all(|w| w.is_finite() && *w >= 0.0)
                && m.q_weight.iter().sum::<f64>() > 0.0)
            {
                return Err(invalid(
                    "slow.mpc.q_weight",
                    m.q_weight,
                    "must be >= 0 and not both 0",
                ));
            }
            if !(m.r_weight.is_finite() && m.r_weight > 0.0) {
                return Err(invalid("slow.mpc.r_weight", m.r_weight, "must be > 0"));
            }
            let st = &m.solver;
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
            for i in 0..n {
                let bound = self.mpc_input_bound(i);
                if bound <= 0.0 {
                    return Err(invalid(
                        format!("fast.ism.gain[{i}]"),
                        self.ism_gain(i),
                        format!(
                            "leaves the MPC no input (constraints.v_max[{i}] = {})",
                            c.v_max[i]
                        ),
                    ));
                }
            }
        }
        let rt = &self.realtime;
        if rt.spin_us >= self.plant.timing.period_us {
            return Err(invalid(
                "realtime.spin_us",
                rt.spin_us,
                "must be shorter than the plant period",
            ));
        }
        if self.lockstep.timeout_ms == 0 {
            return Err(invalid("lockstep.timeout_ms", 0, "must be > 0"));
        }
        validate_faults(
            &self.faults,
            n,
            sc.duration_s,
            self.robot.model.model == ModelKind::SerialChain,
        )?;
        Ok(())
    }

    /// Faults that one clock cannot apply: a compute delay of the fast loop is a wall-clock
    /// effect (in lockstep the plant would simply wait for it).
    pub fn check_faults_for_clock(&self, clock: ClockMode) -> Result<(), ConfigError> {
        for (i, f) in self.faults.iter().enumerate() {
            if clock == ClockMode::Lockstep && f.kind == FaultKind::Delay && f.target == "fast" {
                return Err(invalid(
                    format!("faults[{i}].target"),
                    &f.target,
                    "a compute delay of the fast loop needs the realtime clock (lockstep emulates delays of the slow loop only)",
                ));
            }
        }
        Ok(())
    }

    /// Add faults given on the command line (`--fault kind=...,target=...`), draw the times of
    /// windowed faults from the scenario seed, and validate the result.
    pub fn add_faults(&mut self, args: &[String]) -> Result<(), ConfigError> {
        for a in args {
            self.faults.push(parse_fault_arg(a)?);
        }
        self.validate()?;
        resolve_fault_times(&mut self.faults, self.scenario.seed);
        Ok(())
    }
}

/// Set `dotted.key=value` in a TOML table, creating intermediate tables.
fn apply_override(table: &mut toml::Table, o: &str) -> Result<(), ConfigError> {
    let bad = |why: &str| ConfigError::Invalid {
        field: "--set".into(),
        value: format!("{o:?}"),
        why: why.into(),
    };
    let (key, value) = o.split_once('=').ok_or_else(|| bad("expected KEY=VALUE"))?;
    let key = key.trim();
    let path: Vec<&str> = key.split('.').collect();
    if path.iter().any(|p| p.is_empty()) {
        return Err(bad("the key must be dotted names like fast.ism.gain"));
    }
    let value: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {}", value.trim())) {
        Ok(mut t) => t.remove("v").ok_or_else(|| bad("no value"))?,
        // A bare word is a string (e.g. scenario.clock=lockstep).
        Err(_) => toml::Value::String(value.trim().to_string()),
    };
    let mut t = table;
    for part in &path[..path.len() - 1] {
        let entry = t
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = entry
            .as_table_mut()
            .ok_or_else(|| bad(&format!("'{part}' is not a table")))?;
    }
    t.insert(path[path.len() - 1].to_string(), value);
    Ok(())
}

pub(crate) fn check_vec(
    field: &str,
    v: &[f64],
    n: usize,
    ok: impl Fn(f64) -> bool,
    what: &str,
) -> Result<(), ConfigError> {
    if v.len() != n {
        return Err(invalid(
            field,
            v,
            format!("must have robot.dof = {n} entries, has {}", v.len()),
        ));
    }
    for (i, &x) in v.iter().enumerate() {
        if !x.is_finite() || !ok(x) {
            return Err(invalid(
                format!("{field}[{i}]"),
                x,
                format!("must be finite and {what}"),
            ));
        }
    }
    Ok(())
}

fn check_timing(section: &str, t: &LoopTiming) -> Result<(), ConfigError> {
    if t.period_us == 0 || t.period_us > 10_000_000 {
        return Err(invalid(
            format!("{section}.period_us"),
            t.period_us,
            "must be in 1..=10000000 µs",
        ));
    }
    if t.phase_us >= t.period_us {
        return Err(invalid(
            format!("{section}.phase_us"),
            t.phase_us,
            format!("must be less than {section}.period_us ({})", t.period_us),
        ));
    }
    if let Some(d) = t.deadline_us {
        if d == 0 || d > t.period_us {
            return Err(invalid(
                format!("{section}.deadline_us"),
                d,
                format!("must be in 1..={} (the period)", t.period_us),
            ));
        }
    }
    if let Some(p) = t.priority {
        if !(1..=99).contains(&p) {
            return Err(invalid(
                format!("{section}.priority"),
                p,
                "must be in 1..=99",
            ));
        }
    }
    if let Some(c) = t.core {
        if c >= 1024 {
            return Err(invalid(
                format!("{section}.core"),
                c,
                "must be a core index < 1024",
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> String {
        std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../config/double-integrator.toml"
        ))
        .unwrap()
    }

    fn err_of(text: &str) -> String {
        Scenario::from_toml(text).unwrap_err().to_string()
    }

    #[test]
    fn the_shipped_scenario_is_valid() {
        let s = Scenario::from_toml(&base()).unwrap();
        assert_eq!(s.ticks(), 5000);
        assert_eq!(s.slow_ratio(), 20);
        // A round trip through the resolved TOML gives the same scenario.
        assert_eq!(Scenario::from_toml(&s.to_toml()).unwrap(), s);
    }

    #[test]
    fn bad_values_name_their_field_and_value() {
        let cases = [
            (
                "duration_s = 5.0",
                "duration_s = -1.0",
                "scenario.duration_s",
                "-1.0",
            ),
            ("dof = 3", "dof = 17", "robot.dof", "17"),
            (
                "tau_max = [200.0, 200.0, 200.0]",
                "tau_max = [200.0, 0.0, 200.0]",
                "robot.tau_max[1]",
                "0.0",
            ),
            (
                "q0 = [0.0, 0.0, 0.0]",
                "q0 = [0.0, 0.0]",
                "robot.q0",
                "[0.0, 0.0]",
            ),
            ("substeps = 10", "substeps = 0", "plant.substeps", "0"),
            ("phase_us = 250", "phase_us = 1000", "fast.phase_us", "1000"),
            (
                "period_us = 20000",
                "period_us = 20500",
                "slow.period_us",
                "20500",
            ),
            ("priority = 70", "priority = 120", "slow.priority", "120"),
            (
                "kp = [400.0, 400.0, 400.0]",
                "kp = [400.0, -1.0, 400.0]",
                "fast.pd.kp[1]",
                "-1.0",
            ),
            ("plan_steps = 32", "plan_steps = 1", "slow.plan_steps", "1"),
            ("move_s = 2.0", "move_s = 0.0", "slow.quintic.move_s", "0.0"),
        ];
        for (from, to, field, value) in cases {
            let text = base();
            assert!(text.contains(from), "fixture lacks {from}");
            let msg = err_of(&text.replacen(from, to, 1));
            assert!(msg.contains(field), "{msg} should name {field}");
            assert!(msg.contains(value), "{msg} should show {value}");
        }
    }

    #[test]
    fn unknown_and_missing_keys_are_errors_naming_the_key() {
        let msg = err_of(&base().replace("substeps = 10", "substeps = 10\nsubstep = 3"));
        assert!(msg.contains("substep"), "{msg}");
        let msg = err_of(&base().replace("dof = 3\n", ""));
        assert!(msg.contains("dof"), "{msg}");
        let msg = err_of(&base().replace("law = \"pd\"", "law = \"lqr\""));
        assert!(msg.contains("lqr"), "{msg}");
    }

    #[test]
    fn overrides_apply_before_validation_and_name_themselves_when_malformed() {
        let dir = std::env::temp_dir().join(format!("cadence-cfg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("s.toml");
        std::fs::write(&path, base()).unwrap();
        let s = Scenario::load_with(
            &path,
            &[
                "scenario.seed=7".into(),
                "fast.pd.kp=[1.0, 2.0, 3.0]".into(),
                "scenario.clock=lockstep".into(),
            ],
        )
        .unwrap();
        assert_eq!(s.scenario.seed, 7);
        assert_eq!(s.fast.pd.as_ref().unwrap().kp, vec![1.0, 2.0, 3.0]);
        assert_eq!(s.scenario.clock, ClockMode::Lockstep);
        let e = Scenario::load_with(&path, &["plant.period_us=0".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("plant.period_us"), "{e}");
        let e = Scenario::load_with(&path, &["nonsense".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("--set") && e.contains("KEY=VALUE"), "{e}");
        let e = Scenario::load_with(&path, &["scenario.name.x=1".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a table"), "{e}");
        let _ = std::fs::remove_dir_all(dir);
    }

    #[test]
    fn a_law_without_its_table_is_rejected() {
        let text = base();
        let start = text.find("[fast.pd]").unwrap();
        let end = start + text[start..].find("\n\n").unwrap();
        let msg = err_of(&format!("{}{}", &text[..start], &text[end..]));
        assert!(msg.contains("fast.pd"), "{msg}");
    }
}

#[cfg(test)]
mod fuzz {
    use super::*;
    use crate::rng::SplitMix64;

    /// Random edits of the shipped scenarios: the validator never panics, and whatever it
    /// rejects it rejects with a message naming a field (or the TOML key that failed to parse).
    #[test]
    fn mutated_configs_never_panic_and_every_rejection_names_its_field() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/");
        let values = [
            "0",
            "-1",
            "1e308",
            "-1e308",
            "nan",
            "inf",
            "\"x\"",
            "[]",
            "[1.0]",
            "true",
            "1000000000",
            "0.0",
            "-0.5",
        ];
        let mut rng = SplitMix64::new(99, 0);
        let (mut rejected, mut accepted) = (0, 0);
        for file in [
            "default.toml",
            "double-integrator.toml",
            "prrr-mpc-ism.toml",
            "puma560-pd.toml",
        ] {
            let text = std::fs::read_to_string(format!("{dir}{file}")).unwrap();
            let lines: Vec<&str> = text.lines().collect();
            let assignments: Vec<usize> = (0..lines.len())
                .filter(|&i| lines[i].contains(" = ") && !lines[i].trim_start().starts_with('#'))
                .collect();
            for _ in 0..150 {
                let mut edited: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
                for _ in 0..(1 + rng.next_u64() % 3) {
                    let i = assignments[(rng.next_u64() % assignments.len() as u64) as usize];
                    let key = edited[i].split(" = ").next().unwrap().to_string();
                    let v = values[(rng.next_u64() % values.len() as u64) as usize];
                    edited[i] = format!("{key} = {v}");
                }
                let mutated = edited.join("\n");
                // Chain files are not inlined from text: only scenarios without chain_file.
                if mutated.contains("chain_file") {
                    continue;
                }
                match std::panic::catch_unwind(|| Scenario::from_toml(&mutated)) {
                    Err(_) => panic!("validator panicked on:\n{mutated}"),
                    Ok(Ok(_)) => accepted += 1,
                    Ok(Err(e)) => {
                        rejected += 1;
                        let msg = e.to_string();
                        let names_field = match &e {
                            ConfigError::Invalid { field, .. } => {
                                !field.is_empty() && msg.contains(field.as_str())
                            }
                            ConfigError::Parse(p) => {
                                p.contains("line")
                                    || p.contains("missing field")
                                    || p.contains("unknown")
                                    || p.contains("invalid")
                            }
                            ConfigError::Read { .. } => false,
                        };
                        assert!(
                            names_field,
                            "rejection does not name its field: {msg}\n--- config ---\n{mutated}"
                        );
                    }
                }
            }
        }
        assert!(
            rejected > 100,
            "the mutations should mostly be invalid ({rejected} rejected, {accepted} accepted)"
        );
    }
}
