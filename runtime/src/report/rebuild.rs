//! Rebuild a run's reports from its recording alone: the logger attaches the resolved config,
//! the launcher's record and every process's statistics and histograms to the log when it ends;
//! this writes them back and renders the reports again, from the same code as at the end of a
//! run.

#[cfg(doc)]
use super::write_reports;
use super::{ReportError, Reports, RunRecord};
use crate::config::Scenario;
use crate::layout::{report_inputs, segments, CONFIG_FILE, PIDS_FILE, RUN_RECORD_FILE};
use crate::recording::read_attachments;
use std::collections::BTreeMap;
use std::path::{Component, Path};

/// Why the reports could not be rebuilt.
#[derive(Debug, thiserror::Error)]
pub enum RebuildError {
    /// No log segment in the directory.
    #[error("no recording (log.mcap) in {0}")]
    NoRecording(String),
    /// The segments hold no attachments: the last logger did not end normally.
    #[error("{0}: no attachments; the logger was stopped before the end of the run, so the log holds the messages but not the statistics the reports need")]
    NoAttachments(String),
    /// An attachment the reports need is missing or unreadable.
    #[error("{name} in {log}: {why}")]
    Attachment {
        /// Attachment name.
        name: String,
        /// Segment.
        log: String,
        /// What is wrong.
        why: String,
    },
    /// File system.
    #[error("cannot write {path}: {reason}")]
    Io {
        /// Path.
        path: String,
        /// OS reason.
        reason: String,
    },
}

/// Writes the reports of a rebuilt run into a directory: the caller builds what the report is
/// handed (the reference, the experiments' sections: the task layer's and the experiments'
/// part) from the recorded scenario and calls [`write_reports`], as the launcher does at the
/// end of a run.
pub type WriteReports = dyn Fn(&Path, &Scenario, &RunRecord) -> Result<Reports, ReportError>;

/// Copy the log segments of `from` into `to` (created) and rebuild there, or rebuild in place
/// when the two are the same. Returns the reports written into `to`.
///
/// The run's files come from the recording: the config the logger attached at its start, and
/// what the last logger to end attached (later segments win). What the recording lacks (a
/// logger or launcher that did not end normally) is taken from the run directory `from`, and
/// the launcher's own `run.json` there is preferred, being its last word on the run. When no
/// record of the launcher is found at all, the run is rebuilt as incomplete, with the reason.
pub fn rebuild(from: &Path, to: &Path, write: &WriteReports) -> Result<Reports, RebuildError> {
    let segs = segments(from);
    if segs.is_empty() {
        return Err(RebuildError::NoRecording(from.display().to_string()));
    }
    let io = |p: &Path, e: std::io::Error| RebuildError::Io {
        path: p.display().to_string(),
        reason: e.to_string(),
    };
    std::fs::create_dir_all(to).map_err(|e| io(to, e))?;
    let same = from.canonicalize().ok() == to.canonicalize().ok();
    if !same {
        for s in &segs {
            let dst = to.join(s.file_name().unwrap_or_default());
            let data = std::fs::read(s).map_err(|e| io(s, e))?;
            crate::layout::write_file(&dst, &data).map_err(|e| io(&dst, e))?;
        }
    }
    let mut files: BTreeMap<String, Vec<u8>> = BTreeMap::new();
    for s in &segs {
        let attached = read_attachments(s).map_err(|e| RebuildError::Attachment {
            name: "(all)".into(),
            log: s.display().to_string(),
            why: e.to_string(),
        })?;
        for (name, data) in attached {
            // Only plain relative paths: an attachment never writes outside the run directory.
            if Path::new(&name)
                .components()
                .any(|c| !matches!(c, Component::Normal(_)))
            {
                return Err(RebuildError::Attachment {
                    name,
                    log: s.display().to_string(),
                    why: "not a plain relative path".into(),
                });
            }
            files.insert(name, data);
        }
    }
    let mut not_recorded = Vec::new();
    for (name, data) in report_inputs(from) {
        let recorded = files.contains_key(&name);
        if !recorded {
            not_recorded.push(name.clone());
        }
        if !recorded || name == RUN_RECORD_FILE {
            files.insert(name, data);
        }
    }
    let last_log = segs
        .last()
        .map(|p| p.display().to_string())
        .unwrap_or_default();
    let config = files
        .get(CONFIG_FILE)
        .ok_or_else(|| RebuildError::Attachment {
            name: CONFIG_FILE.into(),
            log: last_log.clone(),
            why: "in neither the recording nor the run directory".into(),
        })?;
    let scenario = Scenario::from_toml(&String::from_utf8_lossy(config)).map_err(|e| {
        RebuildError::Attachment {
            name: CONFIG_FILE.into(),
            log: last_log.clone(),
            why: e.to_string(),
        }
    })?;
    let mut record: RunRecord = match files.get(RUN_RECORD_FILE) {
        Some(d) => serde_json::from_slice(d).map_err(|e| RebuildError::Attachment {
            name: RUN_RECORD_FILE.into(),
            log: last_log.clone(),
            why: e.to_string(),
        })?,
        None => unrecorded_run(from, &scenario, &segs),
    };
    if !not_recorded.is_empty() {
        record.problems.push(format!(
            "the recording lacks {} (written after the logger had ended, or it did not end \
             normally): read from the run directory",
            name_files(&not_recorded)
        ));
    }
    for (name, data) in &files {
        let path =
            crate::layout::file_in(to, Path::new(name)).map_err(|e| io(&to.join(name), e))?;
        crate::layout::write_file(&path, data).map_err(|e| io(&path, e))?;
    }
    write(to, &scenario, &record).map_err(|e| RebuildError::Io {
        path: e.path,
        reason: e.reason,
    })
}

