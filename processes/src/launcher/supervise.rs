//! While the run is under way: the fault plan carried out at its simulated times (kill,
//! restart, pause, a busy core), every process watched, the stop said once the control
//! processes have ended, and a bound on the whole.

use super::files::{runs_until_stop, write_pids, write_record};
use super::procs::{last_error, spawn, Proc};
use super::{die_with_launcher, say, LaunchError, RunRequest};
use crate::fault_driver::{schedule, Action, Scheduled};
use cadence::channels::{self, Endpoint, ReaderDepth};
use cadence::config::{ClockMode, Scenario};
use cadence::layout;
use cadence::process::stop_signalled;
use cadence::report::{AppliedFault, ProcessExit, RunRecord};
use cadence::time::monotonic_ns;
use cadence::wire::{lifecycle_command, Dims, JointState, Lifecycle, Role};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// What supervision needs beyond the processes: where to restart them from, and what it did.
pub(super) struct Supervision<'a> {
    req: &'a RunRequest,
    dir: &'a Path,
    run_id: u64,
    channel_id: u64,
    clock: ClockMode,
    guard_pid: u32,
    epoch: u64,
    endpoint: &'a Endpoint,
    /// Exits of processes that were restarted.
    past_exits: Vec<ProcessExit>,
    /// Fault actions carried out.
    applied: Vec<AppliedFault>,
    /// Busy processes of cpu_load faults, by core.
    burners: Vec<(usize, Child)>,
    /// Wall-clock seconds from the start until the control processes had ended.
    control_wall_s: Option<f64>,
}

impl Supervision<'_> {
    fn act(&mut self, a: &Scheduled, procs: &mut [Proc], sim_ns: u64) -> Result<(), LaunchError> {
        let mut pid = 0;
        match a.action {
            Action::Kill(role) | Action::Stop(role) | Action::Cont(role) => {
                if let Some(p) = procs.iter_mut().find(|p| p.role == role) {
                    pid = p.pid();
                    let sig = match a.action {
                        Action::Kill(_) => {
                            p.planned_exit = true;
                            libc::SIGKILL
                        }
                        Action::Stop(_) => libc::SIGSTOP,
                        _ => libc::SIGCONT,
                    };
                    p.signal(sig);
                }
            }
            Action::Restart(role) => {
                if let Some(p) = procs.iter_mut().find(|p| p.role == role) {
                    let _ = p.child.wait();
                    p.poll();
                    // The dead process's ports block nothing, but clean them so the service
                    // lists only live nodes.
                    let cleaned = self.endpoint.cleanup_dead_nodes();
                    let child = spawn(
                        role,
                        self.req,
                        self.dir,
                        self.run_id,
                        self.clock,
                        Some(self.epoch),
                    )?;
                    if let Some(e) = p.exit.take() {
                        self.past_exits.push(e);
                    }
                    p.child = child;
                    p.planned_exit = false;
                    pid = p.pid();
                    say!("cadence: fault plan: restarted {role} as pid {pid} ({cleaned} dead node(s) cleaned)");
                }
            }
            Action::LoadOn(core) => {
                let bin = self.req.bin_dir.join("cadence");
                let mut cmd = Command::new(&bin);
                cmd.arg("burn")
                    .arg("--core")
                    .arg(core.to_string())
                    .stdin(Stdio::null())
                    .stdout(Stdio::null())
                    .stderr(Stdio::null());
                die_with_launcher(&mut cmd, libc::SIGKILL);
                let child = cmd.spawn().map_err(|e| LaunchError::Spawn {
                    role: Role::Launcher,
                    path: bin.display().to_string(),
                    reason: e.to_string(),
                })?;
                pid = child.id();
                self.burners.push((core, child));
            }
            Action::LoadOff(core) => {
                if let Some(i) = self.burners.iter().position(|(c, _)| *c == core) {
                    let (_, mut b) = self.burners.swap_remove(i);
                    pid = b.id();
                    let _ = b.kill();
                    let _ = b.wait();
                }
            }
        }
        say!(
            "cadence: fault plan: {} {} at {:.3} s (planned {:.3} s)",
            a.action.name(),
            match a.action {
                Action::Kill(r) | Action::Restart(r) | Action::Stop(r) | Action::Cont(r) =>
                    r.name().to_string(),
                Action::LoadOn(c) | Action::LoadOff(c) => format!("core{c}"),
            },
            sim_ns as f64 * 1e-9,
            a.at_ns as f64 * 1e-9
        );
        self.applied.push(AppliedFault {
            index: a.index,
            action: a.action.name().into(),
            planned_s: a.at_ns as f64 * 1e-9,
            sim_s: sim_ns as f64 * 1e-9,
            pid,
            wall_ns: cadence::time::wall_clock_ns(),
        });
        write_pids(
            self.dir,
            self.run_id,
            self.channel_id,
            self.clock,
            self.guard_pid,
            procs,
            &self.burners,
        )
        .map_err(|reason| LaunchError::Io {
            path: self.dir.join(layout::PIDS_FILE).display().to_string(),
            reason,
        })
    }
}

