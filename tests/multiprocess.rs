//! Multi-process tests: whole runs through the launcher, as a user starts them.
//!
//! Every test owns a [`RunGuard`]: when it is dropped (also on a failed assertion) it kills the
//! launcher and every process listed in the run's `pids.json` by PID, and removes the run's
//! shared memory.

// Joint loops index several per-joint arrays at once, as the equations do.
#![allow(clippy::needless_range_loop)]

mod common;

use cadence::channels::resource_files;
use cadence::config::Scenario;
use common::*;
use serde_json::Value;
use std::path::{Path, PathBuf};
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
fn the_lockstep_processes_match_the_in_process_run_bit_for_bit() {
    let _lock = shared();
    // Every shipped scenario: the double integrator; the PUMA with perturbed constants,
    // friction and the seeded η disturbance; the serial-chain PUMA with a payload; seed 000
    // (ISM + MPC with Clarabel) with and without the sliding mode; seed 003's PRRR arm under
    // PID, quintic, open-loop torque and ISM + MPC. The processes run the same tasks (their
    // control policy included) as the in-process simulation.
    let mut names: Vec<String> = std::fs::read_dir(repo().join("config"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    names.sort();
    assert!(names.len() >= 9, "{names:?}");
    for name in &names {
        let dir = out_dir(&format!("bitexact-{name}"));
        let _guard = RunGuard::new(&dir);
        let cfg = repo().join("config").join(name);
        let out = run(&[
            "run",
            "--config",
            cfg.to_str().unwrap(),
            "--clock",
            "lockstep",
            "--duration",
            "2",
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let r = report(&dir);
        let mut s = Scenario::load(&cfg).unwrap();
        s.scenario.duration_s = 2.0;
        let sim =
            cadence::sim::simulate(&s, &cadence::experiments::catalog()).expect("in-process run");
        assert_eq!(
            r["plant"]["trajectory_hash"],
            format!("{:016x}", sim.trajectory_hash),
            "{name}"
        );
        for j in 0..s.robot.dof {
            assert_eq!(
                r["plant"]["final_q"][j].as_f64().unwrap().to_bits(),
                sim.final_q[j].to_bits(),
                "{name}"
            );
            assert_eq!(
                r["plant"]["final_qd"][j].as_f64().unwrap().to_bits(),
                sim.final_qd[j].to_bits(),
                "{name}"
            );
            assert_eq!(
                r["tracking"]["rms_error"][j].as_f64().unwrap().to_bits(),
                sim.tracking.rms_error[j].to_bits(),
                "{name}"
            );
        }
        assert_eq!(r["tracking"]["samples"], sim.tracking.samples, "{name}");
        assert_eq!(
            r["plant"]["counters"]["saturations"], sim.plant.saturations,
            "{name}"
        );
        assert_eq!(r["fast"]["fallback_cycles"], sim.fallback_cycles, "{name}");
    }
}

#[test]
fn the_puma_pd_scenario_reports_its_plant_counters() {
    let _lock = shared();
    let (r, guard) = run_scenario("puma", "puma560-pd", "lockstep", None);
    for k in [
        "saturations",
        "watchdog_periods",
        "watchdog_engagements",
        "limit_periods",
        "limit_entries",
    ] {
        assert!(
            r["plant"]["counters"][k].is_u64(),
            "plant.counters.{k} missing: {}",
            r["plant"]
        );
    }
    // Commands arrive every tick in lockstep: the watchdog never engages.
    assert_eq!(r["plant"]["counters"]["watchdog_periods"], 0);
    // PD alone against the seed-000 disturbance: tracking is visibly hurt, but bounded.
    for j in 0..3 {
        let rms = r["tracking"]["rms_error"][j].as_f64().unwrap();
        assert!(rms > 1e-3 && rms < 0.2, "joint {j} rms {rms}");
    }
    assert_all_gone(&guard);
}

fn check_percentiles(v: &Value, what: &str) {
    for k in ["p50", "p90", "p99", "p999", "max"] {
        assert!(v[k].as_f64().is_some(), "{what}.{k} missing in {v}");
    }
    let (p50, p99, max) = (
        v["p50"].as_f64().unwrap(),
        v["p99"].as_f64().unwrap(),
        v["max"].as_f64().unwrap(),
    );
    assert!(
        p50 <= p99 && p99 <= max,
        "{what}: percentiles out of order {v}"
    );
}

#[test]
fn a_short_realtime_run_writes_a_complete_report() {
    let _lock = shared();
    let (r, guard) = run_scenario("realtime", "double-integrator", "realtime", Some("2"));
    let dir = guard.dir.clone();
    for k in [
        "schema",
        "scenario",
        "clock",
        "duration_s",
        "machine",
        "loops",
        "ipc",
        "tracking",
    ] {
        assert!(!r[k].is_null(), "report lacks {k}");
    }
    assert_eq!(r["clock"], "realtime");
    assert_eq!(r["duration_s"], 2.0);
    for k in [
        "kernel",
        "cpus",
        "sched_fifo",
        "mlockall",
        "cpu_dma_latency",
    ] {
        assert!(!r["machine"][k].is_null(), "machine lacks {k}");
    }
    for role in ["plant", "fast", "slow", "logger"] {
        let l = &r["loops"][role];
        for k in [
            "period_us",
            "core",
            "policy",
            "cycles",
            "deadline_misses",
            "overruns",
        ] {
            assert!(l.get(k).is_some(), "loops.{role} lacks {k}");
        }
        for h in [
            "wakeup_latency_us",
            "compute_us",
            "response_us",
            "input_age_us",
        ] {
            check_percentiles(&l[h], &format!("loops.{role}.{h}"));
            let file = dir
                .join("hgrm")
                .join(format!("{role}_{}.hgrm", h.trim_end_matches("_us")));
            let text = std::fs::read_to_string(&file)
                .unwrap_or_else(|_| panic!("{} missing", file.display()));
            assert!(
                text.contains("Value") && text.contains("#[Mean"),
                "{} is not an hgrm file",
                file.display()
            );
        }
    }
    // Time-resolved jitter: one interval log per loop and metric, tagged, 100 ms intervals.
    for role in ["plant", "fast", "slow", "logger"] {
        for m in ["wakeup_latency", "response"] {
            let file = dir.join("hgrm").join(format!("{role}_{m}.hlog"));
            let text = std::fs::read_to_string(&file)
                .unwrap_or_else(|_| panic!("{} missing", file.display()));
            let intervals = text
                .lines()
                .filter(|l| l.contains(&format!("Tag={role}.{m}")))
                .count();
            assert!(
                (18..=24).contains(&intervals),
                "{}: {intervals} intervals\n{text}",
                file.display()
            );
        }
    }
    // Every release of the plant was either run or skipped after an overrun, never lost.
    let plant = &r["loops"]["plant"];
    let cycles = plant["cycles"].as_u64().unwrap();
    let skipped = plant["skipped_releases"].as_u64().unwrap();
    // (An overrun of one of the last cycles may count releases past the end as skipped.)
    assert!((2001..2001 + 50).contains(&(cycles + skipped)), "{plant}");
    assert_eq!(
        r["plant"]["ticks"], 2000,
        "the plant integrates to the end of the run"
    );
    let slow = &r["loops"]["slow"];
    let slow_total = slow["cycles"].as_u64().unwrap() + slow["skipped_releases"].as_u64().unwrap();
    assert!((101..101 + 5).contains(&slow_total), "{slow}");
    check_percentiles(&r["ipc"]["sense_to_actuate_us"], "ipc.sense_to_actuate_us");
    assert_eq!(r["tracking"]["rms_error"].as_array().unwrap().len(), 3);
    assert!(dir.join("config.toml").exists());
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
fn a_bad_config_stops_before_any_process_starts() {
    let dir = out_dir("badcfg");
    let text =
        std::fs::read_to_string(config())
            .unwrap()
            .replacen("period_us = 1000", "period_us = 0", 1);
    let bad = std::env::temp_dir().join(format!("cadence-bad-{}.toml", std::process::id()));
    std::fs::write(&bad, text).unwrap();
    let out = run(&[
        "run",
        "--config",
        bad.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("plant.period_us") && stderr.contains('0'),
        "{stderr}"
    );
    assert!(
        !dir.exists(),
        "nothing may be started or written for a bad config"
    );
    let out = run(&[
        "run",
        "--config",
        config().to_str().unwrap(),
        "--duration",
        "-3",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("--duration") && stderr.contains("-3"),
        "{stderr}"
    );
    // A typo of a key is no default: the seed-000 scenario with `q_max` of its joint limits
    // misspelt stops here, naming the key, as does an override of a key that does not exist.
    let text = std::fs::read_to_string(repo().join("config/default.toml"))
        .unwrap()
        .replacen(
            "q_max = [1.83, 2.71, 3.49]\n\n[robot",
            "q_mx = [1.83, 2.71, 3.49]\n\n[robot",
            1,
        );
    std::fs::write(&bad, text).unwrap();
    for args in [
        vec!["run", "--config", bad.to_str().unwrap()],
        vec![
            "run",
            "--config",
            config().to_str().unwrap(),
            "--set",
            "robot.q_mx=[1.0, 1.0, 1.0]",
        ],
    ] {
        let mut args = args.clone();
        args.extend(["--out", dir.to_str().unwrap()]);
        let out = run(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains("`robot.q_mx`"), "{args:?}: {stderr}");
        assert!(!dir.exists(), "nothing may be started for {args:?}");
    }
    // A core the machine lacks is a bad configuration here, named, not a warning at run time.
    let out = run(&[
        "run",
        "--config",
        config().to_str().unwrap(),
        "--set",
        "plant.core=1000",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("plant.core"), "{stderr}");
    let _ = std::fs::remove_file(bad);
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

#[test]
fn the_model_command_prints_the_check_values_and_rejects_bad_input() {
    let cfg = repo().join("config/default.toml");
    let out = run(&[
        "model",
        "--config",
        cfg.to_str().unwrap(),
        "--q",
        "0.3,-0.5,0.8",
        "--qd",
        "0.5,-0.4,0.3",
        "--qdd",
        "1,-2,0.5",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    let close = |a: &Value, b: f64| (a.as_f64().unwrap() - b).abs() < 1e-6;
    assert!(close(&v["M"][0][0], 3.851959724), "{}", v["M"]);
    assert!(close(&v["M"][1][2], 0.592192692), "{}", v["M"]);
    assert!(close(&v["g"][1], -35.391397110), "{}", v["g"]);
    assert!(close(&v["C_qd"][0], -0.193770200), "{}", v["C_qd"]);
    for (i, t) in [4.469486460, -50.475755846, -3.129720142]
        .iter()
        .enumerate()
    {
        assert!(close(&v["tau"][i], *t), "{}", v["tau"]);
    }
    // The plant's model differs (perturbed constants): same shape, other numbers.
    let out = run(&[
        "model",
        "--config",
        cfg.to_str().unwrap(),
        "--which",
        "plant",
        "--q",
        "0.3,-0.5,0.8",
    ]);
    let p: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_ne!(p["M"][0][0], v["M"][0][0]);
    // The chain model of the same arm through the same command.
    let chain = repo().join("config/puma560-chain.toml");
    let out = run(&[
        "model",
        "--config",
        chain.to_str().unwrap(),
        "--which",
        "plant",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Bad input: wrong length, not a number.
    let out = run(&["model", "--config", cfg.to_str().unwrap(), "--q", "0.1,0.2"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("--q has 2 values"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = run(&[
        "model",
        "--config",
        cfg.to_str().unwrap(),
        "--q",
        "0.1,x,0.3",
    ]);
    assert!(!out.status.success());
}

#[test]
fn compare_runs_both_strategies_and_writes_the_tables() {
    let _lock = shared();
    let dir = out_dir("compare");
    let _guards = (
        RunGuard::new(&dir.join("mpc_ism")),
        RunGuard::new(&dir.join("mpc_only")),
    );
    let out = run(&[
        "compare",
        "--clock",
        "lockstep",
        "--config-dir",
        repo().join("config").to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let c: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("compare.json")).unwrap()).unwrap();
    for key in ["mpc_ism", "mpc_only"] {
        for k in ["rms_error", "control_effort"] {
            assert_eq!(
                c[key][k].as_array().map(|a| a.len()),
                Some(3),
                "{key}.{k}: {}",
                c[key]
            );
        }
        for k in ["q", "qd", "v"] {
            assert_eq!(
                c[key]["violations"][k].as_array().map(|a| a.len()),
                Some(3),
                "{key}.violations.{k}"
            );
        }
        for t in ["mpc_solve_us", "ism_step_us"] {
            for s in ["mean", "min", "max", "std", "p99"] {
                assert!(c[key][t][s].is_number(), "{key}.{t}.{s}: {}", c[key][t]);
            }
        }
    }
    assert_eq!(c["paper"]["mpc_ism"]["rms_error"][2], 0.0152);
    for j in 0..3 {
        assert!(
            c["rms_ratio"][j].as_f64().unwrap() >= 10.0,
            "{}",
            c["rms_ratio"]
        );
    }
    let md = std::fs::read_to_string(dir.join("compare.md")).unwrap();
    assert!(
        md.contains("MPC/ISM (paper)") && md.contains("MPC solve"),
        "{md}"
    );
}

#[test]
fn the_seed_003_scenarios_run_in_lockstep_and_do_what_the_seed_says() {
    let _lock = shared();
    // Computed-torque PID on the sinusoids: joint 3 starts 0.3 rad off and converges.
    let (r, g) = run_scenario("prrr-pid-lockstep", "prrr-pid", "lockstep", None);
    assert_all_gone(&g);
    for j in 0..4 {
        let fin = r["tracking"]["final_error"][j].as_f64().unwrap().abs();
        assert!(fin < 1e-3, "prrr-pid joint {j} final error {fin}");
    }
    assert!(
        r["tracking"]["max_abs_error"][2].as_f64().unwrap() >= 0.29,
        "joint 3 started 0.3 rad away"
    );
    // The quintic planner's move, followed closely.
    let (r, _g) = run_scenario("prrr-quintic-lockstep", "prrr-quintic", "lockstep", None);
    for j in 0..4 {
        assert!(
            r["tracking"]["max_abs_error"][j].as_f64().unwrap() < 1e-4,
            "{}",
            r["tracking"]
        );
    }
    assert!(
        (r["plant"]["final_q"][3].as_f64().unwrap() - std::f64::consts::FRAC_PI_2).abs() < 1e-4
    );
    // Open loop: the energy books close to integration accuracy, friction included.
    let (r, _g) = run_scenario(
        "prrr-open-loop-lockstep",
        "prrr-open-loop",
        "lockstep",
        None,
    );
    let e = &r["plant"]["energy"];
    assert_eq!(e["disturbance_active"], false);
    assert!(e["friction_loss"].as_f64().unwrap() > 0.1, "{e}");
    assert!(e["relative_residual"].as_f64().unwrap() < 1e-9, "{e}");
    // ISM + MPC on this arm from config alone: accurate, every constraint kept, every solve solved.
    let (r, _g) = run_scenario("prrr-mpc-ism-lockstep", "prrr-mpc-ism", "lockstep", None);
    for k in ["q", "qd", "v"] {
        assert!(
            r["constraints"][k]
                .as_array()
                .unwrap()
                .iter()
                .all(|n| n == 0),
            "{}",
            r["constraints"]
        );
    }
    assert_eq!(r["mpc"]["fallback_plans"], 0);
    for j in 0..4 {
        assert!(
            r["tracking"]["rms_error"][j].as_f64().unwrap() < 5e-3,
            "{}",
            r["tracking"]
        );
    }
}

#[test]
fn the_seed_003_scenarios_run_in_realtime_with_complete_reports() {
    let _lock = shared();
    for name in ["prrr-pid", "prrr-quintic", "prrr-open-loop", "prrr-mpc-ism"] {
        let (r, g) = run_scenario(&format!("{name}-realtime"), name, "realtime", Some("1"));
        assert_eq!(r["complete"], true, "{name}");
        assert_eq!(
            r["tracking"]["rms_error"].as_array().map(|a| a.len()),
            Some(4),
            "{name}"
        );
        for role in ["plant", "fast", "slow", "logger"] {
            assert!(
                r["loops"][role]["cycles"].as_u64().unwrap() > 0,
                "{name} {role}"
            );
        }
        assert_all_gone(&g);
    }
}

#[test]
fn the_seed_004_scenario_runs_in_both_clocks_and_reports_the_platform_pose() {
    let _lock = shared();
    let (r, g) = run_scenario("pm-lockstep", "pm-mpc-ism", "lockstep", None);
    assert_all_gone(&g);
    assert_eq!(r["complete"], true);
    let s = &r["seed004"];
    assert_eq!(s["forward_failures"], 0, "{s}");
    assert!(s["samples"].as_u64().unwrap() >= 4000, "{s}");
    // The platform follows its move: the poses the forward model finds from the legs.
    let rms: Vec<f64> = (0..3)
        .map(|k| s["pose_error_rms"][k].as_f64().unwrap())
        .collect();
    assert!(rms[0] < 1e-3 && rms[1] < 1e-3 && rms[2] < 2e-4, "{s}");
    for k in 0..3 {
        let leg = s["leg_error_rms"][k].as_f64().unwrap();
        assert!(leg > 0.0 && leg < 2e-4, "{s}");
        // the fast loop's own leg tracking and this section's (recorded plant states) agree
        let tr = r["tracking"]["rms_error"][k].as_f64().unwrap();
        assert!(
            (leg - tr).abs() < 0.02 * tr,
            "leg {k}: {leg} vs tracking {tr}"
        );
    }
    assert!(s["forward_solve_us"]["mean"].as_f64().unwrap() > 0.0);
    assert_eq!(r["mpc"]["fallback_plans"], 0);
    for k in ["q", "qd", "v"] {
        assert!(
            r["constraints"][k]
                .as_array()
                .unwrap()
                .iter()
                .all(|n| n == 0),
            "{}",
            r["constraints"]
        );
    }
    let (r, g) = run_scenario("pm-realtime", "pm-mpc-ism", "realtime", Some("1"));
    assert_all_gone(&g);
    assert_eq!(r["complete"], true);
    assert_eq!(r["seed004"]["forward_failures"], 0, "{}", r["seed004"]);
    assert!(r["seed004"]["samples"].as_u64().unwrap() > 500);
}

#[test]
fn the_pm_command_solves_the_mechanism_and_rejects_bad_input() {
    let json = |args: &[&str]| -> Value {
        let out = run(args);
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).expect("JSON on stdout")
    };
    let size = ["--base", "0.6", "--platform", "0.4"];
    let mut inv = vec!["pm", "inverse"];
    inv.extend(size);
    inv.extend(["--alpha", "-0.1", "--lambda-deg", "-12", "--zo", "1.5"]);
    let v = json(&inv);
    assert!(
        (v["pose"]["lambda_deg"].as_f64().unwrap() + 12.0).abs() < 1e-12,
        "{v}"
    );
    assert_eq!(v["pose"]["beta"], 0.0);
    let legs: Vec<String> = (0..3)
        .map(|i| v["legs"][i].as_f64().unwrap().to_string())
        .collect();
    let legs = legs.join(",");
    // forward from those legs, the continuity choice near the pose: the pose again.
    let mut fw = vec!["pm", "forward"];
    fw.extend(size);
    fw.extend(["--legs", &legs, "--near", "-0.1,-0.2,1.5"]);
    let f = json(&fw);
    let k = f["nearest"].as_u64().expect("a nearest solution") as usize;
    let sol = &f["solutions"][k];
    assert!((sol["alpha"].as_f64().unwrap() + 0.1).abs() < 1e-9, "{sol}");
    assert!(
        (sol["lambda"].as_f64().unwrap() + 12f64.to_radians()).abs() < 1e-9,
        "{sol}"
    );
    assert!((sol["zo"].as_f64().unwrap() - 1.5).abs() < 1e-9, "{sol}");
    assert!(sol["residual"].as_f64().unwrap() < 1e-9);
    let t2: Vec<f64> = f["solutions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["t2"].as_f64().unwrap())
        .collect();
    assert!(t2.windows(2).all(|w| w[0] <= w[1]), "sorted by t2: {t2:?}");
    assert_eq!(f["polynomial_degree"], 18);
    // velocity with accelerations, a list that starts with a negative number
    let mut ve = vec!["pm", "velocity"];
    ve.extend(size);
    ve.extend([
        "--alpha",
        "0.1",
        "--lambda",
        "-0.2",
        "--zo",
        "1.4",
        "--rates",
        "-0.1,0.2,0.05",
        "--accels",
        "-1,0,0.5",
    ]);
    let m = json(&ve);
    assert_eq!(m["J"].as_array().unwrap().len(), 6);
    assert!(
        m["epsilon"].is_array()
            && m["a"].is_array()
            && m["J_v"].is_array()
            && m["J_omega"].is_array()
    );
    // stiffness at the paper's example, default material: K symmetric, deformation = −C w
    let v = json(&[
        "pm",
        "stiffness",
        "--base",
        "0.6928203230275509",
        "--platform",
        "0.34641016151377546",
        "--alpha-deg",
        "-18.62",
        "--lambda-deg",
        "12.4",
        "--zo",
        "1.36",
        "--force",
        "-5,10,10",
        "--torque",
        "0,0,0",
    ]);
    for i in 0..6 {
        for j in 0..6 {
            let (a, b) = (
                v["K"][i][j].as_f64().unwrap(),
                v["K"][j][i].as_f64().unwrap(),
            );
            assert!(
                (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0),
                "K[{i}][{j}]"
            );
        }
        let d = v["deformation"][i].as_f64().unwrap();
        let want: f64 = -(0..3)
            .map(|j| v["C"][i][j].as_f64().unwrap() * [-5.0, 10.0, 10.0][j])
            .sum::<f64>();
        assert!(
            (d - want).abs() < 1e-15 + 1e-9 * want.abs(),
            "deformation[{i}]"
        );
        assert!((v["displacement"][i].as_f64().unwrap() + d).abs() < 1e-18);
    }
    // bad input: exit 2, the field named
    for (args, needle) in [
        (
            vec![
                "pm",
                "forward",
                "--base",
                "0.6",
                "--platform",
                "0.4",
                "--legs",
                "1.6,-1,1.6",
            ],
            "leg 2",
        ),
        (
            vec![
                "pm",
                "forward",
                "--base",
                "0.6",
                "--platform",
                "0.4",
                "--legs",
                "0.1,3,0.1",
            ],
            "no assembly",
        ),
        (
            vec![
                "pm",
                "inverse",
                "--base",
                "-0.6",
                "--platform",
                "0.4",
                "--alpha",
                "0",
                "--lambda",
                "0",
                "--zo",
                "1",
            ],
            "base",
        ),
        (
            vec![
                "pm",
                "inverse",
                "--base",
                "0.6",
                "--platform",
                "0.4",
                "--alpha",
                "0",
                "--lambda-deg",
                "90",
                "--zo",
                "1",
            ],
            "lambda",
        ),
        (
            vec![
                "pm",
                "stiffness",
                "--base",
                "0.6",
                "--platform",
                "0.4",
                "--alpha",
                "0.1",
                "--lambda",
                "-0.2",
                "--zo",
                "1.4",
                "--ei",
                "-5",
            ],
            "ei = -5",
        ),
        (
            vec![
                "pm",
                "velocity",
                "--base",
                "0.6",
                "--platform",
                "0.4",
                "--alpha",
                "0.1",
                "--lambda",
                "-0.2",
                "--zo",
                "1.4",
                "--rates",
                "1,2",
            ],
            "--rates",
        ),
    ] {
        let out = run(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    for sub in ["inverse", "forward", "velocity", "stiffness"] {
        let out = run(&["pm", sub, "--help"]);
        assert!(
            out.status.success() && String::from_utf8_lossy(&out.stdout).contains("--base"),
            "{sub} --help"
        );
    }
}

#[test]
fn the_space_robot_planner_solves_both_cases_and_draws_them() {
    let out = std::env::temp_dir().join(format!("cadence-space-plan-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    for case in ["1", "2"] {
        let o = run(&[
            "space-robot-plan",
            "--case",
            case,
            "--out",
            out.to_str().unwrap(),
            "--step",
            "0.002",
        ]);
        assert!(
            o.status.success(),
            "case {case}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let v: Value = serde_json::from_slice(&o.stdout).expect("JSON on stdout");
        assert!(v["boundary_residual"].as_f64().unwrap() < 1e-8, "{v}");
        assert!(v["path_error_max_m"].as_f64().unwrap() < 1e-6, "{v}");
        assert!(
            v["cost"].as_f64().unwrap() > 0.0 && v["continuation_steps"].as_u64().unwrap() >= 1
        );
        let svg = std::fs::read_to_string(out.join(format!("fig3-case{case}.svg"))).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.matches("<polyline").count() == 12,
            "11 frames and the path"
        );
        let m: Value = serde_json::from_str(
            &std::fs::read_to_string(out.join(format!("maneuver-case{case}.json"))).unwrap(),
        )
        .unwrap();
        assert_eq!(m["samples"].as_array().unwrap().len(), 501);
    }
    // the perturbation controller at 1 kHz (a 0.5 ms plan), flown in-process
    let o = run(&[
        "space-robot-plan",
        "--out",
        out.to_str().unwrap(),
        "--step",
        "0.0005",
        "--controller",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON on stdout");
    let c = &v["perturbation_control"];
    assert_eq!(c["period_s"].as_f64(), Some(1e-3), "{c}");
    assert_eq!(c["controlled"]["diverged"], false);
    for key in [
        "translation",
        "rotation_0_1",
        "rotation_2_3",
        "tip_elastic_arm1",
        "tip_elastic_arm2",
    ] {
        let r = &c["uncontrolled_over_controlled"][key];
        assert!(
            r["peak"].as_f64().unwrap() > 10.0 && r["rms"].as_f64().unwrap() > 10.0,
            "{key}: {r}"
        );
    }
    let o = run(&[
        "space-robot-plan",
        "--case",
        "3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--case 3"));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn the_model_command_does_prrr_kinematics_and_inverse_kinematics() {
    let cfg = repo().join("config/prrr-pid.toml");
    let cfg = cfg.to_str().unwrap();
    for elbow in ["up", "down"] {
        let out = run(&[
            "model",
            "--config",
            cfg,
            "--ik",
            "1.2,0.8,0.5,0.9",
            "--elbow",
            elbow,
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        let q: Vec<String> = v["q"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.to_string())
            .collect();
        let out = run(&["model", "--config", cfg, "--q", &q.join(",")]);
        let m: Value = serde_json::from_slice(&out.stdout).unwrap();
        let t = &m["kinematics"]["tool_transform"];
        for (k, want) in [(0, 1.2), (1, 0.8), (2, 0.5)] {
            assert!(
                (t[k][3].as_f64().unwrap() - want).abs() < 1e-9,
                "{elbow}: {t}"
            );
        }
        assert_eq!(m["kinematics"]["jacobian"].as_array().unwrap().len(), 6);
    }
    let out = run(&["model", "--config", cfg, "--ik", "3,0,0.5,0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("out of reach"));
}

#[test]
fn the_recording_holds_every_logged_message_and_exports_to_csv() {
    let _lock = shared();
    let (r, guard) = run_scenario("recording", "default", "lockstep", Some("2"));
    let dir = guard.dir.clone();
    let msgs = cadence::recording::read_messages(&dir.join("log.mcap")).expect("log.mcap readable");
    let count = |t: &str| msgs.iter().filter(|m| m.topic == t).count() as u64;
    for ch in [
        "state",
        "command",
        "telemetry",
        "plan",
        "loop_stats",
        "heartbeat",
    ] {
        let c = &r["logger"]["channels"][ch];
        assert_eq!(
            count(ch),
            c["received"].as_u64().unwrap(),
            "{ch}: recorded vs received"
        );
    }
    // Against the loops' own cycle counts: every state and plan is in the log or counted lost.
    let lost = |ch: &str| r["logger"]["channels"][ch]["lost"].as_u64().unwrap();
    assert_eq!(
        count("state") + lost("state"),
        r["loops"]["plant"]["cycles"].as_u64().unwrap()
    );
    assert_eq!(
        count("plan") + lost("plan"),
        r["loops"]["slow"]["cycles"].as_u64().unwrap()
    );
    let first_state = msgs.iter().find(|m| m.topic == "state").unwrap();
    assert_eq!(first_state.data["q"].as_array().unwrap().len(), 3);
    let telemetry = msgs.iter().find(|m| m.topic == "telemetry").unwrap();
    assert!(telemetry.data["sigma"].is_array() && telemetry.data["u_ism"].is_array());
    // CSV: one file per channel, a header and one row per message.
    let out = run(&["export-csv", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.join("csv/state.csv")).unwrap();
    let mut lines = csv.lines();
    let head = lines.next().unwrap();
    assert!(
        head.starts_with("log_time_ns [ns],")
            && head.contains("q[2] [rad|m]")
            && head.contains("header.tick"),
        "{head}"
    );
    assert_eq!(lines.count() as u64, count("state"));
    // The human report.
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    for section in [
        "# Run report: seed000-mpc-ism",
        "## Tracking",
        "## Loops",
        "## MPC",
        "## Plant",
        "## Recording",
    ] {
        assert!(md.contains(section), "report.md lacks {section}");
    }
    assert_all_gone(&guard);
}

#[test]
fn a_killed_logger_leaves_a_readable_recording() {
    let _lock = shared();
    let dir = out_dir("killlogger");
    let (mut guard, _) = start(&dir, "30");
    guard.kill("logger");
    let _ = wait_launcher(&mut guard, Duration::from_secs(20));
    let msgs =
        cadence::recording::read_messages(&dir.join("log.mcap")).expect("readable after SIGKILL");
    let states = msgs.iter().filter(|m| m.topic == "state").count();
    // 1.5 s of running at 1 kHz, chunks closed every 0.2 s: well over a second of states.
    assert!(states > 800, "only {states} states in the recording");
    assert!(
        msgs.iter().all(|m| !m.data.is_null()),
        "every record is valid JSON"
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
fn the_reports_rebuild_from_the_recording_alone_with_identical_tables() {
    let _lock = shared();
    let (r, guard) = run_scenario("rebuild", "default", "lockstep", Some("2"));
    let dir = guard.dir.clone();
    for f in [
        "log.mcap",
        "report.json",
        "report.md",
        "report.html",
        "run.json",
    ] {
        assert!(dir.join(f).exists(), "{f} written");
    }
    // Only the recording goes to the new directory; everything else comes out of it.
    let again = out_dir("rebuilt");
    let out = run(&[
        "report",
        dir.to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let md = |d: &Path| std::fs::read_to_string(d.join("report.md")).unwrap();
    assert_eq!(md(&dir), md(&again), "report.md rebuilt identically");
    let rebuilt = report(&again);
    for key in [
        "loops",
        "tracking",
        "constraints",
        "mpc",
        "plant",
        "fast",
        "slow",
        "logger",
        "machine",
    ] {
        assert_eq!(r[key], rebuilt[key], "{key}");
    }
    for h in [
        "plant_wakeup_latency.hgrm",
        "fast_response.hgrm",
        "slow_mpc_solve.hgrm",
    ] {
        assert_eq!(
            std::fs::read(dir.join("hgrm").join(h)).unwrap(),
            std::fs::read(again.join("hgrm").join(h)).unwrap(),
            "{h}"
        );
    }
    // A directory without a recording is refused, naming it.
    let empty = out_dir("rebuild-empty");
    std::fs::create_dir_all(&empty).unwrap();
    let out = run(&["report", empty.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no recording"));
}

fn browser() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .flat_map(|b| std::env::split_paths(&path).map(move |d| d.join(b)))
        .find(|p| p.is_file())
}

/// Run the browser with `args` on `page`, killed after 120 s; returns (stdout, stderr).
fn headless(browser: &Path, profile: &Path, args: &[String], page: &Path) -> (String, String) {
    let mut child = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--disable-background-networking",
            "--enable-logging=stderr",
            "--v=0",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(args)
        .arg(format!("file://{}", page.display()))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("browser starts");
    let (mut so, mut se) = (child.stdout.take().unwrap(), child.stderr.take().unwrap());
    let t_out = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut so, &mut s);
        s
    });
    let t_err = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut se, &mut s);
        s
    });
    let t0 = Instant::now();
    loop {
        if child.try_wait().expect("try_wait").is_some() {
            break;
        }
        if t0.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("browser still running after 120 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    (
        t_out.join().unwrap_or_default(),
        t_err.join().unwrap_or_default(),
    )
}

#[test]
fn the_html_report_renders_every_plot_in_a_headless_browser() {
    let _lock = shared();
    let (r, guard) = run_scenario("html", "default", "realtime", Some("2"));
    assert_eq!(r["complete"], true);
    let dir = guard.dir.clone();
    let page = dir.join("report.html");
    let html = std::fs::read_to_string(&page).expect("report.html written");
    // Self-contained: nothing is fetched from anywhere.
    for needle in ["src=\"http", "href=\"http", "@import", "<link"] {
        assert!(!html.contains(needle), "report.html references {needle}");
    }
    let figures = html.matches("<figure class=\"plot\"").count();
    // q/q_ref and v/u_MPC/u_ISM per joint, error, σ per joint, plan compute, four latency plots.
    assert_eq!(figures, 3 + 1 + 3 + 3 + 1 + 4, "{figures} plots");
    // Readable: the reference dashed beneath q, legends in HTML off the data, latency on a log
    // axis with the deadline drawn, text at 14 px and more.
    assert_eq!(html.matches("<div class=\"legend\">").count(), figures);
    assert!(
        html.matches("stroke-dasharray").count() >= 3 + 4,
        "dashed references and deadlines"
    );
    assert!(html.contains("deadline 1000 µs") && html.contains("µs (log)"));
    let smallest = html
        .split("font-size=\"")
        .skip(1)
        .filter_map(|r| r.split('"').next()?.parse::<f64>().ok())
        .fold(f64::INFINITY, f64::min);
    assert!(smallest >= 13.0, "text at {smallest} px");
    let Some(b) = browser() else {
        assert!(
            std::env::var_os("CADENCE_REQUIRE_BROWSER").is_none(),
            "CADENCE_REQUIRE_BROWSER is set but no chromium is on PATH"
        );
        eprintln!("SKIPPED the browser check: no chromium on PATH (install the Debian package `chromium`)");
        return;
    };
    let profile = dir.join("browser-profile");
    let (dom, log) = headless(&b, &profile, &["--dump-dom".into()], &page);
    let attr = |name: &str| -> Option<usize> {
        let key = format!("{name}=\"");
        let start = dom.find(&key)? + key.len();
        dom[start..].split('"').next()?.parse().ok()
    };
    assert_eq!(
        attr("data-plots"),
        Some(figures),
        "{}",
        &dom[..dom.len().min(500)]
    );
    // Every series of every plot drawn with visible extent (the page's own check, in the
    // browser's layout).
    assert_eq!(
        attr("data-plots-ok"),
        Some(figures),
        "plots with a series not drawn or squashed; browser log:\n{log}"
    );
    for bad in ["plot without data", "Uncaught", "plots rendered:"] {
        assert!(!log.contains(bad), "browser console: {bad}\n{log}");
    }
    let png = dir.join("report.png");
    headless(
        &b,
        &profile,
        &[
            format!("--screenshot={}", png.display()),
            "--window-size=1000,5000".into(),
            "--hide-scrollbars".into(),
        ],
        &page,
    );
    let shot = std::fs::read(&png).expect("screenshot written");
    assert_eq!(&shot[..8], b"\x89PNG\r\n\x1a\n", "a PNG");
    // A blank page of this size compresses to a few kB; plots and tables make it far larger.
    assert!(shot.len() > 60_000, "screenshot of {} bytes", shot.len());
}

#[test]
fn the_seed_001_experiment_flies_both_cases_as_processes_and_the_controller_wins_by_far() {
    let _lock = shared();
    for case in ["1", "2"] {
        let dir = out_dir(&format!("space-robot-{case}"));
        let _guards = (
            RunGuard::new(&dir.join("controlled")),
            RunGuard::new(&dir.join("uncontrolled")),
        );
        let out = run(&[
            "space-robot",
            "--case",
            case,
            "--config-dir",
            repo().join("config").to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "case {case}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("space-robot.json")).unwrap())
                .unwrap();
        assert!(std::fs::read_to_string(dir.join("space-robot.md"))
            .unwrap()
            .contains("| arm 1 tip elastic displacement (m) |"));
        for key in ["controlled", "uncontrolled"] {
            assert_eq!(v[key]["complete"], true, "{key}: {}", v[key]);
            // the plan the processes shared is in the run directory
            assert!(dir.join(key).join("tvlqr-schedule.bin").is_file());
        }
        // uncontrolled, the arms bend by metres; controlled, by a fraction of a millimetre
        let u = v["uncontrolled"]["perturbations"]["tip_elastic_arm1"]["peak"]
            .as_f64()
            .unwrap();
        assert!(u > 1.0, "{u}");
        for (k, r) in v["uncontrolled_over_controlled"].as_object().unwrap() {
            let (p, s) = (r["peak"].as_f64().unwrap(), r["rms"].as_f64().unwrap());
            assert!(p > 10.0 && s > 10.0, "case {case} {k}: {r}");
        }
        for tag in ["a", "b", "c", "d"] {
            let svg =
                std::fs::read_to_string(dir.join(format!("fig4{tag}-case{case}.svg"))).unwrap();
            assert!(
                svg.contains("<svg") && svg.contains("controlled") && svg.contains("uncontrolled")
            );
        }
        let html = std::fs::read_to_string(dir.join("controlled").join("report.html")).unwrap();
        assert!(html.contains("seed001-tip-elastic") && html.contains("seed001-translation"));
    }
}

#[test]
fn the_seed_001_scenario_runs_in_realtime_and_refuses_a_start_off_its_maneuver() {
    let _lock = shared();
    let (r, g) = run_scenario("space-robot-rt", "space-robot-case1", "realtime", Some("1"));
    assert_all_gone(&g);
    assert_eq!(r["complete"], true, "{}", r["problems"]);
    let s = &r["seed001"];
    assert!(s["samples"].as_u64().unwrap() > 500, "{s}");
    assert!(s["perturbations"]["tip_elastic_arm1"]["peak"]
        .as_f64()
        .unwrap()
        .is_finite());
    // a start that is not the planned maneuver's: refused before any process starts
    let dir = out_dir("space-robot-bad-q0");
    let _guard = RunGuard::new(&dir);
    let cfg = repo().join("config").join("space-robot-case1.toml");
    let out = run(&[
        "run",
        "--config",
        cfg.to_str().unwrap(),
        "--clock",
        "lockstep",
        "--out",
        dir.to_str().unwrap(),
        "--set",
        "robot.q0=[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("robot.q0") && e.contains("-6.41"), "{e}");
    assert!(!dir.join("pids.json").exists(), "nothing started");
}
