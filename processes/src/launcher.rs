//! The launcher: validates a scenario, starts the four processes, holds the start barrier,
//! supervises them, stops all of them by PID when one fails or on Ctrl-C/SIGTERM, cleans the
//! run's shared memory, and writes the report.

use crate::fault_driver::{schedule, Action, Scheduled};
use crate::guard::Guard;
use cadence::channels::{self, Endpoint, ReaderDepth};
use cadence::config::{ClockMode, Scenario, SlowRelease};
use cadence::layout;
use cadence::process::{install_signal_handlers, stop_signalled};
use cadence::report::{AppliedFault, ProcessExit, Report, RunRecord};
use cadence::tasks::{Plans, Setup};
use cadence::time::monotonic_ns;
use cadence::wire::{
    lifecycle_command, process_state, Dims, Heartbeat, JointState, Lifecycle, Role,
};
use std::collections::BTreeSet;
use std::os::unix::fs::OpenOptionsExt as _;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// What `cadence run` was asked to do.
#[derive(Debug, Clone)]
pub struct RunRequest {
    /// Scenario file.
    pub config: PathBuf,
    /// Clock override.
    pub clock: Option<ClockMode>,
    /// Duration override, s.
    pub duration_s: Option<f64>,
    /// Run directory (created).
    pub out: PathBuf,
    /// Directory holding the process binaries.
    pub bin_dir: PathBuf,
    /// Config overrides `dotted.key=value`.
    pub overrides: Vec<String>,
    /// Faults added to the scenario's plan, `kind=...,target=...,at_s=...`.
    pub faults: Vec<String>,
    /// Clear a run directory that holds files (otherwise such a directory is refused).
    pub force: bool,
    /// The part of a split run this launcher starts (default: the whole run).
    pub split: Split,
}

/// The part of a run one launcher starts: a subset of the roles (`--roles`) and a namespace of
/// channels (`--namespace`), so one run can span two hosts through their bridges, or two
/// launchers on one machine that see each other only through Zenoh.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Split {
    /// The roles started here; `None`: every role the scenario has.
    pub roles: Option<Vec<Role>>,
    /// Channels' namespace (`""`: the default).
    pub namespace: String,
}

impl Split {
    /// Parse `--roles plant,fast,logger,bridge`.
    pub fn parse_roles(text: &str) -> Result<Vec<Role>, String> {
        let mut roles = Vec::new();
        for name in text.split(',').map(str::trim) {
            let role = Role::from_name(name)
                .filter(|r| *r != Role::Launcher)
                .ok_or_else(|| {
                    format!(
                        "'{name}' is not a role; the roles: plant, fast, slow, logger, bridge, live"
                    )
                })?;
            if roles.contains(&role) {
                return Err(format!("'{name}' is named twice"));
            }
            roles.push(role);
        }
        Ok(roles)
    }

    /// Whether `role` runs under this launcher.
    pub fn local(&self, role: Role) -> bool {
        self.roles.as_ref().is_none_or(|r| r.contains(&role))
    }

    /// The run's processes that run under another launcher.
    pub fn remote(&self) -> Vec<Role> {
        Role::PROCESSES
            .into_iter()
            .filter(|r| !self.local(*r))
            .collect()
    }

    /// A launcher without the plant follows: it learns the run id from the other side and its
    /// processes start on the other side's start command.
    pub fn follower(&self) -> bool {
        !self.local(Role::Plant)
    }

