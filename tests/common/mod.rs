//! Helpers of the multi-process tests: run scenarios through the launcher and clean up every
//! process and shared-memory service they start, by PID and run id, even when a test fails.

// Each test binary uses its own subset.
#![allow(dead_code)]

use cadence::channels::{clean_run, resource_files};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

pub const LAUNCHER: &str = env!("CARGO_BIN_EXE_cadence");

/// Tests that start runs share this lock; the crash test takes it alone, so no other test's
/// launcher cleans the crashed run's shared memory before the test looks at it.
pub static RUNS: std::sync::RwLock<()> = std::sync::RwLock::new(());

pub fn shared() -> std::sync::RwLockReadGuard<'static, ()> {
    RUNS.read().unwrap_or_else(|e| e.into_inner())
}

pub fn exclusive() -> std::sync::RwLockWriteGuard<'static, ()> {
    RUNS.write().unwrap_or_else(|e| e.into_inner())
}

pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

pub fn config() -> PathBuf {
    repo().join("config/double-integrator.toml")
}

pub fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cadence-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

pub fn alive(pid: i32) -> bool {
    // A zombie still answers kill(0); read its state to tell.
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(s) => !s
            .split(") ")
            .nth(1)
            .is_some_and(|rest| rest.starts_with('Z')),
        Err(_) => false,
    }
}

/// Cleans up a run by PID and run id, whatever happened in the test.
pub struct RunGuard {
    pub dir: PathBuf,
    pub launcher: Option<Child>,
}

impl RunGuard {
    pub fn new(dir: &Path) -> Self {
        RunGuard {
            dir: dir.to_path_buf(),
            launcher: None,
        }
    }

    pub fn pids(&self) -> Option<Value> {
        serde_json::from_str(&std::fs::read_to_string(self.dir.join("pids.json")).ok()?).ok()
    }

    pub fn run_id(&self) -> Option<u64> {
        u64::from_str_radix(self.pids()?["run_id"].as_str()?, 16).ok()
    }

    /// The id that names the run's shared memory: the run id, or the channel id a launcher in
    /// a namespace of its own wrote beside it.
    pub fn channel_id(&self) -> Option<u64> {
        let p = self.pids()?;
        let hex = p["channel_id"].as_str().or(p["run_id"].as_str())?;
        u64::from_str_radix(hex, 16).ok()
    }

    /// SIGKILL the process of `role` of this run.
    pub fn kill(&self, role: &str) {
        let pid = self
            .process_pids()
            .into_iter()
            .find(|(r, _)| r == role)
            .map(|(_, p)| p);
        let pid = pid.unwrap_or_else(|| panic!("no {role} in pids.json"));
        // SAFETY: kill(2) on a process this test's run started.
        unsafe { libc::kill(pid, libc::SIGKILL) };
    }

    pub fn process_pids(&self) -> Vec<(String, i32)> {
        let Some(p) = self.pids() else { return vec![] };
        ["plant", "fast", "slow", "logger", "live", "bridge"]
            .iter()
            .filter_map(|r| Some((r.to_string(), p[*r].as_i64()? as i32)))
            .collect()
    }
}