/// A failed process (not one the fault plan killed) as a problem of the run.
fn failures(ctx: &Supervision<'_>, procs: &mut [Proc], problems: &mut Vec<String>) {
    for p in procs.iter_mut() {
        let planned = p.planned_exit;
        if let Some(e) = p.poll() {
            if !e.success() && !planned {
                problems.push(format!(
                    "{} (pid {}) {}{}; stopping the others",
                    e.role,
                    e.pid,
                    e.describe(),
                    last_error(ctx.dir, e.role)
                ));
            }
        }
    }
}

/// Once the control processes have ended: what is known goes to run.json before the logger
/// stops (so the logger attaches it to the recording), then the stop is said. Returns whether
/// it was said.
fn end_of_control(
    ctx: &mut Supervision<'_>,
    procs: &mut [Proc],
    lifecycle: &mut channels::Writer<Lifecycle>,
    problems: &mut Vec<String>,
) -> Result<bool, LaunchError> {
    let plant_done = procs
        .iter_mut()
        .find(|p| p.role == Role::Plant)
        .is_none_or(|p| p.poll().is_some());
    let control_done = procs
        .iter_mut()
        .filter(|p| !runs_until_stop(p.role))
        .all(|p| p.poll().is_some());
    // Once the plant has ended, actions still planned (a restart after the end) are moot.
    if plant_done && !control_done {
        // A controller restarted near the end may still be waiting for states.
        for p in procs.iter_mut().filter(|p| !runs_until_stop(p.role)) {
            if p.poll().is_none() {
                p.signal(libc::SIGCONT);
            }
        }
    }
    if !control_done {
        return Ok(false);
    }
    let wall_s = monotonic_ns().saturating_sub(ctx.epoch) as f64 * 1e-9;
    ctx.control_wall_s = Some(wall_s);
    let mut exits = ctx.past_exits.clone();
    exits.extend(procs.iter_mut().filter_map(|p| p.poll().cloned()));
    let record = RunRecord {
        run_id: ctx.run_id,
        clock: ctx.clock,
        wall_s,
        exits,
        complete: problems.is_empty(),
        problems: problems.clone(),
        applied_faults: ctx.applied.clone(),
        remote_roles: ctx.req.split.remote(),
    };
    if let Err(e) = write_record(ctx.dir, &record) {
        problems.push(e);
    }
    lifecycle.publish(Lifecycle {
        command: lifecycle_command::STOP,
        ..Default::default()
    })?;
    Ok(true)
}

/// The simulated time the fault plan runs on: the plant's newest state, or without the plant
/// here (its states come through the bridge, and stop with it when the link fails) the wall
/// clock since the epoch of a realtime run.
struct PlanClock {
    states: Option<channels::Reader<JointState>>,
    wall_driven: bool,
    epoch: u64,
    sim_ns: u64,
}

impl PlanClock {
    fn now(&mut self) -> u64 {
        if let Some(r) = self.states.as_mut() {
            if let Ok(Some(st)) = r.drain_latest() {
                self.sim_ns = self.sim_ns.max(st.header.sample_time_ns);
            }
        }
        if self.wall_driven {
            self.sim_ns = self.sim_ns.max(monotonic_ns().saturating_sub(self.epoch));
        }
        self.sim_ns
    }
}

/// How long the logger and the live view have to stop after the stop is said.
const STOP_GRACE_NS: u64 = 10_000_000_000;

