//! The argument groups several subcommands share, declared once.

use cadence::config::ClockMode;
use std::path::PathBuf;

/// An output directory that holds one thing: refused when used, unless `--force` clears it.
#[derive(clap::Args, Debug, Clone)]
pub struct OutArgs {
    /// Output directory (default: runs/<name>-<time>-<pid>). A used one is refused.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Clear a used --out directory first instead of refusing it.
    #[arg(long)]
    pub force: bool,
}

impl OutArgs {
    /// `--out`, or `runs/<name>-<time>-<pid>`.
    pub fn dir(&self, name: &str) -> PathBuf {
        self.out.clone().unwrap_or_else(|| default_out(name))
    }
}

/// The clock of a batch of runs (lockstep unless asked).
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct ClockArg {
    /// lockstep (default) or realtime.
    #[arg(long, value_parser = crate::parse_clock)]
    pub clock: Option<ClockMode>,
}

impl ClockArg {
    /// The clock asked for, lockstep by default.
    pub fn or_lockstep(&self) -> ClockMode {
        self.clock.unwrap_or(ClockMode::Lockstep)
    }
}

/// Config overrides, `--set dotted.key=VALUE` (TOML syntax), repeatable.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct SetArgs {
    /// Override a config value: --set dotted.key=VALUE (TOML syntax), repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
}

/// The arguments of every merge: shard directories in, one directory out.
#[derive(clap::Args, Debug, Clone)]
pub struct MergeArgs {
    /// The shards' output directories.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Where the combined output goes (new, or cleared with --force).
    #[arg(long)]
    pub out: PathBuf,
    /// Clear a used --out first.
    #[arg(long)]
    pub force: bool,
}

/// `runs/<name>-<time>-<pid>`, the name one safe path component.
pub fn default_out(name: &str) -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    // The scenario name is the user's text: one safe path component under runs/.
    PathBuf::from("runs").join(format!(
        "{}-{secs}-{}",
        cadence::layout::safe_component(name),
        std::process::id()
    ))
}

/// Directory of this binary: the process binaries sit beside it.
pub fn bin_dir() -> PathBuf {
    std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(|d| d.to_path_buf()))
        .unwrap_or_else(|| PathBuf::from("."))
}
