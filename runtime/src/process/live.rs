//! The live-view process: deep-queue readers on every channel of the run, like the logger's,
//! drained on the wall clock into a Foxglove WebSocket server ([`crate::live`]) until the
//! launcher says stop; each cycle it also sends the robot's frames and links from the newest
//! state. Off the control path: a slow live view loses its own samples (counted), never a
//! controller's, and a client that connects or stalls costs the controllers nothing but CPU.

use super::driver::{Cycle, Shell, Step};
use super::lockstep::Lockstep;
use super::outputs::Histograms;
use super::{ProcessError, Session};
use crate::channels::{Reader, ReaderDepth, Topic};
use crate::config::{ClockMode, LoopTiming, Scenario};
use crate::live::{LinkFrame, LiveServer};
use crate::recording::{LogRecord, TimeBase};
use crate::stats::LiveResults;
use crate::tasks::scene::ArmScene;
use crate::wire::*;
use std::collections::BTreeMap;

/// The live view's wiring.
pub struct LiveShell {
    state: Reader<JointState>,
    command: Reader<JointCommand>,
    telemetry: Reader<Telemetry>,
    plan: Reader<Plan>,
    loop_stats: Reader<LoopStats>,
    heartbeat: Reader<Heartbeat>,
    fault: Reader<FaultEvent>,
    scene: Result<ArmScene, String>,
    newest: Option<JointState>,
    sent_tick: Option<u64>,
    server: Option<LiveServer>,
    bind: String,
    port: u16,
    clock: ClockMode,
}

fn pump<T: Topic + LogRecord + Copy>(
    r: &mut Reader<T>,
    server: &mut Option<LiveServer>,
    mut keep: impl FnMut(&T),
) -> Result<(), ProcessError> {
    while let Some(m) = r.next_valid()? {
        keep(&m);
        if let Some(s) = server.as_mut() {
            s.forward(&*m).map_err(|e| ProcessError::Live {
                reason: e.to_string(),
            })?;
        }
    }
    Ok(())
}

impl LiveShell {
    fn drain(&mut self) -> Result<(), ProcessError> {
        let server = &mut self.server;
        let newest = &mut self.newest;
        pump(&mut self.state, server, |m| *newest = Some(*m))?;
        pump(&mut self.command, server, |_| {})?;
        pump(&mut self.telemetry, server, |_| {})?;
        pump(&mut self.plan, server, |_| {})?;
        pump(&mut self.loop_stats, server, |_| {})?;
        pump(&mut self.heartbeat, server, |_| {})?;
        pump(&mut self.fault, server, |_| {})
    }

    /// The robot at the newest state, once per new state.
    fn send_scene(&mut self) {
        let (Some(st), Ok(scene), Some(server)) = (
            self.newest.as_ref(),
            self.scene.as_ref(),
            self.server.as_mut(),
        ) else {
            return;
        };
        if self.sent_tick == Some(st.header.tick) {
            return;
        }
        self.sent_tick = Some(st.header.tick);
        let frames: Vec<LinkFrame> = scene
            .frames(&st.q[..scene.dof()])
            .iter()
            .map(|f| LinkFrame {
                translation: f.translation,
                rotation: f.rotation,
            })
            .collect();
        server.scene(st.header.sample_time_ns, &frames);
    }
}

fn count<T: Topic>(r: &Reader<T>) -> u64 {
    r.accepted()
}

impl Shell for LiveShell {
    const ROLE: Role = Role::Live;
    const UNTIL_STOP: bool = true;
    type Results = LiveResults;

