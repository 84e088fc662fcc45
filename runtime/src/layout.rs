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

/// The files of the run directory `dir` the reports are built from, with their contents: the
/// resolved config, the launcher's record, and every process's statistics and histograms
/// (regular files only, never through a link; temporary files of a write under way skipped).
pub fn report_inputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let regular = |p: &Path| std::fs::symlink_metadata(p).is_ok_and(|m| m.file_type().is_file());
    let mut names = vec![CONFIG_FILE.to_string(), RUN_RECORD_FILE.to_string()];
    for sub in [STATS_DIR, HGRM_DIR] {
        if !std::fs::symlink_metadata(dir.join(sub)).is_ok_and(|m| m.is_dir()) {
            continue;
        }
        let mut entries: Vec<String> = std::fs::read_dir(dir.join(sub))
            .into_iter()
            .flatten()
            .flatten()
            .filter_map(|e| e.file_name().into_string().ok())
            .filter(|n| !n.ends_with(".tmp"))
            .map(|n| format!("{sub}/{n}"))
            .collect();
        entries.sort();
        names.extend(entries);
    }
    names
        .into_iter()
        .filter(|n| regular(&dir.join(n)))
        .filter_map(|n| Some((n.clone(), std::fs::read(dir.join(&n)).ok()?)))
        .collect()
}

/// Why a run directory cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum RunDirError {
    /// It holds files already: a run directory holds one run.
    #[error("{0} is not empty: a run directory holds one run (--force clears it first)")]
    NotEmpty(String),
    /// It is something else than a directory.
    #[error("{0} exists and is not a directory")]
    NotADirectory(String),
    /// File system.
    #[error("{path}: {reason}")]
    Io {
        /// Path.
        path: String,
        /// OS reason.
        reason: String,
    },
}

/// Make `dir` the empty directory of a new run: created if absent; refused if it holds
/// anything, unless `force`, which clears it first (a symlink inside is removed, never
/// followed).
pub fn prepare_run_dir(dir: &Path, force: bool) -> Result<(), RunDirError> {
    let io = |e: std::io::Error| RunDirError::Io {
        path: dir.display().to_string(),
        reason: e.to_string(),
    };
    match std::fs::symlink_metadata(dir) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(io(e)),
        Ok(m) if !m.is_dir() => return Err(RunDirError::NotADirectory(dir.display().to_string())),
        Ok(_) => {
            let used = std::fs::read_dir(dir).map_err(io)?.next().is_some();
            if used && !force {
                return Err(RunDirError::NotEmpty(dir.display().to_string()));
            }
            if used {
                std::fs::remove_dir_all(dir).map_err(io)?;
            }
        }
    }
    std::fs::create_dir_all(dir).map_err(io)
}

/// A name safe as one path component: letters, digits, `-`, `_` and `.` kept, anything else
/// `_`, no leading dot, at most 64 characters (`run` if nothing is left).
pub fn safe_component(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .take(64)
        .collect();
    while s.starts_with('.') {
        s.remove(0);
    }
    if s.is_empty() {
        "run".into()
    } else {
        s
    }
}

/// Make the folders `rel` inside the run directory `base` (`hgrm`, `csv/log.1`): each one
/// created if absent, and refused if it is a symlink or a file, so nothing of a run is written
/// outside its directory. `base` itself may be reached through links.
pub fn make_dirs(base: &Path, rel: &Path) -> std::io::Result<PathBuf> {
    use std::path::Component;
    let mut at = base.to_path_buf();
    for c in rel.components() {
        let Component::Normal(name) = c else {
            return Err(std::io::Error::other(format!(
                "{}: not a plain relative folder",
                rel.display()
            )));
        };
        at.push(name);
        let refuse =
            |what: &str| std::io::Error::other(format!("{} is {what}: refused", at.display()));
        match std::fs::symlink_metadata(&at) {
            Ok(m) if m.file_type().is_symlink() => return Err(refuse("a symbolic link")),
            Ok(m) if !m.is_dir() => return Err(refuse("not a directory")),
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => match std::fs::create_dir(&at) {
                Ok(()) => {}
                // Another process of the run made it meanwhile: check what it is.
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    if !std::fs::symlink_metadata(&at)?.is_dir() {
                        return Err(refuse("not a directory"));
                    }
                }
                Err(e) => return Err(e),
            },
            Err(e) => return Err(e),
        }
    }
    Ok(at)
}

/// Make the parent folders of the file `rel` inside the run directory `base` (see
/// [`make_dirs`]) and return the file's path.
pub fn file_in(base: &Path, rel: &Path) -> std::io::Result<PathBuf> {
    if let Some(parent) = rel.parent() {
        make_dirs(base, parent)?;
    }
    Ok(base.join(rel))
}

