//! The last step: every process stopped by PID (SIGTERM, SIGKILL after a grace) when the run
//! did not end by itself, how each ended, the run's shared memory removed and checked gone,
//! the launcher's record written, and the report.

use super::files::write_record;
use super::procs::{last_error, stop_all, tail};
use super::start::Run;
use super::{say, LaunchError, RunOutcome};
use cadence::channels;
use cadence::layout;
use cadence::report::{Report, RunRecord};
use cadence::time::monotonic_ns;
use cadence::wire::{lifecycle_command, Lifecycle};
use std::path::PathBuf;
use std::time::Duration;

impl Run<'_> {
    /// Stop what still runs (a problem or a signal ended the run early), collect how every
    /// process ended, and remove the run's shared memory.
    pub fn stop(&mut self) {
        if !self.problems.is_empty() || self.interrupted {
            if let Some(c) = self.channels.as_mut() {
                let _ = c.lifecycle.publish(Lifecycle {
                    command: lifecycle_command::STOP,
                    ..Default::default()
                });
            }
            stop_all(&mut self.procs, Duration::from_secs(3));
        }
        for p in self.procs.iter_mut() {
            let planned = p.planned_exit;
            if let Some(e) = p.poll().cloned() {
                if !e.success()
                    && !planned
                    && self.problems.iter().all(|p| !p.starts_with(e.role.name()))
                    && !self.interrupted
                {
                    self.problems.push(format!(
                        "{} (pid {}) {}{}",
                        e.role,
                        e.pid,
                        e.describe(),
                        last_error(&self.dir, e.role)
                    ));
                }
                self.past_exits.push(e);
            }
        }
        for p in &self.problems {
            for proc_ in &self.procs {
                if p.starts_with(proc_.role.name()) {
                    let t = tail(&layout::process_log(&self.dir, proc_.role.name()), 5);
                    if !t.is_empty() {
                        say!("cadence: last lines of {}'s log:\n{t}", proc_.role);
                    }
                }
            }
        }
        // The launcher's own ports go first: the clean-up must find no live node of ours.
        self.channels = None;
        let cleaned = channels::clean_run(self.channel_id);
        let left = channels::resource_files(Some(self.channel_id));
        if !left.is_empty() {
            self.problems.push(format!(
                "shared memory left behind: {}",
                left.iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        if cleaned.alive_nodes > 0 {
            self.problems.push(format!(
                "{} node(s) of the run still alive after stop",
                cleaned.alive_nodes
            ));
        }
    }

    /// The launcher's record of the run.
    fn record(&self) -> RunRecord {
        let wall_s = monotonic_ns().saturating_sub(self.started_ns) as f64 * 1e-9;
        let mut record = RunRecord {
            run_id: self.run_id,
            clock: self.clock,
            // The time the control processes took (as in the record the logger attached), so
            // a report rebuilt from the recording shows the same.
            wall_s: self.control_wall_s.unwrap_or(wall_s),
            exits: self.past_exits.clone(),
            complete: self.problems.is_empty() && !self.interrupted,
            problems: self.problems.clone(),
            applied_faults: self.applied.clone(),
            remote_roles: self.remote.clone(),
        };
        if self.interrupted {
            // The report says why it is incomplete.
            record.problems.insert(
                0,
                format!(
                    "interrupted by {}: every process stopped early",
                    cadence::process::stop_signal_name().unwrap_or("a signal")
                ),
            );
        }
        record
    }

    /// Write the record and the reports; the run's outcome and its report's path.
    pub fn finish(mut self) -> Result<(RunOutcome, PathBuf), LaunchError> {
        let mut record = self.record();
        if let Err(e) = write_record(&self.dir, &record) {
            self.problems.push(e.clone());
            record.problems.push(e);
            record.complete = false;
        }
        // Every process is gone and the memory is clean: the guard has nothing to do.
        self.guard.dismiss();
        let written = crate::reports::write(&self.dir, &self.scenario, &record).map_err(|e| {
            LaunchError::Io {
                path: e.path,
                reason: e.reason,
            }
        })?;
        // A process that left no statistics, and a fault whose expected outcome failed, fail
        // the run: each is named among the problems.
        self.problems.extend(written.stats_problems);
        self.problems.extend(written.failed_faults);
        print_summary(&written.json);
        let outcome = if self.interrupted {
            RunOutcome::Interrupted
        } else if !self.problems.is_empty() {
            RunOutcome::Failed(self.problems)
        } else {
            RunOutcome::Completed
        };
        Ok((outcome, self.dir.join(layout::REPORT_JSON)))
    }
}

fn print_summary(r: &Report) {
    say!(
        "cadence: scenario '{}', clock {}, complete: {}",
        r.scenario,
        r.clock.name(),
        r.complete
    );
    let m = &r.machine;
    for (key, g) in [
        ("sched_fifo", &m.sched_fifo),
        ("mlockall", &m.mlockall),
        ("cpu_dma_latency", &m.cpu_dma_latency),
        ("pinning", &m.pinning),
    ] {
        if let cadence::report::GrantSummary::Refused { refusals } = g {
            let why: Vec<String> = refusals
                .iter()
                .map(|x| format!("{}: errno {} {}", x.role, x.errno, x.error))
                .collect();
            say!(
                "cadence: WARNING: {key} was REFUSED ({}); timing figures are not representative",
                why.join("; ")
            );
        }
    }
    for (name, l) in &r.loops {
        say!(
            "cadence:   {name:<6} {:>6} cycles, {:>4} misses, {:>4} overruns, wake-up p99 {:>8.1} µs, compute p99 {:>8.1} µs ({})",
            l.cycles,
            l.deadline_misses,
            l.overruns,
            l.wakeup_latency_us.p99,
            l.compute_us.p99,
            l.policy
        );
    }
    if let Some(p) = &r.plant {
        let c = &p.counters;
        say!(
            "cadence:   plant: {} saturated periods, watchdog {} periods ({} engagements), outside joint limits {} periods",
            c.saturations, c.watchdog_periods, c.watchdog_engagements, c.limit_periods
        );
    }
    if let Some(t) = &r.tracking {
        let v: Vec<String> = t.rms_error.iter().map(|x| format!("{x:.3e}")).collect();
        say!(
            "cadence:   tracking RMS error per joint: [{}]",
            v.join(", ")
        );
    }
}
