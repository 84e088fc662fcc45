//! What a process leaves in the run directory when it ends: `stats/<role>.json` (its typed
//! statistics), one `.hgrm` per histogram and one `.hlog` per interval log under `hgrm/`.

use super::ProcessError;
use crate::layout;
use crate::loops::LoopMetrics;
use crate::metrics::LatencyHistogram;
use crate::stats::ProcessStats;
use crate::wire::{Reject, RejectCounters, Role};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The histograms and interval logs a process writes beside its statistics.
#[derive(Debug, Clone, Default)]
pub struct Histograms {
    /// (name, histogram): written as `hgrm/<role>_<name>.hgrm`.
    pub histograms: Vec<(String, LatencyHistogram)>,
    /// (metric, interval log text): written as `hgrm/<role>_<metric>.hlog`.
    pub interval_logs: Vec<(String, String)>,
}

impl Histograms {
    /// Add a named histogram.
    pub fn add(&mut self, name: &str, h: &LatencyHistogram) {
        self.histograms.push((name.to_string(), h.clone()));
    }

    /// The loop's four histograms and its interval logs.
    pub fn add_loop(&mut self, role: Role, m: &LoopMetrics) {
        for (name, h) in [
            ("wakeup_latency", &m.wakeup),
            ("compute", &m.compute),
            ("response", &m.response),
            ("input_age", &m.input_age),
        ] {
            self.add(name, h);
        }
        if let Some(iv) = &m.intervals {
            let [mut wake, mut resp] = (**iv).clone();
            self.interval_logs.push((
                "wakeup_latency".into(),
                wake.to_hlog(&format!("{role}.wakeup_latency")),
            ));
            self.interval_logs
                .push(("response".into(), resp.to_hlog(&format!("{role}.response"))));
        }
    }
}

/// Reject counters by kind name, as the statistics file holds them.
pub fn rejects_by_name(counters: &[&RejectCounters]) -> BTreeMap<String, u64> {
    let mut out = BTreeMap::new();
    for c in counters {
        for (i, n) in c.by_kind.iter().enumerate() {
            if *n > 0 {
                *out.entry(Reject::NAMES[i].to_string()).or_default() += n;
            }
        }
    }
    out
}

/// The files of a process as (relative path, contents).
pub fn files<R: Serialize>(stats: &ProcessStats<R>, h: &Histograms) -> Vec<(String, Vec<u8>)> {
    let role = stats.role.name();
    let mut files = Vec::new();
    for (name, hist) in &h.histograms {
        files.push((layout::hgrm_name(role, name), hist.to_hgrm().into_bytes()));
    }
    for (name, text) in &h.interval_logs {
        files.push((layout::hlog_name(role, name), text.clone().into_bytes()));
    }
    let text = serde_json::to_string_pretty(stats)
        .unwrap_or_else(|e| format!("{{\"error\": \"cannot serialise the statistics: {e}\"}}"));
    files.push((layout::stats_name(role), text.into_bytes()));
    files
}

/// Write (relative path, contents) pairs under `dir`; each file is written whole and renamed
/// into place, never through a symlink, so a reader never sees half of one.
pub fn write_files(
    role: Role,
    dir: &Path,
    files: &[(String, Vec<u8>)],
) -> Result<(), ProcessError> {
    for (rel, data) in files {
        let io = |e: std::io::Error| ProcessError::Io {
            role,
            path: dir.join(rel).display().to_string(),
            reason: e.to_string(),
        };
        let path = crate::layout::file_in(dir, Path::new(rel)).map_err(io)?;
        crate::layout::write_file(&path, data).map_err(io)?;
    }
    Ok(())
}
