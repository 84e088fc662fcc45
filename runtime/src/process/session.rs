use super::{ProcessError, ProcessStats, HGRM_DIR, STATS_DIR};
use crate::channels::{Endpoint, Reader, ReaderDepth, Topic, Writer};
use crate::config::{ClockMode, LoopTiming, Scenario};
use crate::faults::link::{Link, LinkFaults};
use crate::loops::LoopMetrics;
use crate::rt::{self, RtRequest, RtSession};
use crate::time::monotonic_ns;
use crate::wire::*;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

/// What every process is started with.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ProcessArgs {
    /// The resolved scenario file.
    pub config: PathBuf,
    /// The run directory.
    pub out: PathBuf,
    /// Run id (shared by every process of the run).
    pub run_id: u64,
    /// Clock.
    pub clock: ClockMode,
    /// A restarted process joining a running run: the run's epoch (no start barrier).
    pub join_epoch_ns: Option<u64>,
}

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

/// SIGINT and SIGTERM set a flag that every loop polls each cycle: the loop ends its cycle,
/// writes its statistics and exits.
pub fn install_signal_handlers() {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
        unsafe {
            libc::signal(sig, on_signal as *const () as libc::sighandler_t);
        }
    }
}

/// True once SIGINT or SIGTERM arrived.
pub fn stop_signalled() -> bool {
    STOP.load(Ordering::Relaxed)
}

/// How long a process waits at the start barrier.
const START_TIMEOUT_NS: u64 = 60_000_000_000;
/// Log the first rejects of a channel, then one in this many.
const REJECT_LOG_EVERY: u64 = 1000;

/// The parts every process shell shares: scenario, channels to the launcher, real-time setup,
/// heartbeats, fault events, loop statistics.
pub struct Session {
    /// This process's role.
    pub role: Role,
    /// Start arguments.
    pub args: ProcessArgs,
    /// The scenario.
    pub scenario: Scenario,
    /// Channel access.
    pub endpoint: Endpoint,
    /// Run epoch, absolute CLOCK_MONOTONIC ns (known after [`Session::wait_for_start`]).
    pub epoch_ns: u64,
    heartbeat: Writer<Heartbeat>,
    faults: Writer<FaultEvent>,
    loop_stats: Writer<LoopStats>,
    lifecycle: Reader<Lifecycle>,
    rt: Option<RtSession>,
    stop_requested: bool,
    rejects_logged: u64,
    /// Peers (bit per role code) whose lockstep input stopped arriving.
    absent: u32,
    pace_deadline_ns: u64,
}

/// What a lockstep wait for one tick's input found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Arrival<T> {
    /// The input for the tick, valid and delivered.
    Fresh(T),
    /// The input for the tick came and is unusable: rejected by validation, or lost or held
    /// back by the plan's link faults. The receiver goes on with what it holds.
    Unusable,
    /// Nothing came within the wait: the peer is absent (dead, paused, or still joining).
    Absent,
    /// A message for a later tick: this receiver is behind (it was paused, or it is joining)
    /// and resynchronises.
    Later(T),
    /// A valid message for an earlier tick (a peer catching up); the wait goes on.
    Earlier(T),
}

impl Session {
    /// Load the scenario and open the shared channels.
    pub fn open(role: Role, args: &ProcessArgs) -> Result<Self, ProcessError> {
        let scenario = Scenario::load(&args.config)?;
        let endpoint = Endpoint::create(role, args.run_id)?;
        let heartbeat = endpoint.writer::<Heartbeat>()?;
        let faults = endpoint.writer::<FaultEvent>()?;
        let loop_stats = endpoint.writer::<LoopStats>()?;
        let lifecycle = endpoint.reader::<Lifecycle>(ReaderDepth::Log, scenario.robot.dof)?;
        Ok(Session {
            role,
            args: args.clone(),
            scenario,
            endpoint,
            epoch_ns: 0,
            heartbeat,
            faults,
            loop_stats,
            lifecycle,
            rt: None,
            stop_requested: false,
            rejects_logged: 0,
            absent: 0,
            pace_deadline_ns: 0,
        })
    }

    /// Interval length and count for the loops' interval logs: 100 ms intervals (longer for
    /// runs beyond 12 s, so at most 120 intervals are kept), and a little slack.
    pub fn interval_plan(&self) -> (u64, usize) {
        let d = self.scenario.scenario.duration_s;
        let interval_s = (d / 120.0).max(0.1);
        (
            ((interval_s * 1e9) as u64),
            ((d / interval_s).ceil() as usize + 3).min(124),
        )
    }

