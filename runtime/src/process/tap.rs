//! The tap: deep-queue readers on every channel of the run, shared by the logger and the live
//! view. The control mailboxes overwrite; these queues are the tap's own, so a slow logger or
//! viewer loses its own samples (counted as gaps), never a controller's.

use super::{ProcessError, Session};
use crate::channels::{Reader, ReaderDepth, Topic};
use crate::recording::LogRecord;
use crate::stats::ChannelCount;
use crate::wire::*;
use std::collections::BTreeMap;

/// Where a drained message goes (the recording, the WebSocket server).
pub trait Sink {
    /// Take one message that passed validation.
    fn take<T: Topic + LogRecord>(&mut self, m: &T) -> Result<(), ProcessError>;
}

/// One deep-queue reader per channel the run records.
pub struct Tap {
    state: Reader<JointState>,
    command: Reader<JointCommand>,
    telemetry: Reader<Telemetry>,
    plan: Reader<Plan>,
    loop_stats: Reader<LoopStats>,
    heartbeat: Reader<Heartbeat>,
    fault: Reader<FaultEvent>,
}

fn pump<T: Topic + LogRecord>(
    r: &mut Reader<T>,
    sink: &mut impl Sink,
    mut keep: impl FnMut(&T),
) -> Result<(), ProcessError> {
    while let Some(m) = r.next_valid()? {
        sink.take(&*m)?;
        keep(&m);
    }
    Ok(())
}

fn count<T: Topic>(r: &Reader<T>) -> ChannelCount {
    ChannelCount {
        received: r.accepted(),
        lost: r.gaps(),
        rejected: r.rejects().total(),
    }
}

impl Tap {
    /// Open a reader on every channel, each with the logger's depth.
    pub fn open(s: &Session) -> Result<Self, ProcessError> {
        Ok(Tap {
            state: s.reader(ReaderDepth::Log)?,
            command: s.reader(ReaderDepth::Log)?,
            telemetry: s.reader(ReaderDepth::Log)?,
            plan: s.reader(ReaderDepth::Log)?,
            loop_stats: s.reader(ReaderDepth::Log)?,
            heartbeat: s.reader(ReaderDepth::Log)?,
            fault: s.reader(ReaderDepth::Log)?,
        })
    }

    /// Drain every queue into `sink`, states first; returns the newest state drained.
    pub fn drain(&mut self, sink: &mut impl Sink) -> Result<Option<JointState>, ProcessError> {
        let mut state = None;
        pump(&mut self.state, sink, |m| state = Some(*m))?;
        pump(&mut self.command, sink, |_| {})?;
        pump(&mut self.telemetry, sink, |_| {})?;
        pump(&mut self.plan, sink, |_| {})?;
        pump(&mut self.loop_stats, sink, |_| {})?;
        pump(&mut self.heartbeat, sink, |_| {})?;
        pump(&mut self.fault, sink, |_| {})?;
        Ok(state)
    }

    /// Per channel: received, lost (the queue overflowed), rejected.
    pub fn counts(&self) -> BTreeMap<String, ChannelCount> {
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

/// The channels advertised by name and type: the live view announces them all at once.
pub trait Advertise {
    /// Announce channel `T`.
    fn advertise<T: Topic + LogRecord>(&mut self) -> Result<(), ProcessError>;
}

/// Announce every channel the tap reads, in its order.
pub fn advertise_all(a: &mut impl Advertise) -> Result<(), ProcessError> {
    a.advertise::<JointState>()?;
    a.advertise::<JointCommand>()?;
    a.advertise::<Telemetry>()?;
    a.advertise::<Plan>()?;
    a.advertise::<LoopStats>()?;
    a.advertise::<Heartbeat>()?;
    a.advertise::<FaultEvent>()
}
