//! The experiments' own commands (`pm`, `space-robot`, `seed002`, ...), reached through the
//! registry, and the [`Host`] the command line lends them: the launcher to run scenarios as
//! processes, the report's reader and the plotting behind its figures.

use super::args::bin_dir;
use super::Outcome;
use cadence::experiments::command::{CommandEntry, Host, HostRun, HostedRun};
use cadence::experiments::EXPERIMENTS;
use cadence::figure::Plot;

/// Every experiment's commands.
pub fn commands() -> impl Iterator<Item = &'static CommandEntry> {
    EXPERIMENTS.iter().flat_map(|e| e.commands().iter())
}

/// The command line's host: runs through this launcher, with the process binaries beside it.
struct CommandLine;

impl Host for CommandLine {
    fn run(&self, run: &HostRun) -> Result<HostedRun, String> {
        let req = crate::launcher::RunRequest {
            config: run.config.clone(),
            clock: Some(run.clock),
            duration_s: None,
            out: run.out.clone(),
            bin_dir: bin_dir(),
            overrides: run.overrides.clone(),
            faults: Vec::new(),
            force: false,
            split: Default::default(),
        };
        let key = run.out.display().to_string();
        let r = crate::batch::compare::run_to_report(&req, &key)?;
        Ok(HostedRun {
            dir: run.out.clone(),
            complete: r.complete,
            wall_s: r.wall_s,
            plant: r.plant.as_ref().map(|p| p.counters),
            sections: r.experiments,
            states: cadence::recording::RunSeries::load(&run.out).states,
        })
    }

    fn svg(&self, plot: &Plot, width: u32, height: u32) -> Result<String, String> {
        let mut plot = plot.clone();
        plot.svg_legend = true;
        cadence::report::plots::render(&plot, width, height)
    }
}

/// Run experiment command `c` with its arguments.
pub fn run(c: &CommandEntry, args: &clap::ArgMatches) -> Outcome {
    match (c.run)(args, &CommandLine) {
        Ok(text) => {
            crate::out!("{text}");
            Outcome::done([])
        }
        Err(e) => Outcome {
            code: e.exit_code(),
            notes: vec![format!("{}: {e}", c.name)],
        },
    }
}
