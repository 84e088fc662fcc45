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
    let mut out = String::new();
    let set_of = |name: &str| match name {
        "core" => "the runtime".to_string(),
        other => format!("experiment {other}"),
    };
    let table = |parent: &str, key: Option<&str>| match key {
        Some(k) => format!(" [{parent}.{k}]"),
        None => String::new(),
    };
    let mut rows: Vec<(&str, String)> = Vec::new();
    for set in catalog.sets() {
        let from = set_of(set.name);
        for m in set.models {
            rows.push((
                "robot.model",
                format!(
                    "{:<20} {} ({from}){}",
                    m.name,
                    m.about,
                    table("robot", m.section.map(|s| s.key))
                ),
            ));
        }
        for l in set.laws {
            rows.push((
                "fast.law",
                format!(
                    "{:<20} {} ({from}){}",
                    l.name,
                    l.about,
                    table("fast", l.section.map(|s| s.key))
                ),
            ));
        }
        for p in set.planners {
            rows.push((
                "slow.planner",
                format!(
                    "{:<20} {} ({from}){}",
                    p.name,
                    p.about,
                    table("slow", p.section.map(|s| s.key))
                ),
            ));
        }
        for r in set.references {
            rows.push((
                "slow.reference",
                format!(
                    "{:<20} {} ({from}){}",
                    r.name,
                    r.about,
                    table("slow", r.section.map(|s| s.key))
                ),
            ));
        }
    }
    for key in ["robot.model", "fast.law", "slow.planner", "slow.reference"] {
        out.push_str(&format!("{key}:\n"));
        for (_, line) in rows.iter().filter(|(k, _)| *k == key) {
            out.push_str(&format!("  {line}\n"));
        }
    }
    out.push_str("experiments:\n");
    for e in cadence::experiments::EXPERIMENTS {
        out.push_str(&format!("  {:<20} {}\n", e.name(), e.about()));
    }
    crate::out_part!("{out}");
    Outcome::done([])
}
