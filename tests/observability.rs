//! What a user's own tools see of a run: the recording's time base in both clocks and after a
//! logger restart (read with the official `mcap` reader too), the interval logs (read with the
//! Python HdrHistogram reader), the telemetry's equivalent control, and the command-line
//! conventions.
//!
//! Every test owns a [`RunGuard`] that kills what its run started, by PID, and removes its
//! shared memory, also when an assertion fails.

mod common;

use cadence::recording::read_messages;
use common::*;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

const PERIOD_NS: u64 = 1_000_000;

/// Per channel (first, last) log time over every segment of a run.
fn spans(dir: &Path) -> BTreeMap<String, (u64, u64)> {
    let mut out: BTreeMap<String, (u64, u64)> = BTreeMap::new();
    for seg in cadence::layout::segments(dir) {
        let msgs = read_messages(&seg).expect("segment readable");
        let mut last: BTreeMap<String, u64> = BTreeMap::new();
        for m in msgs {
            let prev = last.insert(m.topic.clone(), m.log_time);
            assert!(
                prev.is_none_or(|p| p <= m.log_time),
                "{}: {} log times out of order",
                seg.display(),
                m.topic
            );
            let e = out.entry(m.topic).or_insert((u64::MAX, 0));
            e.0 = e.0.min(m.log_time);
            e.1 = e.1.max(m.log_time);
        }
    }
    out
}

/// The whole recording spans the run's duration within one plant period, and every channel
/// lies inside it.
fn assert_span(dir: &Path, duration_ns: u64, base_ns: u64, what: &str) {
    let s = spans(dir);
    let first = s.values().map(|v| v.0).min().expect("messages");
    let last = s.values().map(|v| v.1).max().expect("messages");
    assert!(
        first >= base_ns && first - base_ns <= PERIOD_NS,
        "{what}: starts {} ns after the base",
        first as i128 - base_ns as i128
    );
    let span = last - first;
    assert!(
        span.abs_diff(duration_ns) <= PERIOD_NS,
        "{what}: the recording spans {span} ns for a run of {duration_ns} ns: {s:?}"
    );
}

fn metadata(dir: &Path) -> Value {
    let out = Command::new(LAUNCHER)
        .args(["recording-info", dir.join("log.mcap").to_str().unwrap()])
        .output()
        .expect("launcher runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON")
}

/// What the official reader says of every segment: topics start with '/', chunks are zstd,
/// log times in order per channel, `stamp` and `t_s` agree, log time − stamp is the time
/// base's offset, and the segments together span the run's `duration_ns` within one period.
/// Returns the offset.
fn check_with_official_reader(dir: &Path, duration_ns: u64) -> Option<i64> {
    let segs: Vec<PathBuf> = cadence::layout::segments(dir);
    let refs: Vec<&Path> = segs.iter().map(|p| p.as_path()).collect();
    let v = outside_reader("mcap_summary.py", &refs)?;
    let (mut first, mut last) = (u64::MAX, 0);
    for f in v.as_object().unwrap().values() {
        for t in f["topics"].as_object().unwrap().values() {
            first = first.min(t["first_ns"].as_u64().unwrap());
            last = last.max(t["last_ns"].as_u64().unwrap());
        }
    }
    assert!(
        (last - first).abs_diff(duration_ns) <= PERIOD_NS,
        "the official reader finds a span of {} ns for a run of {duration_ns} ns",
        last - first
    );
    let mut offset = None;
    for (file, f) in v.as_object().unwrap() {
        assert_eq!(f["compressions"], serde_json::json!(["zstd"]), "{file}");
        let base = &f["metadata"]["cadence.time_base"];
        assert!(base["time_base"].is_string(), "{file}: {base}");
        for (topic, t) in f["topics"].as_object().unwrap() {
            assert!(topic.starts_with('/'), "{file}: topic {topic}");
            assert_eq!(t["in_order"], true, "{file} {topic}");
            assert_eq!(t["stamp_equals_t_s"], true, "{file} {topic}");
            assert_eq!(t["schema_encoding"], "jsonschema");
            assert_eq!(t["message_encoding"], "json");
            let o = t["log_minus_stamp_ns"].as_i64().unwrap();
            // The first message of a channel may have been raised to keep the order (several
            // publishers); states never are.
            if topic == "/state" {
                assert_eq!(*offset.get_or_insert(o), o, "{file} {topic}");
            }
        }
    }
    offset
}

