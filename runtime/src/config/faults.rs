//! `[[faults]]`: a fault plan. Each entry says what goes wrong, where, when, for how long, and
//! what the safety contract expects to happen; the report checks it.
//!
//! ```
//! let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../config/default.toml")).unwrap();
//! let plan = "\n[[faults]]\nkind = \"kill\"\ntarget = \"slow\"\nat_s = 1.0\nrestart_after_s = 0.5\n";
//! let s = cadence::config::Scenario::from_toml(&(text.clone() + plan)).unwrap();
//! assert_eq!(s.faults[0].target, "slow");
//! // A time drawn in a window is fixed when the scenario loads, from its seed.
//! let windowed = "\n[[faults]]\nkind = \"pause\"\ntarget = \"fast\"\nwindow_s = [1.0, 2.0]\nduration_s = 0.1\n";
//! let w = cadence::config::Scenario::from_toml(&(text.clone() + windowed)).unwrap();
//! let t = w.faults[0].at_s.unwrap();
//! assert!((1.0..=2.0).contains(&t) && w.faults[0].window_s.is_none());
//! let bad = text + "\n[[faults]]\nkind = \"kill\"\ntarget = \"plant\"\nat_s = 1.0\n";
//! let err = cadence::config::Scenario::from_toml(&bad).unwrap_err();
//! assert!(err.to_string().contains("faults[0].target"));
//! ```

use super::error::{invalid, ConfigError};
use serde::{Deserialize, Serialize};

/// What goes wrong.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// SIGKILL a process; with `restart_after_s`, start it again (it rejoins the run).
    Kill,
    /// SIGSTOP a process, SIGCONT after `duration_s` (the hang case).
    Pause,
    /// Add `delay_ms` of compute to every cycle of a loop for `duration_s`.
    Delay,
    /// Lose a `share` of the messages of a channel for `duration_s`.
    Drop,
    /// Deliver a `share` of the messages of a channel `delay_ms` late.
    DelayMsgs,
    /// Corrupt a `share` of the messages of a channel (`corruption`).
    Corrupt,
    /// The sensor repeats its last reading (fresh stamps) for `duration_s`.
    Freeze,
    /// Extra sensor noise, standard deviation `magnitude` per joint, for `duration_s`.
    NoiseBurst,
    /// The payload becomes `magnitude[0]` kg (serial-chain plants).
    Payload,
    /// A matched disturbance `magnitude` (rad/s² per joint): a step, or a sinusoid of
    /// `frequency_hz`, for `duration_s` (0: to the end).
    Disturbance,
    /// A busy process pinned to `core` for `duration_s`.
    CpuLoad,
}

impl FaultKind {
    /// Every kind, in catalogue order.
    pub const ALL: [FaultKind; 11] = [
        FaultKind::Kill,
        FaultKind::Pause,
        FaultKind::Delay,
        FaultKind::Drop,
        FaultKind::DelayMsgs,
        FaultKind::Corrupt,
        FaultKind::Freeze,
        FaultKind::NoiseBurst,
        FaultKind::Payload,
        FaultKind::Disturbance,
        FaultKind::CpuLoad,
    ];

    /// Name as in the config.
    pub fn name(self) -> &'static str {
        match self {
            FaultKind::Kill => "kill",
            FaultKind::Pause => "pause",
            FaultKind::Delay => "delay",
            FaultKind::Drop => "drop",
            FaultKind::DelayMsgs => "delay_msgs",
            FaultKind::Corrupt => "corrupt",
            FaultKind::Freeze => "freeze",
            FaultKind::NoiseBurst => "noise_burst",
            FaultKind::Payload => "payload",
            FaultKind::Disturbance => "disturbance",
            FaultKind::CpuLoad => "cpu_load",
        }
    }

    /// Parse a config name.
    pub fn from_name(s: &str) -> Option<FaultKind> {
        FaultKind::ALL.into_iter().find(|k| k.name() == s)
    }

    /// Faults the launcher applies from outside (signals, extra processes); the others are
    /// applied inside the processes at the fault time.
    pub fn is_external(self) -> bool {
        matches!(
            self,
            FaultKind::Kill | FaultKind::Pause | FaultKind::CpuLoad
        )
    }
}

