//! The third step: the guard first, then every process of this side, held at the start
//! barrier until each says READY (and, across hosts, the other side's too), then the epoch
//! said to all of them (until the other side's processes say RUNNING).

use super::files::write_pids;
use super::prepare::Prepared;
use super::procs::{last_error, spawn, Proc};
use super::{say, LaunchError, RunRequest};
use crate::guard::Guard;
use cadence::channels::{self, Endpoint, Reader, ReaderDepth, Writer};
use cadence::config::{ClockMode, Scenario};
use cadence::process::stop_signalled;
use cadence::report::{AppliedFault, ProcessExit};
use cadence::time::monotonic_ns;
use cadence::wire::{lifecycle_command, process_state, Dims, Heartbeat, Lifecycle, Role};
use std::collections::BTreeSet;
use std::path::PathBuf;
use std::time::Duration;

/// How long the barrier waits for every process to say READY.
const BARRIER_TIMEOUT_NS: u64 = 30_000_000_000;
/// How far ahead of the barrier's end the epoch lies, so every process is asleep waiting.
const EPOCH_LEAD_NS: u64 = 50_000_000;
/// How long the other side's processes have to start after the start, and how often it is
/// said again until they do.
const REMOTE_START_NS: u64 = 10_000_000_000;
const REMOTE_START_EVERY_NS: u64 = 10_000_000;

/// The launcher's channels to its processes (dropped before the run's memory is cleaned).
pub(super) struct Channels {
    pub endpoint: Endpoint,
    pub lifecycle: Writer<Lifecycle>,
    pub heartbeats: Reader<Heartbeat>,
    /// A follower's start comes from the other side, through its bridge.
    pub starts: Option<Reader<Lifecycle>>,
}

/// A run under way: what every later step reads and what it found.
pub(super) struct Run<'a> {
    pub req: &'a RunRequest,
    pub scenario: Scenario,
    pub clock: ClockMode,
    pub dir: PathBuf,
    pub run_id: u64,
    pub channel_id: u64,
    pub guard: Guard,
    pub channels: Option<Channels>,
    /// The run's processes another launcher starts.
    pub remote: Vec<Role>,
    pub procs: Vec<Proc>,
    /// What went wrong, each naming who.
    pub problems: Vec<String>,
    /// A signal asked the run to stop.
    pub interrupted: bool,
    /// The epoch (or, before it, the barrier's end), CLOCK_MONOTONIC ns.
    pub started_ns: u64,
    /// The epoch once said.
    pub epoch: Option<u64>,
    /// Exits of processes that were restarted.
    pub past_exits: Vec<ProcessExit>,
    /// Fault actions carried out.
    pub applied: Vec<AppliedFault>,
    /// Wall-clock seconds from the start until the control processes had ended.
    pub control_wall_s: Option<f64>,
}

