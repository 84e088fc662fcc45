//! The second step: the run directory made (a used one refused, or cleared with `--force`),
//! the offline plans written into it and the resolved scenario beside them, the shared memory
//! of dead runs removed, and the run id chosen (or, on the side without the plant, learnt from
//! the other side).

use super::files::{clean_stale_runs, write_run_file};
use super::join::learn_run_id;
use super::resolve::{new_run_id, Resolved};
use super::{say, LaunchError, RunRequest};
use cadence::channels;
use cadence::config::{ClockMode, Scenario};
use cadence::layout;
use std::path::PathBuf;

/// A run ready to start.
pub(super) struct Prepared {
    /// The scenario as the processes read it (`config.toml`).
    pub scenario: Scenario,
    /// The clock.
    pub clock: ClockMode,
    /// The run directory.
    pub dir: PathBuf,
    /// The run id.
    pub run_id: u64,
    /// The id that names the run's shared memory (the run id in the launcher's namespace).
    pub channel_id: u64,
}

/// Make the run directory and what the processes read from it, and choose the run id.
pub(super) fn prepare(req: &RunRequest, resolved: Resolved) -> Result<Prepared, LaunchError> {
    let Resolved {
        mut scenario,
        clock,
        plans,
    } = resolved;
    let dir = req.out.clone();
    // A run directory holds one run: a used one is refused (or cleared with --force) before
    // anything starts, so two runs never mix.
    layout::prepare_run_dir(&dir, req.force).map_err(|e| match e {
        layout::RunDirError::Io { path, reason } => LaunchError::Io { path, reason },
        e => LaunchError::Override {
            flag: "out",
            value: dir.display().to_string(),
            why: e.to_string(),
        },
    })?;
    // The offline plans (made by `resolve`) into the run directory, so every process reads
    // the same plan instead of planning again.
    let catalog = cadence::experiments::catalog();
    for file in plans.save(&catalog, &mut scenario, &dir)? {
        say!("cadence: planned {}", file.display());
    }
    write_run_file(&dir, layout::CONFIG_FILE, scenario.to_toml()).map_err(|reason| {
        LaunchError::Io {
            path: dir.join(layout::CONFIG_FILE).display().to_string(),
            reason,
        }
    })?;
    for line in clean_stale_runs() {
        say!("cadence: {line}");
    }
    // A follower (the side without the plant) joins the run of the other side: its id comes
    // over the bridge, from the other side's heartbeats at the start barrier.
    let run_id = match req.split.follower() {
        true => learn_run_id(&scenario)?,
        false => new_run_id(),
    };
    let channel_id = channels::channel_id(run_id, &req.split.namespace);
    Ok(Prepared {
        scenario,
        clock,
        dir,
        run_id,
        channel_id,
    })
}