/// `logger.compression`: the same lockstep run recorded with zstd, LZ4 and no compression
/// holds the same messages (lockstep is deterministic: the same log times and the same states,
/// to the bit), the report names the compression, and the official reader finds the chunks
/// compressed as asked (MCAP names uncompressed chunks "").
#[test]
fn a_recording_compressed_with_lz4_or_not_at_all_holds_the_same_messages() {
    let _lock = shared();
    let cfg = repo().join("config").join("default.toml");
    // per compression: (name, (channel, log time) of the control messages, the states' q)
    type Seen = (String, Vec<(String, u64)>, Vec<Value>);
    let mut seen: Vec<Seen> = Vec::new();
    let mut guards = Vec::new();
    for (mode, mcap_name) in [("zstd", "zstd"), ("lz4", "lz4"), ("none", "")] {
        let dir = out_dir(&format!("obs-compression-{mode}"));
        let guard = RunGuard::new(&dir);
        let set = format!("logger.compression=\"{mode}\"");
        let out = run(&[
            "run",
            "--config",
            cfg.to_str().unwrap(),
            "--clock",
            "lockstep",
            "--duration",
            "0.5",
            "--out",
            dir.to_str().unwrap(),
            "--set",
            &set,
        ]);
        assert!(
            out.status.success(),
            "{mode}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let r = report(&dir);
        assert_eq!(r["recording"]["compression"], mode, "{}", r["recording"]);
        if let Some(v) = outside_reader("mcap_summary.py", &[&dir.join("log.mcap")]) {
            for (file, f) in v.as_object().unwrap() {
                assert_eq!(
                    f["compressions"],
                    serde_json::json!([mcap_name]),
                    "{mode}: {file}"
                );
            }
        }
        let msgs = read_messages(&dir.join("log.mcap")).unwrap();
        // in log-time order per channel (the file interleaves channels as they were drained)
        let mut times: Vec<(String, u64)> = msgs
            .iter()
            .filter(|m| matches!(m.topic.as_str(), "state" | "command" | "telemetry" | "plan"))
            .map(|m| (m.topic.clone(), m.log_time))
            .collect();
        times.sort();
        let q: Vec<Value> = msgs
            .iter()
            .filter(|m| m.topic == "state")
            .map(|m| m.data["q"].clone())
            .collect();
        assert_eq!(q.len(), 501, "{mode}: every state of 0.5 s recorded");
        seen.push((mode.to_string(), times, q));
        guards.push(guard);
    }
    for (mode, times, q) in &seen[1..] {
        assert_eq!(times, &seen[0].1, "{mode}: the same messages as with zstd");
        assert_eq!(q, &seen[0].2, "{mode}: the same states as with zstd");
    }
    for g in &guards {
        assert_all_gone(g);
    }
}

#[test]
fn a_lockstep_recording_is_on_simulated_time_and_spans_the_run() {
    let _lock = shared();
    let (r, guard) = run_scenario("obs-lockstep", "default", "lockstep", Some("2"));
    let dir = guard.dir.clone();
    assert_span(&dir, 2_000_000_000, 0, "lockstep");
    let meta = metadata(&dir);
    assert_eq!(meta["time_base"], "simulated", "{meta}");
    assert_eq!(meta["clock"], "lockstep");
    if let Some(offset) = check_with_official_reader(&dir, 2_000_000_000) {
        assert_eq!(offset, 0, "lockstep log time is simulated time");
    }
    // The equivalent control is recorded and the effort reported both ways.
    let msgs = read_messages(&dir.join("log.mcap")).unwrap();
    let tel = msgs
        .iter()
        .filter(|m| m.topic == "telemetry")
        .nth(1000)
        .expect("telemetry");
    let n = |k: &str| tel.data[k].as_array().map(|a| a.len()).unwrap_or(0);
    assert_eq!((n("u_eq"), n("v_eq")), (3, 3), "{}", tel.data);
    let ueq = tel.data["u_eq"][0].as_f64().unwrap();
    assert!(ueq != 0.0 && ueq.is_finite(), "ũ_eq is published: {ueq}");
    let t = &r["tracking"];
    for j in 0..3 {
        let (e, eq) = (
            t["control_effort"][j].as_f64().unwrap(),
            t["control_effort_eq"][j].as_f64().unwrap(),
        );
        // The switching term is ±U_max every cycle; its filtered equivalent is smaller.
        assert!(eq > 0.0 && eq < e, "joint {j}: E_c {e}, E_c,eq {eq}");
    }
    assert!(std::fs::read_to_string(dir.join("report.md"))
        .unwrap()
        .contains("E_c,eq"));
    assert_all_gone(&guard);
}

#[test]
fn a_restarted_logger_continues_the_same_timeline() {
    let _lock = shared();
    let dir = out_dir("obs-restart");
    let guard = RunGuard::new(&dir);
    let cfg = config();
    let out = run(&[
        "run",
        "--config",
        cfg.to_str().unwrap(),
        "--clock",
        "lockstep",
        "--duration",
        "3",
        "--out",
        dir.to_str().unwrap(),
        "--fault",
        "kind=kill,target=logger,at_s=1,restart_after_s=0.3",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let segs = cadence::layout::segments(&dir);
    assert_eq!(segs.len(), 2, "{segs:?}");
    // The second segment starts where the restart joined, on the same time base.
    let second = read_messages(&segs[1]).unwrap();
    let first_state = second.iter().find(|m| m.topic == "state").unwrap();
    let t = first_state.log_time as f64 * 1e-9;
    assert!(
        (1.0..2.0).contains(&t),
        "the restarted segment starts at {t} s"
    );
    assert_span(&dir, 3_000_000_000, 0, "lockstep with a logger restart");
    if let Some(offset) = check_with_official_reader(&dir, 3_000_000_000) {
        assert_eq!(offset, 0);
    }
    assert_all_gone(&guard);
}

#[test]
fn a_realtime_recording_is_on_the_wall_clock_and_interval_logs_align_with_it() {
    let _lock = shared();
    let (r, guard) = run_scenario("obs-realtime", "default", "realtime", Some("1.5"));
    let dir = guard.dir.clone();
    let meta = metadata(&dir);
    assert_eq!(meta["time_base"], "wall_clock", "{meta}");
    let wall_epoch: u64 = meta["wall_epoch_ns"].as_str().unwrap().parse().unwrap();
    assert_span(&dir, 1_500_000_000, wall_epoch, "realtime");
    if let Some(offset) = check_with_official_reader(&dir, 1_500_000_000) {
        assert_eq!(
            offset as u64, wall_epoch,
            "realtime log time = epoch + stamp"
        );
    }
    // A nominal run sends no fault event: the start-up before the first plan is not one.
    let msgs = read_messages(&dir.join("log.mcap")).unwrap();
    let faults: Vec<&Value> = msgs
        .iter()
        .filter(|m| m.topic == "fault")
        .map(|m| &m.data)
        .collect();
    assert!(
        faults.is_empty(),
        "fault events in a nominal run: {faults:?}"
    );
    assert_eq!(r["fast"]["fallback_entries"], 0, "{}", r["fast"]);
    // Interval logs: 3 significant digits, StartTime and BaseTime at the run epoch, the
    // fast loop's every cycle in some interval.
    let hlog = cadence::layout::hlog_file(&dir, "fast", "wakeup_latency");
    let text = std::fs::read_to_string(&hlog).unwrap();
    assert!(
        text.contains("#[StartTime: ") && text.contains("#[BaseTime: "),
        "{text:.300}"
    );
    let ivs = cadence::metrics::read_hlog(&text);
    assert!(ivs.iter().all(|i| i.histogram.sigfig() == 3));
    let cycles = r["loops"]["fast"]["cycles"].as_u64().unwrap();
    let counted: u64 = ivs.iter().map(|i| i.histogram.len()).sum();
    assert_eq!(counted, cycles, "interval counts against the loop's cycles");
    if let Some(v) = outside_reader("hlog_summary.py", &[hlog.as_path()]) {
        let f = &v[hlog.to_str().unwrap()];
        let epoch_s = wall_epoch as f64 * 1e-9;
        for k in ["start_time_s", "base_time_s"] {
            let t = f[k].as_f64().unwrap();
            assert!(
                (t - epoch_s).abs() < 2e-3,
                "{k} {t} against the epoch {epoch_s}"
            );
        }
        assert_eq!(f["significant_figures"], serde_json::json!([3]));
        let ivs = f["intervals"].as_array().unwrap();
        let total: u64 = ivs.iter().map(|i| i["count"].as_u64().unwrap()).sum();
        assert_eq!(total, cycles);
        let first = ivs[0]["start_s"].as_f64().unwrap();
        assert!((first - epoch_s).abs() < 0.11, "first interval at {first}");
    }
    assert_all_gone(&guard);
}

#[test]
fn the_command_line_follows_the_conventions() {
    let bin = Path::new(LAUNCHER).parent().unwrap();
    let out = run(&["--version"]);
    assert!(out.status.success());
    let v = String::from_utf8_lossy(&out.stdout);
    assert!(
        v.starts_with("cadence ") && v.contains(env!("CARGO_PKG_VERSION")),
        "{v}"
    );
    for (script, arg) in [
        ("clean", "--bogus"),
        ("test", "--release"),
        ("export-csv", "--bogus"),
    ] {
        let out = Command::new(repo().join("scripts").join(script))
            .arg(arg)
            .env("CADENCE_BIN_DIR", bin)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "scripts/{script} {arg}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(arg),
            "scripts/{script} names the argument"
        );
    }
}

#[test]
fn csv_export_writes_where_asked_with_units_in_the_headers() {
    let _lock = shared();
    let (_, guard) = run_scenario("obs-csv", "default", "lockstep", Some("0.5"));
    let dir = guard.dir.clone();
    let target = out_dir("obs-csv-out");
    let out = Command::new(repo().join("scripts/export-csv"))
        .args([dir.to_str().unwrap(), "--out", target.to_str().unwrap()])
        .env("CADENCE_BIN_DIR", Path::new(LAUNCHER).parent().unwrap())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        !dir.join("csv").exists(),
        "nothing written into the run directory"
    );
    let csv = std::fs::read_to_string(target.join("state.csv")).unwrap();
    let head = csv.lines().next().unwrap();
    for col in [
        "log_time_ns [ns]",
        "t_s [s]",
        "q[0] [rad|m]",
        "qd[2] [rad/s|m/s]",
        "tau_applied[1] [N·m|N]",
        "header.seq",
    ] {
        assert!(head.split(',').any(|c| c == col), "{col} not in {head}");
    }
    let tel = std::fs::read_to_string(target.join("telemetry.csv")).unwrap();
    assert!(tel
        .lines()
        .next()
        .unwrap()
        .contains("u_eq[0] [rad/s²|m/s²]"));
    let _ = std::fs::remove_dir_all(&target);
    assert_all_gone(&guard);
}

/// A free TCP port on the loopback interface (the OS picks it; the listener is closed again).
#[test]
fn the_live_view_serves_the_run_to_a_websocket_client() {
    let _lock = shared();
    let dir = out_dir("obs-live");
    let mut guard = RunGuard::new(&dir);
    let port = free_port();
    let cfg = repo().join("config/default.toml");
    guard.launcher = Some(spawn_launcher(&[
        "run",
        "--config",
        cfg.to_str().unwrap(),
        "--clock",
        "realtime",
        "--duration",
        "3",
        "--out",
        dir.to_str().unwrap(),
        "--live",
        &port.to_string(),
    ]));
    // The live view is up before the start barrier: wait for its pid, then connect.
    let t0 = std::time::Instant::now();
    while !guard.pids().is_some_and(|p| p["live"].is_number()) {
        assert!(t0.elapsed().as_secs() < 30, "no live view in pids.json");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    let url = format!("ws://127.0.0.1:{port}");
    let script = repo().join("tests/readers/foxglove_ws_client.py");
    let out = Command::new("python3")
        .args([script.to_str().unwrap(), &url, "--seconds", "1.5"])
        .output();
    let (status, err) = wait_launcher(&mut guard, std::time::Duration::from_secs(60));
    assert!(status.success(), "{err}");
    assert!(
        err.contains(&format!(
            "live view: open ws://127.0.0.1:{port} in Foxglove"
        )),
        "{err}"
    );
    let r = report(&dir);
    assert_eq!(r["processes"]["live"]["exit"], "exited with status 0");
    assert_eq!(r["live"]["scene"], "serial chain");
    let client = match out {
        Ok(o)
            if o.status.code() == Some(3)
                && std::env::var_os("CADENCE_REQUIRE_READERS").is_none() =>
        {
            eprintln!(
                "SKIPPED the WebSocket client: {} (pip install websockets; .ci/run installs it)",
                String::from_utf8_lossy(&o.stderr).trim()
            );
            assert_all_gone(&guard);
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
    assert_eq!(client["subprotocol"], "foxglove.sdk.v1");
    let adv = &client["advertised"];
    for t in [
        "/state",
        "/command",
        "/telemetry",
        "/plan",
        "/loop_stats",
        "/heartbeat",
        "/fault",
    ] {
        assert_eq!(adv[t]["encoding"], "json", "{t}: {adv}");
        assert!(
            adv[t]["required"].as_array().is_some_and(|r| r.len() > 3),
            "{t}"
        );
    }
    assert_eq!(adv["/tf"]["schemaName"], "foxglove.FrameTransforms");
    assert_eq!(adv["/scene"]["schemaName"], "foxglove.SceneUpdate");
    // Messages while the run goes: a count, not a rate.
    let states = client["received"]["/state"].as_u64().unwrap_or(0);
    let tfs = client["received"]["/tf"].as_u64().unwrap_or(0);
    assert!(states >= 100 && tfs >= 10, "{}", client["received"]);
    let first = &client["first"]["/state"];
    assert_eq!(first["q"].as_array().map(|a| a.len()), Some(3), "{first}");
    assert!(first["stamp"]["sec"].is_u64() && first["t_s"].is_f64());
    assert!(r["live"]["forwarded"]["/state"].as_u64().unwrap() >= states);
    assert_all_gone(&guard);
}

#[test]
fn a_live_view_on_a_taken_port_stops_the_run_before_it_starts() {
    let _lock = shared();
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port();
    let dir = out_dir("obs-live-taken");
    let guard = RunGuard::new(&dir);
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
        dir.to_str().unwrap(),
        "--live",
        &port.to_string(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("live") && err.contains(&port.to_string()),
        "{err}"
    );
    // A bad address is a config error: nothing starts.
    let out = run(&[
        "run",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        dir.join("bad").to_str().unwrap(),
        "--live",
        "9",
        "--live-bind",
        "localhost:80",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("live.bind"));
    drop(taken);
    drop(guard);
}

#[test]
fn the_foxglove_layout_plots_fields_that_exist() {
    use cadence::recording::LogRecord;
    use cadence::wire::*;
    let layout: Value = serde_json::from_str(
        &std::fs::read_to_string(repo().join("config/foxglove-layout.json")).unwrap(),
    )
    .unwrap();
    // The layout is the default scenario's: seed 000's law names its signals.
    let law = cadence::experiments::catalog().law("ism_mpc").unwrap();
    let n = cadence::recording::RecordNames::new(law.signals, Dims::new(3, 3));
    let schemas: BTreeMap<&str, Value> = BTreeMap::from([
        ("/state", JointState::schema(&n)),
        ("/command", JointCommand::schema(&n)),
        ("/telemetry", Telemetry::schema(&n)),
        ("/plan", Plan::schema(&n)),
        ("/loop_stats", LoopStats::schema(&n)),
        ("/heartbeat", Heartbeat::schema(&n)),
        ("/fault", FaultEvent::schema(&n)),
    ]);
    let has = |schema: &Value, dotted: &str| {
        dotted
            .split('.')
            .try_fold(schema, |s, k| s["properties"].get(k))
            .is_some()
    };
    let mut paths = 0;
    for (id, panel) in layout["configById"].as_object().unwrap() {
        for p in panel["paths"].as_array().into_iter().flatten() {
            let path = p["value"].as_str().unwrap();
            let topic_end = path.find(['.', '{']).unwrap();
            let topic = &path[..topic_end];
            let schema = schemas
                .get(topic)
                .unwrap_or_else(|| panic!("{id}: topic {topic}"));
            let mut rest = &path[topic_end..];
            if let Some(f) = rest.strip_prefix('{') {
                let (filter, after) = f.split_once('}').unwrap();
                let key = filter.split("==").next().unwrap();
                assert!(has(schema, key), "{id}: filter {key} of {path}");
                rest = after;
            }
            let field = rest.trim_start_matches('.').split('[').next().unwrap();
            assert!(
                has(schema, field),
                "{id}: {field} of {path} not in {topic}'s schema"
            );
            paths += 1;
        }
    }
    assert!(paths >= 12, "{paths} plotted paths");
    assert!(layout["configById"]["3D!arm"]["topics"]["/scene"]["visible"] == true);
}
