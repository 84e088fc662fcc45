//! The statistics every process left, read back with their types. A file that does not parse
//! (a field missing, a wrong type) is a problem of the run, named; a file that is missing is a
//! process that ended without writing it (killed, crashed), also named, unless the fault plan
//! killed it for good.

use crate::layout;
use crate::stats::{FastStats, LoggerStats, PlantStats, SlowStats};
use crate::wire::Role;
use serde::de::DeserializeOwned;
use std::path::Path;

/// The statistics of every process of a run, as far as they were written.
#[derive(Debug, Clone, Default)]
pub struct RunStats {
    /// `stats/plant.json`.
    pub plant: Option<PlantStats>,
    /// `stats/fast.json`.
    pub fast: Option<FastStats>,
    /// `stats/slow.json`.
    pub slow: Option<SlowStats>,
    /// `stats/logger.json`.
    pub logger: Option<LoggerStats>,
    /// Files that did not parse, and processes whose file is missing.
    pub problems: Vec<String>,
    /// Roles whose file is missing.
    pub missing: Vec<Role>,
}

fn read<T: DeserializeOwned>(dir: &Path, role: Role, problems: &mut Vec<String>) -> Option<T> {
    let path = layout::stats_file(dir, role.name());
    let text = std::fs::read_to_string(&path).ok()?;
    match serde_json::from_str(&text) {
        Ok(v) => Some(v),
        Err(e) => {
            problems.push(format!("{}: {e}", layout::stats_name(role.name())));
            None
        }
    }
}

impl RunStats {
    /// Read the statistics files of the run in `dir`.
    pub fn load(dir: &Path) -> RunStats {
        let mut problems = Vec::new();
        let mut s = RunStats {
            plant: read(dir, Role::Plant, &mut problems),
            fast: read(dir, Role::Fast, &mut problems),
            slow: read(dir, Role::Slow, &mut problems),
            logger: read(dir, Role::Logger, &mut problems),
            problems: Vec::new(),
            missing: Vec::new(),
        };
        for role in Role::PROCESSES {
            let exists = layout::stats_file(dir, role.name()).exists();
            if !exists {
                s.missing.push(role);
            }
        }
        s.problems = problems;
        s
    }

    /// Whether `role`'s statistics file exists (it may still fail to parse).
    pub fn written(&self, role: Role) -> bool {
        !self.missing.contains(&role)
    }

    /// The common envelope of `role` as JSON (for the per-loop tables), if read.
    pub fn envelope(&self, role: Role) -> Option<serde_json::Value> {
        match role {
            Role::Plant => self.plant.as_ref().map(|s| serde_json::to_value(s).ok())?,
            Role::Fast => self.fast.as_ref().map(|s| serde_json::to_value(s).ok())?,
            Role::Slow => self.slow.as_ref().map(|s| serde_json::to_value(s).ok())?,
            Role::Logger => self.logger.as_ref().map(|s| serde_json::to_value(s).ok())?,
            Role::Launcher => None,
        }
    }
}