    /// The rules of a split: checked before anything starts.
    pub fn check(&self, s: &Scenario) -> Result<(), LaunchError> {
        let bad = |why: String| LaunchError::Override {
            flag: "roles",
            value: self
                .roles
                .as_ref()
                .map(|r| r.iter().map(|r| r.name()).collect::<Vec<_>>().join(","))
                .unwrap_or_default(),
            why,
        };
        if self
            .namespace
            .chars()
            .any(|c| !(c.is_ascii_alphanumeric() || c == '-' || c == '_'))
        {
            return Err(LaunchError::Override {
                flag: "namespace",
                value: self.namespace.clone(),
                why: "letters, digits, '-' and '_' only".into(),
            });
        }
        if self.roles.is_none() {
            return Ok(());
        }
        if self.local(Role::Plant) != self.local(Role::Fast) {
            return Err(bad(
                "plant and fast run on one host: the 1 kHz loop never crosses a network".into(),
            ));
        }
        for (role, on) in [
            (Role::Bridge, s.bridge.enabled()),
            (Role::Live, s.live.enabled()),
        ] {
            if self.local(role) && !on {
                return Err(bad(format!(
                    "{role} is named but the scenario has none ([{role}] is off)"
                )));
            }
        }
        if self.remote().is_empty() {
            return Ok(());
        }
        if !self.local(Role::Bridge) {
            return Err(bad(format!(
                "{} run elsewhere: a split run needs the bridge here",
                self.remote()
                    .iter()
                    .map(|r| r.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        let needs = |c: &str, why: &str| -> Result<(), LaunchError> {
            match s.bridge.import.iter().any(|i| i == c) {
                true => Ok(()),
                false => Err(bad(format!("bridge.import must hold '{c}': {why}"))),
            }
        };
        if self.follower() {
            needs(
                "lifecycle",
                "the start and the stop come from the plant's host",
            )?;
            if s.bridge.connect.is_empty() {
                return Err(bad(
                    "bridge.connect is empty: this side learns the run id from the other side's bridge"
                        .into(),
                ));
            }
        } else {
            needs(
                "heartbeat",
                "the start barrier waits for the other side's processes",
            )?;
        }
        for name in &s.bridge.import {
            let writer = match name.as_str() {
                "state" => Some(Role::Plant),
                "telemetry" => Some(Role::Fast),
                "plan" => Some(Role::Slow),
                _ => None,
            };
            if let Some(w) = writer.filter(|w| self.local(*w)) {
                return Err(bad(format!(
                    "bridge.import holds '{name}', but its writer {w} runs here"
                )));
            }
        }
        Ok(())
    }
}

/// How a run ended.
#[derive(Debug)]
pub enum RunOutcome {
    /// Every process completed; the report is written.
    Completed,
    /// A process failed; the others were stopped. The messages name it.
    Failed(Vec<String>),
    /// Interrupted by a signal; partial report written.
    Interrupted,
}

/// Errors before any process starts, or of the launcher itself.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// The scenario is invalid (nothing was started).
    #[error(transparent)]
    Config(#[from] cadence::config::ConfigError),
    /// A command-line override is invalid (nothing was started).
    #[error("--{flag} {value}: {why}")]
    Override {
        /// Flag.
        flag: &'static str,
        /// Value.
        value: String,
        /// What is allowed.
        why: String,
    },
    /// File system.
    #[error("cannot write {path}: {reason}")]
    Io {
        /// Path.
        path: String,
        /// OS reason.
        reason: String,
    },
    /// iceoryx2.
    #[error(transparent)]
    Channel(#[from] channels::ChannelError),
    /// A follower could not learn the run from the other side's bridge.
    #[error("split run: {0}")]
    Join(String),
    /// A binary is missing.
    #[error("cannot start {role} from {path}: {reason}")]
    Spawn {
        /// Role.
        role: Role,
        /// Binary.
        path: String,
        /// OS reason.
        reason: String,
    },
}

impl LaunchError {
    /// The launcher's exit status for this error: 2 for a bad configuration or argument
    /// (nothing was started), 1 for anything that went wrong once the run was under way.
    pub fn exit_code(&self) -> u8 {
        match self {
            LaunchError::Config(_) | LaunchError::Override { .. } => 2,
            _ => 1,
        }
    }
}

static QUIET: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Silence the launcher's progress lines on stderr (a campaign prints its own).
pub fn set_quiet(quiet: bool) {
    QUIET.store(quiet, std::sync::atomic::Ordering::Relaxed);
}

macro_rules! say {
    ($($t:tt)*) => {
        if !QUIET.load(std::sync::atomic::Ordering::Relaxed) {
            crate::note!($($t)*);
        }
    };
}

fn io_err(path: &Path, e: std::io::Error) -> LaunchError {
    LaunchError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

/// A scenario resolved for a run: checked, its clock chosen, its offline plans made.
pub struct Resolved {
    /// The scenario as the processes will read it (but for the plans' files).
    pub scenario: Scenario,
    /// The clock it runs on.
    pub clock: ClockMode,
    /// What its planning steps made, for the run directory.
    pub plans: Plans,
}

/// Load the scenario and apply the command-line overrides; validates everything and builds
/// every task once (making the offline plans).
pub fn resolve(req: &RunRequest) -> Result<Resolved, LaunchError> {
    let mut s = Scenario::load_with(&req.config, &req.overrides)?;
    if let Some(d) = req.duration_s {
        if !(d.is_finite() && d > 0.0) {
            return Err(LaunchError::Override {
                flag: "duration",
                value: d.to_string(),
                why: "must be a positive number of seconds".into(),
            });
        }
        s.scenario.duration_s = d;
        s.validate()?;
    }
    s.add_faults(&req.faults)?;
    let clock = req.clock.unwrap_or(s.scenario.clock);
    s.check_faults_for_clock(clock)?;
    // The resolved scenario records the clock it runs on.
    s.scenario.clock = clock;
    // Every task is built once here, as each process will build it: an unknown law, a missing
    // table a plug-in needs, or parameters it rejects stop the run before anything starts.
    let catalog = cadence::experiments::catalog();
    let setup = Setup::new(&s, &catalog)?;
    cadence::tasks::check(&setup)?;
    let plans = setup.plans().clone();
    cadence::config::rules::check_machine(&s, online_cpus())?;
    req.split.check(&s)?;
    // A side without the plant runs on another host's epoch, re-expressed on its own clock
    // through the wall clock: its slow loop follows the states as they arrive instead.
    if s.slow.release == SlowRelease::Auto {
        s.slow.release = match req.split.follower() && clock == ClockMode::Realtime {
            true => SlowRelease::Arrival,
            false => SlowRelease::Clock,
        };
    }
    Ok(Resolved {
        scenario: s,
        clock,
        plans,
    })
}

/// Cores online on this machine.
fn online_cpus() -> usize {
    // SAFETY: sysconf has no preconditions.
    (unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) }).max(1) as usize
}

fn new_run_id() -> u64 {
    let mut x = cadence::time::wall_clock_ns()
        ^ ((std::process::id() as u64) << 40)
        ^ monotonic_ns().rotate_left(17);
    // splitmix64 finaliser: spread the bits.
    x ^= x >> 30;
    x = x.wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x ^= x >> 27;
    x = x.wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

struct Proc {
    role: Role,
    child: Child,
    exit: Option<ProcessExit>,
    /// Killed by the fault plan: its death is the experiment, not a failure.
    planned_exit: bool,
}

impl Proc {
    fn pid(&self) -> u32 {
        self.child.id()
    }

    fn poll(&mut self) -> Option<&ProcessExit> {
        if self.exit.is_none() {
            if let Ok(Some(status)) = self.child.try_wait() {
                self.exit = Some(ProcessExit {
                    role: self.role,
                    pid: self.child.id(),
                    code: status.code(),
                    signal: status.signal(),
                });
            }
        }
        self.exit.as_ref()
    }

    fn signal(&self, sig: i32) {
        if self.exit.is_none() {
            // SAFETY: plain kill(2) on our own child's pid, which we have not reaped yet.
            unsafe { libc::kill(self.pid() as libc::pid_t, sig) };
        }
    }
}

/// Stop every live process: SIGTERM, wait up to `grace`, then SIGKILL, and reap all.
fn stop_all(procs: &mut [Proc], grace: Duration) {
    for p in procs.iter_mut() {
        if p.poll().is_none() {
            // A process paused by the fault plan must run to act on SIGTERM.
            p.signal(libc::SIGCONT);
            p.signal(libc::SIGTERM);
        }
    }
    let t0 = monotonic_ns();
    while procs.iter_mut().any(|p| p.poll().is_none()) {
        if monotonic_ns() - t0 > grace.as_nanos() as u64 {
            for p in procs.iter_mut() {
                p.signal(libc::SIGKILL);
            }
            for p in procs.iter_mut() {
                let _ = p.child.wait();
                p.poll();
                if p.exit.is_none() {
                    p.exit = Some(ProcessExit {
                        role: p.role,
                        pid: p.pid(),
                        code: None,
                        signal: Some(libc::SIGKILL),
                    });
                }
            }
            return;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn spawn(
    role: Role,
    req: &RunRequest,
    dir: &Path,
    run_id: u64,
    clock: ClockMode,
    join_epoch_ns: Option<u64>,
) -> Result<Child, LaunchError> {
    let bin = req.bin_dir.join(role.name());
    let log_path = layout::process_log(dir, role.name());
    layout::make_dirs(dir, Path::new(layout::LOGS_DIR))
        .map_err(|e| io_err(&dir.join(layout::LOGS_DIR), e))?;
    // A restarted process appends to its log, after the lines of the one that died; never
    // through a symlink.
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(join_epoch_ns.is_some())
        .write(true)
        .truncate(join_epoch_ns.is_none())
        .custom_flags(libc::O_NOFOLLOW)
        .open(&log_path)
        .map_err(|e| io_err(&log_path, e))?;
    let mut cmd = Command::new(&bin);
    cmd.arg("--config")
        .arg(dir.join(layout::CONFIG_FILE))
        .arg("--out")
        .arg(dir)
        .arg("--run-id")
        .arg(format!("{run_id:016x}"))
        .arg("--clock")
        .arg(clock.name());
    if let Some(epoch) = join_epoch_ns {
        cmd.arg("--join-epoch-ns").arg(epoch.to_string());
    }
    if !req.split.namespace.is_empty() {
        cmd.arg("--namespace").arg(&req.split.namespace);
    }
    cmd.stdin(Stdio::null()).stdout(Stdio::null()).stderr(log);
    die_with_launcher(&mut cmd, libc::SIGTERM);
    cmd.spawn().map_err(|e| LaunchError::Spawn {
        role,
        path: bin.display().to_string(),
        reason: e.to_string(),
    })
}

/// Ask the kernel to send `signal` to the child when the launcher dies, so no process outlives
/// a killed launcher.
pub(crate) fn die_with_launcher(cmd: &mut Command, signal: libc::c_int) {
    // SAFETY: prctl is async-signal-safe, and it is all the child runs before exec.
    unsafe {
        cmd.pre_exec(move || {
            libc::prctl(libc::PR_SET_PDEATHSIG, signal as libc::c_ulong, 0, 0, 0);
            Ok(())
        });
    }
}

/// `: <the last error line of the role's log>` (what it said before it died, such as the
/// file it could not write), or nothing.
fn last_error(dir: &Path, role: Role) -> String {
    let text = std::fs::read_to_string(layout::process_log(dir, role.name())).unwrap_or_default();
    text.lines()
        .rev()
        .find_map(|l| l.split_once(" ERROR ").map(|(_, m)| m.trim()))
        .map(|m| {
            let m = m.strip_prefix(&format!("{}: ", role.name())).unwrap_or(m);
            format!(": {}", m.chars().take(300).collect::<String>())
        })
        .unwrap_or_default()
}

fn tail(path: &Path, lines: usize) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let all: Vec<&str> = text.lines().collect();
    all[all.len().saturating_sub(lines)..].join("\n")
}

/// Clean what dead earlier runs left in shared memory; returns a line per run cleaned.
pub fn clean_stale_runs() -> Vec<String> {
    let mut lines = Vec::new();
    // Only this user's runs, and only those proven over: a run whose nodes are alive or cannot
    // be read, or that has no node yet and changed within the last seconds, is left alone.
    for id in channels::runs_with_resources() {
        let o = channels::clean_run_if_stale(id, Duration::from_secs(10));
        if o.proven_over() && (o.dead_nodes_cleaned > 0 || o.files_removed > 0) {
            lines.push(format!(
                "cleaned stale run {id:016x}: {} dead node(s), {} file(s)",
                o.dead_nodes_cleaned, o.files_removed
            ));
        }
    }
    lines
}

/// How long a follower waits for the other side's run.
const JOIN_TIMEOUT_NS: u64 = 60_000_000_000;

/// A follower's run id: that of the first heartbeat the other side's bridge publishes (its
/// processes beat at the start barrier; its `[bridge] export` holds `heartbeat`), read over a
/// Zenoh session of the launcher's own that only connects, so `listen` stays the bridge's.
fn learn_run_id(s: &Scenario) -> Result<u64, LaunchError> {
    let mut section = s.bridge.clone();
    section.listen.clear();
    let prefix = section.prefix_for(&s.scenario.name);
    let join = |e: cadence::bridge::BridgeError| LaunchError::Join(e.to_string());
    let settings = cadence::process::bridge::link_settings(&section);
    let link = cadence::bridge::ZenohLink::open(&settings, &prefix).map_err(join)?;
    let mut beats = link.importer::<Heartbeat>().map_err(join)?;
    say!(
        "cadence: waiting for the other side's run on {prefix}/heartbeat via {}",
        section.connect.join(", ")
    );
    let t0 = monotonic_ns();
    loop {
        if stop_signalled() {
            return Err(LaunchError::Join(
                "interrupted while waiting for the other side".into(),
            ));
        }
        while let Some(m) = beats.try_next().map_err(join)? {
            match m {
                Ok(hb) if hb.header.schema == cadence::wire::SCHEMA_VERSION => {
                    say!(
                        "cadence: joining run {:016x} of the other side",
                        hb.header.run_id
                    );
                    return Ok(hb.header.run_id);
                }
                Ok(hb) => say!(
                    "cadence: a heartbeat of schema {} (this side speaks {}): ignored",
                    hb.header.schema,
                    cadence::wire::SCHEMA_VERSION
                ),
                Err(why) => say!("cadence: a message on {prefix}/heartbeat ignored: {why}"),
            }
        }
        if monotonic_ns() - t0 > JOIN_TIMEOUT_NS {
            return Err(LaunchError::Join(format!(
                "no heartbeat on {prefix}/heartbeat within {} s: is the other side running, \
                 with `heartbeat` in its bridge.export, reachable at {}?",
                JOIN_TIMEOUT_NS / 1_000_000_000,
                section.connect.join(", ")
            )));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Run a scenario end to end. Returns the outcome and the report path.
pub fn run(req: &RunRequest) -> Result<(RunOutcome, PathBuf), LaunchError> {
    let Resolved {
        mut scenario,
        clock,
        plans,
    } = resolve(req)?;
    install_signal_handlers();
    channels::quiet_iceoryx_logging();
    let dir = req.out.clone();
    // A run directory holds one run: a used one is refused (or cleared with --force) before
    // anything starts, so two runs never mix.
    layout::prepare_run_dir(&dir, req.force).map_err(|e| match e {
        layout::RunDirError::Io { path, reason } => LaunchError::Io { path, reason },
        e => LaunchError::Override {
            flag: "out",
            value: dir.display().to_string(),
            why: e.to_string(),
        },
    })?;
    // The offline plans (made by `resolve`) into the run directory, so every process reads
    // the same plan instead of planning again.
    let catalog = cadence::experiments::catalog();
    for file in plans.save(&catalog, &mut scenario, &dir)? {
        say!("cadence: planned {}", file.display());
    }
    write_run_file(&dir, layout::CONFIG_FILE, scenario.to_toml()).map_err(|reason| {
        LaunchError::Io {
            path: dir.join(layout::CONFIG_FILE).display().to_string(),
            reason,
        }
    })?;
    for line in clean_stale_runs() {
        say!("cadence: {line}");
    }

    let split = &req.split;
    // A follower (the side without the plant) joins the run of the other side: its id comes
    // over the bridge, from the other side's heartbeats at the start barrier.
    let run_id = match split.follower() {
        true => learn_run_id(&scenario)?,
        false => new_run_id(),
    };
    let channel_id = channels::channel_id(run_id, &split.namespace);
    // First the guard, which outlives a killed launcher and then stops the run's processes
    // (a paused one included) and removes its shared memory.
    let guard = Guard::start(&req.bin_dir, &dir, run_id).map_err(|e| LaunchError::Spawn {
        role: Role::Launcher,
        path: format!("{} guard", req.bin_dir.join("cadence").display()),
        reason: e.to_string(),
    })?;
    let guard_pid = guard.pid();
    let endpoint = Endpoint::create_in(Role::Launcher, run_id, &split.namespace)?;
    // iceoryx2 made the run's management segment open to every user; close it before any
    // other process of the run opens it.
    channels::seal_run_files(channel_id);
    let mut lifecycle = endpoint.writer::<Lifecycle>()?;
    let dims = Dims::new(scenario.robot.dof, scenario.robot.inputs());
    let mut heartbeats = endpoint.reader::<Heartbeat>(ReaderDepth::Log, dims)?;
    // A follower's start comes from the other side, through its bridge.
    let mut starts = match split.follower() {
        true => Some(endpoint.reader::<Lifecycle>(ReaderDepth::Log, dims)?),
        false => None,
    };
    let remote = split.remote();

    let mut procs: Vec<Proc> = Vec::new();
    let mut problems: Vec<String> = Vec::new();
    let optional = Role::OPTIONAL.into_iter().filter(|r| match r {
        Role::Live => scenario.live.enabled(),
        Role::Bridge => scenario.bridge.enabled(),
        _ => false,
    });
    for role in Role::PROCESSES
        .into_iter()
        .chain(optional)
        .filter(|r| split.local(*r))
    {
        match spawn(role, req, &dir, run_id, clock, None) {
            Ok(child) => procs.push(Proc {
                role,
                child,
                exit: None,
                planned_exit: false,
            }),
            Err(e) => {
                // The ones started are stopped in order, their memory cleaned, the report
                // written: a failed start is a failed run, not a bad configuration.
                problems.push(format!("launcher: {e}"));
                break;
            }
        }
    }
    // What a supervisor (or a test) needs to clean up after us even if we die: every pid and
    // the run id that names the shared memory.
    if let Err(e) = write_pids(&dir, run_id, channel_id, clock, guard_pid, &procs, &[]) {
        problems.push(e);
    }
    say!(
        "cadence: run {run_id:016x} '{}' ({}, {} s) in {}: {}",
        scenario.scenario.name,
        clock.name(),
        scenario.scenario.duration_s,
        dir.display(),
        procs
            .iter()
            .map(|p| format!("{} pid {}", p.role, p.pid()))
            .collect::<Vec<_>>()
            .join(", ")
    );

    if scenario.live.enabled() {
        say!(
            "cadence: live view: open ws://{}:{} in Foxglove (layout: config/foxglove-layout.json)",
            scenario.live.bind,
            scenario.live.port
        );
    }

    let mut interrupted = false;

    // Start barrier: every process READY (heartbeat from its pid) before the epoch is set.
    let t0 = monotonic_ns();
    // (role, on the other side): both sides have a bridge.
    let mut ready: BTreeSet<(Role, bool)> = BTreeSet::new();
    // The other side's processes count through their heartbeats, which its bridge carries
    // here (any pid: they are not ours); a follower waits for the other side's start instead.
    let mut follower_epoch = None;
    // The other side's bridge too: it says READY once it subscribes to what this side sends.
    let remote_ready: Vec<Role> = match remote.is_empty() {
        true => Vec::new(),
        false => remote.iter().copied().chain([Role::Bridge]).collect(),
    };
    let expected = procs.len() + remote_ready.len();
    let barrier_done = |ready: &BTreeSet<(Role, bool)>, epoch: Option<u64>| match split.follower() {
        true => epoch.is_some(),
        false => ready.len() >= expected,
    };
    while !barrier_done(&ready, follower_epoch) && problems.is_empty() && !interrupted {
        while let Ok(Some(hb)) = heartbeats.next_valid() {
            if let Some(role) = Role::from_code(hb.header.source) {
                let ours = procs.iter().any(|p| p.role == role && p.pid() == hb.pid);
                let theirs =
                    !procs.iter().any(|p| p.pid() == hb.pid) && remote_ready.contains(&role);
                if (ours || theirs) && hb.state >= process_state::READY {
                    ready.insert((role, theirs));
                }
            }
        }
        if let Some(r) = starts.as_mut() {
            while let Ok(Some(cmd)) = r.next_valid() {
                if cmd.command == lifecycle_command::START {
                    follower_epoch = Some(cmd.epoch_ns);
                }
            }
        }
        for p in procs.iter_mut() {
            if let Some(e) = p.poll() {
                problems.push(format!(
                    "{} (pid {}) {} before the start{}",
                    e.role,
                    e.pid,
                    e.describe(),
                    last_error(&dir, e.role)
                ));
            }
        }
        if stop_signalled() {
            interrupted = true;
        }
        if monotonic_ns() - t0 > 30_000_000_000 {
            let mut missing: Vec<String> = procs
                .iter()
                .map(|p| (p.role, false))
                .chain(remote_ready.iter().map(|r| (*r, true)))
                .filter(|k| !ready.contains(k))
                .map(|(r, theirs)| match theirs {
                    true => format!("{r} (the other side's)"),
                    false => r.name().to_string(),
                })
                .collect();
            if split.follower() {
                missing = vec!["the other side's start".to_string()];
            }
            problems.push(format!("not ready within 30 s: {}", missing.join(", ")));
        }
        std::thread::sleep(Duration::from_millis(1));
    }

    let mut started_ns = monotonic_ns();
    let mut past_exits: Vec<ProcessExit> = Vec::new();
    let mut applied: Vec<AppliedFault> = Vec::new();
    let mut control_wall_s = None;
    if problems.is_empty() && !interrupted {
        // The epoch lies a little ahead so every process is asleep waiting for it. A
        // follower's processes have the other side's start already.
        let epoch = follower_epoch.unwrap_or_else(|| monotonic_ns() + 50_000_000);
        started_ns = epoch;
        let epoch_wall_ns = cadence::time::wall_clock_of(epoch);
        // The start, as said now: its lead is the epoch less the time of saying it.
        let start = || Lifecycle {
            command: lifecycle_command::START,
            epoch_ns: epoch,
            epoch_wall_ns,
            lead_ns: epoch as i64 - monotonic_ns() as i64,
            ..Default::default()
        };
        lifecycle.set_epoch(epoch);
        if !split.follower() {
            if let Err(e) = lifecycle.publish(start()) {
                problems.push(format!("launcher: cannot start the run: {e}"));
            }
        }
        // The other side's processes start on this start once it has crossed: said again
        // every 10 ms until each of them says RUNNING (a process takes the first start it
        // reads; they all carry the one epoch).
        if !split.follower() && !remote.is_empty() && problems.is_empty() {
            let mut running: BTreeSet<Role> = BTreeSet::new();
            let t_start = monotonic_ns();
            let mut last_said = t_start;
            while running.len() < remote.len() && problems.is_empty() {
                while let Ok(Some(hb)) = heartbeats.next_valid() {
                    let role = Role::from_code(hb.header.source);
                    let theirs = !procs.iter().any(|p| p.pid() == hb.pid);
                    if let Some(r) = role.filter(|r| theirs && remote.contains(r)) {
                        if hb.state >= process_state::RUNNING {
                            running.insert(r);
                        }
                    }
                }
                let now = monotonic_ns();
                if now - t_start > 10_000_000_000 {
                    problems.push(format!(
                        "the other side's {} did not start within 10 s of the start",
                        remote
                            .iter()
                            .filter(|r| !running.contains(r))
                            .map(|r| r.name())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ));
                } else if now - last_said > 10_000_000 && running.len() < remote.len() {
                    last_said = now;
                    if let Err(e) = lifecycle.publish(start()) {
                        problems.push(format!("launcher: cannot start the run: {e}"));
                    }
                }
                std::thread::sleep(Duration::from_micros(200));
            }
        }
        let mut ctx = Supervision {
            req,
            dir: &dir,
            run_id,
            channel_id,
            clock,
            guard_pid,
            epoch,
            endpoint: &endpoint,
            past_exits: Vec::new(),
            applied: Vec::new(),
            burners: Vec::new(),
            control_wall_s: None,
        };
        // Whatever goes wrong while the run is under way (a binary gone at a restart, a channel
        // that fails) is a problem of the run: every process is stopped and the report written.
        if problems.is_empty() {
            if let Err(e) = supervise(
                &mut ctx,
                &mut procs,
                &mut lifecycle,
                &scenario,
                &mut problems,
                &mut interrupted,
            ) {
                problems.push(format!("launcher: {e}; stopping the run"));
            }
        }
        for (_, mut b) in ctx.burners.drain(..) {
            let _ = b.kill();
            let _ = b.wait();
        }
        past_exits = ctx.past_exits;
        applied = ctx.applied;
        control_wall_s = ctx.control_wall_s;
    }
    if !problems.is_empty() || interrupted {
        let _ = lifecycle.publish(Lifecycle {
            command: lifecycle_command::STOP,
            ..Default::default()
        });
        stop_all(&mut procs, Duration::from_secs(3));
    }
    let wall_s = monotonic_ns().saturating_sub(started_ns) as f64 * 1e-9;
    let mut exits = past_exits;
    for p in procs.iter_mut() {
        let planned = p.planned_exit;
        if let Some(e) = p.poll().cloned() {
            if !e.success()
                && !planned
                && problems.iter().all(|p| !p.starts_with(e.role.name()))
                && !interrupted
            {
                problems.push(format!(
                    "{} (pid {}) {}{}",
                    e.role,
                    e.pid,
                    e.describe(),
                    last_error(&dir, e.role)
                ));
            }
            exits.push(e);
        }
    }
    for p in &problems {
        for proc_ in &procs {
            if p.starts_with(proc_.role.name()) {
                let t = tail(&layout::process_log(&dir, proc_.role.name()), 5);
                if !t.is_empty() {
                    say!("cadence: last lines of {}'s log:\n{t}", proc_.role);
                }
            }
        }
    }

    drop(heartbeats);
    drop(starts);
    drop(lifecycle);
    drop(endpoint);
    let cleaned = channels::clean_run(channel_id);
    let left = channels::resource_files(Some(channel_id));
    if !left.is_empty() {
        problems.push(format!(
            "shared memory left behind: {}",
            left.iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    if cleaned.alive_nodes > 0 {
        problems.push(format!(
            "{} node(s) of the run still alive after stop",
            cleaned.alive_nodes
        ));
    }

    let complete = problems.is_empty() && !interrupted;
    let mut record = RunRecord {
        run_id,
        clock,
        // The time the control processes took (as in the record the logger attached), so a
        // report rebuilt from the recording shows the same.
        wall_s: control_wall_s.unwrap_or(wall_s),
        exits,
        complete,
        problems: problems.clone(),
        applied_faults: applied,
        remote_roles: remote.clone(),
    };
    if interrupted {
        // The report says why it is incomplete.
        record.problems.insert(
            0,
            format!(
                "interrupted by {}: every process stopped early",
                cadence::process::stop_signal_name().unwrap_or("a signal")
            ),
        );
    }
    if let Err(e) = write_record(&dir, &record) {
        problems.push(e.clone());
        record.problems.push(e);
        record.complete = false;
    }
    // Every process is gone and the memory is clean: the guard has nothing to do.
    guard.dismiss();
    let written = crate::reports::write(&dir, &scenario, &record).map_err(|e| LaunchError::Io {
        path: e.path,
        reason: e.reason,
    })?;
    // A process that left no statistics, and a fault whose expected outcome failed, fail the
    // run: each is named among the problems.
    problems.extend(written.stats_problems);
    problems.extend(written.failed_faults);
    let report = written.json;
    let report_path = dir.join(layout::REPORT_JSON);
    print_summary(&report);
    let outcome = if interrupted {
        RunOutcome::Interrupted
    } else if !problems.is_empty() {
        RunOutcome::Failed(problems)
    } else {
        RunOutcome::Completed
    };
    Ok((outcome, report_path))
}

/// Write a file of the run whole (or not at all); a failure is named with the file.
fn write_run_file(dir: &Path, name: &str, text: String) -> Result<(), String> {
    let path = dir.join(name);
    layout::write_file(&path, text.as_bytes())
        .map_err(|e| format!("launcher: cannot write {}: {e}", path.display()))
}

fn write_record(dir: &Path, record: &RunRecord) -> Result<(), String> {
    write_run_file(
        dir,
        layout::RUN_RECORD_FILE,
        serde_json::to_string_pretty(record).unwrap_or_default(),
    )
}

/// The roles that run until the launcher says stop (the logger, the live view), not to the
/// end of the simulated run.
fn runs_until_stop(role: Role) -> bool {
    matches!(role, Role::Logger | Role::Live | Role::Bridge)
}

fn write_pids(
    dir: &Path,
    run_id: u64,
    channel_id: u64,
    clock: ClockMode,
    guard_pid: u32,
    procs: &[Proc],
    burners: &[(usize, Child)],
) -> Result<(), String> {
    // What a supervisor (or a test) needs to clean up after us even if we die: every pid and
    // the run id that names the shared memory.
    let mut pids = serde_json::Map::new();
    pids.insert("run_id".into(), format!("{run_id:016x}").into());
    if channel_id != run_id {
        pids.insert("channel_id".into(), format!("{channel_id:016x}").into());
    }
    pids.insert("clock".into(), clock.name().into());
    pids.insert("launcher".into(), std::process::id().into());
    pids.insert("guard".into(), guard_pid.into());
    for p in procs {
        pids.insert(p.role.name().into(), p.pid().into());
    }
    let loads: Vec<u32> = burners.iter().map(|(_, c)| c.id()).collect();
    if !loads.is_empty() {
        pids.insert("cpu_load".into(), loads.into());
    }
    write_run_file(
        dir,
        layout::PIDS_FILE,
        serde_json::to_string_pretty(&pids).unwrap_or_default(),
    )
}

/// What supervision needs beyond the processes: where to restart them from, and what it did.
struct Supervision<'a> {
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

fn supervise(
    ctx: &mut Supervision<'_>,
    procs: &mut [Proc],
    lifecycle: &mut channels::Writer<Lifecycle>,
    scenario: &Scenario,
    problems: &mut Vec<String>,
    interrupted: &mut bool,
) -> Result<(), LaunchError> {
    let t0 = monotonic_ns();
    // A bound on the whole run so nothing hangs: realtime runs take their duration; lockstep
    // runs are bounded by their per-tick timeouts, this is the backstop.
    let limit_ns = match ctx.clock {
        ClockMode::Realtime => ((scenario.scenario.duration_s + 30.0) * 1e9) as u64,
        ClockMode::Lockstep => ((scenario.scenario.duration_s * 60.0 + 120.0) * 1e9) as u64,
    };
    // Simulated time, from the plant's newest state, drives the fault plan.
    let plan = schedule(scenario);
    let mut next = 0;
    let mut states = if plan.is_empty() {
        None
    } else {
        Some(ctx.endpoint.reader::<JointState>(
            ReaderDepth::Control,
            Dims::new(scenario.robot.dof, scenario.robot.inputs()),
        )?)
    };
    let mut sim_ns = 0u64;
    let wall_driven = ctx.req.split.follower() && ctx.clock == ClockMode::Realtime;
    let mut stop_sent = false;
    let mut stop_sent_at = 0;
    loop {
        if stop_signalled() {
            *interrupted = true;
            return Ok(());
        }
        if let Some(r) = states.as_mut() {
            if let Ok(Some(st)) = r.drain_latest() {
                sim_ns = sim_ns.max(st.header.sample_time_ns);
            }
        }
        // Without the plant here, the states come through the bridge, and stop with it (a fault
        // of the link): the wall clock since the epoch is the simulated time of a realtime run.
        if wall_driven {
            sim_ns = sim_ns.max(monotonic_ns().saturating_sub(ctx.epoch));
        }
        while next < plan.len() && plan[next].at_ns <= sim_ns {
            ctx.act(&plan[next], procs, sim_ns)?;
            next += 1;
        }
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
        if !problems.is_empty() {
            return Ok(());
        }
        let plant_done = procs
            .iter_mut()
            .find(|p| p.role == Role::Plant)
            .is_none_or(|p| p.poll().is_some());
        let control_done = procs
            .iter_mut()
            .filter(|p| !runs_until_stop(p.role))
            .all(|p| p.poll().is_some());
        // Once the plant has ended, actions still planned (a restart after the end) are moot.
        if (control_done || plant_done) && !stop_sent {
            if plant_done && !control_done {
                // A controller restarted near the end may still be waiting for states.
                for p in procs.iter_mut().filter(|p| !runs_until_stop(p.role)) {
                    if p.poll().is_none() {
                        p.signal(libc::SIGCONT);
                    }
                }
            }
            if control_done {
                // What is known now goes to run.json before the logger stops, so the logger
                // attaches it to the recording.
                let wall_s = monotonic_ns().saturating_sub(ctx.epoch) as f64 * 1e-9;
                ctx.control_wall_s = Some(wall_s);
                let mut exits = ctx.past_exits.clone();
                exits.extend(procs.iter_mut().filter_map(|p| p.poll().cloned()));
                if let Err(e) = write_record(
                    ctx.dir,
                    &RunRecord {
                        run_id: ctx.run_id,
                        clock: ctx.clock,
                        wall_s,
                        exits,
                        complete: problems.is_empty(),
                        problems: problems.clone(),
                        applied_faults: ctx.applied.clone(),
                        remote_roles: ctx.req.split.remote(),
                    },
                ) {
                    problems.push(e);
                }
                lifecycle.publish(Lifecycle {
                    command: lifecycle_command::STOP,
                    ..Default::default()
                })?;
                stop_sent = true;
                stop_sent_at = monotonic_ns();
            }
        }
        if procs.iter_mut().all(|p| p.poll().is_some()) {
            return Ok(());
        }
        if stop_sent && monotonic_ns() - stop_sent_at > 10_000_000_000 {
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
        std::thread::sleep(if near {
            Duration::from_micros(50)
        } else {
            Duration::from_millis(2)
        });
    }
}

fn print_summary(r: &Report) {
    say!(
        "cadence: scenario '{}', clock {}, complete: {}",
        r.scenario,
        r.clock.name(),
        r.complete
    );
    let m = &r.machine;
    for (key, g) in [
        ("sched_fifo", &m.sched_fifo),
        ("mlockall", &m.mlockall),
        ("cpu_dma_latency", &m.cpu_dma_latency),
        ("pinning", &m.pinning),
    ] {
        if let cadence::report::GrantSummary::Refused { refusals } = g {
            let why: Vec<String> = refusals
                .iter()
                .map(|x| format!("{}: errno {} {}", x.role, x.errno, x.error))
                .collect();
            say!(
                "cadence: WARNING: {key} was REFUSED ({}); timing figures are not representative",
                why.join("; ")
            );
        }
    }
    for (name, l) in &r.loops {
        say!(
            "cadence:   {name:<6} {:>6} cycles, {:>4} misses, {:>4} overruns, wake-up p99 {:>8.1} µs, compute p99 {:>8.1} µs ({})",
            l.cycles,
            l.deadline_misses,
            l.overruns,
            l.wakeup_latency_us.p99,
            l.compute_us.p99,
            l.policy
        );
    }
    if let Some(p) = &r.plant {
        let c = &p.counters;
        say!(
            "cadence:   plant: {} saturated periods, watchdog {} periods ({} engagements), outside joint limits {} periods",
            c.saturations, c.watchdog_periods, c.watchdog_engagements, c.limit_periods
        );
    }
    if let Some(t) = &r.tracking {
        let v: Vec<String> = t.rms_error.iter().map(|x| format!("{x:.3e}")).collect();
        say!(
            "cadence:   tracking RMS error per joint: [{}]",
            v.join(", ")
        );
    }
}
