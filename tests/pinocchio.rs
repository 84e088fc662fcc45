//! An outside reference held by CI: every shipped serial chain (each D-H file in
//! `config/robots/`, unperturbed and with each scenario's payload) built in Pinocchio, the
//! reference rigid-body dynamics library (PyPI `pin`), from the same file, and compared with
//! `cadence model --chain` at seeded random states: M, C·q̇, g, τ, the tool frame and its
//! Jacobian to 1e-12 absolute (`tests/readers/pinocchio_check.py`). Skipped, said loudly, when
//! `pin` is missing, unless `CADENCE_REQUIRE_READERS=1` (`.ci/run` sets it and installs `pin`).

mod common;

use common::*;
use serde_json::Value;
use std::process::Command;

/// The check's JSON and exit code, or `None` when it is skipped.
fn pinocchio(extra: &[&str]) -> Option<(Value, i32)> {
    let out = Command::new("python3")
        .arg(repo().join("tests/readers/pinocchio_check.py"))
        .arg(LAUNCHER)
        .arg(repo())
        .args(extra)
        .output();
    let required = std::env::var_os("CADENCE_REQUIRE_READERS").is_some();
    match out {
        Ok(o) if o.status.code() == Some(3) && !required => {
            eprintln!(
                "SKIPPED the Pinocchio check: {} (pip install pin==4.1.0; .ci/run installs it)",
                String::from_utf8_lossy(&o.stderr).trim()
            );
            None
        }
        Err(e) if !required => {
            eprintln!("SKIPPED the Pinocchio check: no python3 ({e})");
            None
        }
        Ok(o) if matches!(o.status.code(), Some(0 | 1)) => Some((
            serde_json::from_slice(&o.stdout)
                .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&o.stderr))),
            o.status.code().unwrap_or(-1),
        )),
        Ok(o) => panic!(
            "pinocchio_check.py failed ({:?}): {}",
            o.status.code(),
            String::from_utf8_lossy(&o.stderr)
        ),
        Err(e) => panic!("CADENCE_REQUIRE_READERS is set but python3 cannot run: {e}"),
    }
}

#[test]
fn every_shipped_chain_agrees_with_pinocchio_to_1e_12() {
    let Some((report, code)) = pinocchio(&["--states", "20", "--seed", "7"]) else {
        return;
    };
    assert_eq!(code, 0, "{report:#}");
    let chains = report["chains"].as_array().expect("chains");
    // Every D-H file, and the PUMA chain again with puma560-chain.toml's 1 kg payload.
    let files: Vec<String> = std::fs::read_dir(repo().join("config/robots"))
        .unwrap()
        .map(|e| format!("config/robots/{}", e.unwrap().file_name().to_string_lossy()))
        .collect();
    for f in &files {
        assert!(
            chains
                .iter()
                .any(|c| c["file"] == *f && c["payload_kg"] == 0.0),
            "{f}"
        );
    }
    assert!(chains
        .iter()
        .any(|c| c["file"] == "config/robots/puma560-akb.toml" && c["payload_kg"] == 1.0));
    for c in chains {
        for key in ["M", "C_qd", "g", "tau", "tool_transform", "jacobian"] {
            let d = c["max_abs_diff"][key].as_f64().expect(key);
            assert!(d <= 1e-12, "{}: {key} differs by {d:e}", c["file"]);
            assert!(
                c["max_abs_value"][key].as_f64().unwrap() > 0.0,
                "{key} was compared"
            );
        }
    }
}

#[test]
fn a_centre_of_mass_moved_by_1_mm_is_caught() {
    // Link 0 is excluded: the PRRR's first link only translates (its centre of mass does not
    // enter its dynamics) and the PUMA's has no mass.
    for link in ["1", "2", "3", "4", "5"] {
        let Some((report, code)) = pinocchio(&["--states", "3", "--shift-com", link]) else {
            return;
        };
        assert_eq!(code, 1, "link {link}: {report:#}");
        let worst = report["worst"].as_f64().unwrap();
        assert!(worst > 1e-6, "link {link}: {worst:e}");
    }
}

#[test]
fn the_model_command_takes_negative_values_as_values() {
    let bin = std::path::Path::new(LAUNCHER).parent().unwrap();
    let out = Command::new(repo().join("scripts/model"))
        .args([
            "--qd",
            "-0.5,0.1,0.2",
            "--q",
            "-0.3,-0.5,0.8",
            "--qdd",
            "-1,2,-0.5",
        ])
        .env("CADENCE_BIN_DIR", bin)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["qd"], serde_json::json!([-0.5, 0.1, 0.2]));
    assert_eq!(v["q"], serde_json::json!([-0.3, -0.5, 0.8]));
    assert_eq!(v["qdd"], serde_json::json!([-1.0, 2.0, -0.5]));
    // --ik too (a target below the base is a value, not a flag)
    let out = Command::new(LAUNCHER)
        .args(["model", "--config"])
        .arg(repo().join("config/prrr-pid.toml"))
        .args(["--ik", "-1.2,0.8,0.5,-0.9"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("unexpected argument"), "{err}");
}

#[test]
fn the_tool_transform_is_the_tool_s_d_h_frame() {
    // The PUMA's tool frame is D-H frame 6, past the locked wrist: at q = 0 the product of the
    // six Rx(α) is the identity, where the last moving body's frame (frame 3) is Rx(−π/2).
    let out = Command::new(LAUNCHER)
        .args(["model", "--chain"])
        .arg(repo().join("config/robots/puma560-akb.toml"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let t = &v["kinematics"]["tool_transform"];
    for i in 0..3 {
        for j in 0..3 {
            let want = if i == j { 1.0 } else { 0.0 };
            let got = t[i][j].as_f64().unwrap();
            assert!((got - want).abs() < 1e-15, "R[{i}][{j}] = {got}");
        }
    }
}