    /// Joints of the scenario.
    pub fn dof(&self) -> usize {
        self.scenario.robot.dof
    }

    /// A writer whose publish times count from the run epoch.
    pub fn writer<T: Topic + crate::channels::HasHeaderMut>(
        &self,
    ) -> Result<Writer<T>, ProcessError> {
        let mut w = self.endpoint.writer::<T>()?;
        w.set_epoch(self.epoch_ns);
        Ok(w)
    }

    /// A validating reader.
    pub fn reader<T: Topic>(&self, depth: ReaderDepth) -> Result<Reader<T>, ProcessError> {
        Ok(self.endpoint.reader::<T>(depth, self.dof())?)
    }

    /// A control mailbox behind the plan's link faults for its channel.
    pub fn link<T: Topic>(&self) -> Result<Link<T>, ProcessError> {
        Ok(Link::new(
            self.reader(ReaderDepth::Control)?,
            LinkFaults::for_channel(&self.scenario, T::NAME),
        ))
    }

    /// Apply the loop's real-time requests (realtime clock only; lockstep asks for nothing, so
    /// that waiting processes share cores fairly). Refusals are logged loudly, never fatal.
    pub fn apply_realtime(&mut self, timing: &LoopTiming) {
        let req = match self.args.clock {
            ClockMode::Lockstep => RtRequest::default(),
            ClockMode::Realtime => {
                let rt = &self.scenario.realtime;
                RtRequest {
                    fifo_priority: if rt.sched_fifo { timing.priority } else { None },
                    mlockall: rt.mlockall,
                    core: timing.core,
                    cpu_dma_latency: rt.cpu_dma_latency,
                    timer_slack_ns: Some(rt.timer_slack_ns),
                }
            }
        };
        let session = rt::apply(&req);
        for refusal in session.grants.refusals() {
            tracing::warn!(role = %self.role, "REAL-TIME REQUEST REFUSED: {refusal}; timing figures of this run are not representative");
        }
        self.rt = Some(session);
    }

