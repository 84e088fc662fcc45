//! What every process shares: its scenario and channels to the launcher, the start barrier,
//! real-time set-up, heartbeats, fault events, loop statistics and the stop request.

use super::ProcessError;
use crate::channels::{Endpoint, Reader, ReaderDepth, Topic, Writer};
use crate::config::{ClockMode, LoopTiming, Scenario};
use crate::faults::link::{Link, LinkFaults};
use crate::loops::LoopMetrics;
use crate::rt::{self, RtGrants, RtRequest, RtSession};
use crate::tasks::{Catalog, Setup};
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
    /// The launcher's namespace of channels (`""`: the default; see
    /// [`crate::channels::channel_id`]).
    pub namespace: String,
}

static STOP: AtomicBool = AtomicBool::new(false);
static STOP_SIGNAL: std::sync::atomic::AtomicI32 = std::sync::atomic::AtomicI32::new(0);

extern "C" fn on_signal(sig: libc::c_int) {
    STOP_SIGNAL.store(sig, Ordering::SeqCst);
    STOP.store(true, Ordering::SeqCst);
}

/// SIGINT, SIGTERM and SIGHUP (a closed terminal) set a flag that every loop polls each
/// cycle: the loop ends its cycle, writes its statistics and exits.
pub fn install_signal_handlers() {
    for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
        unsafe {
            libc::signal(sig, on_signal as *const () as libc::sighandler_t);
        }
    }
}

/// True once SIGINT, SIGTERM or SIGHUP arrived.
pub fn stop_signalled() -> bool {
    STOP.load(Ordering::Relaxed)
}

/// The name of the signal that asked this process to stop (`SIGHUP`), if one did.
pub fn stop_signal_name() -> Option<&'static str> {
    match STOP_SIGNAL.load(Ordering::Relaxed) {
        libc::SIGINT => Some("SIGINT"),
        libc::SIGTERM => Some("SIGTERM"),
        libc::SIGHUP => Some("SIGHUP"),
        _ => None,
    }
}

/// Interval length (ns) and slot count of the interval logs of a run of `duration_s`.
pub fn interval_plan(duration_s: f64) -> (u64, usize) {
    let interval_s = (duration_s / 60.0).max(0.1);
    (
        ((interval_s * 1e9) as u64),
        ((duration_s / interval_s).ceil() as usize + 3).min(64),
    )
}

/// How long a process waits at the start barrier.
const START_TIMEOUT_NS: u64 = 60_000_000_000;
/// Log the first rejects of a channel, then one in this many.
const REJECT_LOG_EVERY: u64 = 1000;

/// The slow loop's time slice in lockstep. It shares its core with the logger, whose drains
/// last hundreds of µs; with the default slice (3 ms on two cores) a slow loop woken for its
/// state waited for a drain to end, and the fast loop (and so the plant) for its plan: the
/// state's age at the slow loop averaged about 100 µs, about 30 µs with this slice
/// (`scripts/bench --only lockstep_realtime_factor` → `last_run.slow_input_age_mean_us`).
const LOCKSTEP_SLOW_SLICE_NS: u64 = 100_000;

/// The parts every process shares: scenario, channels to the launcher, real-time setup,
/// heartbeats, fault events, loop statistics.
pub struct Session {
    /// This process's role.
    pub role: Role,
    /// Start arguments.
    pub args: ProcessArgs,
    /// The scenario.
    pub scenario: Scenario,
    /// The plug-ins the scenario's names resolve in (the binary's: its experiments').
    pub catalog: Catalog,
    /// Channel access.
    pub endpoint: Endpoint,
    /// Run epoch, absolute CLOCK_MONOTONIC ns (known after [`Session::wait_for_start`]).
    pub epoch_ns: u64,
    /// Plant tick of the cycle in progress: the simulated time that the session's own messages
    /// (heartbeats, loop statistics, fault events) carry, so the recording places them on the
    /// run's timeline. 0 until the first cycle.
    pub sim_tick: u64,
    heartbeat: Writer<Heartbeat>,
    faults: Writer<FaultEvent>,
    loop_stats: Writer<LoopStats>,
    lifecycle: Reader<Lifecycle>,
    rt: Option<RtSession>,
    stop_requested: bool,
    rejects_logged: u64,
}