/// `run.json, stats/fast.json and 7 histogram files`.
fn name_files(names: &[String]) -> String {
    let hist = names
        .iter()
        .filter(|n| n.starts_with(crate::layout::HGRM_DIR))
        .count();
    let mut named: Vec<String> = names
        .iter()
        .filter(|n| !n.starts_with(crate::layout::HGRM_DIR))
        .cloned()
        .collect();
    if hist > 0 {
        named.push(format!("{hist} histogram file(s)"));
    }
    match named.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} and {last}", rest.join(", ")),
        Some((last, _)) => last.clone(),
        None => String::new(),
    }
}

/// The record of a run whose launcher left none (it was killed, or the run was cut short
/// before its end): incomplete, with the reason; its run id and clock from `pids.json` where
/// that survives, its wall time from the span of the recording.
fn unrecorded_run(from: &Path, scenario: &Scenario, segs: &[std::path::PathBuf]) -> RunRecord {
    let pids: Option<serde_json::Value> = std::fs::read_to_string(from.join(PIDS_FILE))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let run_id = pids
        .as_ref()
        .and_then(|p| u64::from_str_radix(p["run_id"].as_str()?, 16).ok())
        .unwrap_or(0);
    let clock = pids
        .as_ref()
        .and_then(|p| serde_json::from_value(p["clock"].clone()).ok())
        .unwrap_or(scenario.scenario.clock);
    let (mut first, mut last) = (u64::MAX, 0);
    for s in segs {
        if let Some((a, b)) = crate::recording::publish_time_span(
            s,
            <crate::wire::JointState as crate::channels::Topic>::NAME,
        ) {
            first = first.min(a);
            last = last.max(b);
        }
    }
    RunRecord {
        run_id,
        clock,
        wall_s: last.saturating_sub(first) as f64 * 1e-9,
        exits: Vec::new(),
        complete: false,
        problems: vec![format!(
            "the launcher left no record ({RUN_RECORD_FILE}): it was killed or the run was cut \
             short, so how each process ended and which faults were applied are unknown; \
             rebuilt from what was recorded up to then"
        )],
        applied_faults: Vec::new(),
        remote_roles: Vec::new(),
    }
}
