use super::{LoopResult, ProcessError, ProcessStats, Session};
use crate::channels::{Reader, ReaderDepth, Topic};
use crate::loops::{PeriodicLoop, ReleaseSchedule};
use crate::recording::{segment_path, LogRecord, McapLog, LOG_FILE};
use crate::time::{monotonic_ns, wall_clock_ns, Monotonic};
use crate::wire::*;
use serde::Serialize;
use std::collections::BTreeMap;

/// What the logger saw on one channel.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct ChannelCount {
    /// Valid messages received.
    pub received: u64,
    /// Messages the writer sent that the logger never got (queue overflow): sequence gaps.
    pub lost: u64,
    /// Messages rejected by validation.
    pub rejected: u64,
}

fn count<T: Topic>(r: &Reader<T>) -> ChannelCount {
    ChannelCount {
        received: r.accepted(),
        lost: r.gaps(),
        rejected: r.rejects().total(),
    }
}

/// Deep-queue readers on every channel of the run. The control mailboxes overwrite; these
/// queues are the logger's own, so a slow logger loses its samples, never a controller's.
struct Taps {
    state: Reader<JointState>,
    command: Reader<JointCommand>,
    telemetry: Reader<Telemetry>,
    plan: Reader<Plan>,
    loop_stats: Reader<LoopStats>,
    heartbeat: Reader<Heartbeat>,
    fault: Reader<FaultEvent>,
    newest_state_publish_ns: Option<u64>,
}

impl Taps {
    fn open(s: &Session) -> Result<Self, ProcessError> {
        Ok(Taps {
            state: s.reader(ReaderDepth::Log)?,
            command: s.reader(ReaderDepth::Log)?,
            telemetry: s.reader(ReaderDepth::Log)?,
            plan: s.reader(ReaderDepth::Log)?,
            loop_stats: s.reader(ReaderDepth::Log)?,
            heartbeat: s.reader(ReaderDepth::Log)?,
            fault: s.reader(ReaderDepth::Log)?,
            newest_state_publish_ns: None,
        })
    }

    /// Drain every queue; returns messages taken.
    /// Drain every queue into the recording; returns messages taken.
    fn drain(&mut self, log: &mut Option<McapLog>) -> Result<u64, ProcessError> {
        fn pump<T: Topic + LogRecord>(
            r: &mut Reader<T>,
            log: &mut Option<McapLog>,
            newest: &mut Option<u64>,
        ) -> Result<u64, ProcessError> {
            let mut n = 0;
            while let Some(m) = r.next_valid()? {
                *newest = Some(m.header().publish_ns);
                if let Some(l) = log.as_mut() {
                    l.write(&m).map_err(|e| ProcessError::Io {
                        role: Role::Logger,
                        path: LOG_FILE.into(),
                        reason: e.to_string(),
                    })?;
                }
                n += 1;
            }
            Ok(n)
        }
        let mut newest_state = None;
        let mut other = None;
        let mut n = pump(&mut self.state, log, &mut newest_state)?;
        n += pump(&mut self.command, log, &mut other)?;
        n += pump(&mut self.telemetry, log, &mut other)?;
        n += pump(&mut self.plan, log, &mut other)?;
        n += pump(&mut self.loop_stats, log, &mut other)?;
        n += pump(&mut self.heartbeat, log, &mut other)?;
        n += pump(&mut self.fault, log, &mut other)?;
        if newest_state.is_some() {
            self.newest_state_publish_ns = newest_state;
        }
        Ok(n)
    }

    fn counts(&self) -> BTreeMap<&'static str, ChannelCount> {
        BTreeMap::from([
            (JointState::NAME, count(&self.state)),
            (JointCommand::NAME, count(&self.command)),
            (Telemetry::NAME, count(&self.telemetry)),
            (Plan::NAME, count(&self.plan)),
            (LoopStats::NAME, count(&self.loop_stats)),
            (Heartbeat::NAME, count(&self.heartbeat)),
            (FaultEvent::NAME, count(&self.fault)),
        ])
    }
}