/// Watch the run to its end: carry out the fault plan at its simulated times, fail the run on
/// a process that failed, say the stop when the control processes have ended, and bound it
/// all (realtime runs by their duration; lockstep runs by their per-tick timeouts, this the
/// backstop).
pub(super) fn supervise(
    ctx: &mut Supervision<'_>,
    procs: &mut [Proc],
    lifecycle: &mut channels::Writer<Lifecycle>,
    scenario: &Scenario,
    problems: &mut Vec<String>,
    interrupted: &mut bool,
) -> Result<(), LaunchError> {
    let t0 = monotonic_ns();
    let limit_ns = match ctx.clock {
        ClockMode::Realtime => ((scenario.scenario.duration_s + 30.0) * 1e9) as u64,
        ClockMode::Lockstep => ((scenario.scenario.duration_s * 60.0 + 120.0) * 1e9) as u64,
    };
    let plan = schedule(scenario);
    let mut next = 0;
    let mut clock = PlanClock {
        states: match plan.is_empty() {
            true => None,
            false => Some(ctx.endpoint.reader::<JointState>(
                ReaderDepth::Control,
                Dims::new(scenario.robot.dof, scenario.robot.inputs()),
            )?),
        },
        wall_driven: ctx.req.split.follower() && ctx.clock == ClockMode::Realtime,
        epoch: ctx.epoch,
        sim_ns: 0,
    };
    let mut stop_sent_at = None;
    loop {
        if stop_signalled() {
            *interrupted = true;
            return Ok(());
        }
        let sim_ns = clock.now();
        while next < plan.len() && plan[next].at_ns <= sim_ns {
            ctx.act(&plan[next], procs, sim_ns)?;
            next += 1;
        }
        failures(ctx, procs, problems);
        if !problems.is_empty() {
            return Ok(());
        }
        if stop_sent_at.is_none() && end_of_control(ctx, procs, lifecycle, problems)? {
            stop_sent_at = Some(monotonic_ns());
        }
        if procs.iter_mut().all(|p| p.poll().is_some()) {
            return Ok(());
        }
        if stop_sent_at.is_some_and(|at| monotonic_ns() - at > STOP_GRACE_NS) {
            problems
                .push("logger or live view did not stop within 10 s of the stop command".into());
            return Ok(());
        }
        if monotonic_ns() - t0 > limit_ns {
            problems.push(format!(
                "run exceeded its time bound of {} s",
                limit_ns / 1_000_000_000
            ));
            return Ok(());
        }
        // Close to a planned action, poll finely so it lands near its simulated time.
        let near = next < plan.len() && plan[next].at_ns < sim_ns + 100_000_000;
        std::thread::sleep(match near {
            true => Duration::from_micros(50),
            false => Duration::from_millis(2),
        });
    }
}

impl super::start::Run<'_> {
    /// Supervise the run from its epoch to its end. Whatever goes wrong while it is under way
    /// (a binary gone at a restart, a channel that fails) is a problem of the run: every
    /// process is stopped and the report written.
    pub fn supervise(&mut self) {
        let (Some(epoch), Some(c)) = (self.epoch, self.channels.as_mut()) else {
            return;
        };
        if !self.problems.is_empty() {
            return;
        }
        let mut ctx = Supervision {
            req: self.req,
            dir: &self.dir,
            run_id: self.run_id,
            channel_id: self.channel_id,
            clock: self.clock,
            guard_pid: self.guard.pid(),
            epoch,
            endpoint: &c.endpoint,
            past_exits: Vec::new(),
            applied: Vec::new(),
            burners: Vec::new(),
            control_wall_s: None,
        };
        if let Err(e) = supervise(
            &mut ctx,
            &mut self.procs,
            &mut c.lifecycle,
            &self.scenario,
            &mut self.problems,
            &mut self.interrupted,
        ) {
            self.problems
                .push(format!("launcher: {e}; stopping the run"));
        }
        for (_, mut b) in ctx.burners.drain(..) {
            let _ = b.kill();
            let _ = b.wait();
        }
        self.past_exits = ctx.past_exits;
        self.applied = ctx.applied;
        self.control_wall_s = ctx.control_wall_s;
    }
}
