//! The run's processes as the launcher holds them: started with their arguments and log, polled
//! for their exit, signalled, stopped by PID, and what each said last.

use super::{io_err, LaunchError, RunRequest};
use cadence::config::ClockMode;
use cadence::layout;
use cadence::report::ProcessExit;
use cadence::time::monotonic_ns;
use cadence::wire::Role;
use std::os::unix::fs::OpenOptionsExt as _;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// A process of the run this launcher started.
pub(super) struct Proc {
    pub(super) role: Role,
    pub(super) child: Child,
    pub(super) exit: Option<ProcessExit>,
    /// Killed by the fault plan: its death is the experiment, not a failure.
    pub(super) planned_exit: bool,
}

impl Proc {
    pub(super) fn pid(&self) -> u32 {
        self.child.id()
    }

    pub(super) fn poll(&mut self) -> Option<&ProcessExit> {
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

    pub(super) fn signal(&self, sig: i32) {
        if self.exit.is_none() {
            // SAFETY: plain kill(2) on our own child's pid, which we have not reaped yet.
            unsafe { libc::kill(self.pid() as libc::pid_t, sig) };
        }
    }
}

/// Stop every live process: SIGTERM, wait up to `grace`, then SIGKILL, and reap all.
pub(super) fn stop_all(procs: &mut [Proc], grace: Duration) {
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

pub(super) fn spawn(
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
pub(super) fn last_error(dir: &Path, role: Role) -> String {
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

pub(super) fn tail(path: &Path, lines: usize) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let all: Vec<&str> = text.lines().collect();
    all[all.len().saturating_sub(lines)..].join("\n")
}