/// How a message is corrupted (each is one way a peer can go wrong).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Corruption {
    /// First value NaN.
    #[default]
    Nan,
    /// First value 1e30.
    Huge,
    /// `dof` one more than the run's.
    WrongDof,
    /// The sequence number of the previous message again (a replay).
    StaleSeq,
}

/// What the report checks beyond the safety contract's defaults.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Expectation {
    /// Detection within this many ms of simulated time (default: per kind, from the contract).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detect_within_ms: Option<f64>,
    /// Largest tracking error allowed during the fault, rad (default: not judged, reported).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_error: Option<f64>,
}

/// One fault of a plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    /// What goes wrong.
    pub kind: FaultKind,
    /// A process (`fast`, `slow`, `logger`), a channel (`state`, `command`, `plan`), `plant`
    /// (sensor and physics faults) or `core0`/`core1` (cpu_load).
    pub target: String,
    /// Simulated time of the fault, s. Either this or `window_s`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub at_s: Option<f64>,
    /// A window `[from, to]` s: the time is drawn in it from the scenario seed (the resolved
    /// config of the run records the time drawn).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window_s: Option<[f64; 2]>,
    /// How long the fault lasts, s (pause, delay, drop, delay_msgs, corrupt, freeze,
    /// noise_burst, disturbance, cpu_load).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub duration_s: f64,
    /// Kill: start the process again this long after the kill, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restart_after_s: Option<f64>,
    /// Delay: compute added per cycle; delay_msgs: how late, ms.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub delay_ms: f64,
    /// Drop, delay_msgs, corrupt: the share of messages hit, in (0, 1].
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub share: f64,
    /// Corrupt: how.
    #[serde(default, skip_serializing_if = "is_default")]
    pub corruption: Corruption,
    /// Noise std, disturbance amplitude (per joint), or payload mass (one value).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub magnitude: Vec<f64>,
    /// Disturbance: 0 for a step, else a sinusoid of this frequency, Hz.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub frequency_hz: f64,
    /// What the report checks beyond the contract's defaults.
    #[serde(default, skip_serializing_if = "is_default")]
    pub expect: Expectation,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

fn is_one(x: &f64) -> bool {
    *x == 1.0
}

fn is_default<T: Default + PartialEq>(x: &T) -> bool {
    *x == T::default()
}

impl FaultKind {
    /// The keys a fault of this kind takes beyond `kind`, `target`, `at_s`/`window_s` and
    /// `expect`: any other is an error (it would be ignored).
    pub fn keys(self) -> &'static [&'static str] {
        match self {
            FaultKind::Kill => &["restart_after_s"],
            FaultKind::Pause | FaultKind::Freeze | FaultKind::CpuLoad => &["duration_s"],
            FaultKind::Delay => &["duration_s", "delay_ms"],
            FaultKind::Drop => &["duration_s", "share"],
            FaultKind::DelayMsgs => &["duration_s", "share", "delay_ms"],
            FaultKind::Corrupt => &["duration_s", "share", "corruption"],
            FaultKind::NoiseBurst => &["duration_s", "magnitude"],
            FaultKind::Payload => &["magnitude"],
            FaultKind::Disturbance => &["duration_s", "magnitude", "frequency_hz"],
        }
    }
}

/// Keys every fault takes.
const COMMON_KEYS: [&str; 5] = ["kind", "target", "at_s", "window_s", "expect"];

/// Check the keys of the fault tables `faults[i]` against their kinds, before they are read:
/// a key that does not apply to its kind (`delay_ms` on a `drop`) is named.
pub fn check_fault_keys(table: &toml::Table) -> Result<(), ConfigError> {
    let Some(toml::Value::Array(faults)) = table.get("faults") else {
        return Ok(());
    };
    for (i, f) in faults.iter().enumerate() {
        let Some(f) = f.as_table() else { continue };
        check_keys_of(i, f)?;
    }
    Ok(())
}

