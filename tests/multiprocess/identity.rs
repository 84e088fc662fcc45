//! Identity: every shipped scenario as separate processes in lockstep equals the in-process run bit for bit.

use crate::common::*;
use cadence::config::Scenario;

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
        // The scenario as the processes read it (the run's config.toml): the duration applied,
        // and an offline plan (seed 001's schedule) read from the run directory, not planned
        // a second time.
        let s = Scenario::load(&dir.join("config.toml")).unwrap();
        assert_eq!(s.scenario.duration_s, 2.0, "{name}");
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
