//! `cadence validate`, `cadence plugins` and `cadence clean`: a scenario checked without
//! starting anything, the names a scenario may give, and the shared memory of dead runs removed.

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

/// One name a scenario may give.
struct Entry {
    /// Its config key (`fast.law`).
    key: &'static str,
    /// The parent of its table (`fast`).
    parent: &'static str,
    name: &'static str,
    about: &'static str,
    /// Its own table under the parent, if it has one.
    table: Option<&'static str>,
    /// The plug-in set it comes from.
    from: &'static str,
}

/// The names a scenario may give, by key, with where each comes from and its own table.
pub fn plugins() -> Outcome {
    let catalog = cadence::experiments::catalog();
    let mut rows: Vec<Entry> = Vec::new();
    for set in catalog.sets() {
        let at =
            |key, parent, name, about, section: Option<cadence::tasks::catalog::SectionEntry>| {
                Entry {
                    key,
                    parent,
                    name,
                    about,
                    table: section.map(|s| s.key),
                    from: set.name,
                }
            };
        rows.extend(
            set.models
                .iter()
                .map(|m| at("robot.model", "robot", m.name, m.about, m.section)),
        );
        rows.extend(
            set.laws
                .iter()
                .map(|l| at("fast.law", "fast", l.name, l.about, l.section)),
        );
        rows.extend(
            set.planners
                .iter()
                .map(|p| at("slow.planner", "slow", p.name, p.about, p.section)),
        );
        rows.extend(
            set.references
                .iter()
                .map(|r| at("slow.reference", "slow", r.name, r.about, r.section)),
        );
    }
    let mut out = String::new();
    for key in ["robot.model", "fast.law", "slow.planner", "slow.reference"] {
        out.push_str(&format!("{key}:\n"));
        for e in rows.iter().filter(|e| e.key == key) {
            let from = match e.from {
                "core" => "the runtime".to_string(),
                other => format!("experiment {other}"),
            };
            let table = e
                .table
                .map(|k| format!(" [{}.{k}]", e.parent))
                .unwrap_or_default();
            out.push_str(&format!("  {:<20} {} ({from}){table}\n", e.name, e.about));
        }
    }
    out.push_str("experiments:\n");
    for e in cadence::experiments::EXPERIMENTS {
        out.push_str(&format!("  {:<20} {}\n", e.name(), e.about()));
    }
    crate::out_part!("{out}");
    Outcome::done([])
}