fn check_keys_of(i: usize, f: &toml::Table) -> Result<(), ConfigError> {
    let Some(kind) = f
        .get("kind")
        .and_then(|k| k.as_str())
        .and_then(FaultKind::from_name)
    else {
        return Ok(()); // the typed reading names a missing or unknown kind
    };
    for key in f.keys() {
        if !COMMON_KEYS.contains(&key.as_str())
            && !kind.keys().contains(&key.as_str())
            && FaultSpec::KEYS.contains(&key.as_str())
        {
            return Err(invalid(
                format!("faults[{i}].{key}"),
                &f[key],
                format!(
                    "a {} fault has no {key} (it takes {})",
                    kind.name(),
                    kind.keys().join(", ")
                ),
            ));
        }
    }
    Ok(())
}

fn one() -> f64 {
    1.0
}

impl FaultSpec {
    /// Every key of a fault table.
    pub const KEYS: [&'static str; 12] = [
        "kind",
        "target",
        "at_s",
        "window_s",
        "duration_s",
        "restart_after_s",
        "delay_ms",
        "share",
        "corruption",
        "magnitude",
        "frequency_hz",
        "expect",
    ];
}

/// What a kill or a pause may target: a process of this host, this host's bridge, or the
/// other host's bridge (`remote_bridge`: carried out there by the other side's launcher, as
/// its own `bridge` fault at the same simulated time, and judged here).
pub const OUTAGE_TARGETS: [&str; 5] = ["fast", "slow", "logger", "bridge", "remote_bridge"];

/// The targets of a fault on the link between hosts.
pub const LINK_TARGETS: [&str; 2] = ["bridge", "remote_bridge"];

/// Channels a link fault may target.
pub const FAULT_CHANNELS: [&str; 3] = ["state", "command", "plan"];

impl FaultSpec {
    /// Fault time, ns of simulated time (after [`resolve_fault_times`]).
    pub fn at_ns(&self) -> u64 {
        (self.at_s.unwrap_or(0.0) * 1e9).round() as u64
    }

    /// End of the active window, ns: `at + duration` (kill: the restart, or never).
    pub fn end_ns(&self) -> u64 {
        match self.kind {
            FaultKind::Kill => match self.restart_after_s {
                Some(r) => self.at_ns() + (r * 1e9).round() as u64,
                None => u64::MAX,
            },
            FaultKind::Payload => u64::MAX,
            FaultKind::Disturbance if self.duration_s == 0.0 => u64::MAX,
            _ => self.at_ns() + (self.duration_s * 1e9).round() as u64,
        }
    }

    /// True while the fault acts at simulated time `t_ns`.
    pub fn active_at(&self, t_ns: u64) -> bool {
        t_ns >= self.at_ns() && t_ns < self.end_ns()
    }

    /// Whether the message stamped `tick` is one of the `share` hit. A pure function of the
    /// seed, the fault's index and the tick, so every receiver of a channel agrees and a run
    /// repeats exactly.
    pub fn hits(&self, seed: u64, index: usize, tick: u64) -> bool {
        if self.share >= 1.0 {
            return true;
        }
        crate::rng::SplitMix64::new(seed ^ 0xd309, ((index as u64) << 40) ^ tick).unit()
            < self.share
    }

    /// One line for logs and reports.
    pub fn describe(&self) -> String {
        format!(
            "{} {} at {:.3} s",
            self.kind.name(),
            self.target,
            self.at_s.unwrap_or(f64::NAN)
        )
    }

    fn validate(&self, i: usize, dof: usize, duration_s: f64) -> Result<(), ConfigError> {
        self.validate_target(i)?;
        self.validate_time(i, duration_s)?;
        self.validate_amounts(i, duration_s)?;
        self.validate_magnitude(i, dof)?;
        self.validate_expectation(i)
    }

