//! Process shells: each wraps one task with its channels and a clock.
//!
//! A shell opens its channels, announces itself with heartbeats, waits at the start barrier for
//! the run epoch, applies its real-time requests (realtime clock), runs its loop, and on exit
//! writes its statistics and histograms into the run directory for the launcher's report.
//!
//! Clocks: in `realtime` every loop sleeps to its absolute releases and reads its inputs by
//! polling latest-value mailboxes at its phase; in `lockstep` the plant is the master and each
//! tick waits (with a timeout) for the inputs stamped with that tick, following the rule of
//! [`crate::sim`], so the result is bit-identical to the in-process run.

mod fast;
mod logger;
mod plant;
mod session;
mod slow;
mod stats;

pub use session::{install_signal_handlers, stop_signalled, Arrival, ProcessArgs, Session};
pub use stats::{ProcessStats, HGRM_DIR, STATS_DIR};

use crate::channels::ChannelError;
use crate::config::ConfigError;
use crate::wire::Role;

/// Why a process stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ProcessError {
    /// The scenario did not load.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A channel operation failed.
    #[error(transparent)]
    Channel(#[from] ChannelError),
    /// No start command from the launcher in time.
    #[error("{role}: no start command from the launcher within {waited_ms} ms")]
    StartTimeout {
        /// This process.
        role: Role,
        /// How long it waited.
        waited_ms: u64,
    },
    /// Writing the statistics failed.
    #[error("{role}: cannot write {path}: {reason}")]
    Io {
        /// This process.
        role: Role,
        /// File.
        path: String,
        /// OS reason.
        reason: String,
    },
    /// The plant's state diverged.
    #[error("plant: {0}")]
    Diverged(#[from] crate::tasks::Diverged),
    /// A stop was requested (signal or launcher) before the run ended.
    #[error("{role}: stopped on request before the end of the run")]
    Stopped {
        /// This process.
        role: Role,
    },
}

/// Run the process of `role` to completion. The binaries in `processes/` call this.
pub fn run(role: Role, args: &ProcessArgs) -> Result<(), ProcessError> {
    install_signal_handlers();
    crate::channels::quiet_iceoryx_logging();
    let mut session = Session::open(role, args)?;
    let result = match role {
        Role::Plant => plant::run(&mut session),
        Role::Fast => fast::run(&mut session),
        Role::Slow => slow::run(&mut session),
        Role::Logger => logger::run(&mut session),
        Role::Launcher => Ok(ProcessStats::new(role)),
    };
    match result {
        Ok(stats) => {
            session.finish(stats)?;
            Ok(())
        }
        Err((err, stats)) => {
            let mut stats = *stats;
            stats.complete = false;
            stats.error = Some(err.to_string());
            // Keep what was measured; the original error is the one to report.
            let _ = session.finish(stats);
            match err {
                ProcessError::Stopped { .. } => Ok(()),
                e => Err(e),
            }
        }
    }
}

/// A loop's result: its statistics, or the error with the statistics gathered until then.
pub(crate) type LoopResult = Result<ProcessStats, (ProcessError, Box<ProcessStats>)>;
