//! A run across hosts, tested on one machine as two: two launchers whose channels live in
//! distinct namespaces (`--namespace`), joined only by their Zenoh bridges over TCP on
//! 127.0.0.1. The plant's side runs plant, fast, logger and bridge; the other side the slow
//! loop (the MPC) and its bridge. Also: a Python client nobody here wrote (`eclipse-zenoh`)
//! reads the bridge's JSON states.
//!
//! Every test owns a [`RunGuard`] per launcher that kills what its run started, by PID, and
//! removes its shared memory, also when an assertion fails.

mod common;

use common::*;
use serde_json::Value;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

fn seed000() -> String {
    repo().join("config/default.toml").display().to_string()
}

/// One side of a split run of seed 000: `roles` in `namespace`, with these config overrides.
fn side(
    dir: &Path,
    clock: &str,
    duration: &str,
    roles: &str,
    namespace: &str,
    sets: &[String],
) -> Vec<String> {
    let mut args: Vec<String> = [
        "run",
        "--config",
        &seed000(),
        "--clock",
        clock,
        "--duration",
        duration,
        "--out",
        dir.to_str().unwrap(),
        "--roles",
        roles,
        "--namespace",
        namespace,
    ]
    .map(String::from)
    .to_vec();
    for s in sets {
        args.extend(["--set".to_string(), s.clone()]);
    }
    args
}

/// The plant's side: its bridge listens on `port`.
fn plant_side(dir: &Path, clock: &str, duration: &str, port: u16) -> Vec<String> {
    let sets = [
        format!("bridge.listen=[\"tcp/127.0.0.1:{port}\"]"),
        r#"bridge.export=["state", "heartbeat", "lifecycle"]"#.into(),
        r#"bridge.import=["plan", "heartbeat"]"#.into(),
    ];
    side(
        dir,
        clock,
        duration,
        "plant,fast,logger,bridge",
        "plant-host",
        &sets,
    )
}

/// The MPC's side: its bridge connects to the plant side's; `extra` overrides beside.
fn mpc_side(dir: &Path, clock: &str, duration: &str, port: u16, extra: &[String]) -> Vec<String> {
    let mut sets = vec![
        "bridge.listen=[]".into(),
        format!("bridge.connect=[\"tcp/127.0.0.1:{port}\"]"),
        r#"bridge.export=["plan", "heartbeat"]"#.into(),
        r#"bridge.import=["state", "lifecycle", "heartbeat"]"#.into(),
    ];
    sets.extend_from_slice(extra);
    side(dir, clock, duration, "slow,bridge", "mpc-host", &sets)
}

fn spawn(args: &[String]) -> std::process::Child {
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    spawn_launcher(&refs)
}

/// Start both sides (the MPC's with `mpc_extra` overrides), wait for both; their reports.
fn split_run(
    name: &str,
    clock: &str,
    duration: &str,
    mpc_extra: &[String],
    during: impl FnOnce(&RunGuard, &RunGuard),
) -> (Value, Value, [RunGuard; 2]) {
    let port = free_port();
    let (da, db) = (out_dir(&format!("{name}-a")), out_dir(&format!("{name}-b")));
    let mut a = RunGuard::new(&da);
    let mut b = RunGuard::new(&db);
    a.launcher = Some(spawn(&plant_side(&da, clock, duration, port)));
    b.launcher = Some(spawn(&mpc_side(&db, clock, duration, port, mpc_extra)));
    during(&a, &b);
    let (sa, ea) = wait_launcher(&mut a, Duration::from_secs(120));
    let (sb, eb) = wait_launcher(&mut b, Duration::from_secs(120));
    assert!(sa.success(), "plant side:\n{ea}\nmpc side:\n{eb}");
    assert!(sb.success(), "mpc side:\n{eb}\nplant side:\n{ea}");
    assert!(
        eb.contains(&format!(
            "joining run {:016x} of the other side",
            a.run_id().unwrap()
        )),
        "one run id on both sides: {eb}"
    );
    assert_eq!(a.run_id(), b.run_id());
    assert_all_gone(&a);
    assert_all_gone(&b);
    (report(&da), report(&db), [a, b])
}

fn bits(v: &Value) -> Vec<u64> {
    v.as_array()
        .expect("an array")
        .iter()
        .map(|x| x.as_f64().expect("a number").to_bits())
        .collect()
}

