//! What a run leaves in the system: its iceoryx2 files, found and removed by run id.

use super::{iceoryx_config, run_prefix};
use iceoryx2::prelude::*;
use std::path::{Path, PathBuf};

/// Root directory of iceoryx2's management files (its default).
pub const ICEORYX_ROOT: &str = "/tmp/iceoryx2";
/// Where iceoryx2 puts shared memory on Linux.
pub const SHM_ROOT: &str = "/dev/shm";

/// The run ids of every iceoryx2 resource left in the system by Cadence runs.
pub fn runs_with_resources() -> Vec<u64> {
    let mut ids: Vec<u64> = Vec::new();
    for file in resource_files(None) {
        let name = file
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        if let Some(hex) = name.find("cadence_").and_then(|i| name.get(i + 8..i + 24)) {
            if let Ok(id) = u64::from_str_radix(hex, 16) {
                if !ids.contains(&id) {
                    ids.push(id);
                }
            }
        }
    }
    ids.sort_unstable();
    ids
}

/// Files of iceoryx2 resources of one run (or of every Cadence run with `None`), under
/// [`SHM_ROOT`] and [`ICEORYX_ROOT`].
pub fn resource_files(run_id: Option<u64>) -> Vec<PathBuf> {
    let needle = match run_id {
        Some(id) => run_prefix(id),
        None => "cadence_".to_string(),
    };
    let mut out = Vec::new();
    for root in [Path::new(SHM_ROOT), Path::new(ICEORYX_ROOT)] {
        collect_matching(root, &needle, &mut out, 0);
    }
    out.sort();
    out
}

fn collect_matching(dir: &Path, needle: &str, out: &mut Vec<PathBuf>, depth: usize) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let is_dir = entry.file_type().map(|t| t.is_dir()).unwrap_or(false);
        if is_dir && depth < 4 {
            collect_matching(&path, needle, out, depth + 1);
        } else if entry.file_name().to_string_lossy().contains(needle) {
            out.push(path);
        }
    }
}

/// What [`clean_run`] found and did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CleanOutcome {
    /// Nodes of the run whose process is still alive (nothing of theirs is touched).
    pub alive_nodes: usize,
    /// Dead nodes whose resources iceoryx2 removed.
    pub dead_nodes_cleaned: usize,
    /// Files removed after all nodes were gone (services nobody owns any more).
    pub files_removed: usize,
}

/// Remove what a run left behind, if none of its processes is alive: first through iceoryx2's
/// dead-node cleanup, then any file with the run's prefix that no live node can still use.
pub fn clean_run(run_id: u64) -> CleanOutcome {
    let config = iceoryx_config(run_id);
    let mut outcome = CleanOutcome::default();
    let _ = Node::<ipc::Service>::list(&config, |state| {
        match state {
            NodeState::Alive(_) => outcome.alive_nodes += 1,
            NodeState::Dead(view) => {
                if view.try_remove_stale_resources().is_ok() {
                    outcome.dead_nodes_cleaned += 1;
                }
            }
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => {}
        }
        CallbackProgression::Continue
    });
    if outcome.alive_nodes == 0 {
        for file in resource_files(Some(run_id)) {
            if std::fs::remove_file(&file).is_ok() {
                outcome.files_removed += 1;
            }
        }
    }
    outcome
}
