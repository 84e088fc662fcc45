//! `report.json` as types: one struct per section, written with serde and read back with the
//! same types wherever a report is read (a rebuild, a comparison, a sweep, a campaign, an
//! experiment's command). A field a reader needs and does not find is a named error, never a
//! silent zero: every section is required in the file (a section a run has not is written as
//! `null`, and a `null` is read as `None`, which the reader must handle by name).
//!
//! The keys and their meanings are the ones outside readers use; [`REPORT_SCHEMA`] says which
//! layout a file has. An experiment's section stands at its own key beside these
//! ([`Report::experiments`]), typed by the experiment.

use super::verdicts::FaultOutcome;
use crate::config::ClockMode;
use crate::stats::{
    BridgeResults, FastResults, LiveResults, LoggerResults, MpcReport, Percentiles, PlantResults,
    SlowResults, TrackingSummary, Violations,
};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer, Serialize};
use std::collections::BTreeMap;

/// Layout version of `report.json`: 2 adds `seed003` and types every section; every key of
/// layout 1 stands where it stood.
pub const REPORT_SCHEMA: u32 = 2;

/// An `Option` that must be present in the file (as a value or as `null`): serde reads a
/// missing `Option` field as `None`, which would hide a truncated or renamed section.
fn present<'de, D, T>(d: D) -> Result<Option<T>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    Option::<T>::deserialize(d)
}

/// A run's `report.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Layout version ([`REPORT_SCHEMA`]).
    pub schema: u32,
    /// The scenario's name.
    pub scenario: String,
    /// Its one line for people.
    pub description: String,
    /// The clock the run ran on.
    pub clock: ClockMode,
    /// Simulated duration, s.
    pub duration_s: f64,
    /// Wall-clock seconds from the start to the end of the control processes.
    pub wall_s: f64,
    /// Run id, hexadecimal.
    pub run_id: String,
    /// No process failed, none was interrupted, every process left its statistics.
    pub complete: bool,
    /// Why not complete, and every fault whose expected outcome failed.
    pub problems: Vec<String>,
    /// The machine and what it granted.
    pub machine: Machine,
    /// Each loop's timing, by role.
    pub loops: BTreeMap<String, LoopReport>,
    /// Latency across the processes.
    pub ipc: Ipc,
    /// Tracking per joint, from the fast loop's statistics or, without them, the recording.
    #[serde(deserialize_with = "present")]
    pub tracking: Option<Tracking>,
    /// Constraint violations per joint.
    #[serde(deserialize_with = "present")]
    pub constraints: Option<Violations>,
    /// The MPC's account, for a run whose slow loop solves one.
    #[serde(deserialize_with = "present")]
    pub mpc: Option<MpcReport>,
    /// The fast loop's law: its step time and, for a law with a sliding surface, |σ|.
    #[serde(deserialize_with = "present")]
    pub ism: Option<LawReport>,
    /// The plant's results.
    #[serde(deserialize_with = "present")]
    pub plant: Option<PlantResults>,
    /// The fast loop's results.
    #[serde(deserialize_with = "present")]
    pub fast: Option<FastResults>,
    /// The slow loop's results.
    #[serde(deserialize_with = "present")]
    pub slow: Option<SlowResults>,
    /// The logger's results.
    #[serde(deserialize_with = "present")]
    pub logger: Option<LoggerResults>,
    /// The live view's results (a run with one).
    #[serde(deserialize_with = "present")]
    pub live: Option<LiveResults>,
    /// The bridge's results (a run with one).
    #[serde(deserialize_with = "present")]
    pub bridge: Option<BridgeResults>,
    /// The recording's size on disk.
    pub recording: RecordingSize,
    /// How each process ended, by role.
    pub processes: BTreeMap<String, ProcessReport>,
    /// The verdict on every fault of the plan.
    pub faults: Vec<FaultOutcome>,
    /// What the launcher carried out of the plan.
    pub fault_actions: Vec<AppliedFault>,
    /// Every fault's expected outcome held.
    pub faults_passed: bool,
    /// The experiments' sections, by their keys (`seed001`, ...): `null` where the run is not
    /// of that experiment. Each experiment reads its own with its own type
    /// ([`Report::experiment`]).
    #[serde(flatten)]
    pub experiments: BTreeMap<String, serde_json::Value>,
}

/// Why a report could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReportReadError {
    /// The file could not be read.
    #[error("{path}: {reason}")]
    Io {
        /// The file.
        path: String,
        /// The system's reason.
        reason: String,
    },
    /// It is not a report of this layout (a key missing, a wrong type).
    #[error("{path}: not a report of layout {REPORT_SCHEMA}: {reason}")]
    Layout {
        /// The file.
        path: String,
        /// serde's words, with the key.
        reason: String,
    },
    /// A key that no section and no experiment of `known` has (a renamed key).
    #[error("{path}: unknown key {key:?} (the experiments' keys: {known})")]
    UnknownKey {
        /// The file.
        path: String,
        /// The key.
        key: String,
        /// The experiments' keys.
        known: String,
    },
    /// A section the reader needs is `null` in the file.
    #[error("{path}: `{section}` is null: {why}")]
    Missing {
        /// The file.
        path: String,
        /// The section.
        section: String,
        /// What the reader needed it for.
        why: String,
    },
    /// An experiment's section does not read as its type.
    #[error("{path}: `{key}`: {reason}")]
    Section {
        /// The file.
        path: String,
        /// Its key.
        key: String,
        /// serde's words.
        reason: String,
    },
}