    /// Announce readiness and wait for the launcher's start command; returns the run epoch. A
    /// restarted process joins at once with the epoch it was given.
    pub fn wait_for_start(&mut self) -> Result<u64, ProcessError> {
        if let Some(epoch) = self.args.join_epoch_ns {
            self.epoch_ns = epoch;
            for w in [
                &mut self.heartbeat as &mut dyn SetEpoch,
                &mut self.faults,
                &mut self.loop_stats,
            ] {
                w.set_epoch_dyn(epoch);
            }
            self.beat(process_state::RUNNING)?;
            tracing::info!(role = %self.role, "restarted: joining the run");
            return Ok(epoch);
        }
        let t0 = monotonic_ns();
        let mut last_beat = 0;
        loop {
            if stop_signalled() {
                return Err(ProcessError::Stopped { role: self.role });
            }
            let now = monotonic_ns();
            if now - last_beat > 10_000_000 {
                self.beat(process_state::READY)?;
                last_beat = now;
            }
            while let Some(cmd) = self.lifecycle.next_valid()? {
                match cmd.command {
                    lifecycle_command::START => {
                        self.epoch_ns = cmd.epoch_ns;
                        for w in [
                            &mut self.heartbeat as &mut dyn SetEpoch,
                            &mut self.faults,
                            &mut self.loop_stats,
                        ] {
                            w.set_epoch_dyn(cmd.epoch_ns);
                        }
                        self.beat(process_state::RUNNING)?;
                        // Both clocks start at the epoch, so every publish time is after it.
                        crate::time::sleep_until(cmd.epoch_ns, 0);
                        return Ok(cmd.epoch_ns);
                    }
                    lifecycle_command::STOP => {
                        return Err(ProcessError::Stopped { role: self.role })
                    }
                    _ => {}
                }
            }
            if now - t0 > START_TIMEOUT_NS {
                return Err(ProcessError::StartTimeout {
                    role: self.role,
                    waited_ms: (now - t0) / 1_000_000,
                });
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
    }

    /// Publish a heartbeat with `state`.
    pub fn beat(&mut self, state: u32) -> Result<(), ProcessError> {
        self.heartbeat.publish(Heartbeat {
            pid: std::process::id(),
            state,
            ..Default::default()
        })?;
        Ok(())
    }

    /// True once a signal arrived or the launcher sent STOP. Cheap: one poll of a mailbox.
    pub fn stop_requested(&mut self) -> bool {
        if !self.stop_requested {
            self.stop_requested = stop_signalled();
            while let Ok(Some(cmd)) = self.lifecycle.next_valid() {
                if cmd.command == lifecycle_command::STOP {
                    self.stop_requested = true;
                }
            }
        }
        self.stop_requested
    }

    /// Publish the loop's running totals (about once a second) and a heartbeat.
    pub fn publish_loop_stats(
        &mut self,
        m: &LoopMetrics,
        rejects: u64,
    ) -> Result<(), ProcessError> {
        let p3 = |h: &crate::metrics::LatencyHistogram| {
            [h.quantile_ns(0.5), h.quantile_ns(0.99), h.max_ns()]
        };
        self.loop_stats.publish(LoopStats {
            cycles: m.cycles,
            deadline_misses: m.deadline_misses,
            overruns: m.overruns,
            rejects,
            wakeup_ns: p3(&m.wakeup),
            compute_ns: p3(&m.compute),
            response_ns: p3(&m.response),
            ..Default::default()
        })?;
        self.beat(process_state::RUNNING)
    }

    /// Turn new rejects of `reader` into a fault event and a (rate-limited) log line.
    pub fn report_rejects<T: Topic>(
        &mut self,
        reader: &mut Reader<T>,
        peer: Option<Role>,
    ) -> Result<(), ProcessError> {
        if let Some((n, reject)) = reader.take_new_rejects() {
            self.faults.publish(FaultEvent {
                kind: fault_kind::REJECT,
                code: reject.code() as u32,
                peer: peer.map(|r| r.code()).unwrap_or(0),
                value: reject.value(),
                ..Default::default()
            })?;
            let before = self.rejects_logged;
            self.rejects_logged += n;
            if before < 10 || before / REJECT_LOG_EVERY != self.rejects_logged / REJECT_LOG_EVERY {
                tracing::warn!(role = %self.role, channel = T::NAME, "rejected {n} message(s): {reject} (total {})", self.rejects_logged);
            }
        }
        Ok(())
    }

    /// Publish a fault event.
    pub fn fault(
        &mut self,
        kind: u32,
        code: u32,
        peer: Option<Role>,
        value: f64,
    ) -> Result<(), ProcessError> {
        self.faults.publish(FaultEvent {
            kind,
            code,
            peer: peer.map(|r| r.code()).unwrap_or(0),
            value,
            ..Default::default()
        })?;
        Ok(())
    }

    /// The files this process leaves in the run directory, as (relative path, contents):
    /// `stats/<role>.json`, and one `.hgrm` per histogram and `.hlog` per interval log under
    /// `hgrm/`. The real-time grants are filled into `stats` here.
    pub fn output_files(&self, stats: &mut ProcessStats) -> Vec<(String, Vec<u8>)> {
        if let Some(rt) = &self.rt {
            stats.policy = rt.grants.policy().to_string();
            stats.core = rt.grants.core;
            stats.grants = Some(rt.grants.clone());
        }
        let mut files = Vec::new();
        for (name, h) in &stats.histograms {
            files.push((
                format!("{HGRM_DIR}/{}_{name}.hgrm", self.role),
                h.to_hgrm().into_bytes(),
            ));
        }
        for (name, text) in &stats.interval_logs {
            files.push((
                format!("{HGRM_DIR}/{}_{name}.hlog", self.role),
                text.clone().into_bytes(),
            ));
        }
        let text = serde_json::to_string_pretty(&stats)
            .unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
        files.push((format!("{STATS_DIR}/{}.json", self.role), text.into_bytes()));
        files
    }

    /// Write `stats/<role>.json` and the `.hgrm` and `.hlog` files into the run directory.
    pub fn finish(&mut self, mut stats: ProcessStats) -> Result<(), ProcessError> {
        let _ = self.beat(process_state::STOPPING);
        let files = self.output_files(&mut stats);
        write_files(self.role, &self.args.out, &files)
    }

    /// Lockstep pacing: while a peer is absent, every tick takes `period_ns` of wall time, so
    /// that an outage, a restart and a rejoin happen at the rates they would in real time.
    /// Called once at the start of every lockstep tick; free when every peer is present.
    pub fn pace(&mut self, period_ns: u64) {
        if self.absent == 0 {
            self.pace_deadline_ns = 0;
            return;
        }
        let now = monotonic_ns();
        if self.pace_deadline_ns == 0 || self.pace_deadline_ns + period_ns < now {
            self.pace_deadline_ns = now;
        } else {
            crate::time::sleep_until(self.pace_deadline_ns, 0);
        }
        self.pace_deadline_ns += period_ns;
    }

    /// True while `peer`'s lockstep input is absent.
    pub fn is_absent(&self, peer: Role) -> bool {
        self.absent & (1 << peer.code()) != 0
    }

    fn set_absent(&mut self, peer: Role, absent: bool, tick: u64) -> Result<(), ProcessError> {
        if self.is_absent(peer) == absent {
            return Ok(());
        }
        self.absent ^= 1 << peer.code();
        let t = tick as f64 * self.scenario.plant.timing.period_us as f64 * 1e-6;
        if absent {
            tracing::warn!(role = %self.role, %peer, "no input from {peer} for tick {tick}: going on without it (lockstep paced at real time while it is absent)");
        } else {
            tracing::info!(role = %self.role, %peer, "input from {peer} again at tick {tick}");
        }
        self.fault(fault_kind::PEER_ABSENT, absent as u32, Some(peer), t)
    }

    /// In lockstep: wait for `peer`'s message stamped with `tick` on `link`. A present peer is
    /// waited for up to `lockstep.timeout_ms` (wall clock); after that it is absent, and an
    /// absent peer is waited for until the end of this tick's paced slot only. Rejected
    /// messages are counted by the reader and reported.
    pub fn await_tick<T: Topic>(
        &mut self,
        link: &mut Link<T>,
        tick: u64,
        peer: Role,
    ) -> Result<Arrival<T>, ProcessError> {
        let absent = self.is_absent(peer);
        let t0 = monotonic_ns();
        let deadline = if absent {
            self.pace_deadline_ns.max(t0)
        } else {
            t0 + self.scenario.lockstep.timeout_ms * 1_000_000
        };
        let mut backoff = Backoff::default();
        loop {
            if let Some(msg) = link.reader.next_valid()? {
                let found = msg.header().tick;
                self.set_absent(peer, false, tick)?;
                if found < tick {
                    return Ok(Arrival::Earlier(msg));
                }
                if found > tick {
                    return Ok(Arrival::Later(msg));
                }
                return Ok(match link.admit(msg) {
                    Some(m) => Arrival::Fresh(m),
                    None => Arrival::Unusable,
                });
            }
            if link.reader.last_rejected_tick() == Some(tick) {
                self.report_rejects(&mut link.reader, Some(peer))?;
                self.set_absent(peer, false, tick)?;
                return Ok(Arrival::Unusable);
            }
            if backoff.polls % 256 == 0 && self.stop_requested() {
                return Err(ProcessError::Stopped { role: self.role });
            }
            if monotonic_ns() > deadline {
                self.set_absent(peer, true, tick)?;
                return Ok(Arrival::Absent);
            }
            backoff.snooze();
        }
    }
}

/// Write (relative path, contents) pairs under `dir`; each file is written whole and renamed
/// into place, so a reader never sees half of one.
pub fn write_files(
    role: Role,
    dir: &std::path::Path,
    files: &[(String, Vec<u8>)],
) -> Result<(), ProcessError> {
    for (rel, data) in files {
        let path = dir.join(rel);
        let io = |e: std::io::Error| ProcessError::Io {
            role,
            path: path.display().to_string(),
            reason: e.to_string(),
        };
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(io)?;
        }
        let tmp = path.with_extension("tmp");
        std::fs::write(&tmp, data).map_err(io)?;
        std::fs::rename(&tmp, &path).map_err(io)?;
    }
    Ok(())
}

/// Type-erased epoch setter for the session's writers.
trait SetEpoch {
    fn set_epoch_dyn(&mut self, epoch_ns: u64);
}

impl<T: Topic> SetEpoch for Writer<T> {
    fn set_epoch_dyn(&mut self, epoch_ns: u64) {
        self.set_epoch(epoch_ns);
    }
}

/// Polling backoff for lockstep waits: spin briefly (the peer is usually microseconds away),
/// then yield the core (plant and fast loop may share one), then sleep so a dead peer costs
/// no CPU.
#[derive(Debug, Default)]
struct Backoff {
    polls: u64,
}

impl Backoff {
    fn snooze(&mut self) {
        self.polls += 1;
        if self.polls < 64 {
            for _ in 0..32 {
                core::hint::spin_loop();
            }
        } else if self.polls < 4096 {
            std::thread::yield_now();
        } else {
            std::thread::sleep(std::time::Duration::from_micros(50));
        }
    }
}
