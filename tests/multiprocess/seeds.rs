//! Seeds as processes: seed 003 in realtime, seed 004 in both clocks, seed 001 flown as processes and in realtime.

use crate::common::*;
use serde_json::Value;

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
fn the_seed_001_scenario_runs_in_realtime() {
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
}
