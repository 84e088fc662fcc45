//! The commands that read a run's recording: `report` (the reports rebuilt from it alone),
//! `export-csv` (one CSV per channel) and `recording-info` (its time base and channels).

use super::Outcome;
use std::path::{Path, PathBuf};

/// Rebuild a run's reports (report.json, report.md, report.html) from its recording alone.
#[derive(clap::Args, Debug)]
pub struct ReportArgs {
    /// The run directory (its log.mcap segments are read).
    run_dir: PathBuf,
    /// Write the rebuilt run here (the log is copied in) instead of over RUN_DIR. A used
    /// directory is refused.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Clear a used --out directory first instead of refusing it.
    #[arg(long)]
    force: bool,
}

/// Write one CSV per channel of a run's recording (RUN_DIR/log.mcap) into RUN_DIR/csv/ (a
/// restarted logger's segment log.N.mcap into RUN_DIR/csv/log.N/).
#[derive(clap::Args, Debug)]
pub struct ExportCsvArgs {
    /// The run directory.
    run_dir: PathBuf,
    /// Write the CSV files here instead of RUN_DIR/csv (created if missing; a restarted
    /// logger's segment n goes to OUT/log.n/).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// What a recording holds: its time base (and the run it belongs to), and per channel the
/// message count and the first and last log time, as JSON.
#[derive(clap::Args, Debug)]
pub struct RecordingInfoArgs {
    /// A recording (log.mcap or a restarted logger's log.N.mcap).
    file: PathBuf,
}

/// The directory a rebuild writes into: RUN_DIR itself, or a new one that does not hold it.
fn rebuild_target(run_dir: &Path, out: Option<PathBuf>, force: bool) -> Result<PathBuf, String> {
    let to = out.unwrap_or_else(|| run_dir.to_path_buf());
    // Another directory receives a whole rebuilt run: never mixed into an older one.
    let (from_c, to_c) = (run_dir.canonicalize().ok(), to.canonicalize().ok());
    let same = from_c.is_some() && from_c == to_c;
    if let (Some(f), Some(t), false) = (&from_c, &to_c, same) {
        if f.starts_with(t) {
            return Err(format!(
                "--out {} contains the run directory {}: refused",
                to.display(),
                run_dir.display()
            ));
        }
    }
    if !same {
        cadence::layout::prepare_run_dir(&to, force).map_err(|e| format!("--out {e}"))?;
    }
    Ok(to)
}

/// Rebuild the reports.
pub fn report(a: ReportArgs) -> Outcome {
    let to = match rebuild_target(&a.run_dir, a.out, a.force) {
        Ok(t) => t,
        Err(e) => return Outcome::refused(e),
    };
    let r = match cadence::report::rebuild::rebuild(&a.run_dir, &to, &crate::reports::write) {
        Ok(r) => r,
        Err(e) => return Outcome::failed(e),
    };
    let mut notes = vec![format!(
        "rebuilt {}/report.json, report.md and report.html from the recording",
        to.display()
    )];
    if !r.json.complete {
        notes.push("the run is incomplete:".into());
        notes.extend(r.json.problems.iter().map(|p| format!("  {p}")));
    } else {
        notes.extend(r.failed_faults.iter().map(|f| format!("FAILED: {f}")));
    }
    Outcome::done(notes)
}

/// Where segment `n` of the run's recording goes: csv/ (or OUT/), a restarted logger's
/// segment n into csv/log.n/ (OUT/log.n/).
fn csv_dir(run_dir: &Path, out: Option<&Path>, n: usize) -> Result<PathBuf, String> {
    match out {
        Some(base) => {
            let dir = match n {
                0 => base.to_path_buf(),
                n => base.join(format!("log.{n}")),
            };
            std::fs::create_dir_all(&dir)
                .map(|()| dir.clone())
                .map_err(|e| format!("--out {}: {e}", dir.display()))
        }
        None => {
            let dir = cadence::layout::csv_dir(run_dir, n);
            // Inside the run directory, never through a planted link.
            let rel = dir.strip_prefix(run_dir).unwrap_or(&dir).to_path_buf();
            cadence::layout::make_dirs(run_dir, &rel)
                .map(|_| dir)
                .map_err(|e| e.to_string())
        }
    }
}

/// Export the CSV files.
pub fn export_csv(a: ExportCsvArgs) -> Outcome {
    let segments = cadence::layout::segments(&a.run_dir);
    if segments.is_empty() {
        return Outcome::failed(format!(
            "no recording (log.mcap) in {}",
            a.run_dir.display()
        ));
    }
    let mut notes = Vec::new();
    for (n, log) in segments.iter().enumerate() {
        let out = match csv_dir(&a.run_dir, a.out.as_deref(), n) {
            Ok(dir) => dir,
            Err(e) => return Outcome::failed(e),
        };
        match cadence::recording::export_csv(log, &out) {
            Ok(rows) => notes.extend(
                rows.into_iter()
                    .map(|(topic, k)| format!("{}/{topic}.csv: {k} rows", out.display())),
            ),
            Err(e) => return Outcome::failed(e),
        }
    }
    Outcome::done(notes)
}

/// The time-base metadata, flattened, and per channel the count and the first and last log
/// time (ns on that base).
fn info(file: &Path) -> Result<String, String> {
    let meta = cadence::recording::read_metadata(file).map_err(|e| e.to_string())?;
    let mut out = serde_json::Map::new();
    if let Some(base) = meta.get(cadence::recording::McapLog::TIME_BASE_METADATA) {
        for (k, v) in base {
            out.insert(k.clone(), serde_json::json!(v));
        }
    }
    let msgs = cadence::recording::read_messages(file).map_err(|e| e.to_string())?;
    let mut channels: std::collections::BTreeMap<String, (u64, u64, u64)> = Default::default();
    for m in &msgs {
        let c = channels.entry(m.topic.clone()).or_insert((0, u64::MAX, 0));
        c.0 += 1;
        c.1 = c.1.min(m.log_time);
        c.2 = c.2.max(m.log_time);
    }
    let channels: serde_json::Map<String, serde_json::Value> = channels
        .into_iter()
        .map(|(k, (n, a, b))| {
            (
                k,
                serde_json::json!({"messages": n, "first_log_time_ns": a, "last_log_time_ns": b}),
            )
        })
        .collect();
    out.insert("channels".into(), serde_json::Value::Object(channels));
    serde_json::to_string_pretty(&out).map_err(|e| e.to_string())
}

/// Print what the recording holds.
pub fn recording_info(a: RecordingInfoArgs) -> Outcome {
    match info(&a.file) {
        Ok(json) => {
            crate::out!("{json}");
            Outcome::done([])
        }
        Err(e) => Outcome::failed(e),
    }
}
