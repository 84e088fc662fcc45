//! Fault injection through the launcher, as a user runs it: the lockstep catalogue, a verdict
//! that can fail, repeatability, and a realtime kill. Every run is cleaned up by PID and run
//! id, also when a test fails.

mod common;

use common::*;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::time::Duration;

fn default_config() -> PathBuf {
    repo().join("config/default.toml")
}

/// Run the default scenario (lockstep unless `clock` says otherwise) with `faults`; returns the
/// exit status, the report and the guard.
fn run_with_faults(
    tag: &str,
    clock: &str,
    duration: &str,
    extra: &[&str],
) -> (std::process::ExitStatus, Value, RunGuard) {
    let dir = out_dir(tag);
    let guard = RunGuard::new(&dir);
    let cfg = default_config();
    let mut args = vec![
        "run",
        "--config",
        cfg.to_str().unwrap(),
        "--clock",
        clock,
        "--duration",
        duration,
        "--out",
        dir.to_str().unwrap(),
        "--set",
        "lockstep.timeout_ms=500",
    ];
    args.extend_from_slice(extra);
    let out = run(&args);
    let r = report(&dir);
    (out.status, r, guard)
}

/// Cleans up every run of a campaign directory, and the campaign process itself.
struct CampaignGuard {
    dir: PathBuf,
    child: Option<std::process::Child>,
}

impl Drop for CampaignGuard {
    fn drop(&mut self) {
        if let Some(c) = &mut self.child {
            let _ = c.kill();
            let _ = c.wait();
        }
        for e in std::fs::read_dir(&self.dir).into_iter().flatten().flatten() {
            if e.path().join("pids.json").exists() {
                drop(RunGuard::new(&e.path()));
            }
        }
    }
}

#[test]
fn the_whole_catalogue_passes_in_lockstep() {
    let _lock = shared();
    let dir = out_dir("campaign");
    let mut guard = CampaignGuard {
        dir: dir.clone(),
        child: None,
    };
    guard.child = Some(spawn_launcher(&[
        "fault-campaign",
        "--seeds",
        "1",
        "--config",
        default_config().to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]));
    let (status, err) = wait_child(guard.child.as_mut().unwrap(), Duration::from_secs(900));
    let c: Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("campaign.json")).expect("campaign.json"),
    )
    .expect("campaign.json is JSON");
    let failed: Vec<String> = c["runs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["passed"] != true)
        .map(|r| format!("{}: {} {:?}", r["name"], r["fault"]["why"], r["problems"]))
        .collect();
    assert!(failed.is_empty(), "failed runs: {failed:#?}\n{err}");
    assert!(status.success(), "{err}");
    assert_eq!(c["total_runs"], c["total_passed"]);
    assert_eq!(
        c["total_runs"], 26,
        "every lockstep entry of the catalogue, one seed"
    );
    let kinds = c["kinds"].as_object().unwrap();
    assert_eq!(kinds.len(), 11, "every fault kind: {:?}", kinds.keys());
    // The contract's numbers: the stale plan noticed within one horizon, the watchdog within W.
    for r in c["runs"].as_array().unwrap() {
        let d = r["fault"]["detected_after_ms"].as_f64();
        match r["name"].as_str().unwrap() {
            "kill-slow" | "pause-slow" => assert!(d.unwrap() <= 205.0, "{r}"),
            "kill-fast" | "pause-fast" => assert!(d.unwrap() <= 8.0, "{r}"),
            _ => {}
        }
    }
    // The long outages: the safe stop was judged on each (standstill reached within the
    // derived time, the position held), not skipped as too short.
    for name in [
        "kill-fast-2s",
        "pause-fast-2s",
        "corrupt-command-all-1s",
        "drop-state-all-0.5s",
    ] {
        let r = c["runs"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["name"] == name)
            .unwrap_or_else(|| panic!("{name} ran"));
        let stops = r["fault"]["details"]["safe_stop"]
            .as_array()
            .unwrap_or_else(|| panic!("{r}"));
        assert!(!stops.is_empty(), "{name}: {r}");
        for s in stops {
            assert_eq!(s["judged"], true, "{name}: {s}");
            let (after, allowed) = (
                s["standstill_after_s"].as_f64().unwrap(),
                s["allowed_s"].as_f64().unwrap(),
            );
            assert!(after <= allowed, "{name}: {s}");
            assert!(s["hold_deviation"].as_f64().unwrap() < 0.05, "{name}: {s}");
            assert!(
                s["released_s"].is_number(),
                "{name}: commands came back: {s}"
            );
        }
    }
    assert!(dir.join("campaign.md").exists());
    // Each run left no process and no shared memory behind.
    for r in c["runs"].as_array().unwrap() {
        let g = RunGuard::new(Path::new(r["dir"].as_str().unwrap()));
        for (role, pid) in g.process_pids() {
            assert!(!alive(pid), "{}: {role} still alive", r["name"]);
        }
        let left = cadence::channels::resource_files(g.run_id());
        assert!(left.is_empty(), "{}: {left:?}", r["name"]);
    }
}