    /// What a fault of this kind can act on.
    fn validate_target(&self, i: usize) -> Result<(), ConfigError> {
        let f = |name: &str| format!("faults[{i}].{name}");
        let k = self.kind;
        let targets: &[&str] = match k {
            FaultKind::Kill | FaultKind::Pause => &OUTAGE_TARGETS,
            FaultKind::Delay => &["fast", "slow"],
            FaultKind::Drop | FaultKind::Corrupt => &FAULT_CHANNELS,
            // A late measurement would need a lockstep answer that is not stamped with the tick
            // it answers; commands and plans are what a receiver holds on to anyway.
            FaultKind::DelayMsgs => &["command", "plan"],
            FaultKind::Freeze
            | FaultKind::NoiseBurst
            | FaultKind::Payload
            | FaultKind::Disturbance => &["plant"],
            FaultKind::CpuLoad => &["core0", "core1"],
        };
        if !targets.contains(&self.target.as_str()) {
            let why = if self.target == "plant" && k.is_external() {
                "the plant stands for the robot and is never killed or paused; ".to_string()
            } else {
                String::new()
            };
            return Err(invalid(
                f("target"),
                &self.target,
                format!("{why}a {} fault targets one of {targets:?}", k.name()),
            ));
        }
        Ok(())
    }

    /// When: one instant or a window, inside the run.
    fn validate_time(&self, i: usize, duration_s: f64) -> Result<(), ConfigError> {
        let f = |name: &str| format!("faults[{i}].{name}");
        match (self.at_s, self.window_s) {
            (Some(_), Some(_)) | (None, None) => {
                return Err(invalid(
                    f("at_s"),
                    self.at_s,
                    "give either at_s or window_s = [from, to]",
                ))
            }
            (Some(t), None) if !(t.is_finite() && t >= 0.0 && t < duration_s) => {
                return Err(invalid(
                    f("at_s"),
                    t,
                    format!("must be in [0, scenario.duration_s = {duration_s})"),
                ))
            }
            (None, Some([a, b]))
                if !(a.is_finite() && b.is_finite() && 0.0 <= a && a <= b && b < duration_s) =>
            {
                return Err(invalid(
                    f("window_s"),
                    [a, b],
                    format!("must satisfy 0 <= from <= to < scenario.duration_s = {duration_s}"),
                ))
            }
            _ => {}
        }
        Ok(())
    }

    /// How long, how late, how often: duration, restart, delay and share.
    fn validate_amounts(&self, i: usize, duration_s: f64) -> Result<(), ConfigError> {
        let f = |name: &str| format!("faults[{i}].{name}");
        let k = self.kind;
        let needs_duration = !matches!(
            k,
            FaultKind::Kill | FaultKind::Payload | FaultKind::Disturbance
        );
        if !(self.duration_s.is_finite() && self.duration_s >= 0.0)
            || (needs_duration && self.duration_s <= 0.0)
        {
            return Err(invalid(
                f("duration_s"),
                self.duration_s,
                format!("a {} fault needs a duration > 0 s", k.name()),
            ));
        }
        if k == FaultKind::Pause {
            let latest = self.window_s.map(|w| w[1]).or(self.at_s).unwrap_or(0.0);
            if latest + self.duration_s >= duration_s {
                return Err(invalid(
                    f("duration_s"),
                    self.duration_s,
                    format!(
                        "a pause from {latest} s must end before the run does (scenario.duration_s = {duration_s}): a process stopped at the end cannot finish"
                    ),
                ));
            }
        }
        if let Some(r) = self.restart_after_s {
            if k != FaultKind::Kill || !(r.is_finite() && r > 0.0) {
                return Err(invalid(
                    f("restart_after_s"),
                    r,
                    "only a kill restarts, after a positive time",
                ));
            }
        }
        if matches!(k, FaultKind::Delay | FaultKind::DelayMsgs)
            && !(self.delay_ms.is_finite() && self.delay_ms > 0.0 && self.delay_ms <= 10_000.0)
        {
            return Err(invalid(
                f("delay_ms"),
                self.delay_ms,
                "must be in (0, 10000] ms",
            ));
        }
        if !(self.share.is_finite() && self.share > 0.0 && self.share <= 1.0) {
            return Err(invalid(f("share"), self.share, "must be in (0, 1]"));
        }
        Ok(())
    }

