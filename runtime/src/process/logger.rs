//! The logger process: deep-queue readers on every channel of the run, drained into the MCAP
//! recording on the wall clock until the launcher says stop. At its end it attaches the run's
//! files to the recording, so the reports can be rebuilt from it alone.

use super::driver::{Cycle, Shell, Step};
use super::lockstep::Lockstep;
use super::outputs::Histograms;
use super::{ProcessError, Session};
use crate::channels::{Reader, ReaderDepth, Topic};
use crate::config::{ChunkCompression, ClockMode, LoopTiming, Scenario};
use crate::layout;
use crate::recording::{Compression, LogRecord, McapLog, TimeBase};
use crate::stats::{ChannelCount, LoggerResults};
use crate::wire::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn count<T: Topic>(r: &Reader<T>) -> ChannelCount {
    ChannelCount {
        received: r.accepted(),
        lost: r.gaps(),
        rejected: r.rejects().total(),
    }
}

/// The logger's wiring. The control mailboxes overwrite; these queues are the logger's own,
/// so a slow logger loses its samples, never a controller's.
pub struct LoggerShell {
    state: Reader<JointState>,
    command: Reader<JointCommand>,
    telemetry: Reader<Telemetry>,
    plan: Reader<Plan>,
    loop_stats: Reader<LoopStats>,
    heartbeat: Reader<Heartbeat>,
    fault: Reader<FaultEvent>,
    out: PathBuf,
    restarted: bool,
    log: Option<McapLog>,
    about: Vec<(&'static str, String)>,
    names: crate::recording::RecordNames,
    compression: ChunkCompression,
    clock: ClockMode,
    /// The previous drain found a state.
    found_before: bool,
}

/// The recording's compression as the scenario chose it.
fn codec(c: ChunkCompression) -> Compression {
    match c {
        ChunkCompression::Zstd => Compression::Zstd,
        ChunkCompression::Lz4 => Compression::Lz4,
        ChunkCompression::None => Compression::None,
    }
}

/// The logger's period in lockstep, µs.
const LOCKSTEP_DRAIN_US: u64 = 1000;

fn pump<T: Topic + LogRecord>(
    r: &mut Reader<T>,
    log: &mut Option<McapLog>,
    newest: &mut Option<(u64, u64)>,
) -> Result<u64, ProcessError> {
    let mut n = 0;
    while let Some(m) = r.next_valid()? {
        *newest = Some((m.header().publish_ns, m.header().tick));
        if let Some(l) = log.as_mut() {
            l.write(&*m).map_err(|e| ProcessError::Io {
                role: Role::Logger,
                path: layout::LOG_FILE.into(),
                reason: e.to_string(),
            })?;
        }
        n += 1;
    }
    Ok(n)
}

impl LoggerShell {
    /// Drain every queue into the recording; returns the newest state's (publish time, tick).
    fn drain(&mut self) -> Result<Option<(u64, u64)>, ProcessError> {
        let (mut state, mut other) = (None, None);
        let log = &mut self.log;
        pump(&mut self.state, log, &mut state)?;
        pump(&mut self.command, log, &mut other)?;
        pump(&mut self.telemetry, log, &mut other)?;
        pump(&mut self.plan, log, &mut other)?;
        pump(&mut self.loop_stats, log, &mut other)?;
        pump(&mut self.heartbeat, log, &mut other)?;
        pump(&mut self.fault, log, &mut other)?;
        Ok(state)
    }

    fn counts(&self) -> BTreeMap<String, ChannelCount> {
        BTreeMap::from([
            (JointState::NAME.into(), count(&self.state)),
            (JointCommand::NAME.into(), count(&self.command)),
            (Telemetry::NAME.into(), count(&self.telemetry)),
            (Plan::NAME.into(), count(&self.plan)),
            (LoopStats::NAME.into(), count(&self.loop_stats)),
            (Heartbeat::NAME.into(), count(&self.heartbeat)),
            (FaultEvent::NAME.into(), count(&self.fault)),
        ])
    }
}

impl Shell for LoggerShell {
    const ROLE: Role = Role::Logger;
    const UNTIL_STOP: bool = true;
    type Results = LoggerResults;

    fn open(s: &Session) -> Result<Self, ProcessError> {
        Ok(LoggerShell {
            state: s.reader(ReaderDepth::Log)?,
            command: s.reader(ReaderDepth::Log)?,
            telemetry: s.reader(ReaderDepth::Log)?,
            plan: s.reader(ReaderDepth::Log)?,
            loop_stats: s.reader(ReaderDepth::Log)?,
            heartbeat: s.reader(ReaderDepth::Log)?,
            fault: s.reader(ReaderDepth::Log)?,
            out: s.args.out.clone(),
            restarted: s.args.join_epoch_ns.is_some(),
            log: None,
            about: vec![
                ("clock", s.args.clock.name().to_string()),
                ("run_id", format!("{:016x}", s.args.run_id)),
                ("scenario", s.scenario.scenario.name.clone()),
                (
                    "plant_period_ns",
                    s.scenario.plant.timing.period_ns().to_string(),
                ),
            ],
            compression: s.scenario.logger.compression,
            clock: s.args.clock,
            found_before: false,
            names: s.record_names()?,
        })
    }

    fn timing(s: &Scenario) -> LoopTiming {
        s.logger.timing
    }

