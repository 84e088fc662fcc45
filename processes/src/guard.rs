//! The run's guard: a small process the launcher starts first, which outlives it. It holds the
//! read end of a pipe whose write end only the launcher has; when the launcher ends without
//! saying it is done (killed with SIGKILL, or crashed), the guard stops every process of the
//! run by PID and removes the run's shared memory.
//!
//! The kernel's parent-death signal (SIGTERM) already reaches a running process, but a process
//! stopped by a `pause` fault does not act on it: it would stay stopped, with its shared memory,
//! for good. The guard sends SIGCONT with the SIGTERM, waits for an orderly stop (each process
//! writes its statistics), and sends SIGKILL to what is left after [`GRACE`].

use cadence::channels;
use cadence::layout;
use std::io::{Read as _, Write as _};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::time::{Duration, Instant};

/// How long the processes have to stop in order before SIGKILL.
pub const GRACE: Duration = Duration::from_secs(3);

/// What the launcher writes before it closes the pipe at a normal end.
const DONE: &[u8] = b"done\n";

/// The launcher's end of the guard.
pub struct Guard {
    child: Child,
    pipe: Option<ChildStdin>,
}

impl Guard {
    /// Start `cadence guard` from `bin_dir` for the run `run_id` in `dir`; its output goes to
    /// `logs/guard.log`.
    pub fn start(bin_dir: &Path, dir: &Path, run_id: u64) -> std::io::Result<Guard> {
        layout::make_dirs(dir, Path::new(layout::LOGS_DIR))?;
        let log = layout::create_new(&layout::process_log(dir, "guard"))?;
        let mut child = Command::new(bin_dir.join("cadence"))
            .arg("guard")
            .arg("--run-dir")
            .arg(dir)
            .arg("--run-id")
            .arg(format!("{run_id:016x}"))
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()?;
        let pipe = child.stdin.take();
        Ok(Guard { child, pipe })
    }

    /// Its pid.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// The run ended in order: tell the guard, which then exits without acting.
    pub fn dismiss(mut self) {
        if let Some(mut p) = self.pipe.take() {
            let _ = p.write_all(DONE);
        }
        let _ = self.child.wait();
    }
}

/// The processes of the run as `pids.json` lists them now (restarts rewrite it).
fn run_pids(dir: &Path) -> Vec<(String, i32)> {
    let Some(p) = std::fs::read_to_string(dir.join(layout::PIDS_FILE))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
    else {
        return Vec::new();
    };
    cadence::wire::Role::PROCESSES
        .into_iter()
        .chain(cadence::wire::Role::OPTIONAL)
        .map(|r| r.name())
        .filter_map(|r| Some((r.to_string(), i32::try_from(p[r].as_i64()?).ok()?)))
        .collect()
}

/// True while `pid` is a live (not zombie) process of this run: its command line carries the
/// run id, so a pid the system has reused for something else is never signalled.
fn of_this_run(pid: i32, run_id: u64) -> bool {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    if stat.is_empty() || stat.split(") ").nth(1).is_some_and(|s| s.starts_with('Z')) {
        return false;
    }
    let cmdline = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
    let id = format!("{run_id:016x}");
    cmdline.split(|b| *b == 0).any(|arg| arg == id.as_bytes())
}

fn signal(pid: i32, sig: i32) {
    // SAFETY: kill(2) on a pid checked to be a process of this run just before.
    unsafe { libc::kill(pid, sig) };
}

/// Stop the run's processes (SIGCONT + SIGTERM, SIGKILL after [`GRACE`]) and clean its
/// shared memory. Returns one line per thing done.
pub fn stop_run(dir: &Path, run_id: u64) -> Vec<String> {
    let t0 = Instant::now();
    let mut lines = Vec::new();
    let live = |pids: &[(String, i32)]| -> Vec<(String, i32)> {
        pids.iter()
            .filter(|(_, p)| of_this_run(*p, run_id))
            .cloned()
            .collect()
    };
    let pids = live(&run_pids(dir));
    for (role, pid) in &pids {
        // A stopped process acts on SIGTERM only once it runs again.
        signal(*pid, libc::SIGCONT);
        signal(*pid, libc::SIGTERM);
        lines.push(format!("SIGCONT + SIGTERM to {role} (pid {pid})"));
    }
    while !live(&pids).is_empty() && t0.elapsed() < GRACE {
        std::thread::sleep(Duration::from_millis(10));
    }
    for (role, pid) in live(&pids) {
        signal(pid, libc::SIGKILL);
        lines.push(format!(
            "SIGKILL to {role} (pid {pid}): no orderly stop within {GRACE:?}"
        ));
    }
    while !live(&pids).is_empty() && t0.elapsed() < GRACE * 2 {
        std::thread::sleep(Duration::from_millis(10));
    }
    // A launcher in a namespace of its own (a split run on one machine) names its shared memory
    // by the channel id it wrote beside the run id.
    let channel_id = std::fs::read_to_string(dir.join(layout::PIDS_FILE))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|p| {
            p["channel_id"]
                .as_str()
                .and_then(|h| u64::from_str_radix(h, 16).ok())
        })
        .unwrap_or(run_id);
    let o = channels::clean_run(channel_id);
    lines.push(format!(
        "all processes gone after {:.0} ms; shared memory: {} dead node(s) cleaned, {} file(s) removed{}",
        t0.elapsed().as_secs_f64() * 1e3,
        o.dead_nodes_cleaned,
        o.files_removed,
        if o.proven_over() {
            String::new()
        } else {
            format!(", {} node(s) still alive or unreadable: left", o.alive_nodes + o.unknown_nodes)
        }
    ));
    lines
}

/// `cadence guard`: wait for the launcher's pipe to close; act unless it said it was done.
pub fn watch(dir: PathBuf, run_id: u64) -> std::process::ExitCode {
    // Ctrl-C, a hang-up or a SIGTERM to the whole group reach the launcher, which stops the
    // run in order; the guard waits for its word.
    for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: setting a signal's disposition to ignored has no preconditions.
        unsafe { libc::signal(sig, libc::SIG_IGN) };
    }
    let mut said = Vec::new();
    let _ = std::io::stdin().read_to_end(&mut said);
    if said.starts_with(DONE) {
        return std::process::ExitCode::SUCCESS;
    }
    crate::note!("guard: the launcher of run {run_id:016x} ended without stopping the run");
    for line in stop_run(&dir, run_id) {
        crate::note!("guard: {line}");
    }
    std::process::ExitCode::SUCCESS
}