    /// How much: a magnitude per joint, one payload mass, or none.
    fn validate_magnitude(&self, i: usize, dof: usize) -> Result<(), ConfigError> {
        let f = |name: &str| format!("faults[{i}].{name}");
        let k = self.kind;
        let m = &self.magnitude;
        match k {
            FaultKind::NoiseBurst | FaultKind::Disturbance => {
                super::check_vec(&f("magnitude"), m, dof, |x| x >= 0.0, ">= 0")?
            }
            FaultKind::Payload
                if m.len() != 1 || !(m[0].is_finite() && (0.0..=1000.0).contains(&m[0])) =>
            {
                return Err(invalid(
                    f("magnitude"),
                    m,
                    "a payload fault gives one mass in [0, 1000] kg",
                ));
            }
            FaultKind::Payload => {}
            _ if !m.is_empty() => {
                return Err(invalid(
                    f("magnitude"),
                    m,
                    format!("a {} fault has no magnitude", k.name()),
                ))
            }
            _ => {}
        }
        Ok(())
    }

    /// The frequency of a periodic fault and what the campaign expects of the run.
    fn validate_expectation(&self, i: usize) -> Result<(), ConfigError> {
        let f = |name: &str| format!("faults[{i}].{name}");
        if !(self.frequency_hz.is_finite() && self.frequency_hz >= 0.0) {
            return Err(invalid(
                f("frequency_hz"),
                self.frequency_hz,
                "must be >= 0",
            ));
        }
        if let Some(d) = self.expect.detect_within_ms {
            if !(d.is_finite() && d > 0.0) {
                return Err(invalid(f("expect.detect_within_ms"), d, "must be > 0"));
            }
        }
        if let Some(e) = self.expect.max_error {
            if !(e.is_finite() && e > 0.0) {
                return Err(invalid(f("expect.max_error"), e, "must be > 0"));
            }
        }
        Ok(())
    }
}

/// Check every fault of a plan against the scenario's dof and duration. Whether the plant can
/// take a fault (a payload step needs a model with a tool point) is the task registry's check.
pub fn validate_faults(
    faults: &[FaultSpec],
    dof: usize,
    duration_s: f64,
) -> Result<(), ConfigError> {
    for (i, fault) in faults.iter().enumerate() {
        fault.validate(i, dof, duration_s)?;
    }
    Ok(())
}

/// Draw the time of every fault given as a window, from `seed`; afterwards each has `at_s`.
pub fn resolve_fault_times(faults: &mut [FaultSpec], seed: u64) {
    for (i, f) in faults.iter_mut().enumerate() {
        if let (None, Some([a, b])) = (f.at_s, f.window_s) {
            let mut rng = crate::rng::SplitMix64::new(seed ^ 0xfa17, i as u64);
            // Millisecond resolution, so the time is exact in the resolved config.
            let t = a + (b - a) * rng.unit();
            f.at_s = Some((t * 1000.0).round() / 1000.0);
            f.window_s = None;
        }
    }
}

/// Parse a fault given on the command line, `kind=kill,target=slow,at_s=2,restart_after_s=1`
/// (lists as `magnitude=[1,2,3]`), into a spec (validated with the scenario afterwards).
pub fn parse_fault_arg(arg: &str) -> Result<FaultSpec, ConfigError> {
    spec_of(arg, fault_table(arg)?)
}