impl Drop for RunGuard {
    fn drop(&mut self) {
        if let Some(c) = &mut self.launcher {
            let _ = c.kill();
            let _ = c.wait();
        }
        let mut loads: Vec<i32> = self
            .pids()
            .and_then(|p| p["cpu_load"].as_array().cloned())
            .unwrap_or_default()
            .iter()
            .filter_map(|v| v.as_i64().map(|p| p as i32))
            .collect();
        // The run's guard too (it outlives a killed launcher by design).
        loads.extend(
            self.pids()
                .and_then(|p| p["guard"].as_i64())
                .map(|p| p as i32),
        );
        let all = self.process_pids().into_iter().map(|(_, p)| p).chain(loads);
        for pid in all {
            if alive(pid) {
                // SAFETY: kill(2) on a pid this test's run started.
                unsafe { libc::kill(pid, libc::SIGKILL) };
            }
        }
        if let Some(id) = self.channel_id() {
            std::thread::sleep(Duration::from_millis(50));
            clean_run(id);
        }
        // The run directory goes with a passing test; a failing one's stays to be read.
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

pub fn run(args: &[&str]) -> Output {
    Command::new(LAUNCHER)
        .args(args)
        .output()
        .expect("launcher runs")
}

pub fn report(dir: &Path) -> Value {
    let text = std::fs::read_to_string(dir.join("report.json")).expect("report.json written");
    serde_json::from_str(&text).expect("report.json is JSON")
}

/// Run `config/<config>.toml` to completion in its own directory (named by `tag`), asserting
/// success; returns the report and the guard that cleans up.
pub fn run_scenario(
    tag: &str,
    config: &str,
    clock: &str,
    duration: Option<&str>,
) -> (Value, RunGuard) {
    let dir = out_dir(tag);
    let guard = RunGuard::new(&dir);
    let cfg = repo().join("config").join(format!("{config}.toml"));
    let mut args = vec![
        "run",
        "--config",
        cfg.to_str().unwrap(),
        "--clock",
        clock,
        "--out",
        dir.to_str().unwrap(),
    ];
    if let Some(d) = duration {
        args.extend(["--duration", d]);
    }
    let out = run(&args);
    assert!(
        out.status.success(),
        "{config} ({clock}): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    (report(&dir), guard)
}

pub fn assert_all_gone(guard: &RunGuard) {
    let pids = guard.process_pids();
    let p = guard.pids().unwrap_or_default();
    let optional = ["live", "bridge"]
        .iter()
        .filter(|r| p[**r].is_number())
        .count();
    // One side of a split run (in a namespace of its own) lists only its own processes.
    if p["channel_id"].is_null() {
        assert_eq!(
            pids.len(),
            4 + optional,
            "pids.json lists the four processes (and the live view and bridge when asked)"
        );
    }
    assert!(!pids.is_empty(), "pids.json lists the processes");
    for (role, pid) in pids {
        assert!(!alive(pid), "{role} (pid {pid}) is still alive");
    }
    let id = guard.channel_id().expect("run id in pids.json");
    let left = resource_files(Some(id));
    assert!(left.is_empty(), "shared memory left behind: {left:?}");
}

pub fn start(dir: &Path, duration: &str) -> (RunGuard, Instant) {
    let mut guard = RunGuard::new(dir);
    let cfg = config();
    guard.launcher = Some(spawn_launcher(&[
        "run",
        "--config",
        cfg.to_str().unwrap(),
        "--clock",
        "realtime",
        "--duration",
        duration,
        "--out",
        dir.to_str().unwrap(),
    ]));
    // Wait until the processes run: their loop statistics begin once the start barrier passed.
    let t0 = Instant::now();
    while guard.process_pids().len() < 4 {
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "no pids.json after 30 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(1500));
    (guard, Instant::now())
}

/// Start the launcher with `args`, stderr captured.
pub fn spawn_launcher(args: &[&str]) -> Child {
    Command::new(LAUNCHER)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("launcher starts")
}

/// Wait for `child` up to `limit`; returns its status and stderr. Panics (the caller's guard
/// then cleans up) when it is still running.
pub fn wait_child(child: &mut Child, limit: Duration) -> (std::process::ExitStatus, String) {
    let t0 = Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("try_wait") {
            let mut err = String::new();
            if let Some(mut e) = child.stderr.take() {
                use std::io::Read;
                let _ = e.read_to_string(&mut err);
            }
            return (status, err);
        }
        assert!(t0.elapsed() <= limit, "still running after {limit:?}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

pub fn wait_launcher(guard: &mut RunGuard, limit: Duration) -> (std::process::ExitStatus, String) {
    let child = guard.launcher.as_mut().expect("launcher");
    let r = wait_child(child, limit);
    guard.launcher = None;
    r
}

/// Run one of the reader scripts in `tests/readers/` (readers nobody here wrote: PyPI's `mcap`
/// and `hdrhistogram`) on `files`; its JSON output. `None`, said loudly, when Python or the
/// package is missing, unless `CADENCE_REQUIRE_READERS=1` (as `.ci/run` sets), which makes it
/// a failure.
pub fn outside_reader(script: &str, files: &[&Path]) -> Option<Value> {
    let path = repo().join("tests/readers").join(script);
    let out = Command::new("python3").arg(&path).args(files).output();
    let required = std::env::var_os("CADENCE_REQUIRE_READERS").is_some();
    match out {
        Ok(o) if o.status.success() => {
            Some(serde_json::from_slice(&o.stdout).expect("the reader prints JSON"))
        }
        Ok(o) if o.status.code() == Some(3) && !required => {
            eprintln!(
                "SKIPPED the outside reader {script}: {} (pip install mcap hdrhistogram; .ci/run installs them)",
                String::from_utf8_lossy(&o.stderr).trim()
            );
            None
        }
        Err(e) if !required => {
            eprintln!("SKIPPED the outside reader {script}: no python3 ({e})");
            None
        }
        Ok(o) => panic!(
            "{script} failed ({:?}): {}",
            o.status.code(),
            String::from_utf8_lossy(&o.stderr)
        ),
        Err(e) => panic!("CADENCE_REQUIRE_READERS is set but python3 cannot run: {e}"),
    }
}

/// A TCP port on 127.0.0.1 that nothing listens on now.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}
