//! The layout of a run directory: every file and folder a run writes, in one place. The
//! launcher, the processes, the logger, the report and the rebuild from a recording all name
//! files through this module, so they cannot disagree.
//!
//! ```
//! use cadence::layout;
//! use std::path::Path;
//! let run = Path::new("runs/x");
//! assert_eq!(layout::stats_file(run, "plant"), Path::new("runs/x/stats/plant.json"));
//! assert_eq!(layout::segment(run, 0), Path::new("runs/x/log.mcap"));
//! assert_eq!(layout::segment(run, 2), Path::new("runs/x/log.2.mcap"));
//! ```

use std::path::{Path, PathBuf};

/// The resolved scenario the processes load.
pub const CONFIG_FILE: &str = "config.toml";
/// What the launcher knows of the run beyond the processes' statistics.
pub const RUN_RECORD_FILE: &str = "run.json";
/// Every pid of the run and its run id, for whoever must clean up after it.
pub const PIDS_FILE: &str = "pids.json";
/// The machine-readable report.
pub const REPORT_JSON: &str = "report.json";
/// The report's tables for a person.
pub const REPORT_MD: &str = "report.md";
/// The self-contained report page with its plots.
pub const REPORT_HTML: &str = "report.html";
/// The first segment of the recording.
pub const LOG_FILE: &str = "log.mcap";
/// Each process's statistics, `<role>.json`.
pub const STATS_DIR: &str = "stats";
/// HdrHistogram files: `<role>_<name>.hgrm` and `<role>_<metric>.hlog`.
pub const HGRM_DIR: &str = "hgrm";
/// Each process's stderr, `<role>.log`.
pub const LOGS_DIR: &str = "logs";
/// The recording exported as CSV, one file per channel.
pub const CSV_DIR: &str = "csv";

/// Relative path of a process's statistics file.
pub fn stats_name(role: &str) -> String {
    format!("{STATS_DIR}/{role}.json")
}

/// A process's statistics file.
pub fn stats_file(dir: &Path, role: &str) -> PathBuf {
    dir.join(stats_name(role))
}

/// Relative path of a histogram's percentile-distribution file.
pub fn hgrm_name(role: &str, histogram: &str) -> String {
    format!("{HGRM_DIR}/{role}_{histogram}.hgrm")
}

/// A histogram's percentile-distribution file.
pub fn hgrm_file(dir: &Path, role: &str, histogram: &str) -> PathBuf {
    dir.join(hgrm_name(role, histogram))
}

/// Relative path of a loop's interval log of one metric.
pub fn hlog_name(role: &str, metric: &str) -> String {
    format!("{HGRM_DIR}/{role}_{metric}.hlog")
}

/// A loop's interval log of one metric.
pub fn hlog_file(dir: &Path, role: &str, metric: &str) -> PathBuf {
    dir.join(hlog_name(role, metric))
}

/// A process's stderr log.
pub fn process_log(dir: &Path, role: &str) -> PathBuf {
    dir.join(LOGS_DIR).join(format!("{role}.log"))
}

/// Segment `n` of the recording: `log.mcap` for the first logger, `log.<n>.mcap` for the
/// logger restarted the n-th time.
pub fn segment(dir: &Path, n: usize) -> PathBuf {
    if n == 0 {
        dir.join(LOG_FILE)
    } else {
        dir.join(format!("log.{n}.mcap"))
    }
}

/// Every segment of the recording in `dir`, in order.
pub fn segments(dir: &Path) -> Vec<PathBuf> {
    (0..)
        .map(|n| segment(dir, n))
        .take_while(|p| p.exists())
        .collect()
}

/// Where the CSV export of segment `n` goes.
pub fn csv_dir(dir: &Path, n: usize) -> PathBuf {
    if n == 0 {
        dir.join(CSV_DIR)
    } else {
        dir.join(CSV_DIR).join(format!("log.{n}"))
    }
}