/// The table of a command-line fault.
fn fault_table(arg: &str) -> Result<toml::Table, ConfigError> {
    let mut table = toml::Table::new();
    let mut rest = arg;
    while !rest.is_empty() {
        let (key, after) = rest.split_once('=').ok_or_else(|| {
            invalid(
                "--fault",
                arg,
                "expected key=value pairs separated by commas",
            )
        })?;
        // A bracketed list may contain commas.
        let (value, next) = if after.starts_with('[') {
            match after.find(']') {
                Some(end) => (&after[..=end], after[end + 1..].trim_start_matches(',')),
                None => return Err(invalid("--fault", arg, "unclosed '['")),
            }
        } else {
            match after.split_once(',') {
                Some((v, n)) => (v, n),
                None => (after, ""),
            }
        };
        let key = key.trim();
        // Names stay names (`corruption=nan` is not the float NaN).
        let parsed: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {value}")) {
            Ok(mut t) if !matches!(key, "kind" | "target" | "corruption") => {
                t.remove("v").unwrap_or(toml::Value::String(value.into()))
            }
            _ => toml::Value::String(value.trim().to_string()),
        };
        if let Some(sub) = key.strip_prefix("expect.") {
            let e = table
                .entry("expect")
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            if let Some(t) = e.as_table_mut() {
                t.insert(sub.to_string(), parsed);
            }
        } else {
            table.insert(key.to_string(), parsed);
        }
        rest = next;
    }
    Ok(table)
}

fn spec_of(arg: &str, table: toml::Table) -> Result<FaultSpec, ConfigError> {
    toml::Value::Table(table)
        .try_into()
        .map_err(|e: toml::de::Error| invalid("--fault", arg, e.message().to_string()))
}

