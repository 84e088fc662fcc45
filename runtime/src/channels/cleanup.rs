//! What a run leaves in the system: its iceoryx2 files, found and removed by run id. Only
//! this user's files are ever listed or removed, and only of runs proven over.

use super::root::{ipc_root, owned_by_me};
use super::Ipc;
use super::{iceoryx_config, run_prefix};
use iceoryx2::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Where iceoryx2 puts shared memory on Linux (shared by every user).
pub const SHM_ROOT: &str = "/dev/shm";

/// The run ids of every iceoryx2 resource this user's Cadence runs left in the system.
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

/// This user's files of iceoryx2 resources of one run (or of every Cadence run with `None`),
/// under [`SHM_ROOT`] and this user's iceoryx2 root. Another user's files are never listed.
pub fn resource_files(run_id: Option<u64>) -> Vec<PathBuf> {
    let needle = match run_id {
        Some(id) => run_prefix(id),
        None => "cadence_".to_string(),
    };
    let mut out = Vec::new();
    for root in [PathBuf::from(SHM_ROOT), ipc_root()] {
        collect_matching(&root, &needle, &mut out, 0);
    }
    out.retain(|p| owned_by_me(p));
    out.sort();
    out
}

fn collect_matching(dir: &Path, needle: &str, out: &mut Vec<PathBuf>, depth: usize) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        // Never into a link: only the directories themselves are walked.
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
    /// Nodes whose state could not be read (another user's, or half made): the run is not
    /// proven over, so nothing of it is touched.
    pub unknown_nodes: usize,
    /// Nodes iceoryx2 listed as dead (their process is gone).
    pub dead_nodes: usize,
    /// Dead nodes whose resources iceoryx2 removed.
    pub dead_nodes_cleaned: usize,
    /// Files removed after all nodes were gone (services nobody owns any more).
    pub files_removed: usize,
}

impl CleanOutcome {
    /// Every node of the run was seen, and none is alive.
    pub fn proven_over(&self) -> bool {
        self.alive_nodes == 0 && self.unknown_nodes == 0
    }
}

fn list_nodes(run_id: u64, clean_dead: bool) -> CleanOutcome {
    let config = iceoryx_config(run_id);
    let mut outcome = CleanOutcome::default();
    let _ = Node::<Ipc>::list(&config, |state| {
        match state {
            NodeState::Alive(_) => outcome.alive_nodes += 1,
            NodeState::Dead(view) => {
                outcome.dead_nodes += 1;
                if clean_dead && view.try_remove_stale_resources().is_ok() {
                    outcome.dead_nodes_cleaned += 1;
                }
            }
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => outcome.unknown_nodes += 1,
        }
        CallbackProgression::Continue
    });
    outcome
}

fn remove_files(run_id: u64, outcome: &mut CleanOutcome) {
    for file in resource_files(Some(run_id)) {
        if std::fs::remove_file(&file).is_ok() {
            outcome.files_removed += 1;
        }
    }
}

/// Remove what a run of this user's left behind once it is over: first through iceoryx2's
/// dead-node cleanup, then this user's files with the run's prefix, if no node of the run is
/// alive or of unknown state. For the caller's own run, which it knows has ended.
pub fn clean_run(run_id: u64) -> CleanOutcome {
    let mut outcome = list_nodes(run_id, true);
    if outcome.proven_over() {
        remove_files(run_id, &mut outcome);
    }
    outcome
}

/// [`clean_run`] for a run of unknown state (another launcher's): cleaned only if proven over,
/// and, unless iceoryx2 lists a dead node of it (a crash), only if none of its files changed
/// within `settle`. A node that is starting is not listed at all (iceoryx2 reports a node
/// whose monitor is not yet held as not existing) while its files are already there, so a run
/// with no listed node may be one that is starting, not one that is over.
pub fn clean_run_if_stale(run_id: u64, settle: Duration) -> CleanOutcome {
    let probe = list_nodes(run_id, false);
    if !probe.proven_over() {
        return probe;
    }
    if probe.dead_nodes == 0 && changed_within(run_id, settle) {
        return probe;
    }
    clean_run(run_id)
}

/// True if a file of the run (a node's entry included) changed within `settle`, or its age
/// cannot be read.
fn changed_within(run_id: u64, settle: Duration) -> bool {
    resource_files(Some(run_id)).iter().any(|f| {
        std::fs::symlink_metadata(f)
            .and_then(|m| m.modified())
            .ok()
            .and_then(|t| t.elapsed().ok())
            .is_none_or(|age| age < settle)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::SystemTime;

    /// A run whose processes are starting: a node's entry under the root, which iceoryx2 does
    /// not list yet, and a service file, both new. Another launcher's clean-up must leave
    /// them; once they are older than the settle time with still no node listed, they are a
    /// leftover and go.
    #[test]
    fn a_starting_run_whose_nodes_are_not_listed_yet_is_left_alone() {
        let run_id = 0x5eed_0000_0000_0000 | (std::process::id() as u64) << 8;
        let prefix = run_prefix(run_id);
        let node_dir = ipc_root().join("nodes").join(format!("9{run_id}"));
        std::fs::create_dir_all(&node_dir).unwrap();
        let node_file = node_dir.join(format!("{prefix}node.details"));
        let service_dir = ipc_root().join("services");
        std::fs::create_dir_all(&service_dir).unwrap();
        let service_file = service_dir.join(format!("{prefix}state.service"));
        for f in [&node_file, &service_file] {
            std::fs::write(f, b"starting").unwrap();
        }
        let settle = Duration::from_secs(10);
        let outcome = clean_run_if_stale(run_id, settle);
        assert!(
            outcome.proven_over() && outcome.dead_nodes == 0,
            "{outcome:?}"
        );
        assert!(node_file.exists() && service_file.exists(), "{outcome:?}");

        let old = SystemTime::now() - Duration::from_secs(60);
        for f in [&node_file, &service_file] {
            std::fs::File::options()
                .write(true)
                .open(f)
                .and_then(|h| h.set_modified(old))
                .unwrap();
        }
        clean_run_if_stale(run_id, settle);
        assert!(!node_file.exists() && !service_file.exists());
        let _ = std::fs::remove_dir(&node_dir);
    }
}
