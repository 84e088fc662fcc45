//! The statistics every process left, read back with their types. A file that does not parse
//! (a field missing, a wrong type) is a problem of the run, named; a file that is missing is a
//! process that ended without writing it (killed, crashed), also named, unless the fault plan
//! killed it for good.

use crate::layout;
use crate::stats::{
    BridgeStats, FastStats, LiveStats, LoggerStats, LoopSummary, PlantStats, ProcessStats,
    RtGrants, SlowStats,
};
use crate::wire::Role;
use serde::de::DeserializeOwned;
use std::collections::BTreeMap;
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

    /// The common envelope of `role`'s statistics (its loop, its grants, its rejects), if
    /// read.
    pub fn envelope(&self, role: Role) -> Option<Envelope<'_>> {
        match role {
            Role::Plant => self.plant.as_ref().map(Envelope::of),
            Role::Fast => self.fast.as_ref().map(Envelope::of),
            Role::Slow => self.slow.as_ref().map(Envelope::of),
            Role::Logger => self.logger.as_ref().map(Envelope::of),
            Role::Live => self.live.as_ref().map(Envelope::of),
            Role::Bridge => self.bridge.as_ref().map(Envelope::of),
            Role::Launcher => None,
        }
    }
}

/// What every process's statistics hold beside its role's results.
#[derive(Debug, Clone, Copy)]
pub struct Envelope<'a> {
    /// The role.
    pub role: Role,
    /// Its loop ran to the end of the run.
    pub complete: bool,
    /// Why not.
    pub error: &'a Option<String>,
    /// What it was granted (none in lockstep).
    pub grants: Option<&'a RtGrants>,
    /// Core asked for.
    pub core: Option<usize>,
    /// Scheduling policy in effect.
    pub policy: &'a str,
    /// Its loop's totals (none if it never started).
    pub loop_summary: Option<&'a LoopSummary>,
    /// Rejected inputs per reason.
    pub rejects: &'a BTreeMap<String, u64>,
    /// Peak resident memory, kB.
    pub max_rss_kb: Option<u64>,
    /// CPU time, s.
    pub cpu_s: Option<f64>,
}

impl<'a> Envelope<'a> {
    fn of<R>(s: &'a ProcessStats<R>) -> Envelope<'a> {
        Envelope {
            role: s.role,
            complete: s.complete,
            error: &s.error,
            grants: s.grants.as_ref(),
            core: s.core,
            policy: &s.policy,
            loop_summary: s.loop_summary.as_ref(),
            rejects: &s.rejects,
            max_rss_kb: s.max_rss_kb,
            cpu_s: s.cpu_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::LoggerResults;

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
            applied_faults: vec![crate::report::AppliedFault {
                index: 0,
                action: "kill".into(),
                planned_s: 1.0,
                sim_s: 1.0,
                pid: 42,
                wall_ns: 0,
            }],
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
