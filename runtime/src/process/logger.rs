//! The logger process: deep-queue readers on every channel of the run, drained into the MCAP
//! recording on the wall clock until the launcher says stop. At its end it attaches the run's
//! files to the recording, so the reports can be rebuilt from it alone.

use super::driver::{Cycle, Shell};
use super::outputs::Histograms;
use super::tap::{Sink, Tap};
use super::wall_clock::WallClockShell;
use super::{ProcessError, Session};
use crate::channels::Topic;
use crate::config::{ChunkCompression, ClockMode, LoopTiming, Scenario};
use crate::layout;
use crate::recording::{Compression, LogRecord, McapLog};
use crate::stats::LoggerResults;
use crate::wire::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The logger's wiring: the tap on every channel, and the recording it drains into.
pub struct LoggerShell {
    tap: Tap,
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

/// The recording as the tap's sink (none before the run epoch opens it).
struct Recording<'a>(&'a mut Option<McapLog>);

impl Sink for Recording<'_> {
    fn take<T: Topic + LogRecord>(&mut self, m: &T) -> Result<(), ProcessError> {
        let Some(l) = self.0.as_mut() else {
            return Ok(());
        };
        l.write(m).map_err(|e| ProcessError::Io {
            role: Role::Logger,
            path: layout::LOG_FILE.into(),
            reason: e.to_string(),
        })
    }
}

impl LoggerShell {
    /// Drain every queue into the recording; returns the newest state's (publish time, tick).
    fn drain(&mut self) -> Result<Option<(u64, u64)>, ProcessError> {
        let newest = self.tap.drain(&mut Recording(&mut self.log))?;
        Ok(newest.map(|st| (st.header.publish_ns, st.header.tick)))
    }
}

impl Shell for LoggerShell {
    const ROLE: Role = Role::Logger;
    type Results = LoggerResults;

    fn open(s: &Session) -> Result<Self, ProcessError> {
        Ok(LoggerShell {
            tap: Tap::open(s)?,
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

    fn start(&mut self, epoch: u64) -> Result<(), ProcessError> {
        let time_base = super::driver::time_base(self.clock, epoch);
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

    fn finish(&self, _h: &mut Histograms) -> (LoggerResults, BTreeMap<String, u64>) {
        let recorded = self
            .log
            .as_ref()
            .map(|l| l.written.iter().map(|(k, v)| (k.to_string(), *v)).collect())
            .unwrap_or_default();
        let channels = self.tap.counts();
        let results = LoggerResults {
            reordered: self.log.as_ref().map(|l| l.reordered).unwrap_or(0),
            recorded,
            lost_total: channels.values().map(|c| c.lost).sum(),
            channels,
        };
        (results, BTreeMap::new())
    }
}

impl WallClockShell for LoggerShell {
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

    fn cycle(&mut self, cx: &mut Cycle<'_>) -> Result<(), ProcessError> {
        let found = self.drain()?;
        if let Some((published, tick)) = found {
            cx.record_input_age(cx.now_rel(), published);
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

    fn end(&mut self, _cx: &mut Cycle<'_>) -> Result<(), ProcessError> {
        self.drain().map(|_| ())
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
