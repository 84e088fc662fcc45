//! Cadence's binaries: the six processes (the control processes `plant`, `fast`, `slow`; the
//! wall-clock processes `logger`, `live`, `bridge`), the launcher (`cadence`) and the
//! benchmarks (`cadence-bench`). No control math lives here: each process binary parses its
//! arguments and hands over to [`cadence::process::run_control`] or
//! [`cadence::process::run_wall_clock`] with its shell.

/// A line on stderr. A closed stderr (a pipe whose reader has gone, `scripts/run 2>&1 | head
/// -1`) never fails a run: a diagnostic that cannot be printed is dropped.
#[macro_export]
macro_rules! note {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}

/// A line on stdout, dropped when stdout is closed (see [`note!`]).
#[macro_export]
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

/// Text on stderr without a newline, dropped when stderr is closed (see [`note!`]).
#[macro_export]
macro_rules! note_part {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stderr(), $($t)*);
    }};
}

/// Text on stdout without a newline, dropped when stdout is closed (see [`note!`]).
#[macro_export]
macro_rules! out_part {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($t)*);
    }};
}

pub mod batch;
pub mod bench;
pub mod cli;
pub mod fault_driver;
pub mod guard;
pub mod launcher;
pub mod reports;

use cadence::config::ClockMode;
use cadence::process::{ProcessArgs, ProcessError};
use clap::Parser;
use std::path::PathBuf;

/// Arguments of every process binary (the launcher passes them).
#[derive(Debug, Parser)]
pub struct ProcessCli {
    /// The resolved scenario file.
    #[arg(long)]
    pub config: PathBuf,
    /// The run directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Run id, hexadecimal.
    #[arg(long, value_parser = parse_hex)]
    pub run_id: u64,
    /// realtime or lockstep.
    #[arg(long, value_parser = parse_clock)]
    pub clock: ClockMode,
    /// Restarted process: join the running run with this epoch (CLOCK_MONOTONIC ns).
    #[arg(long)]
    pub join_epoch_ns: Option<u64>,
    /// The launcher's namespace of channels (a split run on one machine).
    #[arg(long, default_value = "")]
    pub namespace: String,
}

/// Parse a hexadecimal run id.
pub fn parse_hex(s: &str) -> Result<u64, String> {
    u64::from_str_radix(s.trim_start_matches("0x"), 16)
        .map_err(|e| format!("run id '{s}' is not hexadecimal: {e}"))
}

/// Parse a clock name.
pub fn parse_clock(s: &str) -> Result<ClockMode, String> {
    ClockMode::from_name(s)
        .ok_or_else(|| format!("clock '{s}' is neither 'realtime' nor 'lockstep'"))
}

/// Set up logging to stderr (RUST_LOG overrides the level).
pub fn init_logging() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(false)
        .with_target(false)
        .try_init();
}

/// The entry of a process of one kind and shell: `cadence::process::run_control::<FastShell>`.
pub type ProcessEntry = fn(&ProcessArgs, cadence::tasks::Catalog) -> Result<(), ProcessError>;

/// `main` of a process binary: the process `run` starts, of its kind and shell
/// (`process_main(run_control::<FastShell>)`).
pub fn process_main(run: ProcessEntry) -> std::process::ExitCode {
    init_logging();
    let cli = ProcessCli::parse();
    let args = ProcessArgs {
        config: cli.config,
        out: cli.out,
        run_id: cli.run_id,
        clock: cli.clock,
        join_epoch_ns: cli.join_epoch_ns,
        namespace: cli.namespace,
    };
    match run(&args, cadence::experiments::catalog()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e}");
            std::process::ExitCode::FAILURE
        }
    }
}
