//! `report.json` assembled as a [`Report`] from what the run left: each process's typed
//! statistics, the launcher's record, the recording (where the verdicts, or the tracking of a
//! fast loop that left no statistics, need it) and the experiments' sections.

use super::document::{
    GrantSummary, Ipc, LawReport, LoopReport, Machine, ProcessReport, RecordingSize, Refusal,
    Report, Spread, Tracking, REPORT_SCHEMA,
};
use super::run_stats::Envelope;
use super::verdicts::{evaluate, Evidence};
use super::{recorded, RunInfo, RunStats};
use crate::config::{LoopTiming, Scenario};
use crate::recording::RunSeries;
use crate::section::ExperimentSection;
use crate::stats::Grant;
use crate::wire::Role;
use std::collections::BTreeMap;
use std::path::Path;

/// Build the report of the run in `dir` from its statistics, its recording and the
/// experiments' sections.
pub fn assemble(
    dir: &Path,
    info: &RunInfo<'_>,
    stats: &RunStats,
    series: &RunSeries,
    sections: &[ExperimentSection],
) -> Report {
    let s = info.scenario;
    let record = info.record;
    let envelopes: Vec<Envelope<'_>> = roles(info, stats)
        .filter_map(|r| stats.envelope(r))
        .collect();
    let fast = stats.fast.as_ref().map(|f| &f.results);
    let plant = stats.plant.as_ref().map(|p| &p.results);
    let slow = stats.slow.as_ref().map(|p| &p.results);
    let faults = match s.faults.is_empty() {
        true => Vec::new(),
        false => evaluate(&Evidence {
            scenario: s,
            series,
            stats,
            applied: &record.applied_faults,
            dir,
            reference: info.reference,
            remote_roles: &record.remote_roles,
        }),
    };
    let tracking = match fast {
        Some(f) => Some(Tracking::of(&f.tracking, "fast loop")),
        None => recorded::tracking(series).map(|t| Tracking::of(&t, "recording")),
    };
    Report {
        schema: REPORT_SCHEMA,
        scenario: s.scenario.name.clone(),
        description: s.scenario.description.clone(),
        clock: record.clock,
        duration_s: s.scenario.duration_s,
        wall_s: record.wall_s,
        run_id: format!("{:016x}", record.run_id),
        complete: record.complete,
        problems: record.problems.clone(),
        machine: machine(&envelopes),
        loops: envelopes
            .iter()
            .filter_map(|e| Some((e.role.name().to_string(), loop_report(s, e, record.wall_s)?)))
            .collect(),
        ipc: Ipc {
            sense_to_actuate_us: plant.map(|p| Spread::from(&p.sense_to_actuate_us)),
        },
        tracking,
        constraints: fast.map(|f| f.constraints.clone()),
        mpc: slow.and_then(|p| p.mpc.clone()),
        ism: fast.map(|f| LawReport {
            step_us: f.law_step_us,
            sigma_abs_max: f.signal_abs_max.get("sigma").cloned(),
        }),
        plant: plant.cloned(),
        fast: fast.cloned(),
        slow: slow.cloned(),
        logger: stats.logger.as_ref().map(|p| p.results.clone()),
        live: stats.live.as_ref().map(|p| p.results.clone()),
        bridge: stats.bridge.as_ref().map(|p| p.results.clone()),
        recording: recording_size(dir, s),
        processes: processes(info, stats),
        faults,
        fault_actions: record.applied_faults.clone(),
        faults_passed: true,
        experiments: sections
            .iter()
            .map(|x| (x.key.to_string(), x.value.clone()))
            .collect(),
    }
}

/// The run's processes: the four always, the optional ones where the run started them (they
/// left statistics or an exit).
fn roles<'a>(info: &'a RunInfo<'_>, stats: &'a RunStats) -> impl Iterator<Item = Role> + 'a {
    let optional = Role::OPTIONAL.into_iter().filter(move |r| {
        stats.envelope(*r).is_some() || info.record.exits.iter().any(|e| e.role == *r)
    });
    Role::PROCESSES.into_iter().chain(optional)
}

