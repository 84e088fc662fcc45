//! The statistics every process left, read back with their types. A file that does not parse
//! (a field missing, a wrong type) is a problem of the run, named; a file that is missing is a
//! process that ended without writing it (killed, crashed), also named, unless the fault plan
//! killed it for good.

use crate::layout;
use crate::stats::{BridgeStats, FastStats, LiveStats, LoggerStats, PlantStats, SlowStats};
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
    /// `stats/live.json`, of a run with a live view.
    pub live: Option<LiveStats>,
    /// `stats/bridge.json`, of a run with a bridge.
    pub bridge: Option<BridgeStats>,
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
            live: read(dir, Role::Live, &mut problems),
            bridge: read(dir, Role::Bridge, &mut problems),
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
            Role::Live => self.live.as_ref().map(|s| serde_json::to_value(s).ok())?,
            Role::Bridge => self.bridge.as_ref().map(|s| serde_json::to_value(s).ok())?,
            Role::Launcher => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::{LoggerResults, ProcessStats};

    fn dir(tag: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("cadence-stats-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(d.join(layout::STATS_DIR)).unwrap();
        d
    }

    #[test]
    fn a_field_missing_in_a_statistics_file_is_a_problem_naming_the_file_and_the_field() {
        let d = dir("missing-field");
        let logger = ProcessStats::new(Role::Logger, LoggerResults::default());
        let mut v = serde_json::to_value(&logger).unwrap();
        std::fs::write(
            layout::stats_file(&d, "logger"),
            serde_json::to_string(&v).unwrap(),
        )
        .unwrap();
        assert!(
            RunStats::load(&d).logger.is_some(),
            "a whole file reads back"
        );
        v["results"].as_object_mut().unwrap().remove("lost_total");
        std::fs::write(
            layout::stats_file(&d, "logger"),
            serde_json::to_string(&v).unwrap(),
        )
        .unwrap();
        let s = RunStats::load(&d);
        assert!(s.logger.is_none());
        assert!(
            s.problems
                .iter()
                .any(|p| p.contains("stats/logger.json") && p.contains("lost_total")),
            "{:?}",
            s.problems
        );
        // An absent optional value must be written as null, not left out.
        v["results"]["lost_total"] = 0.into();
        v.as_object_mut().unwrap().remove("error");
        std::fs::write(
            layout::stats_file(&d, "logger"),
            serde_json::to_string(&v).unwrap(),
        )
        .unwrap();
        let s = RunStats::load(&d);
        assert!(
            s.logger.is_none() && s.problems[0].contains("error"),
            "{:?}",
            s.problems
        );
        assert_eq!(s.missing, [Role::Plant, Role::Fast, Role::Slow]);
        let _ = std::fs::remove_dir_all(d);
    }

    #[test]
    fn a_process_without_statistics_makes_the_report_incomplete_unless_the_plan_killed_it() {
        use crate::report::{ProcessExit, RunRecord};
        let stats = RunStats {
            missing: vec![Role::Fast, Role::Logger],
            ..Default::default()
        };
        let exit = |role, pid| ProcessExit {
            role,
            pid,
            code: None,
            signal: Some(9),
        };
        let record = RunRecord {
            run_id: 1,
            clock: crate::config::ClockMode::Lockstep,
            wall_s: 1.0,
            exits: vec![exit(Role::Fast, 41), exit(Role::Logger, 42)],
            complete: true,
            problems: vec![],
            applied_faults: serde_json::json!([{"index": 0, "action": "kill", "pid": 42}]),
            remote_roles: Vec::new(),
        };
        let problems = super::super::stats_problems(&stats, &record);
        assert_eq!(problems.len(), 1, "{problems:?}");
        assert!(
            problems[0].starts_with("fast left no statistics"),
            "{problems:?}"
        );
    }
}