    fn open(s: &Session) -> Result<Self, ProcessError> {
        let scene = ArmScene::from_scenario(&s.scenario);
        if let Err(why) = &scene {
            tracing::warn!("live view: {why}; the channels are served, the 3D scene is not");
        }
        let live = |e: crate::live::LiveError| ProcessError::Live {
            reason: e.to_string(),
        };
        // Up before the start barrier: a taken port stops the run before it starts. Times are
        // placed on the run's time base once its epoch is known.
        let mut server = LiveServer::start(
            &s.scenario.live.bind,
            s.scenario.live.port,
            &format!("cadence: {}", s.scenario.scenario.name),
            TimeBase::Simulated { wall_epoch_ns: 0 },
            s.scenario.live.rate_hz,
            s.record_names()?,
        )
        .map_err(live)?;
        // Every channel advertised at once, so a client sees the whole run from the start.
        server.advertise::<JointState>().map_err(live)?;
        server.advertise::<JointCommand>().map_err(live)?;
        server.advertise::<Telemetry>().map_err(live)?;
        server.advertise::<Plan>().map_err(live)?;
        server.advertise::<LoopStats>().map_err(live)?;
        server.advertise::<Heartbeat>().map_err(live)?;
        server.advertise::<FaultEvent>().map_err(live)?;
        tracing::info!("live view: open {} in Foxglove", server.url());
        Ok(LiveShell {
            state: s.reader(ReaderDepth::Log)?,
            command: s.reader(ReaderDepth::Log)?,
            telemetry: s.reader(ReaderDepth::Log)?,
            plan: s.reader(ReaderDepth::Log)?,
            loop_stats: s.reader(ReaderDepth::Log)?,
            heartbeat: s.reader(ReaderDepth::Log)?,
            fault: s.reader(ReaderDepth::Log)?,
            scene,
            newest: None,
            sent_tick: None,
            server: Some(server),
            bind: s.scenario.live.bind.clone(),
            port: s.scenario.live.port,
            clock: s.args.clock,
        })
    }

    fn timing(s: &Scenario) -> LoopTiming {
        s.live.timing
    }

    fn start(&mut self, epoch: u64) -> Result<(), ProcessError> {
        let wall_epoch_ns = crate::time::wall_clock_of(epoch);
        let time_base = match self.clock {
            ClockMode::Lockstep => TimeBase::Simulated { wall_epoch_ns },
            ClockMode::Realtime => TimeBase::WallClock { wall_epoch_ns },
        };
        if let Some(s) = self.server.as_mut() {
            s.set_time_base(time_base);
        }
        Ok(())
    }

    fn realtime_cycle(&mut self, cx: &mut Cycle<'_>) -> Result<(), ProcessError> {
        self.drain()?;
        if let Some(st) = &self.newest {
            cx.metrics
                .record_input_age(cx.now_rel().saturating_sub(st.header.publish_ns));
            cx.s.sim_tick = cx.s.sim_tick.max(st.header.tick);
        }
        self.send_scene();
        Ok(())
    }

    fn realtime_end(&mut self, _cx: &mut Cycle<'_>) -> Result<(), ProcessError> {
        self.drain()?;
        self.send_scene();
        if let Some(s) = self.server.as_mut() {
            s.stop();
        }
        Ok(())
    }

    fn lockstep_cycle(
        &mut self,
        _cx: &mut Cycle<'_>,
        _ls: &mut Lockstep,
    ) -> Result<Step, ProcessError> {
        unreachable!("the live view runs on the wall clock in both clocks (UNTIL_STOP)")
    }

    fn rejects_total(&self) -> u64 {
        0
    }

    fn report_rejects(&mut self, _s: &mut Session) -> Result<(), ProcessError> {
        Ok(())
    }

    fn finish(&self, _h: &mut Histograms) -> (LiveResults, BTreeMap<String, u64>) {
        let received = BTreeMap::from([
            (JointState::NAME.into(), count(&self.state)),
            (JointCommand::NAME.into(), count(&self.command)),
            (Telemetry::NAME.into(), count(&self.telemetry)),
            (Plan::NAME.into(), count(&self.plan)),
            (LoopStats::NAME.into(), count(&self.loop_stats)),
            (Heartbeat::NAME.into(), count(&self.heartbeat)),
            (FaultEvent::NAME.into(), count(&self.fault)),
        ]);
        let lost = self.state.gaps()
            + self.command.gaps()
            + self.telemetry.gaps()
            + self.plan.gaps()
            + self.loop_stats.gaps()
            + self.heartbeat.gaps()
            + self.fault.gaps();
        let results = LiveResults {
            url: self
                .server
                .as_ref()
                .map(|s| s.url().to_string())
                .unwrap_or_else(|| format!("ws://{}:{}", self.bind, self.port)),
            received,
            forwarded: self
                .server
                .as_ref()
                .map(|s| s.forwarded.clone())
                .unwrap_or_default(),
            lost,
            decimated: self.server.as_ref().map(|s| s.decimated).unwrap_or(0),
            scene: match &self.scene {
                Ok(_) => "serial chain".into(),
                Err(why) => why.clone(),
            },
        };
        (results, BTreeMap::new())
    }
}
