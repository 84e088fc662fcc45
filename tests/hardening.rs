//! Hardening, as an adversarial user tries it: a used run directory, planted symlinks, a hostile
//! scenario name, a closed stderr, SIGHUP, a binary gone at a restart and a full disk. Every run
//! is cleaned up by PID and run id, also when a test fails.

mod common;

use common::*;
use serde_json::Value;
use std::os::unix::process::CommandExt as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn args_for<'a>(dir: &'a Path, cfg: &'a Path, clock: &'a str, duration: &'a str) -> Vec<&'a str> {
    vec![
        "run",
        "--config",
        cfg.to_str().unwrap(),
        "--clock",
        clock,
        "--duration",
        duration,
        "--out",
        dir.to_str().unwrap(),
    ]
}

/// Wait until the run in `dir` has written its pids (every process spawned).
fn wait_for_pids(guard: &RunGuard) {
    let t0 = Instant::now();
    while guard.process_pids().len() < 4 {
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "no pids.json after 30 s"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn files_named(dir: &Path, suffix: &str) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                todo.push(p);
            } else if p.to_string_lossy().ends_with(suffix) {
                found.push(p);
            }
        }
    }
    found
}

#[test]
fn a_used_run_directory_is_refused_and_force_starts_it_afresh() {
    let _lock = shared();
    let dir = out_dir("reuse");
    let guard = RunGuard::new(&dir);
    let cfg = config();
    let first = run(&args_for(&dir, &cfg, "lockstep", "0.5"));
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let report_before = std::fs::read(dir.join("report.json")).unwrap();
    // What a second run must never mix into its report: a stale segment of another run.
    std::fs::write(dir.join("log.1.mcap"), b"another run").unwrap();

    let second = run(&args_for(&dir, &cfg, "lockstep", "0.5"));
    let stderr = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("--out")
            && stderr.contains(dir.to_str().unwrap())
            && stderr.contains("not empty"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read(dir.join("report.json")).unwrap(),
        report_before,
        "a refused run touches nothing"
    );

    // A rebuild into a used directory is refused the same way.
    let other = out_dir("reuse-other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::write(other.join("keep"), b"x").unwrap();
    let out = run(&[
        "report",
        dir.to_str().unwrap(),
        "--out",
        other.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("not empty"), "{stderr}");
    assert!(other.join("keep").exists());
    let _ = std::fs::remove_dir_all(&other);

    let mut forced = args_for(&dir, &cfg, "lockstep", "0.5");
    forced.push("--force");
    let third = run(&forced);
    assert!(
        third.status.success(),
        "{}",
        String::from_utf8_lossy(&third.stderr)
    );
    assert!(
        !dir.join("log.1.mcap").exists(),
        "--force clears the directory first"
    );
    assert_eq!(report(&dir)["complete"], true);
    assert_all_gone(&guard);
}

#[test]
fn no_file_of_a_run_is_written_through_a_symlink_planted_while_it_runs() {
    let _lock = shared();
    let dir = out_dir("symlinks");
    let mut guard = RunGuard::new(&dir);
    let victim = std::env::temp_dir().join(format!("cadence-victim-{}", std::process::id()));
    let victim_dir =
        std::env::temp_dir().join(format!("cadence-victim-dir-{}", std::process::id()));
    std::fs::write(&victim, b"precious").unwrap();
    std::fs::create_dir_all(&victim_dir).unwrap();
    let cfg = config();
    guard.launcher = Some(spawn_launcher(&args_for(&dir, &cfg, "realtime", "2")));
    wait_for_pids(&guard);
    // Planted after the launcher made the directory and before any of these is written.
    for name in ["report.json", "report.md", "report.html", "run.json"] {
        std::os::unix::fs::symlink(&victim, dir.join(name))
            .unwrap_or_else(|e| panic!("plant {name}: {e}"));
    }
    std::os::unix::fs::symlink(&victim_dir, dir.join("stats")).unwrap();
    let (status, stderr) = wait_launcher(&mut guard, Duration::from_secs(60));
    assert_eq!(
        std::fs::read(&victim).unwrap(),
        b"precious",
        "written through a link"
    );
    assert_eq!(
        std::fs::read_dir(&victim_dir).unwrap().count(),
        0,
        "statistics written into a linked folder"
    );
    // The processes refused the linked stats folder, so the run fails, named, and the
    // reports are real files.
    assert_eq!(status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("symbolic link"), "{stderr}");
    for name in ["report.json", "report.md", "report.html"] {
        let m = std::fs::symlink_metadata(dir.join(name)).unwrap();
        assert!(m.file_type().is_file(), "{name} is a regular file");
    }
    assert_eq!(report(&dir)["complete"], false);
    assert_all_gone(&guard);
    let _ = std::fs::remove_file(victim);
    let _ = std::fs::remove_dir_all(victim_dir);
}

#[test]
fn the_default_run_directory_stays_inside_runs_whatever_the_scenario_name() {
    let _lock = shared();
    let cwd = out_dir("default-out");
    std::fs::create_dir_all(&cwd).unwrap();
    let out = Command::new(LAUNCHER)
        .current_dir(&cwd)
        .args([
            "run",
            "--config",
            config().to_str().unwrap(),
            "--clock",
            "lockstep",
            "--duration",
            "0.2",
            "--set",
            "scenario.name=\"../../escaped/x y\"",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let runs: Vec<PathBuf> = std::fs::read_dir(cwd.join("runs"))
        .map(|d| d.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    // Clean up by the pids the run wrote, wherever it wrote them.
    let _guards: Vec<RunGuard> = runs.iter().map(|d| RunGuard::new(d)).collect();
    assert!(out.status.success(), "{stderr}");
    assert_eq!(runs.len(), 1, "{runs:?}");
    let name = runs[0].file_name().unwrap().to_string_lossy().into_owned();
    assert!(name.starts_with("_.._escaped_x_y-"), "{name}");
    assert!(runs[0].join("report.json").exists());
    assert_eq!(
        std::fs::read_dir(&cwd).unwrap().count(),
        1,
        "nothing written beside runs/"
    );
    let _ = std::fs::remove_dir_all(&cwd);
}

#[test]
fn a_closed_stderr_never_fails_a_run() {
    let _lock = shared();
    let dir = out_dir("closed-stderr");
    let guard = RunGuard::new(&dir);
    let cfg = config();
    // `scripts/run 2>&1 | head -1`: the reader is gone after the first line; here before it.
    let mut child = Command::new(LAUNCHER)
        .args(args_for(&dir, &cfg, "lockstep", "1"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    drop(child.stderr.take());
    let (status, _) = wait_child(&mut child, Duration::from_secs(60));
    assert!(status.success(), "{status:?}");
    assert_eq!(report(&dir)["complete"], true);
    assert_all_gone(&guard);
}

#[test]
fn sighup_to_the_launcher_stops_the_run_in_order_with_a_report() {
    let _lock = shared();
    let dir = out_dir("sighup");
    let (mut guard, _) = start(&dir, "30");
    let launcher = guard.launcher.as_ref().unwrap().id() as i32;
    // SAFETY: kill(2) on the launcher this test started.
    unsafe { libc::kill(launcher, libc::SIGHUP) };
    let (status, stderr) = wait_launcher(&mut guard, Duration::from_secs(20));
    assert_eq!(status.code(), Some(130), "{stderr}");
    let r = report(&dir);
    assert_eq!(r["complete"], false);
    assert!(
        r["problems"].to_string().contains("SIGHUP"),
        "{}",
        r["problems"]
    );
    assert!(r["loops"]["plant"]["cycles"].as_u64().unwrap() > 100);
    assert_all_gone(&guard);
}

/// The launcher and the process binaries linked into a folder of their own, so a test may
/// take one away.
fn private_bin_dir(tag: &str) -> PathBuf {
    let from = Path::new(LAUNCHER).parent().unwrap();
    let to =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("bin-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&to);
    std::fs::create_dir_all(&to).unwrap();
    for b in ["cadence", "plant", "fast", "slow", "logger"] {
        if std::fs::hard_link(from.join(b), to.join(b)).is_err() {
            std::fs::copy(from.join(b), to.join(b)).unwrap();
        }
    }
    to
}

#[test]
fn a_binary_gone_at_a_restart_fails_the_run_with_exit_1_an_orderly_stop_and_a_report() {
    let _lock = shared();
    let bin = private_bin_dir("restart");
    let dir = out_dir("gone-at-restart");
    let mut guard = RunGuard::new(&dir);
    let cfg = config();
    let mut args = args_for(&dir, &cfg, "realtime", "4");
    args.extend([
        "--fault",
        "kind=kill,target=slow,at_s=2,restart_after_s=0.5",
    ]);
    guard.launcher = Some(
        Command::new(bin.join("cadence"))
            .args(&args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    wait_for_pids(&guard);
    std::fs::remove_file(bin.join("slow")).unwrap();
    let (status, stderr) = wait_launcher(&mut guard, Duration::from_secs(60));
    assert_eq!(
        status.code(),
        Some(1),
        "not the exit of a bad config: {stderr}"
    );
    assert!(stderr.contains("cannot start slow"), "{stderr}");
    let r = report(&dir);
    assert_eq!(r["complete"], false);
    assert!(
        r["problems"].to_string().contains("cannot start slow"),
        "{}",
        r["problems"]
    );
    // The others were stopped in order: each wrote its statistics.
    for role in ["plant", "fast", "logger"] {
        assert!(r["loops"][role]["cycles"].as_u64().unwrap() > 100, "{role}");
    }
    assert_all_gone(&guard);
    let _ = std::fs::remove_dir_all(bin);
}

#[test]
fn a_full_disk_fails_the_run_with_exit_1_naming_the_file_and_writes_nothing_half_done() {
    let _lock = shared();
    let dir = out_dir("full-disk");
    let guard = RunGuard::new(&dir);
    let cfg = repo().join("config/default.toml");
    // A file-size limit stands in for a full disk: the shared memory (under 20 MB a file here)
    // fits, the recording of 80 simulated seconds of the default scenario (about 38 MB, zstd)
    // does not.
    let mut cmd = Command::new(LAUNCHER);
    cmd.args(args_for(&dir, &cfg, "lockstep", "80"));
    // SAFETY: setrlimit and signal are async-signal-safe; nothing else runs before exec.
    unsafe {
        cmd.pre_exec(|| {
            let lim = libc::rlimit {
                rlim_cur: 20_000_000,
                rlim_max: 20_000_000,
            };
            libc::setrlimit(libc::RLIMIT_FSIZE, &lim);
            // A write past the limit then fails with EFBIG instead of killing the writer.
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            Ok(())
        });
    }
    let out = cmd.output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("log.mcap"),
        "the file that failed is named: {stderr}"
    );
    let r: Value = report(&dir);
    assert_eq!(r["complete"], false);
    assert!(
        r["problems"].to_string().contains("log.mcap"),
        "{}",
        r["problems"]
    );
    assert!(
        files_named(&dir, ".tmp").is_empty(),
        "{:?}",
        files_named(&dir, ".tmp")
    );
    for f in files_named(&dir, ".json") {
        let text = std::fs::read_to_string(&f).unwrap();
        assert!(
            serde_json::from_str::<Value>(&text).is_ok(),
            "{} is not whole JSON",
            f.display()
        );
    }
    assert_all_gone(&guard);
}

/// Rebuild `dir`'s reports into a fresh directory, from the recording (and what the run
/// directory holds that the recording lacks); returns the rebuilt report.
fn rebuild(dir: &Path, tag: &str) -> Value {
    let to = out_dir(tag);
    let out = run(&[
        "report",
        dir.to_str().unwrap(),
        "--out",
        to.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{tag}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r = report(&to);
    let _ = std::fs::remove_dir_all(&to);
    r
}

#[test]
fn a_report_rebuilds_after_every_abnormal_end_marked_incomplete_with_the_reason() {
    let _lock = shared();
    for (end, reason) in [
        ("SIGINT", "interrupted by SIGINT"),
        ("SIGTERM", "interrupted by SIGTERM"),
        ("killed fast", "SIGKILL"),
        ("killed launcher", "the launcher left no record"),
    ] {
        let tag = end.replace(' ', "-");
        let dir = out_dir(&format!("abnormal-{tag}"));
        let (mut guard, _) = start(&dir, "30");
        let launcher = guard.launcher.as_ref().unwrap().id() as i32;
        let sig = match end {
            "SIGINT" => libc::SIGINT,
            "SIGTERM" => libc::SIGTERM,
            _ => libc::SIGKILL,
        };
        if end == "killed fast" {
            guard.kill("fast");
        } else {
            // SAFETY: kill(2) on the launcher this test started.
            unsafe { libc::kill(launcher, sig) };
        }
        let _ = wait_launcher(&mut guard, Duration::from_secs(20));
        // Whatever killed the launcher, its processes end (they are told when it dies).
        let t0 = Instant::now();
        while guard.process_pids().iter().any(|(_, p)| alive(*p)) {
            assert!(
                t0.elapsed() < Duration::from_secs(10),
                "{end}: processes outlive the launcher"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        let r = rebuild(&dir, &format!("abnormal-{tag}-rebuilt"));
        assert_eq!(r["complete"], false, "{end}");
        assert!(
            r["problems"].to_string().contains(reason),
            "{end}: {}",
            r["problems"]
        );
        // What was recorded up to the end is in it.
        assert!(
            r["tracking"]["samples"].as_u64().unwrap_or(0) > 100,
            "{end}: {}",
            r["tracking"]
        );
        if end == "killed launcher" {
            // The recording alone, without the run directory, rebuilds too.
            let alone = out_dir("abnormal-log-alone");
            std::fs::create_dir_all(&alone).unwrap();
            std::fs::copy(dir.join("log.mcap"), alone.join("log.mcap")).unwrap();
            let r = rebuild(&alone, "abnormal-log-alone-rebuilt");
            assert_eq!(r["complete"], false);
            assert!(
                r["problems"].to_string().contains(reason),
                "{}",
                r["problems"]
            );
            assert!(r["tracking"]["samples"].as_u64().unwrap_or(0) > 100);
            let _ = std::fs::remove_dir_all(&alone);
        }
    }
}

#[test]
fn tracking_read_from_the_recording_agrees_with_the_fast_loops_own() {
    let _lock = shared();
    // What stands in for a killed fast loop's statistics must be the same quantity.
    let (r, guard) = run_scenario("recorded-tracking", "default", "lockstep", Some("1"));
    let series = cadence::recording::RunSeries::load(&guard.dir);
    let rec = cadence::report::recorded::tracking(&series).expect("telemetry recorded");
    let own = &r["tracking"];
    assert_eq!(own["source"], "fast loop");
    assert_eq!(rec.samples, own["samples"].as_u64().unwrap());
    for j in 0..3 {
        for (name, v) in [
            ("rms_error", rec.rms_error[j]),
            ("max_abs_error", rec.max_abs_error[j]),
            ("final_error", rec.final_error[j]),
            ("control_effort", rec.control_effort[j]),
        ] {
            let o = own[name][j].as_f64().unwrap();
            assert!(
                (v - o).abs() <= 1e-9 * o.abs().max(1e-12),
                "{name}[{j}]: recording {v}, fast loop {o}"
            );
        }
    }
}

/// A command run as the user `uid` (group `uid`, no supplementary groups), without the
/// session's runtime directory.
fn as_user(program: &Path, uid: u32) -> Command {
    let mut cmd = Command::new(program);
    cmd.env_remove("XDG_RUNTIME_DIR").env("HOME", "/tmp");
    // SAFETY: setgroups, setgid and setuid are async-signal-safe; nothing else runs before exec.
    unsafe {
        cmd.pre_exec(move || {
            if libc::setgroups(0, std::ptr::null()) != 0
                || libc::setgid(uid) != 0
                || libc::setuid(uid) != 0
            {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    cmd
}

/// A run directory the user `uid` may write.
fn dir_for_user(tag: &str, uid: u32) -> PathBuf {
    let d = out_dir(tag);
    std::fs::create_dir_all(&d).unwrap();
    std::os::unix::fs::chown(&d, Some(uid), Some(uid)).unwrap();
    d
}

/// Files of `uid` with the run's prefix, in /dev/shm and that user's iceoryx2 root.
fn files_of_user(uid: u32, run_id: u64) -> Vec<(PathBuf, u32)> {
    use std::os::unix::fs::MetadataExt as _;
    let needle = format!("cadence_{run_id:016x}_");
    let mut out = Vec::new();
    let mut todo = vec![
        PathBuf::from("/dev/shm"),
        PathBuf::from(format!("/tmp/cadence-iceoryx2-{uid}")),
    ];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let Ok(m) = std::fs::symlink_metadata(e.path()) else {
                continue;
            };
            if m.is_dir() {
                todo.push(e.path());
            } else if m.uid() == uid && e.file_name().to_string_lossy().contains(&needle) {
                out.push((e.path(), m.mode() & 0o777));
            }
        }
    }
    out
}

/// Kills the other user's run by PID and removes its files, also when the test fails.
struct OtherUserRun {
    uid: u32,
    guard: RunGuard,
}

impl Drop for OtherUserRun {
    fn drop(&mut self) {
        let id = self.guard.run_id();
        if let Some(c) = &mut self.guard.launcher {
            let _ = c.kill();
            let _ = c.wait();
        }
        for (_, pid) in self.guard.process_pids() {
            if alive(pid) {
                // SAFETY: kill(2) on a pid this test's run started.
                unsafe { libc::kill(pid, libc::SIGKILL) };
            }
        }
        if let Some(id) = id {
            std::thread::sleep(Duration::from_millis(50));
            for (f, _) in files_of_user(self.uid, id) {
                let _ = std::fs::remove_file(f);
            }
        }
    }
}

#[test]
fn another_users_live_run_is_never_touched_and_every_user_has_a_root_of_their_own() {
    // SAFETY: geteuid(2) has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        eprintln!(
            "SKIPPED: acting as a second local user needs root; the per-user root and the \
             ownership checks are not exercised across users here"
        );
        return;
    }
    let _lock = shared();
    const NOBODY: u32 = 65534;
    // The other user must reach the binaries and the scenario (a checkout in a private home
    // directory does not let it).
    let cfg = config();
    let probe = as_user(Path::new(LAUNCHER), NOBODY)
        .args(["validate", "--config", cfg.to_str().unwrap()])
        .output();
    match &probe {
        Ok(o) if o.status.success() => {}
        _ => {
            eprintln!(
                "SKIPPED: user {NOBODY} cannot run {LAUNCHER} on {} ({:?}); the per-user root \
                 and the ownership checks are not exercised across users here",
                cfg.display(),
                probe.map(|o| String::from_utf8_lossy(&o.stderr).into_owned())
            );
            return;
        }
    }
    // This user (root) has run before: its own root exists.
    cadence::channels::ensure_ipc_root().unwrap();
    let dir = dir_for_user("other-user", NOBODY);
    let mut other = OtherUserRun {
        uid: NOBODY,
        guard: RunGuard::new(&dir),
    };
    other.guard.launcher = Some(
        as_user(Path::new(LAUNCHER), NOBODY)
            .args(args_for(&dir, &cfg, "realtime", "4"))
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    wait_for_pids(&other.guard);
    let id = other.guard.run_id().unwrap();
    std::thread::sleep(Duration::from_millis(1000));
    let theirs = files_of_user(NOBODY, id);
    assert!(!theirs.is_empty(), "the other user's run has files");
    for (f, mode) in &theirs {
        assert_eq!(
            mode & 0o077,
            0,
            "{} is open to others: {mode:o}",
            f.display()
        );
    }
    // This user's clean-up, and a run of this user's, meanwhile: neither touches them.
    let clean = run(&["clean"]);
    assert!(clean.status.success());
    let (r, _guard) = run_scenario(
        "beside-other-user",
        "double-integrator",
        "lockstep",
        Some("0.5"),
    );
    assert_eq!(r["complete"], true);
    let after: Vec<PathBuf> = files_of_user(NOBODY, id)
        .into_iter()
        .map(|(f, _)| f)
        .collect();
    for (f, _) in &theirs {
        assert!(
            after.contains(f),
            "{} of the other user's live run was removed",
            f.display()
        );
    }
    let (status, stderr) = wait_launcher(&mut other.guard, Duration::from_secs(60));
    assert!(status.success(), "the other user's run failed: {stderr}");
    assert_eq!(report(&dir)["complete"], true, "{stderr}");
    assert!(
        files_of_user(NOBODY, id).is_empty(),
        "the other user's run cleaned up its own files"
    );

    // A root squatted by someone else is refused, named, before anything starts: exit 1.
    const SQUATTED: u32 = 65533;
    let squat = PathBuf::from(format!("/tmp/cadence-iceoryx2-{SQUATTED}"));
    let _ = std::fs::remove_dir_all(&squat);
    std::fs::create_dir_all(&squat).unwrap();
    let dir2 = dir_for_user("squatted", SQUATTED);
    let out = as_user(Path::new(LAUNCHER), SQUATTED)
        .args(args_for(&dir2, &cfg, "lockstep", "0.5"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let _ = std::fs::remove_dir_all(&squat);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains(squat.to_str().unwrap()) && stderr.contains("belongs to uid 0"),
        "{stderr}"
    );
    assert!(!dir2.join("pids.json").exists(), "nothing started");
}

#[test]
fn every_shared_memory_file_of_a_live_run_is_closed_to_other_users() {
    use std::os::unix::fs::MetadataExt as _;
    let _lock = shared();
    let dir = out_dir("sealed");
    let (mut guard, _) = start(&dir, "3");
    let id = guard.run_id().unwrap();
    let files = cadence::channels::resource_files(Some(id));
    assert!(files.len() > 10, "{files:?}");
    for f in &files {
        let mode = std::fs::symlink_metadata(f).unwrap().mode() & 0o777;
        // iceoryx2 0.10 makes the management segment 0666; the launcher closes it.
        assert_eq!(mode & 0o077, 0, "{} has mode {mode:o}", f.display());
    }
    let (status, stderr) = wait_launcher(&mut guard, Duration::from_secs(30));
    assert!(status.success(), "{stderr}");
    assert_all_gone(&guard);
}

#[test]
fn no_process_of_the_run_outlives_a_killed_launcher_not_even_a_paused_one() {
    let _lock = shared();
    let dir = out_dir("paused-orphan");
    let mut guard = RunGuard::new(&dir);
    let cfg = config();
    let mut args = args_for(&dir, &cfg, "realtime", "30");
    args.extend(["--fault", "kind=pause,target=slow,at_s=1,duration_s=20"]);
    guard.launcher = Some(spawn_launcher(&args));
    wait_for_pids(&guard);
    let id = guard.run_id().unwrap();
    let slow = guard
        .process_pids()
        .into_iter()
        .find(|(r, _)| r == "slow")
        .map(|(_, p)| p)
        .unwrap();
    // Until the fault plan has stopped the slow loop.
    let t0 = Instant::now();
    while !std::fs::read_to_string(format!("/proc/{slow}/stat"))
        .unwrap_or_default()
        .split(") ")
        .nth(1)
        .is_some_and(|s| s.starts_with('T'))
    {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "slow was never paused"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let launcher = guard.launcher.as_ref().unwrap().id() as i32;
    // SAFETY: kill(2) on the launcher this test started.
    unsafe { libc::kill(launcher, libc::SIGKILL) };
    let killed = Instant::now();
    let _ = wait_launcher(&mut guard, Duration::from_secs(5));
    while guard.process_pids().iter().any(|(_, p)| alive(*p)) {
        assert!(
            killed.elapsed() < Duration::from_secs(10),
            "still alive 10 s after the launcher was killed: {:?}",
            guard
                .process_pids()
                .into_iter()
                .filter(|(_, p)| alive(*p))
                .collect::<Vec<_>>()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let gone_after = killed.elapsed();
    // The guard cleans the run's shared memory once the processes are gone.
    while !cadence::channels::resource_files(Some(id)).is_empty() {
        assert!(
            killed.elapsed() < Duration::from_secs(10),
            "shared memory left 10 s after the launcher was killed: {:?}",
            cadence::channels::resource_files(Some(id))
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    eprintln!(
        "every process gone {:.0} ms and the shared memory {:.0} ms after SIGKILL to the launcher",
        gone_after.as_secs_f64() * 1e3,
        killed.elapsed().as_secs_f64() * 1e3
    );
    let log = std::fs::read_to_string(dir.join("logs/guard.log")).unwrap_or_default();
    assert!(log.contains("SIGCONT + SIGTERM to slow"), "{log}");
    // The stopped slow loop ran again, stopped in order and wrote its statistics.
    assert!(dir.join("stats/slow.json").exists(), "{log}");
    // The next run starts clean.
    let (r, _next) = run_scenario("after-orphan", "double-integrator", "lockstep", Some("0.5"));
    assert_eq!(r["complete"], true);
}
