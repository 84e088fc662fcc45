//! `cadence validate` and `cadence clean`: a scenario checked without starting anything, and the
//! shared memory of dead runs removed.

use super::Outcome;
use std::path::PathBuf;

/// Validate a scenario file and print the resolved configuration.
#[derive(clap::Args, Debug)]
pub struct ValidateArgs {
    /// Scenario file.
    #[arg(long)]
    config: PathBuf,
}

/// Check every section and build every task once, as a run would.
pub fn validate(a: ValidateArgs) -> Outcome {
    let checked = cadence::config::Scenario::load(&a.config).and_then(|s| {
        let catalog = cadence::experiments::catalog();
        cadence::tasks::check(&cadence::tasks::Setup::new(&s, &catalog)?)?;
        Ok(s)
    });
    match checked {
        Ok(s) => {
            crate::out_part!("{}", s.to_toml());
            Outcome::done([])
        }
        Err(e) => Outcome::refused(e),
    }
}

/// Remove the shared memory of this user's dead runs.
pub fn clean() -> Outcome {
    let lines = crate::launcher::clean_stale_runs();
    match lines.is_empty() {
        true => Outcome::done(["no stale shared memory".to_string()]),
        false => Outcome::done(lines),
    }
}
