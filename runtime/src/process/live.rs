//! The live-view process: deep-queue readers on every channel of the run, like the logger's,
//! drained on the wall clock into a Foxglove WebSocket server ([`crate::live`]) until the
//! launcher says stop; each cycle it also sends the robot's frames and links from the newest
//! state. Off the control path: a slow live view loses its own samples (counted), never a
//! controller's, and a client that connects or stalls costs the controllers nothing but CPU.

use super::driver::{Cycle, Shell};
use super::outputs::Histograms;
use super::tap::{advertise_all, Advertise, Sink, Tap};
use super::wall_clock::WallClockShell;
use super::{ProcessError, Session};
use crate::channels::Topic;
use crate::config::{ClockMode, LoopTiming, Scenario};
use crate::live::{LinkFrame, LiveServer};
use crate::recording::{LogRecord, TimeBase};
use crate::stats::LiveResults;
use crate::tasks::scene::ArmScene;
use crate::wire::*;
use std::collections::BTreeMap;

/// The live view's wiring.
pub struct LiveShell {
    tap: Tap,
    scene: Result<ArmScene, String>,
    newest: Option<JointState>,
    sent_tick: Option<u64>,
    server: Option<LiveServer>,
    bind: String,
    port: u16,
    clock: ClockMode,
}

fn live(e: crate::live::LiveError) -> ProcessError {
    ProcessError::Live {
        reason: e.to_string(),
    }
}

/// The server as the tap's sink.
struct Served<'a>(&'a mut Option<LiveServer>);

impl Sink for Served<'_> {
    fn take<T: Topic + LogRecord>(&mut self, m: &T) -> Result<(), ProcessError> {
        match self.0.as_mut() {
            Some(s) => s.forward(m).map_err(live),
            None => Ok(()),
        }
    }
}

impl Advertise for LiveServer {
    fn advertise<T: Topic + LogRecord>(&mut self) -> Result<(), ProcessError> {
        LiveServer::advertise::<T>(self).map_err(live)
    }
}

impl LiveShell {
    fn drain(&mut self) -> Result<(), ProcessError> {
        if let Some(st) = self.tap.drain(&mut Served(&mut self.server))? {
            self.newest = Some(st);
        }
        Ok(())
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

impl Shell for LiveShell {
    const ROLE: Role = Role::Live;
    type Results = LiveResults;

    fn open(s: &Session) -> Result<Self, ProcessError> {
        let scene = ArmScene::from_scenario(&s.scenario);
        if let Err(why) = &scene {
            tracing::warn!("live view: {why}; the channels are served, the 3D scene is not");
        }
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
        advertise_all(&mut server)?;
        tracing::info!("live view: open {} in Foxglove", server.url());
        Ok(LiveShell {
            tap: Tap::open(s)?,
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
        let time_base = super::driver::time_base(self.clock, epoch);
        if let Some(s) = self.server.as_mut() {
            s.set_time_base(time_base);
        }
        Ok(())
    }

    fn finish(&self, _h: &mut Histograms) -> (LiveResults, BTreeMap<String, u64>) {
        let counts = self.tap.counts();
        let received = counts
            .iter()
            .map(|(name, c)| (name.clone(), c.received))
            .collect();
        let lost = counts.values().map(|c| c.lost).sum();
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

impl WallClockShell for LiveShell {
    fn cycle(&mut self, cx: &mut Cycle<'_>) -> Result<(), ProcessError> {
        self.drain()?;
        if let Some(st) = &self.newest {
            cx.record_input_age(cx.now_rel(), st.header.publish_ns);
            cx.s.sim_tick = cx.s.sim_tick.max(st.header.tick);
        }
        self.send_scene();
        Ok(())
    }

    fn end(&mut self, _cx: &mut Cycle<'_>) -> Result<(), ProcessError> {
        self.drain()?;
        self.send_scene();
        if let Some(s) = self.server.as_mut() {
            s.stop();
        }
        Ok(())
    }
}
