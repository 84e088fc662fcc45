//! Lifecycle: a run starts, tracks, stops and cleans up; a killed process, SIGTERM to the launcher, a crashed run's shared memory, two runs at once, and `scripts/run` itself.

use crate::common::*;
use cadence::channels::resource_files;
use cadence::config::Scenario;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn a_lockstep_run_tracks_exits_cleanly_and_leaves_no_shared_memory() {
    let _lock = shared();
    let (r, guard) = run_scenario("lockstep", "double-integrator", "lockstep", None);
    assert_eq!(r["complete"], true);
    assert_eq!(r["clock"], "lockstep");
    for role in ["plant", "fast", "slow", "logger"] {
        assert_eq!(
            r["processes"][role]["exit"], "exited with status 0",
            "{role}"
        );
    }
    assert_eq!(r["loops"]["plant"]["cycles"], 5001);
    assert_eq!(r["loops"]["fast"]["cycles"], 5001);
    assert_eq!(r["loops"]["slow"]["cycles"], 251);
    // The double integrator follows its quintic to micro-radians and ends at the goal.
    let goal = [
        std::f64::consts::FRAC_PI_4,
        std::f64::consts::FRAC_PI_3,
        std::f64::consts::FRAC_PI_2,
    ];
    for j in 0..3 {
        let rms = r["tracking"]["rms_error"][j].as_f64().unwrap();
        assert!(rms < 1e-5, "joint {j} rms {rms}");
        let q = r["plant"]["final_q"][j].as_f64().unwrap();
        assert!((q - goal[j]).abs() < 1e-9, "joint {j} final {q}");
    }
    // The logger saw every state, command and plan, or counted what it lost.
    for (ch, n) in [
        ("state", 5001),
        ("command", 5001),
        ("telemetry", 5001),
        ("plan", 251),
    ] {
        let c = &r["logger"]["channels"][ch];
        let seen = c["received"].as_u64().unwrap() + c["lost"].as_u64().unwrap();
        assert_eq!(seen, n, "{ch}: {c}");
    }
    assert_all_gone(&guard);
}

#[test]
fn killing_one_process_stops_the_others_and_names_it() {
    let _lock = shared();
    let dir = out_dir("kill");
    let (mut guard, _) = start(&dir, "30");
    guard.kill("fast");
    let (status, stderr) = wait_launcher(&mut guard, Duration::from_secs(20));
    assert!(
        !status.success(),
        "launcher must fail when a process dies: {stderr}"
    );
    assert!(
        stderr.contains("fast") && stderr.contains("SIGKILL"),
        "stderr must name the process and signal: {stderr}"
    );
    let r = report(&dir);
    assert_eq!(r["complete"], false);
    assert!(
        r["problems"].to_string().contains("fast"),
        "{}",
        r["problems"]
    );
    assert_all_gone(&guard);
}

#[test]
fn sigterm_to_the_launcher_stops_everything_and_marks_the_report_incomplete() {
    let _lock = shared();
    let dir = out_dir("sigterm");
    let (mut guard, _) = start(&dir, "30");
    let launcher = guard.launcher.as_ref().unwrap().id() as i32;
    // SAFETY: kill(2) on the launcher this test started.
    unsafe { libc::kill(launcher, libc::SIGTERM) };
    let (status, stderr) = wait_launcher(&mut guard, Duration::from_secs(20));
    assert_eq!(status.code(), Some(130), "{stderr}");
    let r = report(&dir);
    assert_eq!(r["complete"], false);
    // Each process wrote the statistics of what it ran before it stopped.
    assert!(
        r["loops"]["plant"]["cycles"].as_u64().unwrap() > 100,
        "{}",
        r["loops"]["plant"]
    );
    assert_all_gone(&guard);
}

