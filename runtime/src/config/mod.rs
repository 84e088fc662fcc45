//! Scenario configuration: plain data from TOML, every field checked before any process
//! starts.
//!
//! Each section checks its own fields ([`robot`], [`plant`], [`fast`], [`slow`], [`host`],
//! [`faults`]); the rules that span sections live in [`rules`]. Which model, law and planner a
//! name means, and whether the tables they need are there, is the task registry's part
//! (`cadence::tasks::registry`): config knows names and numbers, not what they build.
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

mod bridge;
mod error;
mod fast;
mod faults;
mod host;
mod overrides;
mod parse;
mod plant;
mod robot;
pub mod rules;
mod sections;
mod slow;
mod timing;

pub use bridge::*;
pub use error::{check_optional_vec, check_vec, ConfigError};
pub use fast::*;
pub use faults::*;
pub use host::*;
pub use overrides::apply_override;
pub use plant::*;
pub use robot::*;
pub use sections::{parse_table, PluginSections, PLUGIN_PARENTS};
pub use slow::*;
pub use timing::LoopTiming;

use error::invalid;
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
    /// The live view (off by default).
    #[serde(default)]
    pub live: LiveSection,
    /// The Zenoh bridge to other hosts (off by default).
    #[serde(default)]
    pub bridge: BridgeSection,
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

impl ScenarioSection {
    /// Check the section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.name.trim().is_empty() {
            return Err(invalid("scenario.name", &self.name, "must not be empty"));
        }
        if !(self.duration_s.is_finite() && self.duration_s > 0.0 && self.duration_s <= 86_400.0) {
            return Err(invalid(
                "scenario.duration_s",
                self.duration_s,
                "must be in (0, 86400] s",
            ));
        }
        Ok(())
    }
}

impl Scenario {
    /// The core `role`'s loop is placed on, if the scenario places it.
    pub fn core_of(&self, role: crate::wire::Role) -> Option<usize> {
        use crate::wire::Role;
        match role {
            Role::Plant => self.plant.timing.core,
            Role::Fast => self.fast.timing.core,
            Role::Slow => self.slow.timing.core,
            Role::Logger => self.logger.timing.core,
            Role::Live => self.live.timing.core,
            Role::Bridge => self.bridge.timing.core,
            _ => None,
        }
    }

    /// Parse and validate TOML text.
    pub fn from_toml(text: &str) -> Result<Scenario, ConfigError> {
        let mut s = Scenario::from_file_table(parse::table(text)?)?;
        s.validate()?;
        resolve_fault_times(&mut s.faults, s.scenario.seed);
        Ok(s)
    }

    /// A scenario from the file's table: the loops' timing keys nested, the plug-in sections
    /// taken out and kept as written (see [`PluginSections`]), the rest parsed.
    fn from_file_table(mut table: toml::Table) -> Result<Scenario, ConfigError> {
        check_fault_keys(&table)?;
        parse::nest_timing(&mut table)?;
        let mut take = |name: &str, known: &[&str]| match table.get_mut(name) {
            Some(toml::Value::Table(t)) => PluginSections::take_from(t, known),
            _ => PluginSections::default(),
        };
        let robot = take("robot", RobotSection::TABLES);
        let nominal = take("nominal", ModelSpec::TABLES);
        let fast = take("fast", FastSection::TABLES);
        let slow = take("slow", SlowSection::TABLES);
        let mut s: Scenario = parse::from_table(table)?;
        s.robot.plugins = robot;
        if let Some(n) = s.nominal.as_mut() {
            n.plugins = nominal;
        }
        s.fast.plugins = fast;
        s.slow.plugins = slow;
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
        let mut table = parse::table(&text)?;
        for o in overrides {
            apply_override(&mut table, o)?;
        }
        let mut s = Scenario::from_file_table(table)?;
        let base = path.parent().unwrap_or(Path::new("."));
        s.robot.inline_chain_file(base)?;
        if let Some(n) = &mut s.nominal {
            n.inline_chain_file(base, "nominal")?;
        }
        s.validate()?;
        // Fault times drawn in a window are fixed here, from the seed, wherever the scenario
        // is loaded, so every process and the report agree on them.
        resolve_fault_times(&mut s.faults, s.scenario.seed);
        Ok(s)
    }

