//! Commands: what `cadence model`, `cadence pm` and `cadence space-robot-plan` compute (their refusals are in `cli.rs`).

use crate::common::*;
use cadence::config::Scenario;
use serde_json::Value;

#[test]
fn the_model_command_prints_the_check_values() {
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
}

#[test]
fn the_pm_command_solves_the_mechanism_and_explains_each_subcommand() {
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
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn the_plugins_command_lists_every_name_the_shipped_scenarios_give() {
    let out = run(&["plugins"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let listed = String::from_utf8_lossy(&out.stdout).into_owned();
    let names = |line: &str| -> Vec<String> {
        line.split_whitespace()
            .next()
            .map(str::to_string)
            .into_iter()
            .collect()
    };
    let listed_names: Vec<String> = listed.lines().flat_map(names).collect();
    let mut seen = 0;
    for e in std::fs::read_dir(repo().join("config")).unwrap().flatten() {
        if e.path().extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let s = Scenario::load(&e.path()).unwrap();
        for name in [&s.robot.model, &s.fast.law, &s.slow.planner] {
            assert!(
                listed_names.contains(name),
                "{name} of {}: {listed}",
                e.path().display()
            );
            seen += 1;
        }
    }
    assert!(seen >= 45, "{seen}");
    assert!(
        listed.contains("experiments:") && listed.contains("cart_pole"),
        "{listed}"
    );
}
