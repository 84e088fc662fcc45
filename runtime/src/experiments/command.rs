//! An experiment's commands of the `cadence` command line: each a subcommand with its own
//! arguments (clap), run with what the command line lends it ([`Host`]): running a scenario as
//! separate processes, and drawing a figure, the two things that lie above the experiments'
//! part. A command prints its result (JSON or a table) and writes its files itself.

use crate::config::ClockMode;
use crate::figure::Plot;
use crate::samples::StateSample;
use crate::stats::PlantCounters;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// One subcommand of an experiment.
pub struct CommandEntry {
    /// Its name on the command line (`pm`, `space-robot-plan`).
    pub name: &'static str,
    /// Its arguments and their help, as clap builds them (a derive's `command()`).
    pub args: fn() -> clap::Command,
    /// Run it with its parsed arguments: what it prints on stdout.
    pub run: fn(&clap::ArgMatches, &dyn Host) -> Result<String, CommandError>,
}

/// Why a command did not do what it was asked.
#[derive(Debug, thiserror::Error)]
pub enum CommandError {
    /// Its arguments were wrong (nothing was done): exit status 2.
    #[error("{0}")]
    Usage(String),
    /// It failed while it ran: exit status 1.
    #[error("{0}")]
    Failed(String),
}

impl CommandError {
    /// The command line's exit status for it.
    pub fn exit_code(&self) -> u8 {
        match self {
            CommandError::Usage(_) => 2,
            CommandError::Failed(_) => 1,
        }
    }
}

/// Parse a command's arguments into its clap type (`Args::from_arg_matches`), a mismatch a
/// usage error.
pub fn parsed<T: clap::FromArgMatches>(m: &clap::ArgMatches) -> Result<T, CommandError> {
    T::from_arg_matches(m).map_err(|e| CommandError::Usage(e.to_string()))
}

/// A run an experiment's command asks the host for.
#[derive(Debug, Clone, PartialEq)]
pub struct HostRun {
    /// The scenario file.
    pub config: PathBuf,
    /// The clock.
    pub clock: ClockMode,
    /// `--set` overrides.
    pub overrides: Vec<String>,
    /// The run directory (new).
    pub out: PathBuf,
}

/// What the host tells of a run it made.
#[derive(Debug, Clone, PartialEq)]
pub struct HostedRun {
    /// The run directory.
    pub dir: PathBuf,
    /// Every process ended normally and every fault's expectation held.
    pub complete: bool,
    /// Wall-clock seconds of the control processes.
    pub wall_s: f64,
    /// The plant's counters (`None`: the plant left no statistics).
    pub plant: Option<PlantCounters>,
    /// The experiments' report sections by key: each experiment reads its own with its type.
    pub sections: BTreeMap<String, serde_json::Value>,
    /// The recorded plant states.
    pub states: Vec<StateSample>,
}

/// What the command line lends an experiment's command.
pub trait Host {
    /// Run a scenario end to end as separate processes; a run that failed or was
    /// interrupted is an error naming why.
    fn run(&self, run: &HostRun) -> Result<HostedRun, String>;
    /// Draw a plot as a standalone SVG (its legend inside) of `width` × `height` px.
    fn svg(&self, plot: &Plot, width: u32, height: u32) -> Result<String, String>;
}