/// [`parse_fault_arg`] for the fault that becomes `faults[index]`: its keys are checked
/// against its kind too, and named with that index.
pub fn parse_fault_arg_at(arg: &str, index: usize) -> Result<FaultSpec, ConfigError> {
    let table = fault_table(arg)?;
    check_keys_of(index, &table)?;
    spec_of(arg, table)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(text: &str) -> FaultSpec {
        parse_fault_arg(text).expect(text)
    }

    #[test]
    fn command_line_faults_parse_with_lists_and_expectations() {
        let f = spec("kind=disturbance,target=plant,at_s=1.5,magnitude=[1, 2, 3],frequency_hz=2,expect.max_error=0.1");
        assert_eq!(f.kind, FaultKind::Disturbance);
        assert_eq!(f.magnitude, vec![1.0, 2.0, 3.0]);
        assert_eq!(f.at_s, Some(1.5));
        assert_eq!(f.expect.max_error, Some(0.1));
        let f = spec(
            "kind=corrupt,target=command,at_s=1,duration_s=0.5,share=0.1,corruption=stale_seq",
        );
        assert_eq!(f.corruption, Corruption::StaleSeq);
        let f = spec("kind=corrupt,target=command,at_s=1,duration_s=0.5,corruption=nan");
        assert_eq!(f.corruption, Corruption::Nan);
        assert!(parse_fault_arg("kind=explode,target=slow,at_s=1").is_err());
        assert!(parse_fault_arg("kind").is_err());
    }

    #[test]
    fn every_invalid_field_is_named() {
        let cases = [
            ("kind=kill,target=plant,at_s=1", "faults[0].target"),
            ("kind=pause,target=slow,at_s=1", "faults[0].duration_s"),
            ("kind=kill,target=slow,at_s=9", "faults[0].at_s"),
            ("kind=kill,target=slow", "faults[0].at_s"),
            (
                "kind=kill,target=slow,window_s=[3, 1]",
                "faults[0].window_s",
            ),
            (
                "kind=drop,target=state,at_s=1,duration_s=1,share=0",
                "faults[0].share",
            ),
            (
                "kind=delay,target=slow,at_s=1,duration_s=1",
                "faults[0].delay_ms",
            ),
            (
                "kind=noise_burst,target=plant,at_s=1,duration_s=1,magnitude=[1]",
                "faults[0].magnitude",
            ),
            (
                "kind=pause,target=slow,at_s=1,duration_s=1,restart_after_s=1",
                "faults[0].restart_after_s",
            ),
            (
                "kind=cpu_load,target=core7,at_s=1,duration_s=1",
                "faults[0].target",
            ),
        ];
        for (arg, field) in cases {
            let err = validate_faults(&[spec(arg)], 3, 5.0).unwrap_err();
            assert!(err.to_string().contains(field), "{arg}: {err}");
        }
        let ok = spec("kind=payload,target=plant,at_s=1,magnitude=[2]");
        validate_faults(&[ok], 3, 5.0).unwrap();
    }

    #[test]
    fn a_key_that_does_not_apply_to_its_kind_and_a_pause_past_the_end_are_named() {
        let base = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../config/default.toml"
        ))
        .unwrap();
        let mut s = crate::config::Scenario::from_toml(&base).unwrap();
        for (arg, field) in [
            (
                "kind=drop,target=command,at_s=1,duration_s=0.5,delay_ms=30",
                "faults[0].delay_ms",
            ),
            (
                "kind=kill,target=slow,at_s=1,duration_s=0.5",
                "faults[0].duration_s",
            ),
            (
                "kind=payload,target=plant,at_s=1,magnitude=[1],share=0.5",
                "faults[0].share",
            ),
            (
                "kind=freeze,target=plant,at_s=1,duration_s=0.1,corruption=nan",
                "faults[0].corruption",
            ),
            (
                "kind=pause,target=slow,at_s=4,duration_s=2",
                "faults[0].duration_s",
            ),
            (
                "kind=pause,target=fast,window_s=[1, 4.5],duration_s=0.6",
                "faults[0].duration_s",
            ),
        ] {
            let e = s.clone().add_faults(&[arg.into()]).unwrap_err().to_string();
            assert!(e.contains(field), "{arg}: {e}");
        }
        // In a file the same.
        let text = format!(
            "{base}\n[[faults]]\nkind = \"drop\"\ntarget = \"plan\"\nat_s = 1.0\nduration_s = 0.5\nfrequency_hz = 2.0\n"
        );
        let e = crate::config::Scenario::from_toml(&text)
            .unwrap_err()
            .to_string();
        assert!(e.contains("faults[0].frequency_hz"), "{e}");
        // The resolved scenario writes a fault's defaults out, so it reads back.
        s.add_faults(&["kind=drop,target=plan,at_s=1,duration_s=0.5".into()])
            .unwrap();
        assert_eq!(crate::config::Scenario::from_toml(&s.to_toml()).unwrap(), s);
    }

    #[test]
    fn window_times_are_drawn_from_the_seed_inside_the_window() {
        let mut a = vec![spec("kind=kill,target=slow,window_s=[1, 2]"); 4];
        let mut b = a.clone();
        resolve_fault_times(&mut a, 7);
        resolve_fault_times(&mut b, 7);
        assert_eq!(a, b);
        for f in &a {
            let t = f.at_s.unwrap();
            assert!((1.0..=2.0).contains(&t) && f.window_s.is_none());
        }
        assert_ne!(a[0].at_s, a[1].at_s);
        let mut c = vec![spec("kind=kill,target=slow,window_s=[1, 2]")];
        resolve_fault_times(&mut c, 8);
        assert_ne!(c[0].at_s, a[0].at_s);
    }

    #[test]
    fn hits_take_about_the_share_and_agree_between_receivers() {
        let f = spec("kind=drop,target=command,at_s=0,duration_s=1,share=0.2");
        let n = (0..100_000).filter(|&t| f.hits(3, 0, t)).count();
        assert!((19_000..21_000).contains(&n), "{n}");
        assert_eq!(f.hits(3, 0, 1234), f.hits(3, 0, 1234));
        let windows = spec("kind=kill,target=slow,at_s=1,restart_after_s=0.5");
        assert!(windows.active_at(1_200_000_000) && !windows.active_at(1_500_000_000));
    }
}