    /// In lockstep the plant runs tens of times faster than real time and waits for a
    /// recording more than `MAX_LEAD` ticks behind: drain every millisecond, not every 10, so
    /// each drain is short and the plant seldom waits.
    fn timing_under(s: &Scenario, clock: ClockMode) -> LoopTiming {
        let mut t = s.logger.timing;
        if clock == ClockMode::Lockstep {
            t.period_us = t.period_us.min(LOCKSTEP_DRAIN_US);
            t.phase_us = t.phase_us.min(t.period_us - 1);
            t.deadline_us = t.deadline_us.map(|d| d.min(t.period_us));
        }
        t
    }

    fn start(&mut self, epoch: u64) -> Result<(), ProcessError> {
        // The run epoch on the wall clock: realtime log times start there, so viewers show
        // when the run happened; lockstep log times are simulated time.
        let wall_epoch_ns = crate::time::wall_clock_of(epoch);
        let time_base = match self.clock {
            ClockMode::Lockstep => TimeBase::Simulated { wall_epoch_ns },
            ClockMode::Realtime => TimeBase::WallClock { wall_epoch_ns },
        };
        // A restarted logger writes a new segment; what the dead one wrote stays as it is.
        let path = match self.restarted {
            false => layout::segment(&self.out, 0),
            true => (1..)
                .map(|n| layout::segment(&self.out, n))
                .find(|p| !p.exists())
                .unwrap_or_else(|| layout::segment(&self.out, 1)),
        };
        let io = |e: crate::recording::RecordingError| ProcessError::Io {
            role: Role::Logger,
            path: path.display().to_string(),
            reason: e.to_string(),
        };
        let mut log = McapLog::create(
            &path,
            time_base,
            codec(self.compression),
            &self.about,
            self.names.clone(),
        )
        .map_err(io)?;
        // The resolved scenario goes in first, on disk at once: a recording cut short by any
        // end still says what ran, and its report can be rebuilt.
        let config =
            std::fs::read(self.out.join(layout::CONFIG_FILE)).map_err(|e| ProcessError::Io {
                role: Role::Logger,
                path: self.out.join(layout::CONFIG_FILE).display().to_string(),
                reason: e.to_string(),
            })?;
        log.attach(layout::CONFIG_FILE, "text/plain", &config)
            .and_then(|()| log.flush())
            .map_err(io)?;
        self.log = Some(log);
        Ok(())
    }

    fn realtime_cycle(&mut self, cx: &mut Cycle<'_>) -> Result<(), ProcessError> {
        let found = self.drain()?;
        if let Some((published, tick)) = found {
            cx.metrics
                .record_input_age(cx.now_rel().saturating_sub(published));
            // The logger's own messages carry the run's simulated time: the newest state's.
            cx.s.sim_tick = cx.s.sim_tick.max(tick);
        }
        // In lockstep the plant paces itself by the recording's progress (`recorder_pace`):
        // say how far it is after every drain that found a state, and after the first one
        // that found none (the plant's last wait needs a drain after the last messages of
        // every loop).
        if self.clock == ClockMode::Lockstep && (found.is_some() || self.found_before) {
            cx.s.beat(process_state::RUNNING)?;
        }
        self.found_before = found.is_some();
        Ok(())
    }

    fn realtime_end(&mut self, _cx: &mut Cycle<'_>) -> Result<(), ProcessError> {
        self.drain().map(|_| ())
    }

    fn lockstep_cycle(
        &mut self,
        _cx: &mut Cycle<'_>,
        _ls: &mut Lockstep,
    ) -> Result<Step, ProcessError> {
        unreachable!("the logger runs on the wall clock in both clocks (UNTIL_STOP)")
    }

    fn rejects_total(&self) -> u64 {
        0
    }

    fn report_rejects(&mut self, _s: &mut Session) -> Result<(), ProcessError> {
        Ok(())
    }

    fn finish(&self, _h: &mut Histograms) -> (LoggerResults, BTreeMap<String, u64>) {
        let recorded = self
            .log
            .as_ref()
            .map(|l| l.written.iter().map(|(k, v)| (k.to_string(), *v)).collect())
            .unwrap_or_default();
        let channels = self.counts();
        let results = LoggerResults {
            reordered: self.log.as_ref().map(|l| l.reordered).unwrap_or(0),
            recorded,
            lost_total: channels.values().map(|c| c.lost).sum(),
            channels,
        };
        (results, BTreeMap::new())
    }

    fn before_write(&mut self, _s: &Session, own: &[(String, Vec<u8>)]) {
        let Some(mut l) = self.log.take() else {
            return;
        };
        // Everything the reports are built from goes into the recording, so they can be
        // rebuilt from it alone: the other processes have ended and left their files.
        // The config went in at the start.
        let mut files: Vec<(String, Vec<u8>)> = run_files(&self.out)
            .into_iter()
            .filter(|(n, _)| n != layout::CONFIG_FILE)
            .collect();
        files.extend(own.iter().cloned());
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
            tracing::error!("logger: cannot finish {}: {e}", layout::LOG_FILE);
        }
    }
}

/// The files of the run directory the reports read, other than the logger's own: the resolved
/// config, the launcher's record, and the other processes' statistics and histograms.
fn run_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    layout::report_inputs(dir)
        .into_iter()
        .filter(|(n, _)| {
            let base = n.rsplit('/').next().unwrap_or(n);
            !base.starts_with("logger")
        })
        .collect()
}