/// Open a new file at `path` for writing: created, never an existing file, never through a
/// symlink.
pub fn create_new(path: &Path) -> std::io::Result<std::fs::File> {
    use std::os::unix::fs::OpenOptionsExt as _;
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .custom_flags(libc::O_NOFOLLOW)
        .open(path)
}

/// Write `data` to `path` whole or not at all: into a new temporary file beside it (never
/// through a symlink), then renamed over `path` (which replaces a symlink there, never writes
/// through it). A full disk leaves no half-written file.
pub fn write_file(path: &Path, data: &[u8]) -> std::io::Result<()> {
    use std::io::Write as _;
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(format!(".{}.tmp", std::process::id()));
    let tmp = PathBuf::from(tmp);
    let _ = std::fs::remove_file(&tmp);
    let result = (|| {
        let mut f = create_new(&tmp)?;
        f.write_all(data)?;
        f.sync_data()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("cadence-layout-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn a_used_run_directory_is_refused_unless_forced_and_forcing_follows_no_link() {
        let d = scratch("rundir");
        prepare_run_dir(&d, false).unwrap();
        prepare_run_dir(&d, false).unwrap(); // empty: fine
        std::fs::write(d.join("report.json"), "{}").unwrap();
        let outside = scratch("outside");
        std::fs::create_dir_all(&outside).unwrap();
        std::fs::write(outside.join("keep"), "x").unwrap();
        std::os::unix::fs::symlink(&outside, d.join("link")).unwrap();
        assert!(matches!(
            prepare_run_dir(&d, false),
            Err(RunDirError::NotEmpty(_))
        ));
        prepare_run_dir(&d, true).unwrap();
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 0);
        assert!(
            outside.join("keep").exists(),
            "the link's target is untouched"
        );
        let f = d.join("file");
        std::fs::write(&f, "x").unwrap();
        assert!(matches!(
            prepare_run_dir(&f, true),
            Err(RunDirError::NotADirectory(_))
        ));
        let _ = std::fs::remove_dir_all(d);
        let _ = std::fs::remove_dir_all(outside);
    }

    #[test]
    fn a_write_replaces_a_planted_symlink_and_never_writes_through_it() {
        let d = scratch("write");
        std::fs::create_dir_all(&d).unwrap();
        let target = d.join("elsewhere");
        std::fs::write(&target, "precious").unwrap();
        std::os::unix::fs::symlink(&target, d.join("report.md")).unwrap();
        write_file(&d.join("report.md"), b"report").unwrap();
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "precious");
        assert_eq!(
            std::fs::read_to_string(d.join("report.md")).unwrap(),
            "report"
        );
        assert!(!std::fs::symlink_metadata(d.join("report.md"))
            .unwrap()
            .file_type()
            .is_symlink());
        std::os::unix::fs::symlink(&target, d.join("log.mcap")).unwrap();
        assert!(create_new(&d.join("log.mcap")).is_err());
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "precious");
        let _ = std::fs::remove_dir_all(d);
    }

    #[test]
    fn run_folders_are_made_inside_the_run_and_never_through_a_link() {
        let d = scratch("dirs");
        std::fs::create_dir_all(&d).unwrap();
        let made = make_dirs(&d, Path::new("csv/log.1")).unwrap();
        assert!(made.is_dir());
        make_dirs(&d, Path::new("csv/log.1")).unwrap(); // again: fine
        let outside = scratch("dirs-outside");
        std::fs::create_dir_all(&outside).unwrap();
        std::os::unix::fs::symlink(&outside, d.join("hgrm")).unwrap();
        let e = make_dirs(&d, Path::new("hgrm")).unwrap_err();
        assert!(e.to_string().contains("symbolic link"), "{e}");
        assert!(file_in(&d, Path::new("hgrm/plant_cycle.hgrm")).is_err());
        std::fs::write(d.join("stats"), "x").unwrap();
        assert!(make_dirs(&d, Path::new("stats")).is_err());
        assert!(make_dirs(&d, Path::new("../x")).is_err());
        assert_eq!(
            file_in(&d, Path::new("report.json")).unwrap(),
            d.join("report.json")
        );
        let _ = std::fs::remove_dir_all(d);
        let _ = std::fs::remove_dir_all(outside);
    }

    #[test]
    fn scenario_names_become_one_safe_path_component() {
        assert_eq!(safe_component("seed000-mpc-ism"), "seed000-mpc-ism");
        assert_eq!(safe_component("../../etc/passwd"), "_.._etc_passwd");
        assert_eq!(safe_component("a/b c"), "a_b_c");
        assert_eq!(safe_component("..."), "run");
        assert_eq!(safe_component(&"x".repeat(200)).len(), 64);
    }
}