    /// The resolved scenario as TOML (what a run directory records), the plug-in sections
    /// where the file had them.
    pub fn to_toml(&self) -> String {
        match toml::Table::try_from(self) {
            Ok(mut t) => {
                let mut put = |name: &str, p: &PluginSections| {
                    if let Some(toml::Value::Table(section)) = t.get_mut(name) {
                        p.write_into(section);
                    }
                };
                put("robot", &self.robot.plugins);
                if let Some(n) = &self.nominal {
                    put("nominal", &n.plugins);
                }
                put("fast", &self.fast.plugins);
                put("slow", &self.slow.plugins);
                parse::flatten_timing(&mut t);
                t.to_string()
            }
            Err(e) => format!("# cannot serialise: {e}\n"),
        }
    }

    /// Plant ticks in the run: states 0..=ticks are produced.
    pub fn ticks(&self) -> u64 {
        rules::ticks(self)
    }

    /// Plant ticks per slow-loop period.
    pub fn slow_ratio(&self) -> u64 {
        rules::slow_ratio(self)
    }

    /// The controller's nominal model spec: `[nominal]` or the robot's own model.
    pub fn nominal_model(&self) -> ModelSpec {
        self.nominal
            .clone()
            .unwrap_or_else(|| self.robot.model_spec())
    }

    /// Initial velocities, with zeros where absent.
    pub fn qd0(&self) -> Vec<f64> {
        if self.robot.qd0.is_empty() {
            vec![0.0; self.robot.dof]
        } else {
            self.robot.qd0.clone()
        }
    }

    /// Check every section, then the rules between them; the first problem found is returned.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.scenario.validate()?;
        let (n, m) = self.robot.validate()?;
        if let Some(nominal) = &self.nominal {
            nominal.validate("nominal", n)?;
        }
        self.plant.validate()?;
        self.fast.validate(n, m)?;
        self.slow.validate(n)?;
        self.logger.timing.validate("logger")?;
        self.live.validate()?;
        self.bridge.validate()?;
        if let Some(c) = &self.constraints {
            c.validate(n)?;
        }
        self.lockstep.validate()?;
        rules::check(self)?;
        validate_faults(&self.faults, n, self.scenario.duration_s)?;
        if let Some((i, f)) = self
            .faults
            .iter()
            .enumerate()
            .find(|(_, f)| LINK_TARGETS.contains(&f.target.as_str()) && !self.bridge.enabled())
        {
            return Err(invalid(
                format!("faults[{i}].target"),
                &f.target,
                "this run has no bridge ([bridge] exports or imports nothing)",
            ));
        }
        Ok(())
    }

    /// Faults that one clock cannot apply: a compute delay of the fast loop is a wall-clock
    /// effect (in lockstep the plant would simply wait for it).
    pub fn check_faults_for_clock(&self, clock: ClockMode) -> Result<(), ConfigError> {
        for (i, f) in self.faults.iter().enumerate() {
            if clock == ClockMode::Lockstep && LINK_TARGETS.contains(&f.target.as_str()) {
                return Err(invalid(
                    format!("faults[{i}].target"),
                    &f.target,
                    "a fault of the link needs the realtime clock (a lockstep run across hosts waits for every answer)",
                ));
            }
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
            let spec = parse_fault_arg_at(a, self.faults.len())?;
            self.faults.push(spec);
        }
        self.validate()?;
        resolve_fault_times(&mut self.faults, self.scenario.seed);
        Ok(())
    }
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
    fn a_fault_of_the_link_needs_a_bridge_and_the_realtime_clock() {
        let mut s = Scenario::from_toml(&base()).unwrap();
        let fault = "kind=pause,target=remote_bridge,at_s=1,duration_s=0.5".to_string();
        let e = s
            .clone()
            .add_faults(std::slice::from_ref(&fault))
            .unwrap_err();
        assert!(e.to_string().contains("faults[0].target"), "{e}");
        assert!(e.to_string().contains("no bridge"), "{e}");
        s.bridge.listen = vec!["tcp/127.0.0.1:7447".into()];
        s.bridge.export = vec!["state".into()];
        s.add_faults(&[fault]).unwrap();
        assert!(s.check_faults_for_clock(ClockMode::Realtime).is_ok());
        let e = s.check_faults_for_clock(ClockMode::Lockstep).unwrap_err();
        assert!(e.to_string().contains("realtime clock"), "{e}");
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
            (
                "substeps = 10",
                "substeps = 10\nwatchdog_ms = 1e9",
                "plant.watchdog_ms",
                "1000000000",
            ),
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
                            ConfigError::Unknown { keys, .. } => {
                                keys.iter().all(|k| msg.contains(k.as_str()))
                            }
                            ConfigError::Missing { field } | ConfigError::Type { field, .. } => {
                                !field.is_empty() && msg.contains(field.as_str())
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
