//! The launcher's own helpers, started by it: the run's guard and a busy process.

use std::path::PathBuf;
use std::process::ExitCode;

/// Guard a run (the launcher starts it): when the launcher ends without saying it is done,
/// stop every process of the run by PID (SIGCONT + SIGTERM, SIGKILL after 3 s) and remove
/// the run's shared memory.
#[derive(clap::Args, Debug)]
pub struct GuardArgs {
    /// The run directory (its pids.json names the processes).
    #[arg(long)]
    run_dir: PathBuf,
    /// The run id, hexadecimal.
    #[arg(long, value_parser = crate::parse_hex)]
    run_id: u64,
}

/// A busy process pinned to a core, until killed (the cpu_load fault).
#[derive(clap::Args, Debug)]
pub struct BurnArgs {
    /// Core to load.
    #[arg(long)]
    core: usize,
}

/// Watch the launcher.
pub fn guard(a: GuardArgs) -> ExitCode {
    crate::guard::watch(a.run_dir, a.run_id)
}

/// Load the core.
pub fn burn(a: BurnArgs) -> ExitCode {
    crate::fault_driver::burn(a.core)
}