pub(super) fn run(s: &mut Session) -> LoopResult {
    let timing = s.scenario.logger.timing;
    let mut taps = Taps::open(s).map_err(|e| (e, Box::new(ProcessStats::new(Role::Logger))))?;
    s.apply_realtime(&timing);
    let mut lp: Option<PeriodicLoop<Monotonic>> = None;
    let mut log: Option<McapLog> = None;
    let result = (|| {
        let epoch = s.wait_for_start()?;
        // Log times on the wall clock, so viewers show when the run happened.
        let wall_epoch = wall_clock_ns().saturating_sub(monotonic_ns().saturating_sub(epoch));
        // A restarted logger writes a new segment; what the dead one wrote stays as it is.
        let path = match s.args.join_epoch_ns {
            None => segment_path(&s.args.out, 0),
            Some(_) => (1..)
                .map(|n| segment_path(&s.args.out, n))
                .find(|p| !p.exists())
                .unwrap_or_else(|| segment_path(&s.args.out, 1)),
        };
        log = Some(
            McapLog::create(&path, wall_epoch).map_err(|e| ProcessError::Io {
                role: Role::Logger,
                path: path.display().to_string(),
                reason: e.to_string(),
            })?,
        );
        let schedule = ReleaseSchedule {
            epoch_ns: epoch,
            phase_ns: timing.phase_ns(),
            period_ns: timing.period_ns(),
        };
        let l = lp.insert(PeriodicLoop::new(
            Monotonic::default(),
            schedule,
            timing.deadline_ns(),
        ));
        let (interval_ns, intervals) = s.interval_plan();
        l.metrics.enable_intervals(interval_ns, intervals);
        // The logger runs until the launcher says stop (after the control processes ended),
        // then drains what is left. It paces itself on the wall clock in both clock modes.
        let mut stats_every = 0u64;
        loop {
            let release = l.wait_release();
            let stop = s.stop_requested();
            let start = l.now_ns();
            taps.drain(&mut log)?;
            if let Some(p) = taps.newest_state_publish_ns.take() {
                l.metrics
                    .record_input_age(monotonic_ns().saturating_sub(epoch).saturating_sub(p));
            }
            l.finish(&release, start);
            stats_every += 1;
            if stats_every.is_multiple_of(100) {
                s.publish_loop_stats(&l.metrics, 0)?;
            }
            if stop {
                taps.drain(&mut log)?;
                return Ok(());
            }
        }
    })();
    let mut stats = ProcessStats::new(Role::Logger);
    if let Some(l) = &lp {
        stats = stats.with_loop(&l.metrics);
    }
    let recorded = log.as_ref().map(|l| l.written.clone()).unwrap_or_default();
    stats.put("recorded", recorded);
    let counts = taps.counts();
    stats.put("lost_total", counts.values().map(|c| c.lost).sum::<u64>());
    stats.put("channels", counts);
    let normal_end = matches!(result, Ok(()) | Err(ProcessError::Stopped { .. }));
    stats.complete = normal_end;
    if let Some(mut l) = log.take() {
        // Everything the reports are built from goes into the recording, so they can be
        // rebuilt from it alone: the other processes have ended and left their files.
        let mut own = stats.clone();
        let mut files = run_files(&s.args.out);
        files.extend(s.output_files(&mut own));
        for (name, data) in &files {
            let media = if name.ends_with(".json") {
                "application/json"
            } else {
                "text/plain"
            };
            if let Err(e) = l.attach(name, media, data) {
                tracing::error!("logger: cannot attach {name}: {e}");
            }
        }
        if let Err(e) = l.finish() {
            tracing::error!("logger: cannot finish {LOG_FILE}: {e}");
        }
    }
    match result {
        // The logger's normal end is a stop request.
        Ok(()) | Err(ProcessError::Stopped { .. }) => Ok(stats),
        Err(e) => Err((e, Box::new(stats))),
    }
}

/// The files of the run directory the reports read, other than the logger's own: the resolved
/// config, the launcher's record, and the other processes' statistics and histograms.
fn run_files(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut names = vec![
        "config.toml".to_string(),
        crate::report::RUN_RECORD_FILE.to_string(),
    ];
    for sub in [super::STATS_DIR, super::HGRM_DIR] {
        let mut entries: Vec<String> = std::fs::read_dir(dir.join(sub))
            .into_iter()
            .flatten()
            .flatten()
            .filter_map(|e| e.file_name().into_string().ok())
            .filter(|n| !n.starts_with("logger") && !n.ends_with(".tmp"))
            .map(|n| format!("{sub}/{n}"))
            .collect();
        entries.sort();
        names.extend(entries);
    }
    names
        .into_iter()
        .filter_map(|n| Some((n.clone(), std::fs::read(dir.join(&n)).ok()?)))
        .collect()
}