impl Report {
    /// A report of scenario `name` with no section filled in: what a tool or a test builds
    /// one from.
    pub fn empty(name: &str, clock: ClockMode) -> Report {
        let none = || GrantSummary::NotRequested;
        Report {
            schema: REPORT_SCHEMA,
            scenario: name.into(),
            description: String::new(),
            clock,
            duration_s: 0.0,
            wall_s: 0.0,
            run_id: String::new(),
            complete: false,
            problems: Vec::new(),
            machine: Machine {
                kernel: String::new(),
                cpus: 0,
                sched_fifo: none(),
                mlockall: none(),
                cpu_dma_latency: none(),
                pinning: none(),
            },
            loops: BTreeMap::new(),
            ipc: Ipc {
                sense_to_actuate_us: None,
            },
            tracking: None,
            constraints: None,
            mpc: None,
            ism: None,
            plant: None,
            fast: None,
            slow: None,
            logger: None,
            live: None,
            bridge: None,
            recording: RecordingSize {
                segments: 0,
                bytes: 0,
                bytes_per_s: None,
                compression: String::new(),
            },
            processes: BTreeMap::new(),
            faults: Vec::new(),
            fault_actions: Vec::new(),
            faults_passed: true,
            experiments: BTreeMap::new(),
        }
    }

    /// Read `report.json` at `path`; a key that is neither a section nor one of the
    /// experiments' `keys` is an error naming it.
    pub fn read(path: &std::path::Path, keys: &[&str]) -> Result<Report, ReportReadError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ReportReadError::Io {
            path: shown.clone(),
            reason: e.to_string(),
        })?;
        let r: Report = serde_json::from_str(&text).map_err(|e| ReportReadError::Layout {
            path: shown.clone(),
            reason: e.to_string(),
        })?;
        if let Some(key) = r.experiments.keys().find(|k| !keys.contains(&k.as_str())) {
            return Err(ReportReadError::UnknownKey {
                path: shown,
                key: key.clone(),
                known: keys.join(", "),
            });
        }
        Ok(r)
    }

    /// The experiment section `key` read as `T`; `None` where it is `null` or absent.
    pub fn experiment<T: DeserializeOwned>(&self, key: &str) -> Result<Option<T>, ReportReadError> {
        match self.experiments.get(key) {
            None | Some(serde_json::Value::Null) => Ok(None),
            Some(v) => {
                serde_json::from_value(v.clone())
                    .map(Some)
                    .map_err(|e| ReportReadError::Section {
                        path: self.scenario.clone(),
                        key: key.into(),
                        reason: e.to_string(),
                    })
            }
        }
    }

    /// The faults whose expected outcome failed, one line each.
    pub fn failed_faults(&self) -> Vec<String> {
        self.faults
            .iter()
            .filter(|f| f.outcome == super::verdicts::Outcome::Fail)
            .map(|f| {
                format!(
                    "fault {} {} at {} s: {}",
                    f.kind.name(),
                    f.target,
                    serde_json::Value::from(f.at_s),
                    f.why
                )
            })
            .collect()
    }
}

/// The machine a run ran on and what every process was granted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Machine {
    /// `uname -r`.
    pub kernel: String,
    /// CPUs the process saw.
    pub cpus: usize,
    /// SCHED_FIFO, over the processes.
    pub sched_fifo: GrantSummary,
    /// mlockall.
    pub mlockall: GrantSummary,
    /// /dev/cpu_dma_latency held at 0.
    pub cpu_dma_latency: GrantSummary,
    /// Core pinning.
    pub pinning: GrantSummary,
}

/// One kind of real-time request over the processes: granted where every process that asked
/// got it, refused where any was refused (each named), not requested where none asked.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum GrantSummary {
    /// Every process that asked got it.
    Granted,
    /// Some process was refused.
    Refused {
        /// Each refusal.
        refusals: Vec<Refusal>,
    },
    /// No process asked.
    NotRequested,
}

impl GrantSummary {
    /// `granted`, `refused` or `not_requested`.
    pub fn status(&self) -> &'static str {
        match self {
            GrantSummary::Granted => "granted",
            GrantSummary::Refused { .. } => "refused",
            GrantSummary::NotRequested => "not_requested",
        }
    }
}

/// One process's refusal.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Refusal {
    /// The role.
    pub role: crate::wire::Role,
    /// errno.
    pub errno: i32,
    /// The OS's message.
    pub error: String,
}

/// A histogram's percentiles as the report shows them, µs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    /// Median.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 99th percentile.
    pub p99: f64,
    /// 99.9th percentile.
    pub p999: f64,
    /// Largest.
    pub max: f64,
    /// Mean.
    pub mean: f64,
    /// Values recorded.
    pub count: u64,
}

