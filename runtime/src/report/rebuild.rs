//! Rebuild a run's reports from its recording alone: the logger attaches the resolved config,
//! the launcher's record and every process's statistics and histograms to the log when it ends;
//! this writes them back and renders the reports again, from the same code as at the end of a
//! run.

use super::{write_reports, Reports, RunInfo, RunRecord};
use crate::config::Scenario;
use crate::layout::{segments, CONFIG_FILE, RUN_RECORD_FILE};
use crate::recording::read_attachments;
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

/// The reference trajectory of a scenario, as the report reads it (joint, t → q_ref). The caller
/// gives it: evaluating a scenario's reference is the task layer's part.
pub type ReferenceOf = dyn Fn(&Scenario) -> Box<dyn Fn(usize, f64) -> f64>;

/// Copy the log segments of `from` into `to` (created) and rebuild there, or rebuild in place
/// when the two are the same. Returns the reports written into `to`.
pub fn rebuild(
    from: &Path,
    to: &Path,
    reference_of: &ReferenceOf,
) -> Result<Reports, RebuildError> {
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
    // The last logger to end normally attached the files; a restarted logger's segment is last.
    let mut found = None;
    for s in segs.iter().rev() {
        let a = read_attachments(s).map_err(|e| RebuildError::Attachment {
            name: "(all)".into(),
            log: s.display().to_string(),
            why: e.to_string(),
        })?;
        if !a.is_empty() {
            found = Some((s.clone(), a));
            break;
        }
    }
    let (log, files) = found.ok_or_else(|| {
        RebuildError::NoAttachments(
            segs.last()
                .map(|p| p.display().to_string())
                .unwrap_or_default(),
        )
    })?;
    let log_name = log.display().to_string();
    for (name, data) in &files {
        // Only plain relative paths: an attachment never writes outside the run directory.
        let rel = Path::new(name);
        if rel.components().any(|c| !matches!(c, Component::Normal(_))) {
            return Err(RebuildError::Attachment {
                name: name.clone(),
                log: log_name,
                why: "not a plain relative path".into(),
            });
        }
        let path = crate::layout::file_in(to, rel).map_err(|e| io(&to.join(rel), e))?;
        crate::layout::write_file(&path, data).map_err(|e| io(&path, e))?;
    }
    let get = |name: &str| {
        files
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, d)| d.as_slice())
            .ok_or_else(|| RebuildError::Attachment {
                name: name.into(),
                log: log_name.clone(),
                why: "missing".into(),
            })
    };
    let config = String::from_utf8_lossy(get(CONFIG_FILE)?).into_owned();
    let scenario = Scenario::from_toml(&config).map_err(|e| RebuildError::Attachment {
        name: CONFIG_FILE.into(),
        log: log_name.clone(),
        why: e.to_string(),
    })?;
    let record: RunRecord =
        serde_json::from_slice(get(RUN_RECORD_FILE)?).map_err(|e| RebuildError::Attachment {
            name: RUN_RECORD_FILE.into(),
            log: log_name.clone(),
            why: e.to_string(),
        })?;
    let reference = reference_of(&scenario);
    write_reports(
        to,
        &RunInfo {
            scenario: &scenario,
            record: &record,
            reference: &*reference,
        },
    )
    .map_err(|e| RebuildError::Io {
        path: e.path,
        reason: e.reason,
    })
}
