use super::{LoopResult, ProcessError, ProcessStats, Session};
use crate::channels::{Reader, ReaderDepth, Topic};
use crate::loops::{PeriodicLoop, ReleaseSchedule};
use crate::time::{monotonic_ns, Monotonic};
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
    fn drain(&mut self) -> Result<u64, ProcessError> {
        let mut n = 0;
        while let Some(m) = self.state.next_valid()? {
            self.newest_state_publish_ns = Some(m.header.publish_ns);
            n += 1;
        }
        while self.command.next_valid()?.is_some() {
            n += 1;
        }
        while self.telemetry.next_valid()?.is_some() {
            n += 1;
        }
        while self.plan.next_valid()?.is_some() {
            n += 1;
        }
        while self.loop_stats.next_valid()?.is_some() {
            n += 1;
        }
        while self.heartbeat.next_valid()?.is_some() {
            n += 1;
        }
        while self.fault.next_valid()?.is_some() {
            n += 1;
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
    let result = (|| {
        let epoch = s.wait_for_start()?;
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
        // The logger runs until the launcher says stop (after the control processes ended),
        // then drains what is left. It paces itself on the wall clock in both clock modes.
        let mut stats_every = 0u64;
        loop {
            let release = l.wait_release();
            let stop = s.stop_requested();
            let start = l.now_ns();
            taps.drain()?;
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
                taps.drain()?;
                return Ok(());
            }
        }
    })();
    let mut stats = ProcessStats::new(Role::Logger);
    if let Some(l) = &lp {
        stats = stats.with_loop(&l.metrics);
    }
    let counts = taps.counts();
    stats.put("lost_total", counts.values().map(|c| c.lost).sum::<u64>());
    stats.put("channels", counts);
    match result {
        // The logger's normal end is a stop request.
        Ok(()) | Err(ProcessError::Stopped { .. }) => {
            stats.complete = true;
            Ok(stats)
        }
        Err(e) => Err((e, Box::new(stats))),
    }
}
