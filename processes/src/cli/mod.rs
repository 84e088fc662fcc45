//! The `cadence` command line: one module per subcommand (or per family of them), the argument
//! groups they share in [`args`], how each ends in [`outcome`], and the experiments' own
//! commands reached through the registry ([`experiment`]).

pub mod args;
mod batch;
mod experiment;
mod internal;
mod model;
pub mod outcome;
mod recording;
mod run;
mod scenario;

pub use outcome::Outcome;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use std::process::ExitCode;

/// Cadence's launcher.
#[derive(Parser)]
#[command(
    name = "cadence",
    version,
    about = "Cadence: multi-rate control runs as separate processes"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scenario end to end and write its report.
    Run(run::RunArgs),
    /// Run the fault catalogue on a scenario, several seeds each; writes campaign.json and
    /// campaign.md. Exits non-zero if any expected outcome failed.
    FaultCampaign(batch::CampaignArgs),
    /// Combine the shard directories of one fault campaign into exactly the campaign.json and
    /// campaign.md one unsharded campaign writes. Exits non-zero if any expected outcome failed.
    FaultCampaignMerge(args::MergeArgs),
    /// Rebuild a run's reports (report.json, report.md, report.html) from its recording alone.
    Report(recording::ReportArgs),
    /// Guard a run (the launcher starts it): when the launcher ends without saying it is done,
    /// stop every process of the run by PID (SIGCONT + SIGTERM, SIGKILL after 3 s) and remove
    /// the run's shared memory.
    Guard(internal::GuardArgs),
    /// A busy process pinned to a core, until killed (the cpu_load fault).
    Burn(internal::BurnArgs),
    /// Validate a scenario file and print the resolved configuration.
    Validate(scenario::ValidateArgs),
    /// Remove shared memory left by dead runs.
    Clean,
    /// List every name a scenario may give (models, laws, planners, references), where each
    /// comes from and the table it reads, and every experiment.
    Plugins,
    /// Write one CSV per channel of a run's recording (RUN_DIR/log.mcap) into RUN_DIR/csv/ (a
    /// restarted logger's segment log.N.mcap into RUN_DIR/csv/log.N/).
    ExportCsv(recording::ExportCsvArgs),
    /// What a recording holds: its time base (and the run it belongs to), and per channel
    /// the message count and the first and last log time, as JSON.
    RecordingInfo(recording::RecordingInfoArgs),
    /// Run a scenario over a grid of config values × seeds 1..N, each run a lockstep run of
    /// separate processes, several at once; resumable; writes sweep.json, sweep.csv and
    /// sweep.html (box plots per figure and grid point).
    Sweep(batch::SweepArgs),
    /// Combine the shard directories of one sweep into exactly what one unsharded sweep
    /// writes (sweep.json, sweep.csv, sweep.html).
    SweepMerge(args::MergeArgs),
    /// A figure against a swept value, several one-parameter sweeps overlaid (a robustness
    /// map): writes OUT.svg (a panel per joint; mean and the seeds' smallest to largest) and
    /// OUT.md (mean ± std [max] per point).
    SweepTrend(batch::TrendArgs),
    /// Seed 000's experiment: MPC/ISM and MPC alone on the same plant, with the paper's tables.
    Compare(batch::CompareArgs),
    /// Combine the shard directories of one comparison into exactly the compare.json and
    /// compare.md one unsharded comparison writes.
    CompareMerge(args::MergeArgs),
    /// Evaluate a scenario's robot model (or a D-H file's chain) at a state and print JSON:
    /// M, C·q̇, g, τ.
    Model(model::ModelArgs),
}

/// The command line, the experiments' commands among its subcommands.
fn command() -> clap::Command {
    experiment::commands().fold(Cli::command(), |cli, c| {
        let sub = (c.args)().name(c.name);
        cli.subcommand(sub)
    })
}

/// `cadence`'s main.
pub fn main() -> ExitCode {
    crate::init_logging();
    let matches = command().get_matches();
    if let Some((name, sub)) = matches.subcommand() {
        if let Some(c) = experiment::commands().find(|c| c.name == name) {
            return experiment::run(c, sub).exit();
        }
    }
    let cli = match Cli::from_arg_matches(&matches) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    match cli.command {
        Cmd::Guard(a) => internal::guard(a),
        Cmd::Burn(a) => internal::burn(a),
        Cmd::Run(a) => run::run(a).exit(),
        Cmd::Validate(a) => scenario::validate(a).exit(),
        Cmd::Clean => scenario::clean().exit(),
        Cmd::Plugins => scenario::plugins().exit(),
        Cmd::Report(a) => recording::report(a).exit(),
        Cmd::ExportCsv(a) => recording::export_csv(a).exit(),
        Cmd::RecordingInfo(a) => recording::recording_info(a).exit(),
        Cmd::Model(a) => model::model(a).exit(),
        Cmd::FaultCampaign(a) => batch::fault_campaign(a).exit(),
        Cmd::FaultCampaignMerge(a) => batch::fault_campaign_merge(a).exit(),
        Cmd::Sweep(a) => batch::sweep(a).exit(),
        Cmd::SweepMerge(a) => batch::sweep_merge(a).exit(),
        Cmd::SweepTrend(a) => batch::sweep_trend(a).exit(),
        Cmd::Compare(a) => batch::compare(a).exit(),
        Cmd::CompareMerge(a) => batch::compare_merge(a).exit(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_command_line_is_well_formed_with_every_experiment_s_commands() {
        let cli = command();
        cli.clone().debug_assert();
        for c in experiment::commands() {
            assert!(
                cli.find_subcommand(c.name).is_some(),
                "{} is a subcommand",
                c.name
            );
        }
    }
}
