//! Recording: every logged message in `log.mcap` and its CSV export, a killed logger's readable recording, and a recording replayed through the fast task.

use crate::common::*;
use cadence::config::Scenario;
use std::path::Path;
use std::time::Duration;

#[test]
fn the_recording_holds_every_logged_message_exports_to_csv_and_replays() {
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
    replays_through_the_fast_task(&dir);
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

/// The recorded plant states of a lockstep run, handed one by one to the run's own fast task
/// in this process (planned for by its own slow task on the states the slow loop saw):
/// every cycle's v is the recorded one, bit for bit.
fn replays_through_the_fast_task(dir: &Path) {
    use cadence::harness::{recorded_state, FastHarness};
    let s = Scenario::load(&dir.join("config.toml")).expect("the run's config.toml");
    let series = cadence::recording::RunSeries::load(dir);
    assert!(series.states.len() > 1000 && series.states.len() == series.telemetry.len());
    let catalog = cadence::experiments::catalog();
    let setup = cadence::tasks::Setup::new(&s, &catalog).unwrap();
    let mut fast = FastHarness::new(&setup).unwrap();
    let dof = s.robot.dof;
    for (x, recorded) in series.states.iter().zip(&series.telemetry) {
        assert_eq!(
            x.t.to_bits(),
            recorded.t.to_bits(),
            "one telemetry record per state"
        );
        let answer = fast.step(&recorded_state(&s, x));
        for j in 0..dof {
            assert_eq!(
                answer.telemetry.v[j].to_bits(),
                recorded.v[j].to_bits(),
                "t = {} s, joint {j}: replayed v {} against recorded {}",
                x.t,
                answer.telemetry.v[j],
                recorded.v[j]
            );
        }
    }
}