#[test]
fn a_broken_expectation_fails_the_run_and_says_why() {
    let _lock = shared();
    // A plan stays valid for its 200 ms horizon, so the fast loop cannot notice a dead slow loop
    // within 50 ms: the expectation must fail, and the run with it.
    let (status, r, _guard) = run_with_faults(
        "broken-expectation",
        "lockstep",
        "2",
        &[
            "--fault",
            "kind=kill,target=slow,at_s=0.8,expect.detect_within_ms=50",
        ],
    );
    assert!(!status.success());
    let f = &r["faults"][0];
    assert_eq!(f["outcome"], "fail", "{f}");
    assert!(f["why"].as_str().unwrap().contains("more than 50"), "{f}");
    assert!(
        r["problems"]
            .as_array()
            .unwrap()
            .iter()
            .any(|p| p.as_str().unwrap().contains("fault kill slow")),
        "{}",
        r["problems"]
    );
    // The run itself went on to the end on the terminal law.
    assert_eq!(r["loops"]["plant"]["cycles"], 2001);
}

#[test]
fn a_safe_stop_too_weak_for_the_disturbance_fails_its_verdict() {
    let _lock = shared();
    // Hold gains of 4 /s² and 4 /s cannot stop the arm against the seed-000 disturbance before
    // it passes its joint limits: the verdict must say so, and the run fail.
    let (status, r, _guard) = run_with_faults(
        "weak-safe-stop",
        "lockstep",
        "4",
        &[
            "--set",
            "plant.safe_stop.hold_kp=4",
            "--set",
            "plant.safe_stop.hold_kd=4",
            "--fault",
            "kind=kill,target=fast,at_s=1.2,restart_after_s=2",
        ],
    );
    assert!(!status.success());
    let f = &r["faults"][0];
    assert_eq!(f["outcome"], "fail", "{f}");
    assert!(
        f["why"]
            .as_str()
            .unwrap()
            .contains("outside the joint limits during the safe stop"),
        "{f}"
    );
}

#[test]
fn faults_inside_the_processes_repeat_exactly_in_lockstep() {
    let _lock = shared();
    let faults = [
        "--fault",
        "kind=corrupt,target=command,at_s=0.5,duration_s=0.5,share=0.2,corruption=huge",
        "--fault",
        "kind=drop,target=state,at_s=0.7,duration_s=0.5,share=0.2",
        "--fault",
        "kind=delay,target=slow,at_s=1.0,duration_s=0.4,delay_ms=30",
    ];
    let (s1, a, _g1) = run_with_faults("repeat-a", "lockstep", "2", &faults);
    let (s2, b, _g2) = run_with_faults("repeat-b", "lockstep", "2", &faults);
    assert!(
        s1.success() && s2.success(),
        "{}\n{}",
        a["faults"],
        b["faults"]
    );
    assert_eq!(a["plant"]["trajectory_hash"], b["plant"]["trajectory_hash"]);
    assert_eq!(a["faults"], b["faults"]);
    // ... and they did something: the trajectory differs from a clean run.
    let (_, clean, _g3) = run_with_faults("repeat-clean", "lockstep", "2", &[]);
    assert_ne!(
        a["plant"]["trajectory_hash"],
        clean["plant"]["trajectory_hash"]
    );
    assert_eq!(
        a["faults"][0]["details"]["corrupted_sent"],
        a["faults"][0]["details"]["rejected"]
    );
}

#[test]
fn a_realtime_kill_of_the_slow_loop_falls_back_and_recovers_after_the_restart() {
    let _lock = shared();
    let (status, r, guard) = run_with_faults(
        "realtime-kill",
        "realtime",
        "2.5",
        &[
            "--fault",
            "kind=kill,target=slow,at_s=0.8,restart_after_s=0.5",
        ],
    );
    let f = &r["faults"][0];
    assert!(status.success(), "{f}");
    assert_eq!(f["outcome"], "pass", "{f}");
    assert_eq!(f["recovered"], true, "{f}");
    assert_eq!(r["fault_actions"].as_array().unwrap().len(), 2);
    // The restarted process is the one in pids.json, and it is gone now.
    for (role, pid) in guard.process_pids() {
        assert!(!alive(pid), "{role} still alive");
    }
}
