//! The launcher's own files of a run (its record, the pids a supervisor cleans up by) and the
//! shared memory of dead runs.

use super::procs::Proc;
use cadence::channels;
use cadence::config::ClockMode;
use cadence::layout;
use cadence::report::RunRecord;
use cadence::wire::Role;
use std::path::Path;
use std::process::Child;
use std::time::Duration;

/// Clean what dead earlier runs left in shared memory; returns a line per run cleaned.
pub fn clean_stale_runs() -> Vec<String> {
    let mut lines = Vec::new();
    // Only this user's runs, and only those proven over: a run whose nodes are alive or cannot
    // be read, or that has no node yet and changed within the last seconds, is left alone.
    for id in channels::runs_with_resources() {
        let o = channels::clean_run_if_stale(id, Duration::from_secs(10));
        if o.proven_over() && (o.dead_nodes_cleaned > 0 || o.files_removed > 0) {
            lines.push(format!(
                "cleaned stale run {id:016x}: {} dead node(s), {} file(s)",
                o.dead_nodes_cleaned, o.files_removed
            ));
        }
    }
    lines
}

/// Write a file of the run whole (or not at all); a failure is named with the file.
pub(super) fn write_run_file(dir: &Path, name: &str, text: String) -> Result<(), String> {
    let path = dir.join(name);
    layout::write_file(&path, text.as_bytes())
        .map_err(|e| format!("launcher: cannot write {}: {e}", path.display()))
}

pub(super) fn write_record(dir: &Path, record: &RunRecord) -> Result<(), String> {
    write_run_file(
        dir,
        layout::RUN_RECORD_FILE,
        serde_json::to_string_pretty(record).unwrap_or_default(),
    )
}

/// The roles that run until the launcher says stop (the logger, the live view), not to the
/// end of the simulated run.
pub(super) fn runs_until_stop(role: Role) -> bool {
    matches!(role, Role::Logger | Role::Live | Role::Bridge)
}

pub(super) fn write_pids(
    dir: &Path,
    run_id: u64,
    channel_id: u64,
    clock: ClockMode,
    guard_pid: u32,
    procs: &[Proc],
    burners: &[(usize, Child)],
) -> Result<(), String> {
    // What a supervisor (or a test) needs to clean up after us even if we die: every pid and
    // the run id that names the shared memory.
    let mut pids = serde_json::Map::new();
    pids.insert("run_id".into(), format!("{run_id:016x}").into());
    if channel_id != run_id {
        pids.insert("channel_id".into(), format!("{channel_id:016x}").into());
    }
    pids.insert("clock".into(), clock.name().into());
    pids.insert("launcher".into(), std::process::id().into());
    pids.insert("guard".into(), guard_pid.into());
    for p in procs {
        pids.insert(p.role.name().into(), p.pid().into());
    }
    let loads: Vec<u32> = burners.iter().map(|(_, c)| c.id()).collect();
    if !loads.is_empty() {
        pids.insert("cpu_load".into(), loads.into());
    }
    write_run_file(
        dir,
        layout::PIDS_FILE,
        serde_json::to_string_pretty(&pids).unwrap_or_default(),
    )
}