#[test]
fn a_lockstep_run_with_the_mpc_on_another_host_equals_the_one_host_run_bit_for_bit() {
    let _lock = shared();
    let (a, b, _guards) = split_run("split-lockstep", "lockstep", "2", &[], |_, _| {});
    let one = out_dir("split-lockstep-one");
    let guard = RunGuard::new(&one);
    let out = run(&[
        "run",
        "--config",
        &seed000(),
        "--clock",
        "lockstep",
        "--duration",
        "2",
        "--out",
        one.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let o = report(&one);
    assert_all_gone(&guard);
    for key in ["final_q", "final_qd"] {
        assert_eq!(
            bits(&a["plant"][key]),
            bits(&o["plant"][key]),
            "plant.{key}"
        );
    }
    for key in ["rms_error", "max_abs_error", "control_effort"] {
        assert_eq!(
            bits(&a["tracking"][key]),
            bits(&o["tracking"][key]),
            "tracking.{key}"
        );
    }
    assert_eq!(a["fast"]["plans_adopted"], o["fast"]["plans_adopted"]);
    assert_eq!(a["fast"]["fallback_cycles"], o["fast"]["fallback_cycles"]);
    // Every state the MPC plans from crossed, and every plan came back, none rejected.
    let ticks = 2000 / 20 + 1;
    assert_eq!(b["bridge"]["imported"]["state"]["delivered"], ticks);
    assert_eq!(a["bridge"]["imported"]["plan"]["delivered"], ticks);
    assert_eq!(
        a["bridge"]["imported"]["plan"]["rejected"],
        serde_json::json!({})
    );
    // Each side's report holds its own processes and names the others as remote.
    assert_eq!(a["processes"]["slow"]["stats_written"], false);
    assert_eq!(b["processes"]["plant"]["stats_written"], false);
    assert!(b["mpc"].is_object(), "the MPC's figures are on its side");
}

#[test]
fn a_realtime_run_with_the_mpc_on_a_host_whose_clock_is_30_s_off_plans_from_every_state() {
    let _lock = shared();
    // The MPC's host takes its wall clock to be 30 s ahead: the epoch through the wall clock
    // would start its processes 30 s late. Its bridge sees the two readings disagree and takes
    // the start's lead; its slow loop follows the states as they arrive.
    let offset = ["bridge.clock_offset_us=30000000".to_string()];
    let (a, b, _guards) = split_run("split-realtime", "realtime", "3", &offset, |_, _| {});
    let dir = std::env::temp_dir().join(format!(
        "cadence-test-split-realtime-b-{}",
        std::process::id()
    ));
    let log = std::fs::read_to_string(dir.join("logs/bridge.log")).unwrap_or_default();
    assert!(
        log.contains("s off the other side's"),
        "no clock warning in:\n{log}"
    );
    let config = std::fs::read_to_string(dir.join("config.toml")).unwrap_or_default();
    assert!(config.contains("release = \"arrival\""), "{config}");
    let plan_age = &a["bridge"]["imported"]["plan"]["age_us"];
    let state_age = &b["bridge"]["imported"]["state"]["age_us"];
    eprintln!(
        "state through two bridges: p50 {} µs, p99 {} µs, max {} µs; plan: p50 {} µs, p99 {} µs, max {} µs; \
         e_RMS {:?}",
        state_age["p50"],
        state_age["p99"],
        state_age["max"],
        plan_age["p50"],
        plan_age["p99"],
        plan_age["max"],
        a["tracking"]["rms_error"]
    );
    assert!(plan_age["count"].as_u64().unwrap() > 100, "{plan_age}");
    assert!(state_age["count"].as_u64().unwrap() > 100, "{state_age}");
    // The fast loop used the remote plans (a few may miss their cycle on this shared VM).
    let adopted = a["fast"]["plans_adopted"].as_u64().unwrap();
    assert!(adopted > 140, "plans adopted of 151: {adopted}");
    // Every planning tick's state found the slow loop, released by its arrival.
    let without = b["slow"]["cycles_without_state"].as_u64().unwrap();
    assert!(without <= 3, "cycles without state: {without}");
    assert_eq!(
        b["loops"]["slow"]["cycles"].as_u64().unwrap() + without,
        151
    );
    for e in a["tracking"]["rms_error"].as_array().unwrap() {
        assert!(e.as_f64().unwrap().is_finite());
    }
}

#[test]
fn the_link_faults_of_the_campaign_send_the_fast_loop_to_its_fallback_and_back() {
    let _lock = shared();
    // Three split runs: the MPC side's bridge paused, or killed and restarted, or the plant
    // side's bridge paused (the link cut), each for 0.5 s, judged on the plant's side.
    let out = out_dir("link-campaign");
    let entries = [
        "link-pause-remote-bridge",
        "link-kill-remote-bridge",
        "link-cut",
    ];
    let guards: Vec<RunGuard> = entries
        .iter()
        .flat_map(|e| {
            ["plant-side", "mpc-side"]
                .map(|side| RunGuard::new(&out.join(format!("{e}-seed1")).join(side)))
        })
        .collect();
    let config = seed000();
    let o = run(&[
        "fault-campaign",
        "--config",
        &config,
        "--clock",
        "realtime",
        "--only",
        "link",
        "--seeds",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    for g in &guards {
        assert_all_gone(g);
    }
    let c: Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("campaign.json")).expect("campaign.json"),
    )
    .expect("JSON");
    let runs = c["runs"].as_array().expect("runs");
    let names: Vec<&str> = runs.iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert_eq!(names, entries);
    for r in runs {
        let f = &r["fault"];
        assert_eq!(r["passed"], true, "{}: {}", r["name"], f["why"]);
        // Noticed when the last plan's horizon ran out (200 ms), back on the MPC after.
        let detected = f["detected_after_ms"].as_f64().unwrap();
        assert!(detected <= 202.0, "{}: {detected} ms", r["name"]);
        assert_eq!(f["recovered"], true, "{}", r["name"]);
    }
    // The MPC side carried out its bridge's fault and left the judgement to the plant's side.
    let mpc = report(&out.join("link-kill-remote-bridge-seed1/mpc-side"));
    assert_eq!(mpc["faults"][0]["outcome"], "judged_on_the_other_host");
    let actions: Vec<&str> = mpc["fault_actions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["action"].as_str().unwrap())
        .collect();
    assert_eq!(actions, ["kill", "restart"]);
}

#[test]
fn a_python_zenoh_client_receives_the_bridged_states_as_json() {
    let _lock = shared();
    let port = free_port();
    let dir = out_dir("zenoh-client");
    let mut guard = RunGuard::new(&dir);
    guard.launcher = Some(spawn_launcher(&[
        "run",
        "--config",
        &seed000(),
        "--clock",
        "realtime",
        "--duration",
        "3",
        "--out",
        dir.to_str().unwrap(),
        "--set",
        &format!("bridge.listen=[\"tcp/127.0.0.1:{port}\"]"),
        "--set",
        "bridge.export=[\"state\"]",
        "--set",
        "bridge.json=true",
    ]));
    let t0 = Instant::now();
    while !guard.pids().is_some_and(|p| p["bridge"].is_number()) {
        assert!(t0.elapsed().as_secs() < 30, "no bridge in pids.json");
        std::thread::sleep(Duration::from_millis(20));
    }
    let script = repo().join("tests/readers/zenoh_client.py");
    let out = Command::new("python3")
        .args([
            script.to_str().unwrap(),
            &format!("tcp/127.0.0.1:{port}"),
            "cadence/seed000-mpc-ism/json/state",
            "--seconds",
            "2",
        ])
        .output();
    let (status, err) = wait_launcher(&mut guard, Duration::from_secs(60));
    assert!(status.success(), "{err}");
    let r = report(&dir);
    assert_all_gone(&guard);
    let client = match out {
        Ok(o)
            if o.status.code() == Some(3)
                && std::env::var_os("CADENCE_REQUIRE_READERS").is_none() =>
        {
            eprintln!(
                "SKIPPED the Zenoh client: {} (pip install eclipse-zenoh==1.10.2; .ci/run installs it)",
                String::from_utf8_lossy(&o.stderr).trim()
            );
            return;
        }
        Ok(o) => {
            assert!(
                o.status.success(),
                "client: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            serde_json::from_slice::<Value>(&o.stdout).expect("the client prints JSON")
        }
        Err(e) => panic!("python3 cannot run: {e}"),
    };
    let ticks: Vec<u64> = client["ticks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_u64().unwrap())
        .collect();
    // 2 s of states at the slow loop's rate (every 20th tick): a count, not a rate.
    assert!(ticks.len() >= 20, "{client}");
    assert!(
        ticks.windows(2).all(|w| w[1] > w[0]),
        "ticks increase: {ticks:?}"
    );
    assert!(ticks.iter().all(|t| t % 20 == 0), "{ticks:?}");
    assert_eq!(client["encoding"], "application/json;cadence.JointState");
    assert_eq!(client["first"]["dof"], 3);
    assert!(r["bridge"]["exported"]["state"].as_u64().unwrap() >= ticks.len() as u64);
}

#[test]
fn a_split_that_would_carry_the_1khz_loop_or_lacks_a_bridge_is_refused_before_anything_starts() {
    let dir = out_dir("split-refused");
    for (roles, sets, expect) in [
        (
            "plant,logger,bridge",
            vec![],
            "plant and fast run on one host",
        ),
        (
            "plant,fast,logger",
            vec![],
            "a split run needs the bridge here",
        ),
        (
            "plant,fast,logger,bridge",
            vec![
                "bridge.listen=[\"tcp/127.0.0.1:7447\"]",
                "bridge.export=[\"state\"]",
            ],
            "bridge.import must hold 'heartbeat'",
        ),
        (
            "slow,bridge",
            vec![
                "bridge.connect=[\"tcp/127.0.0.1:7447\"]",
                "bridge.import=[\"heartbeat\", \"state\", \"lifecycle\", \"plan\"]",
            ],
            "its writer slow runs here",
        ),
        ("fast,plant,tower", vec![], "'tower' is not a role"),
    ] {
        let mut args = vec![
            "run".to_string(),
            "--config".into(),
            seed000(),
            "--out".into(),
            dir.display().to_string(),
            "--roles".into(),
            roles.into(),
        ];
        for s in sets {
            args.push("--set".into());
            args.push(s.into());
        }
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = run(&refs);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{roles}: {err}");
        assert!(err.contains(expect), "{roles}: {err}");
        assert!(!dir.join("pids.json").exists(), "{roles}: nothing started");
    }
}