impl<'a> Run<'a> {
    /// Start the guard (it outlives a killed launcher, stops the run's processes and removes
    /// its shared memory) and open the launcher's channels.
    pub fn open(req: &'a RunRequest, p: Prepared) -> Result<Run<'a>, LaunchError> {
        let guard =
            Guard::start(&req.bin_dir, &p.dir, p.run_id).map_err(|e| LaunchError::Spawn {
                role: Role::Launcher,
                path: format!("{} guard", req.bin_dir.join("cadence").display()),
                reason: e.to_string(),
            })?;
        let split = &req.split;
        let endpoint = Endpoint::create_in(Role::Launcher, p.run_id, &split.namespace)?;
        // iceoryx2 made the run's management segment open to every user; close it before any
        // other process of the run opens it.
        channels::seal_run_files(p.channel_id);
        let lifecycle = endpoint.writer::<Lifecycle>()?;
        let dims = Dims::new(p.scenario.robot.dof, p.scenario.robot.inputs());
        let heartbeats = endpoint.reader::<Heartbeat>(ReaderDepth::Log, dims)?;
        let starts = match split.follower() {
            true => Some(endpoint.reader::<Lifecycle>(ReaderDepth::Log, dims)?),
            false => None,
        };
        Ok(Run {
            req,
            scenario: p.scenario,
            clock: p.clock,
            dir: p.dir,
            run_id: p.run_id,
            channel_id: p.channel_id,
            guard,
            channels: Some(Channels {
                endpoint,
                lifecycle,
                heartbeats,
                starts,
            }),
            remote: split.remote(),
            procs: Vec::new(),
            problems: Vec::new(),
            interrupted: false,
            started_ns: monotonic_ns(),
            epoch: None,
            past_exits: Vec::new(),
            applied: Vec::new(),
            control_wall_s: None,
        })
    }

    /// Start every process of this side; a failed start is a problem of the run (the ones
    /// started are stopped in order and the report written), not a bad configuration.
    pub fn spawn_all(&mut self) {
        let s = &self.scenario;
        let split = &self.req.split;
        let optional = Role::OPTIONAL.into_iter().filter(|r| match r {
            Role::Live => s.live.enabled(),
            Role::Bridge => s.bridge.enabled(),
            _ => false,
        });
        for role in Role::PROCESSES
            .into_iter()
            .chain(optional)
            .filter(|r| split.local(*r))
        {
            match spawn(role, self.req, &self.dir, self.run_id, self.clock, None) {
                Ok(child) => self.procs.push(Proc {
                    role,
                    child,
                    exit: None,
                    planned_exit: false,
                }),
                Err(e) => {
                    self.problems.push(format!("launcher: {e}"));
                    break;
                }
            }
        }
        // What a supervisor (or a test) needs to clean up after us even if we die: every pid
        // and the run id that names the shared memory.
        let pids = write_pids(
            &self.dir,
            self.run_id,
            self.channel_id,
            self.clock,
            self.guard.pid(),
            &self.procs,
            &[],
        );
        if let Err(e) = pids {
            self.problems.push(e);
        }
        say!(
            "cadence: run {:016x} '{}' ({}, {} s) in {}: {}",
            self.run_id,
            s.scenario.name,
            self.clock.name(),
            s.scenario.duration_s,
            self.dir.display(),
            self.procs
                .iter()
                .map(|p| format!("{} pid {}", p.role, p.pid()))
                .collect::<Vec<_>>()
                .join(", ")
        );
        if s.live.enabled() {
            say!(
                "cadence: live view: open ws://{}:{} in Foxglove (layout: config/foxglove-layout.json)",
                s.live.bind,
                s.live.port
            );
        }
    }

    /// The start barrier: every process READY (a heartbeat from its pid) and, across hosts,
    /// the other side's processes and bridge (their heartbeats come through it); a follower
    /// waits for the other side's start instead. The epoch, or `None` when the run cannot
    /// start (a problem, a signal).
    pub fn barrier(&mut self) -> Option<u64> {
        let follower = self.req.split.follower();
        let t0 = monotonic_ns();
        // (role, on the other side): both sides have a bridge.
        let mut ready: BTreeSet<(Role, bool)> = BTreeSet::new();
        let mut follower_epoch = None;
        // The other side's bridge too: it says READY once it subscribes to what this side
        // sends.
        let remote_ready: Vec<Role> = match self.remote.is_empty() {
            true => Vec::new(),
            false => self.remote.iter().copied().chain([Role::Bridge]).collect(),
        };
        let expected = self.procs.len() + remote_ready.len();
        let done = |ready: &BTreeSet<(Role, bool)>, epoch: Option<u64>| match follower {
            true => epoch.is_some(),
            false => ready.len() >= expected,
        };
        while !done(&ready, follower_epoch) && self.problems.is_empty() && !self.interrupted {
            self.read_ready(&remote_ready, &mut ready, &mut follower_epoch);
            for p in self.procs.iter_mut() {
                if let Some(e) = p.poll() {
                    self.problems.push(format!(
                        "{} (pid {}) {} before the start{}",
                        e.role,
                        e.pid,
                        e.describe(),
                        last_error(&self.dir, e.role)
                    ));
                }
            }
            self.interrupted |= stop_signalled();
            if monotonic_ns() - t0 > BARRIER_TIMEOUT_NS {
                let missing: Vec<String> = match follower {
                    true => vec!["the other side's start".to_string()],
                    false => self
                        .procs
                        .iter()
                        .map(|p| (p.role, false))
                        .chain(remote_ready.iter().map(|r| (*r, true)))
                        .filter(|k| !ready.contains(k))
                        .map(|(r, theirs)| match theirs {
                            true => format!("{r} (the other side's)"),
                            false => r.name().to_string(),
                        })
                        .collect(),
                };
                self.problems
                    .push(format!("not ready within 30 s: {}", missing.join(", ")));
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        self.started_ns = monotonic_ns();
        if !self.problems.is_empty() || self.interrupted {
            return None;
        }
        // The epoch lies a little ahead so every process is asleep waiting for it. A
        // follower's processes have the other side's start already.
        Some(follower_epoch.unwrap_or_else(|| monotonic_ns() + EPOCH_LEAD_NS))
    }

    /// The barrier's messages since the last look: READY heartbeats of ours (by pid) and of
    /// the other side's, and a follower's start.
    fn read_ready(
        &mut self,
        remote_ready: &[Role],
        ready: &mut BTreeSet<(Role, bool)>,
        follower_epoch: &mut Option<u64>,
    ) {
        let Some(c) = self.channels.as_mut() else {
            return;
        };
        while let Ok(Some(hb)) = c.heartbeats.next_valid() {
            if let Some(role) = Role::from_code(hb.header.source) {
                let ours = self
                    .procs
                    .iter()
                    .any(|p| p.role == role && p.pid() == hb.pid);
                let theirs =
                    !self.procs.iter().any(|p| p.pid() == hb.pid) && remote_ready.contains(&role);
                if (ours || theirs) && hb.state >= process_state::READY {
                    ready.insert((role, theirs));
                }
            }
        }
        if let Some(r) = c.starts.as_mut() {
            while let Ok(Some(cmd)) = r.next_valid() {
                if cmd.command == lifecycle_command::START {
                    *follower_epoch = Some(cmd.epoch_ns);
                }
            }
        }
    }

    /// Say the start with `epoch` (the side with the plant), and again every 10 ms until the
    /// other side's processes run: a process takes the first start it reads, and they all
    /// carry the one epoch.
    pub fn start(&mut self, epoch: u64) {
        self.started_ns = epoch;
        self.epoch = Some(epoch);
        let follower = self.req.split.follower();
        let Some(c) = self.channels.as_mut() else {
            return;
        };
        c.lifecycle.set_epoch(epoch);
        if follower {
            return;
        }
        let epoch_wall_ns = cadence::time::wall_clock_of(epoch);
        // The start, as said now: its lead is the epoch less the time of saying it.
        let start = || Lifecycle {
            command: lifecycle_command::START,
            epoch_ns: epoch,
            epoch_wall_ns,
            lead_ns: epoch as i64 - monotonic_ns() as i64,
            ..Default::default()
        };
        if let Err(e) = c.lifecycle.publish(start()) {
            self.problems
                .push(format!("launcher: cannot start the run: {e}"));
        }
        if self.remote.is_empty() || !self.problems.is_empty() {
            return;
        }
        let mut running: BTreeSet<Role> = BTreeSet::new();
        let t_start = monotonic_ns();
        let mut last_said = t_start;
        while running.len() < self.remote.len() && self.problems.is_empty() {
            while let Ok(Some(hb)) = c.heartbeats.next_valid() {
                let role = Role::from_code(hb.header.source);
                let theirs = !self.procs.iter().any(|p| p.pid() == hb.pid);
                if let Some(r) = role.filter(|r| theirs && self.remote.contains(r)) {
                    if hb.state >= process_state::RUNNING {
                        running.insert(r);
                    }
                }
            }
            let now = monotonic_ns();
            if now - t_start > REMOTE_START_NS {
                self.problems.push(format!(
                    "the other side's {} did not start within 10 s of the start",
                    self.remote
                        .iter()
                        .filter(|r| !running.contains(r))
                        .map(|r| r.name())
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            } else if now - last_said > REMOTE_START_EVERY_NS && running.len() < self.remote.len() {
                last_said = now;
                if let Err(e) = c.lifecycle.publish(start()) {
                    self.problems
                        .push(format!("launcher: cannot start the run: {e}"));
                }
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }
}