impl Session {
    /// Load the scenario and open the channels to the launcher; the scenario's names resolve
    /// in `catalog`.
    pub fn open(role: Role, args: &ProcessArgs, catalog: Catalog) -> Result<Self, ProcessError> {
        let scenario = Scenario::load(&args.config)?;
        let endpoint = Endpoint::create_in(role, args.run_id, &args.namespace)?;
        let heartbeat = endpoint.writer::<Heartbeat>()?;
        let faults = endpoint.writer::<FaultEvent>()?;
        let loop_stats = endpoint.writer::<LoopStats>()?;
        let dims = Dims::new(scenario.robot.dof, scenario.robot.inputs());
        let lifecycle = endpoint.reader::<Lifecycle>(ReaderDepth::Log, dims)?;
        Ok(Session {
            role,
            args: args.clone(),
            scenario,
            catalog,
            endpoint,
            epoch_ns: 0,
            sim_tick: 0,
            heartbeat,
            faults,
            loop_stats,
            lifecycle,
            rt: None,
            stop_requested: false,
            rejects_logged: 0,
        })
    }

    /// Interval length and count for the loops' interval logs: 100 ms intervals (longer for
    /// runs beyond 6 s, so at most 60 intervals are kept), and a little slack: at most 64
    /// slots of 86 KB per series, two series per loop.
    pub fn interval_plan(&self) -> (u64, usize) {
        interval_plan(self.scenario.scenario.duration_s)
    }

