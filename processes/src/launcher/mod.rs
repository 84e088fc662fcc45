//! The launcher: a run as named steps. [`resolve`] checks the scenario and builds every task
//! once (a bad value stops the run before anything starts); [`prepare`] makes the run
//! directory, writes the plans and the resolved config and chooses the run id; [`start`]
//! starts the guard and every process and holds them at the start barrier until the epoch;
//! [`supervise`] carries out the fault plan and watches every process; [`finish`] stops them
//! by PID, cleans the run's shared memory and writes the report. [`split`] is the part of a
//! run one launcher starts when a run spans two hosts.

mod files;
mod finish;
mod join;
mod prepare;
mod procs;
mod resolve;
mod split;
mod start;
mod supervise;

pub use files::clean_stale_runs;
pub(crate) use procs::die_with_launcher;
pub use resolve::{resolve, Resolved};
pub use split::Split;

use cadence::channels;
use cadence::config::ClockMode;
use cadence::process::install_signal_handlers;
use cadence::wire::Role;
use std::path::{Path, PathBuf};

/// What `cadence run` was asked to do.
#[derive(Debug, Clone)]
pub struct RunRequest {
    /// Scenario file.
    pub config: PathBuf,
    /// Clock override.
    pub clock: Option<ClockMode>,
    /// Duration override, s.
    pub duration_s: Option<f64>,
    /// Run directory (created).
    pub out: PathBuf,
    /// Directory holding the process binaries.
    pub bin_dir: PathBuf,
    /// Config overrides `dotted.key=value`.
    pub overrides: Vec<String>,
    /// Faults added to the scenario's plan, `kind=...,target=...,at_s=...`.
    pub faults: Vec<String>,
    /// Clear a run directory that holds files (otherwise such a directory is refused).
    pub force: bool,
    /// The part of a split run this launcher starts (default: the whole run).
    pub split: Split,
}

/// How a run ended.
#[derive(Debug)]
pub enum RunOutcome {
    /// Every process completed; the report is written.
    Completed,
    /// A process failed; the others were stopped. The messages name it.
    Failed(Vec<String>),
    /// Interrupted by a signal; partial report written.
    Interrupted,
}

/// Errors before any process starts, or of the launcher itself.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// The scenario is invalid (nothing was started).
    #[error(transparent)]
    Config(#[from] cadence::config::ConfigError),
    /// A command-line override is invalid (nothing was started).
    #[error("--{flag} {value}: {why}")]
    Override {
        /// Flag.
        flag: &'static str,
        /// Value.
        value: String,
        /// What is allowed.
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
    /// iceoryx2.
    #[error(transparent)]
    Channel(#[from] channels::ChannelError),
    /// A follower could not learn the run from the other side's bridge.
    #[error("split run: {0}")]
    Join(String),
    /// A binary is missing.
    #[error("cannot start {role} from {path}: {reason}")]
    Spawn {
        /// Role.
        role: Role,
        /// Binary.
        path: String,
        /// OS reason.
        reason: String,
    },
}

impl LaunchError {
    /// The launcher's exit status for this error: 2 for a bad configuration or argument
    /// (nothing was started), 1 for anything that went wrong once the run was under way.
    pub fn exit_code(&self) -> u8 {
        match self {
            LaunchError::Config(_) | LaunchError::Override { .. } => 2,
            _ => 1,
        }
    }
}

static QUIET: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Silence the launcher's progress lines on stderr (a campaign prints its own).
pub fn set_quiet(quiet: bool) {
    QUIET.store(quiet, std::sync::atomic::Ordering::Relaxed);
}

/// Whether the launcher's progress lines are silenced.
pub(crate) fn quiet() -> bool {
    QUIET.load(std::sync::atomic::Ordering::Relaxed)
}

/// A progress line on stderr, unless silenced.
macro_rules! say {
    ($($t:tt)*) => {
        if !$crate::launcher::quiet() {
            crate::note!($($t)*);
        }
    };
}
pub(crate) use say;

pub(super) fn io_err(path: &Path, e: std::io::Error) -> LaunchError {
    LaunchError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

/// Run a scenario end to end. Returns the outcome and the report path.
pub fn run(req: &RunRequest) -> Result<(RunOutcome, PathBuf), LaunchError> {
    let resolved = resolve(req)?;
    install_signal_handlers();
    channels::quiet_iceoryx_logging();
    let prepared = prepare::prepare(req, resolved)?;
    let mut run = start::Run::open(req, prepared)?;
    run.spawn_all();
    if let Some(epoch) = run.barrier() {
        run.start(epoch);
        run.supervise();
    }
    run.stop();
    run.finish()
}
