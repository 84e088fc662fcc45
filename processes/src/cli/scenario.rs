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

/// The names a scenario may give, by key, with where each comes from and its own table.
pub fn plugins() -> Outcome {
    let catalog = cadence::experiments::catalog();
    // (config key, the parent of its plug-ins' tables, name, about, table key) of every entry.
    let mut rows: Vec<(&str, &str, &str, &str, Option<&str>, &str)> = Vec::new();
    for set in catalog.sets() {
        let from = set.name;
        let key = |e: Option<cadence::tasks::catalog::SectionEntry>| e.map(|s| s.key);
        rows.extend(set.models.iter().map(|m| ("robot.model", "robot", m.name, m.about, key(m.section), from)));
        rows.extend(set.laws.iter().map(|l| ("fast.law", "fast", l.name, l.about, key(l.section), from)));
        rows.extend(set.planners.iter().map(|p| ("slow.planner", "slow", p.name, p.about, key(p.section), from)));
        rows.extend(set.references.iter().map(|r| ("slow.reference", "slow", r.name, r.about, key(r.section), from)));
    }
    let mut out = String::new();
    for key in ["robot.model", "fast.law", "slow.planner", "slow.reference"] {
        out.push_str(&format!("{key}:\n"));
        for (_, parent, name, about, table, from) in rows.iter().filter(|r| r.0 == key) {
            let from = match *from {
                "core" => "the runtime".to_string(),
                other => format!("experiment {other}"),
            };
            let table = table.map(|k| format!(" [{parent}.{k}]")).unwrap_or_default();
            out.push_str(&format!("  {name:<20} {about} ({from}){table}\n"));
        }
    }
    out.push_str("experiments:\n");
    for e in cadence::experiments::EXPERIMENTS {
        out.push_str(&format!("  {:<20} {}\n", e.name(), e.about()));
    }
    crate::out_part!("{out}");
    Outcome::done([])
}
