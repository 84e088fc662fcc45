use crate::loops::{LoopMetrics, LoopSummary};
use crate::metrics::LatencyHistogram;
use crate::rt::RtGrants;
use crate::wire::{Reject, RejectCounters, Role};
use serde::Serialize;
use std::collections::BTreeMap;

/// Subdirectory of the run directory where each process leaves its statistics.
pub const STATS_DIR: &str = "stats";
/// Subdirectory of the run directory with one HdrHistogram `.hgrm` file per histogram.
pub const HGRM_DIR: &str = "hgrm";

/// What a process leaves for the report: `stats/<role>.json` plus one `.hgrm` per histogram.
#[derive(Debug, Clone, Serialize)]
pub struct ProcessStats {
    /// Role.
    pub role: String,
    /// OS process id.
    pub pid: u32,
    /// The loop ran to the end of the run.
    pub complete: bool,
    /// Why it did not, if it did not.
    pub error: Option<String>,
    /// Real-time requests and what was granted.
    pub grants: Option<RtGrants>,
    /// Core asked for.
    pub core: Option<usize>,
    /// Scheduling policy in effect.
    pub policy: String,
    /// Loop totals and percentiles.
    #[serde(rename = "loop")]
    pub loop_summary: Option<LoopSummary>,
    /// Rejected input messages per reason.
    pub rejects: BTreeMap<String, u64>,
    /// Role-specific results.
    pub extra: serde_json::Map<String, serde_json::Value>,
    /// Histograms to write as `.hgrm` (not serialised inline).
    #[serde(skip)]
    pub histograms: Vec<(String, LatencyHistogram)>,
    /// Interval logs to write as `.hlog` (name, text).
    #[serde(skip)]
    pub interval_logs: Vec<(String, String)>,
}

impl ProcessStats {
    /// Empty statistics for `role`.
    pub fn new(role: Role) -> Self {
        ProcessStats {
            role: role.name().to_string(),
            pid: std::process::id(),
            complete: false,
            error: None,
            grants: None,
            core: None,
            policy: "SCHED_OTHER".into(),
            loop_summary: None,
            rejects: BTreeMap::new(),
            extra: serde_json::Map::new(),
            histograms: Vec::new(),
            interval_logs: Vec::new(),
        }
    }

    /// Take the loop's summary and its four histograms.
    pub fn with_loop(mut self, m: &LoopMetrics) -> Self {
        self.loop_summary = Some(m.summary());
        for (name, h) in [
            ("wakeup_latency", &m.wakeup),
            ("compute", &m.compute),
            ("response", &m.response),
            ("input_age", &m.input_age),
        ] {
            self.histograms.push((name.to_string(), h.clone()));
        }
        if let Some(iv) = &m.intervals {
            let [mut wake, mut resp] = (**iv).clone();
            let role = self.role.clone();
            self.interval_logs.push((
                "wakeup_latency".into(),
                wake.to_hlog(&format!("{role}.wakeup_latency")),
            ));
            self.interval_logs
                .push(("response".into(), resp.to_hlog(&format!("{role}.response"))));
        }
        self
    }

    /// Add reject counters.
    pub fn add_rejects(&mut self, c: &RejectCounters) {
        for (i, n) in c.by_kind.iter().enumerate() {
            if *n > 0 {
                *self
                    .rejects
                    .entry(Reject::NAMES[i].to_string())
                    .or_default() += n;
            }
        }
    }

    /// Set a role-specific value.
    pub fn put(&mut self, key: &str, value: impl Serialize) {
        self.extra.insert(
            key.to_string(),
            serde_json::to_value(value).unwrap_or(serde_json::Value::Null),
        );
    }
}