    /// What the role's task is built from: the scenario, the catalog and the plans (read from
    /// the run directory, where the launcher planned them).
    pub fn setup(&self) -> Result<Setup<'_>, ProcessError> {
        Ok(Setup::new(&self.scenario, &self.catalog)?)
    }

    /// What the run's records are named by beyond their types: its law's signals.
    pub fn record_names(&self) -> Result<crate::recording::RecordNames, ProcessError> {
        let law = self.catalog.law(&self.scenario.fast.law)?;
        Ok(crate::recording::RecordNames::new(law.signals, self.dims()))
    }

    /// The run's coordinates and inputs.
    pub fn dims(&self) -> Dims {
        Dims::new(self.scenario.robot.dof, self.scenario.robot.inputs())
    }

    /// A writer (its publish times count from the run epoch once it is known).
    pub fn writer<T: Topic>(&self) -> Result<Writer<T>, ProcessError> {
        let mut w = self.endpoint.writer::<T>()?;
        w.set_epoch(self.epoch_ns);
        Ok(w)
    }

    /// A validating reader.
    pub fn reader<T: Topic>(&self, depth: ReaderDepth) -> Result<Reader<T>, ProcessError> {
        Ok(self.endpoint.reader::<T>(depth, self.dims())?)
    }

    /// A control mailbox behind the plan's link faults for its channel.
    pub fn link<T: Topic>(&self) -> Result<Link<T>, ProcessError> {
        Ok(Link::new(
            self.reader(ReaderDepth::Control)?,
            LinkFaults::for_channel(&self.scenario, T::NAME),
        ))
    }

    /// Apply the loop's real-time requests. Lockstep asks only for the loop's core (when
    /// `lockstep.pin`) and, for the slow loop, a short time slice: simulated time needs no
    /// priority, and the placement lets a wait hand its core to the peer. Refusals are logged
    /// loudly, never fatal.
    pub fn apply_realtime(&mut self, timing: &LoopTiming) {
        let req = match self.args.clock {
            ClockMode::Lockstep => RtRequest {
                core: timing.core.filter(|_| self.scenario.lockstep.pin),
                // the short sleeps of a lockstep wait end on time
                timer_slack_ns: Some(self.scenario.realtime.timer_slack_ns),
                time_slice_ns: (self.role == Role::Slow).then_some(LOCKSTEP_SLOW_SLICE_NS),
                ..RtRequest::default()
            },
            ClockMode::Realtime => {
                let rt = &self.scenario.realtime;
                RtRequest {
                    fifo_priority: if rt.sched_fifo { timing.priority } else { None },
                    mlockall: rt.mlockall,
                    core: timing.core,
                    cpu_dma_latency: rt.cpu_dma_latency,
                    timer_slack_ns: Some(rt.timer_slack_ns),
                    time_slice_ns: None,
                }
            }
        };
        let session = rt::apply(&req);
        for refusal in session.grants.refusals() {
            tracing::warn!(role = %self.role, "REAL-TIME REQUEST REFUSED: {refusal}; timing figures of this run are not representative");
        }
        self.rt = Some(session);
    }

    /// Whether this process and `peer` were placed on one core and this process's pinning was
    /// granted: a wait for that peer must give up the core at once (spinning holds off the
    /// very process it waits for).
    pub fn shares_core_with(&self, peer: Role) -> bool {
        let pinned = self
            .grants()
            .is_some_and(|g| matches!(g.pinned, crate::stats::Grant::Granted));
        let (mine, theirs) = (
            self.scenario.core_of(self.role),
            self.scenario.core_of(peer),
        );
        pinned && mine.is_some() && mine == theirs
    }

    /// What the real-time requests got, once applied.
    pub fn grants(&self) -> Option<&RtGrants> {
        self.rt.as_ref().map(|r| &r.grants)
    }

    fn set_epoch(&mut self, epoch: u64) {
        self.epoch_ns = epoch;
        self.heartbeat.set_epoch(epoch);
        self.faults.set_epoch(epoch);
        self.loop_stats.set_epoch(epoch);
    }

    /// Announce readiness and wait for the launcher's start command; returns the run epoch. A
    /// restarted process joins at once with the epoch it was given.
    pub fn wait_for_start(&mut self) -> Result<u64, ProcessError> {
        self.wait_for_start_while(|_| Ok(true))
    }

    /// [`Session::wait_for_start`], calling `idle` about every millisecond while it waits, up to
    /// the epoch; READY is announced only while `idle` says the process is ready.
    pub fn wait_for_start_while(
        &mut self,
        mut idle: impl FnMut(&mut Session) -> Result<bool, ProcessError>,
    ) -> Result<u64, ProcessError> {
        if let Some(epoch) = self.args.join_epoch_ns {
            self.set_epoch(epoch);
            // On the wall clock the run's simulated time is the time since the epoch; in
            // lockstep it is known at the first tick, and the recording keeps each channel's
            // times in order meanwhile.
            if self.args.clock == ClockMode::Realtime {
                self.sim_tick =
                    monotonic_ns().saturating_sub(epoch) / self.scenario.plant.timing.period_ns();
            }
            self.beat(process_state::RUNNING)?;
            tracing::info!(role = %self.role, "restarted: joining the run");
            return Ok(epoch);
        }
        let t0 = monotonic_ns();
        let mut last_beat = 0;
        let mut ready = idle(self)?;
        loop {
            if stop_signalled() {
                return Err(ProcessError::Stopped { role: self.role });
            }
            let now = monotonic_ns();
            if ready && now - last_beat > 10_000_000 {
                self.beat(process_state::READY)?;
                last_beat = now;
            }
            while let Some(cmd) = self.lifecycle.next_valid()? {
                match cmd.command {
                    lifecycle_command::START => {
                        let epoch = cmd.epoch_ns;
                        drop(cmd);
                        self.set_epoch(epoch);
                        self.beat(process_state::RUNNING)?;
                        // Both clocks start at the epoch, so every publish time is after it.
                        // Until then the idle work goes on: the bridge carries this very
                        // start to the other host, which must have it before the epoch.
                        while monotonic_ns() + 1_000_000 < epoch {
                            idle(self)?;
                            std::thread::sleep(std::time::Duration::from_millis(1));
                        }
                        crate::time::sleep_until(epoch, 0);
                        return Ok(epoch);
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
            ready = idle(self)?;
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
    }

    /// A header stamped with the cycle's simulated time ([`Session::sim_tick`]).
    fn stamped(&self) -> Header {
        Header {
            tick: self.sim_tick,
            sample_time_ns: self.sim_tick * self.scenario.plant.timing.period_ns(),
            ..Default::default()
        }
    }

    /// Publish a heartbeat with `state`.
    pub fn beat(&mut self, state: u32) -> Result<(), ProcessError> {
        let header = self.stamped();
        self.heartbeat.publish(Heartbeat {
            header,
            pid: std::process::id(),
            state,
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
        let header = self.stamped();
        self.loop_stats.publish(LoopStats {
            header,
            cycles: m.cycles,
            deadline_misses: m.deadline_misses,
            overruns: m.overruns,
            rejects,
            wakeup_ns: p3(&m.wakeup),
            compute_ns: p3(&m.compute),
            response_ns: p3(&m.response),
        })?;
        self.beat(process_state::RUNNING)
    }

    /// Turn the new rejects of a channel (from its reader or link) into a fault event and a
    /// (rate-limited) log line.
    pub fn report_rejects(
        &mut self,
        channel: &str,
        new: Option<(u64, Reject)>,
        peer: Option<Role>,
    ) -> Result<(), ProcessError> {
        if let Some((n, reject)) = new {
            self.fault(
                fault_kind::REJECT,
                reject.code() as u32,
                peer,
                reject.value(),
            )?;
            let before = self.rejects_logged;
            self.rejects_logged += n;
            if before < 10 || before / REJECT_LOG_EVERY != self.rejects_logged / REJECT_LOG_EVERY {
                tracing::warn!(role = %self.role, channel, "rejected {n} message(s): {reject} (total {})", self.rejects_logged);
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
        let header = self.stamped();
        self.faults.publish(FaultEvent {
            header,
            kind,
            code,
            peer: peer.map(|r| r.code()).unwrap_or(0),
            value,
            ..Default::default()
        })?;
        Ok(())
    }
}
