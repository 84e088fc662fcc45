//! `cadence run`: a scenario end to end, its report written.

use super::args::{default_out, SetArgs};
use super::Outcome;
use crate::launcher::{self, RunOutcome, RunRequest};
use std::path::PathBuf;

/// Run a scenario end to end and write its report.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// Scenario file.
    #[arg(long)]
    config: PathBuf,
    /// realtime or lockstep (default: the scenario's).
    #[arg(long, value_parser = crate::parse_clock)]
    clock: Option<cadence::config::ClockMode>,
    /// Simulated duration, s (default: the scenario's).
    #[arg(long, allow_negative_numbers = true)]
    duration: Option<f64>,
    /// Run directory (default: runs/<scenario>-<time>). A used one is refused.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Clear a used --out directory first instead of refusing it.
    #[arg(long)]
    force: bool,
    #[command(flatten)]
    set: SetArgs,
    /// Add a fault to the plan: --fault kind=kill,target=slow,at_s=2,restart_after_s=1
    /// (the keys of a [[faults]] entry), repeatable.
    #[arg(long = "fault", value_name = "SPEC")]
    faults: Vec<String>,
    /// Serve the run live to Foxglove over WebSocket on this port (the live-view
    /// process; `--set live.port=PORT`).
    #[arg(long, value_name = "PORT")]
    live: Option<u16>,
    /// Address the live view binds to (default 127.0.0.1: this machine only).
    #[arg(long, value_name = "ADDR")]
    live_bind: Option<String>,
    /// Start only these roles, comma-separated (plant, fast, slow, logger, bridge, live): one
    /// side of a split run; the others run under a launcher on another host, joined through
    /// the bridges (plant and fast always together). Default: every role.
    #[arg(long, value_name = "LIST")]
    roles: Option<String>,
    /// Name the run's channels in a namespace of their own, so two launchers on one machine
    /// see each other only through their bridges.
    #[arg(long, value_name = "NAME", default_value = "")]
    namespace: String,
}

/// `s` as a TOML string literal (JSON's string escapes are TOML's).
fn toml_string(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_else(|_| format!("{s:?}"))
}

/// Run it.
pub fn run(a: RunArgs) -> Outcome {
    let roles = match a
        .roles
        .as_deref()
        .map(launcher::Split::parse_roles)
        .transpose()
    {
        Ok(r) => r,
        Err(why) => {
            return Outcome::refused(format!("--roles {}: {why}", a.roles.unwrap_or_default()))
        }
    };
    // The live view is config like the rest: checked, resolved into config.toml.
    let mut overrides = a.set.overrides;
    if let Some(port) = a.live {
        overrides.push(format!("live.port={port}"));
    }
    if let Some(addr) = a.live_bind {
        overrides.push(format!("live.bind={}", toml_string(&addr)));
    }
    // Named as the run will be (an override of the name included).
    let name = cadence::config::Scenario::load_with(&a.config, &overrides)
        .map(|s| s.scenario.name)
        .unwrap_or_else(|_| "run".into());
    let req = RunRequest {
        config: a.config,
        clock: a.clock,
        duration_s: a.duration,
        out: a.out.unwrap_or_else(|| default_out(&name)),
        bin_dir: super::args::bin_dir(),
        overrides,
        faults: a.faults,
        force: a.force,
        split: launcher::Split {
            roles,
            namespace: a.namespace,
        },
    };
    match launcher::run(&req) {
        Ok((RunOutcome::Completed, path)) => Outcome::done([format!("report: {}", path.display())]),
        Ok((RunOutcome::Failed(problems), path)) => Outcome {
            code: 1,
            notes: problems
                .into_iter()
                .map(|p| format!("FAILED: {p}"))
                .chain([format!("partial report: {}", path.display())])
                .collect(),
        },
        Ok((RunOutcome::Interrupted, path)) => Outcome {
            code: 130,
            notes: vec![format!(
                "interrupted; partial report (marked incomplete): {}",
                path.display()
            )],
        },
        Err(e) => Outcome {
            code: e.exit_code(),
            notes: vec![e.to_string()],
        },
    }
}
