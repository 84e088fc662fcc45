//! The run report: `report.json` assembled from what each process left in `stats/` (read back
//! with its types), `report.md` and `report.html`, and the verdict on every fault of the plan.
//!
//! Keys are stable (`schema` says which layout): scenario, clock, duration, the machine and what
//! it granted, per-loop timing percentiles and counts, IPC latency, tracking, and each process's
//! role-specific results.

mod assemble;
mod document;
pub mod html;
mod markdown;
pub mod plots;
pub mod rebuild;
pub mod recorded;
mod run_stats;
pub mod verdicts;

pub use assemble::assemble;
pub use document::*;
pub use markdown::markdown;
pub use run_stats::{Envelope, RunStats};

use crate::config::{ClockMode, Scenario};
use crate::layout;
use crate::recording::RunSeries;
use crate::section::ExperimentSection;
use crate::wire::Role;
use std::path::Path;

/// How each process ended, as the launcher saw it.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ProcessExit {
    /// Role.
    pub role: Role,
    /// OS process id.
    pub pid: u32,
    /// Exit code, if it exited.
    pub code: Option<i32>,
    /// Signal that killed it, if one did.
    pub signal: Option<i32>,
}

impl ProcessExit {
    /// Exited with status 0.
    pub fn success(&self) -> bool {
        self.code == Some(0)
    }

    /// How it ended, in words.
    pub fn describe(&self) -> String {
        match (self.code, self.signal) {
            (Some(c), _) => format!("exited with status {c}"),
            (None, Some(s)) => format!("was killed by signal {s} ({})", signal_name(s)),
            (None, None) => "did not exit".into(),
        }
    }
}

/// Conventional name of a signal number.
pub fn signal_name(sig: i32) -> &'static str {
    match sig {
        libc::SIGKILL => "SIGKILL",
        libc::SIGTERM => "SIGTERM",
        libc::SIGINT => "SIGINT",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGABRT => "SIGABRT",
        libc::SIGBUS => "SIGBUS",
        libc::SIGSTOP => "SIGSTOP",
        _ => "signal",
    }
}

/// What the launcher knows of a run beyond the processes' statistics. Written to `run.json`
/// when the control processes have ended (before the logger stops, so the logger attaches it
/// to the recording and the reports can be rebuilt from the log alone).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunRecord {
    /// Run id.
    pub run_id: u64,
    /// Clock used.
    pub clock: ClockMode,
    /// Wall-clock seconds from the start to the end of the control processes.
    pub wall_s: f64,
    /// Process exits (restarted processes appear once per incarnation).
    pub exits: Vec<ProcessExit>,
    /// No process failed and no signal interrupted the run.
    pub complete: bool,
    /// Why not complete.
    pub problems: Vec<String>,
    /// Fault-plan actions the launcher carried out.
    pub applied_faults: Vec<AppliedFault>,
    /// The run's processes another launcher started (a split run): their statistics are in
    /// that side's run directory.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub remote_roles: Vec<Role>,
}

/// A report could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {path}: {reason}")]
pub struct ReportError {
    /// File.
    pub path: String,
    /// OS reason.
    pub reason: String,
}

/// The reports of a run, as written.
#[derive(Debug, Clone)]
pub struct Reports {
    /// `report.json`.
    pub json: Report,
    /// One line per fault whose expected outcome failed (each also among `problems`).
    pub failed_faults: Vec<String>,
    /// Statistics files missing (a process ended without writing its own) or unreadable (each
    /// also among `problems`).
    pub stats_problems: Vec<String>,
}

/// Assemble the reports of the run in `dir` (its `stats/`, `hgrm/` and recording) and write
/// `report.json`, `report.md` and `report.html` there. A fault whose expected outcome failed
/// is added to the problems. The launcher calls this at the end of a run; `cadence report`
/// calls it on a directory rebuilt from the recording alone.
pub fn write_reports(dir: &Path, info: &RunInfo<'_>) -> Result<Reports, ReportError> {
    let stats = RunStats::load(dir);
    let stats_problems = stats_problems(&stats, info.record);
    let series = RunSeries::load(dir);
    let sections = (info.sections)(&series);
    let mut r = assemble(dir, info, &stats, &series, &sections);
    let failed_faults = r.failed_faults();
    r.faults_passed = failed_faults.is_empty();
    r.problems.extend(stats_problems.iter().cloned());
    r.problems.extend(failed_faults.iter().cloned());
    if !stats_problems.is_empty() {
        r.complete = false;
    }
    let write = |name: &str, text: String| {
        let path = dir.join(name);
        layout::write_file(&path, text.as_bytes()).map_err(|e| ReportError {
            path: path.display().to_string(),
            reason: e.to_string(),
        })
    };
    write(
        layout::REPORT_JSON,
        serde_json::to_string_pretty(&r).unwrap_or_default(),
    )?;
    write(layout::REPORT_MD, markdown(&r, &sections))?;
    write(
        layout::REPORT_HTML,
        html::page(&r, info, &series, dir, &sections),
    )?;
    Ok(Reports {
        json: r,
        failed_faults,
        stats_problems,
    })
}

/// The processes that left no statistics, other than one the fault plan killed for good, and
/// the statistics files that did not parse.
fn stats_problems(stats: &RunStats, record: &RunRecord) -> Vec<String> {
    let killed_for_good = |role: Role| {
        let last = record.exits.iter().rfind(|e| e.role == role);
        last.is_some_and(|e| {
            record
                .applied_faults
                .iter()
                .any(|x| x.action == "kill" && x.pid == e.pid)
        })
    };
    let mut out = stats.problems.clone();
    for role in &stats.missing {
        if !killed_for_good(*role) && !record.remote_roles.contains(role) {
            out.push(format!(
                "{role} left no statistics ({} missing): it ended without writing them, so the report lacks its results",
                layout::stats_name(role.name())
            ));
        }
    }
    out
}

/// The reference trajectory a run tracks: q_ref of joint `i` at `t` s. The launcher passes the
/// scenario's (the task layer evaluates it); the report only reads it.
pub type ReferenceFn<'a> = &'a dyn Fn(usize, f64) -> f64;

/// The experiments' sections of a run from its recording: the launcher hands the function in
/// (what an experiment computes is its own; the report writes what it gets).
pub type SectionsFn<'a> = &'a dyn Fn(&RunSeries) -> Vec<ExperimentSection>;

/// What a report is assembled from.
pub struct RunInfo<'a> {
    /// The scenario.
    pub scenario: &'a Scenario,
    /// The launcher's record.
    pub record: &'a RunRecord,
    /// The reference the run tracks.
    pub reference: ReferenceFn<'a>,
    /// The experiments' sections.
    pub sections: SectionsFn<'a>,
}

/// The machine's CPU count as the process sees it.
pub fn cpus() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}
