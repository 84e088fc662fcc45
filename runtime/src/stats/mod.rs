//! What each process leaves for the report, as typed records: the common envelope of every
//! process (its loop, its grants, its rejects) and one results struct per role. The processes
//! write them as `stats/<role>.json`; the report and the fault verdicts read them back with the
//! same types. Every field is required: a statistics file missing one is an error, never a 0.
//!
//! ```
//! use cadence::stats::{PlantStats, ProcessStats};
//! let text = r#"{"role": "plant"}"#;
//! let err = serde_json::from_str::<PlantStats>(text).unwrap_err();
//! assert!(err.to_string().contains("missing field"));
//! ```

mod bridge;
mod fast;
mod live;
mod logger;
mod plant;
mod slow;
mod timing;

pub use bridge::{BridgeResults, ImportedChannel};
pub use fast::{FastResults, TrackingSummary, Violations};
pub use live::LiveResults;
pub use logger::{ChannelCount, LoggerResults};
pub use plant::{EnergyReport, PlantCounters, PlantResults, SafeStopReport};
pub use slow::{IterationStats, MpcReport, SlowResults, TerminalLevel};
pub use timing::{Grant, LoopSummary, Percentiles, RtGrants};

use crate::wire::Role;
use serde::{Deserialize, Deserializer, Serialize};
use std::collections::BTreeMap;

/// Deserialize an `Option` that must be present in the file (as a value or as `null`): serde
/// reads a missing `Option` field as `None`, which would hide a truncated file.
pub(crate) fn present<'de, D, T>(d: D) -> Result<Option<T>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    Option::<T>::deserialize(d)
}

/// Counts of what a link's faults did to the messages of one channel, at its receiver.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkCounters {
    /// Messages lost on purpose.
    pub dropped: u64,
    /// Messages held back.
    pub delayed: u64,
    /// Late messages lost because the delay line was full.
    pub overflowed: u64,
}

impl LinkCounters {
    /// Messages the link's faults hit in any way.
    pub fn hit(&self) -> u64 {
        self.dropped + self.delayed + self.overflowed
    }
}

/// What a process leaves in `stats/<role>.json`: the envelope every process shares and its
/// role's `results`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcessStats<R> {
    /// Role.
    pub role: Role,
    /// OS process id.
    pub pid: u32,
    /// The loop ran to the end of the run.
    pub complete: bool,
    /// Why it did not, if it did not.
    #[serde(deserialize_with = "present")]
    pub error: Option<String>,
    /// Real-time requests and what was granted (none in lockstep).
    #[serde(deserialize_with = "present")]
    pub grants: Option<RtGrants>,
    /// Core asked for.
    #[serde(deserialize_with = "present")]
    pub core: Option<usize>,
    /// Scheduling policy in effect.
    pub policy: String,
    /// Loop totals and percentiles (none if the loop never started).
    #[serde(rename = "loop", deserialize_with = "present")]
    pub loop_summary: Option<LoopSummary>,
    /// Rejected input messages per reason.
    pub rejects: BTreeMap<String, u64>,
    /// The process's peak resident memory, kB (`VmHWM` of /proc/self/status; with mlockall
    /// every mapped page counts). Absent in statistics written before it existed.
    #[serde(default)]
    pub max_rss_kb: Option<u64>,
    /// CPU time the process used, user and system, s (`getrusage`): over the run's wall time,
    /// what the loop costs its core, spinning included.
    #[serde(default)]
    pub cpu_s: Option<f64>,
    /// The role's own results.
    pub results: R,
}

impl<R> ProcessStats<R> {
    /// Empty statistics of `role` with `results`, for this process.
    pub fn new(role: Role, results: R) -> Self {
        ProcessStats {
            role,
            pid: std::process::id(),
            complete: false,
            error: None,
            grants: None,
            core: None,
            policy: "SCHED_OTHER".into(),
            loop_summary: None,
            rejects: BTreeMap::new(),
            max_rss_kb: None,
            cpu_s: None,
            results,
        }
    }

    /// All rejects counted.
    pub fn rejects_total(&self) -> u64 {
        self.rejects.values().sum()
    }
}

/// The plant's statistics file.
pub type PlantStats = ProcessStats<PlantResults>;
/// The fast loop's statistics file.
pub type FastStats = ProcessStats<FastResults>;
/// The slow loop's statistics file.
pub type SlowStats = ProcessStats<SlowResults>;
/// The logger's statistics file.
pub type LoggerStats = ProcessStats<LoggerResults>;
/// `stats/live.json`.
pub type LiveStats = ProcessStats<LiveResults>;
/// `stats/bridge.json`.
pub type BridgeStats = ProcessStats<BridgeResults>;