impl From<&Percentiles> for Spread {
    fn from(p: &Percentiles) -> Spread {
        Spread {
            p50: p.p50,
            p90: p.p90,
            p99: p.p99,
            p999: p.p999,
            max: p.max,
            mean: p.mean,
            count: p.count,
        }
    }
}

/// One loop's timing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopReport {
    /// Period, µs.
    pub period_us: u64,
    /// Phase, µs.
    pub phase_us: u64,
    /// Deadline, µs.
    pub deadline_us: u64,
    /// Core asked for.
    #[serde(deserialize_with = "present")]
    pub core: Option<usize>,
    /// Scheduling policy in effect.
    pub policy: String,
    /// Priority asked for.
    #[serde(deserialize_with = "present")]
    pub priority: Option<i32>,
    /// Cycles run.
    pub cycles: u64,
    /// Cycles whose response passed the deadline.
    pub deadline_misses: u64,
    /// Cycles that ended past the next release.
    pub overruns: u64,
    /// Releases skipped after overruns.
    pub skipped_releases: u64,
    /// Wake-up latency.
    pub wakeup_latency_us: Spread,
    /// Compute time.
    pub compute_us: Spread,
    /// Response time.
    pub response_us: Spread,
    /// Age of the newest primary input.
    pub input_age_us: Spread,
    /// Rejected inputs per reason.
    pub rejects: BTreeMap<String, u64>,
    /// Peak resident memory, kB.
    #[serde(deserialize_with = "present")]
    pub max_rss_kb: Option<u64>,
    /// CPU time, s.
    #[serde(deserialize_with = "present")]
    pub cpu_s: Option<f64>,
    /// What the loop cost its core over the run (set-up included, spinning too), %.
    #[serde(deserialize_with = "present")]
    pub busy_percent: Option<f64>,
}

/// Latency across the processes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ipc {
    /// State k published → the command computed from it published, µs (the plant measures).
    #[serde(deserialize_with = "present")]
    pub sense_to_actuate_us: Option<Spread>,
}

/// Tracking per joint, and where the numbers come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tracking {
    /// `fast loop` (its statistics) or `recording` (a run whose fast loop left none).
    pub source: String,
    /// Samples included.
    pub samples: u64,
    /// RMS of e = q − q_ref per joint.
    pub rms_error: Vec<f64>,
    /// Largest |e| per joint.
    pub max_abs_error: Vec<f64>,
    /// e at the last sample per joint.
    pub final_error: Vec<f64>,
    /// E_c = RMS of v per joint.
    pub control_effort: Vec<f64>,
    /// E_c with the switching term replaced by its equivalent control.
    pub control_effort_eq: Vec<f64>,
}

impl Tracking {
    /// The summary from `source`.
    pub fn of(t: &TrackingSummary, source: &str) -> Tracking {
        Tracking {
            source: source.into(),
            samples: t.samples,
            rms_error: t.rms_error.clone(),
            max_abs_error: t.max_abs_error.clone(),
            final_error: t.final_error.clone(),
            control_effort: t.control_effort.clone(),
            control_effort_eq: t.control_effort_eq.clone(),
        }
    }
}

/// The fast loop's law: how long its step took and, for a law that publishes a sliding
/// variable σ, its largest magnitude per joint (`None` for a law without one).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LawReport {
    /// The law's step, µs.
    pub step_us: Percentiles,
    /// Largest |σ| per joint after the first cycle.
    #[serde(deserialize_with = "present")]
    pub sigma_abs_max: Option<Vec<f64>>,
}

/// The recording's size on disk.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordingSize {
    /// Segments (one per logger incarnation).
    pub segments: usize,
    /// Bytes in all.
    pub bytes: u64,
    /// Bytes per simulated second.
    #[serde(deserialize_with = "present")]
    pub bytes_per_s: Option<f64>,
    /// The chunks' compression.
    pub compression: String,
}

/// How one process ended.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ProcessReport {
    /// Its pid (the last incarnation's).
    #[serde(deserialize_with = "present")]
    pub pid: Option<u32>,
    /// How it ended, in words.
    #[serde(deserialize_with = "present")]
    pub exit: Option<String>,
    /// It wrote its statistics file.
    pub stats_written: bool,
    /// Its loop ran to the end of the run (from its statistics).
    #[serde(deserialize_with = "present")]
    pub complete: Option<bool>,
    /// Why not, from its statistics.
    #[serde(deserialize_with = "present")]
    pub error: Option<String>,
}

/// An action the launcher carried out of the fault plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AppliedFault {
    /// Fault index in the plan.
    pub index: usize,
    /// What was done (`kill`, `restart`, `stop`, `cont`, `load_on`, `load_off`).
    pub action: String,
    /// Simulated time planned, s.
    pub planned_s: f64,
    /// Simulated time it was carried out (the newest state the launcher had seen), s.
    pub sim_s: f64,
    /// The pid acted on or started.
    pub pid: u32,
    /// Wall-clock time it was carried out, ns since the Unix epoch (the log's time base).
    pub wall_ns: u64,
}