fn processes(info: &RunInfo<'_>, stats: &RunStats) -> BTreeMap<String, ProcessReport> {
    roles(info, stats)
        .map(|role| {
            let st = stats.envelope(role);
            let exit = info.record.exits.iter().rfind(|e| e.role == role);
            let report = ProcessReport {
                pid: exit.map(|e| e.pid),
                exit: exit.map(|e| e.describe()),
                stats_written: stats.written(role),
                complete: st.as_ref().map(|e| e.complete),
                error: st.as_ref().and_then(|e| e.error.clone()),
            };
            (role.name().to_string(), report)
        })
        .collect()
}

/// The timing section a role's loop runs on.
fn timing_of(s: &Scenario, role: Role) -> LoopTiming {
    match role {
        Role::Plant => s.plant.timing,
        Role::Fast => s.fast.timing,
        Role::Slow => s.slow.timing,
        Role::Live => s.live.timing,
        Role::Bridge => s.bridge.timing,
        _ => s.logger.timing,
    }
}

/// A loop's timing; `None` for a loop that never started.
fn loop_report(s: &Scenario, e: &Envelope<'_>, wall_s: f64) -> Option<LoopReport> {
    let timing = timing_of(s, e.role);
    let l = e.loop_summary?;
    Some(LoopReport {
        period_us: timing.period_us,
        phase_us: timing.phase_us,
        deadline_us: timing.deadline_ns() / 1000,
        core: e.core,
        policy: e.policy.to_string(),
        priority: e.grants.and_then(|g| g.priority),
        cycles: l.cycles,
        deadline_misses: l.deadline_misses,
        overruns: l.overruns,
        skipped_releases: l.skipped_releases,
        wakeup_latency_us: Spread::from(&l.wakeup_latency_us),
        compute_us: Spread::from(&l.compute_us),
        response_us: Spread::from(&l.response_us),
        input_age_us: Spread::from(&l.input_age_us),
        rejects: e.rejects.clone(),
        max_rss_kb: e.max_rss_kb,
        cpu_s: e.cpu_s,
        // what the loop costs its core over the run (set-up included, spinning too)
        busy_percent: e.cpu_s.filter(|_| wall_s > 0.0).map(|c| 100.0 * c / wall_s),
    })
}

fn machine(envelopes: &[Envelope<'_>]) -> Machine {
    Machine {
        kernel: std::fs::read_to_string("/proc/sys/kernel/osrelease")
            .map(|s| s.trim().to_string())
            .unwrap_or_else(|_| "unknown".into()),
        cpus: super::cpus(),
        sched_fifo: grant_summary(envelopes, |g| &g.sched_fifo),
        mlockall: grant_summary(envelopes, |g| &g.mlockall),
        cpu_dma_latency: grant_summary(envelopes, |g| &g.cpu_dma_latency),
        pinning: grant_summary(envelopes, |g| &g.pinned),
    }
}

/// One kind of grant over the processes: granted if every process that asked got it, refused
/// if any was refused, not requested if none asked.
fn grant_summary(
    envelopes: &[Envelope<'_>],
    of: fn(&crate::stats::RtGrants) -> &Grant,
) -> GrantSummary {
    let mut asked = 0;
    let mut refusals = Vec::new();
    for e in envelopes {
        match e.grants.map(of) {
            Some(Grant::Granted) => asked += 1,
            Some(Grant::Refused { errno, error }) => {
                asked += 1;
                refusals.push(Refusal {
                    role: e.role,
                    errno: *errno,
                    error: error.clone(),
                });
            }
            _ => {}
        }
    }
    match (refusals.is_empty(), asked) {
        (false, _) => GrantSummary::Refused { refusals },
        (true, 0) => GrantSummary::NotRequested,
        (true, _) => GrantSummary::Granted,
    }
}

/// The recording's size on disk: every segment, in bytes and per simulated second.
fn recording_size(dir: &Path, s: &Scenario) -> RecordingSize {
    let segments = crate::layout::segments(dir);
    let bytes: u64 = segments
        .iter()
        .filter_map(|p| std::fs::metadata(p).ok())
        .map(|m| m.len())
        .sum();
    let duration_s = s.scenario.duration_s;
    RecordingSize {
        segments: segments.len(),
        bytes,
        bytes_per_s: (duration_s > 0.0).then(|| (bytes as f64 / duration_s).round()),
        compression: s.logger.compression.name().to_string(),
    }
}