#[test]
fn a_run_starts_cleanly_over_the_shared_memory_of_a_crashed_one() {
    let _lock = exclusive();
    let dir = out_dir("crashed");
    let (mut guard, _) = start(&dir, "30");
    let id = guard.run_id().unwrap();
    // Crash everything at once: the run's guard, the launcher and every process, no clean-up
    // of any kind.
    let guard_pid = guard.pids().and_then(|p| p["guard"].as_i64()).unwrap() as i32;
    // SAFETY: kill(2) on the guard this test's run started.
    unsafe { libc::kill(guard_pid, libc::SIGKILL) };
    let mut launcher = guard.launcher.take().unwrap();
    let _ = launcher.kill();
    let _ = launcher.wait();
    for (_, pid) in guard.process_pids() {
        // SAFETY: kill(2) on processes this test started.
        unsafe { libc::kill(pid, libc::SIGKILL) };
    }
    let t0 = Instant::now();
    while guard.process_pids().iter().any(|(_, p)| alive(*p))
        && t0.elapsed() < Duration::from_secs(5)
    {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(
        !resource_files(Some(id)).is_empty(),
        "a crashed run leaves its shared memory"
    );
    // The next run cleans it and runs.
    let dir2 = out_dir("after-crash");
    let guard2 = RunGuard::new(&dir2);
    let cfg = config();
    let out = run(&[
        "run",
        "--config",
        cfg.to_str().unwrap(),
        "--clock",
        "lockstep",
        "--duration",
        "1",
        "--out",
        dir2.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        resource_files(Some(id)).is_empty(),
        "stale files of {id:016x} remain: {:?}",
        resource_files(Some(id))
    );
    assert!(
        stderr.contains(&format!("cleaned stale run {id:016x}")),
        "{stderr}"
    );
    assert_all_gone(&guard2);
}

#[test]
fn two_runs_at_once_do_not_see_each_other() {
    let _lock = shared();
    let (a, b) = (out_dir("twin-a"), out_dir("twin-b"));
    let (_ga, _gb) = (RunGuard::new(&a), RunGuard::new(&b));
    let cfg_a = repo().join("config/double-integrator.toml");
    let cfg_b = repo().join("config/default.toml");
    let spawn = |cfg: &Path, dir: &Path| {
        Command::new(LAUNCHER)
            .args([
                "run",
                "--config",
                cfg.to_str().unwrap(),
                "--clock",
                "lockstep",
                "--duration",
                "2",
                "--out",
                dir.to_str().unwrap(),
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (ca, cb) = (spawn(&cfg_a, &a), spawn(&cfg_b, &b));
    let (oa, ob) = (
        ca.wait_with_output().unwrap(),
        cb.wait_with_output().unwrap(),
    );
    assert!(
        oa.status.success(),
        "{}",
        String::from_utf8_lossy(&oa.stderr)
    );
    assert!(
        ob.status.success(),
        "{}",
        String::from_utf8_lossy(&ob.stderr)
    );
    let (ra, rb) = (report(&a), report(&b));
    assert_ne!(ra["run_id"], rb["run_id"]);
    // Each is exactly its own in-process run: nothing crossed over.
    for (r, cfg) in [(&ra, &cfg_a), (&rb, &cfg_b)] {
        let mut s = Scenario::load(cfg).unwrap();
        s.scenario.duration_s = 2.0;
        let sim = cadence::sim::simulate(&s, &cadence::experiments::catalog()).unwrap();
        assert_eq!(
            r["plant"]["trajectory_hash"],
            format!("{:016x}", sim.trajectory_hash)
        );
        assert!(
            r["loops"]["fast"]["rejects"]
                .as_object()
                .unwrap()
                .is_empty(),
            "{}",
            r["loops"]["fast"]
        );
    }
}

#[test]
fn scripts_run_runs_the_scenario_and_explains_itself() {
    let _lock = shared();
    let bin_dir = Path::new(LAUNCHER).parent().unwrap();
    let help = Command::new(repo().join("scripts/run"))
        .arg("--help")
        .output()
        .unwrap();
    assert!(help.status.success());
    assert!(String::from_utf8_lossy(&help.stdout).contains("--clock realtime|lockstep"));
    let dir = out_dir("script");
    let guard = RunGuard::new(&dir);
    let out = Command::new(repo().join("scripts/run"))
        .args([
            "--clock",
            "lockstep",
            "--duration",
            "1",
            "--out",
            dir.to_str().unwrap(),
        ])
        .env("CADENCE_BIN_DIR", bin_dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        report(&dir)["scenario"],
        "seed000-mpc-ism",
        "scripts/run defaults to config/default.toml"
    );
    assert_all_gone(&guard);
}
