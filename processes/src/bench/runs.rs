//! The benchmarks that run whole scenarios as processes: the lockstep run's factor over real
//! time (and against its length), the recording's compression, and a split run's Zenoh link.

use super::fail;
use cadence::experiments::bench::{BenchContext, BenchEntry, BenchError, BenchKind};
use cadence::report::Report;
use serde_json::{json, Map, Value};
use std::path::PathBuf;

/// A whole lockstep run of separate processes.
const LOCKSTEP: &str = "a whole lockstep run: each process pinned to its loop's core (lockstep.pin), SCHED_OTHER; the run's grants are in its report.json → machine";

/// The whole-run benchmarks.
pub const BENCHES: &[BenchEntry] = &[
    BenchEntry {
        name: "lockstep_realtime_factor",
        about: "simulated seconds per wall second of the default 5 s lockstep run (5 runs)",
        kind: BenchKind::Study,
        placement: LOCKSTEP,
        run: |cx| lockstep_factor(cx, 5.0, 5),
    },
    BenchEntry {
        name: "lockstep_factor_by_duration",
        about: "the lockstep factor against the run's length (1, 5, 20 s; 3 runs each)",
        kind: BenchKind::Study,
        placement: LOCKSTEP,
        run: lockstep_by_duration,
    },
    BenchEntry {
        name: "logger_compression",
        about: "the logger's cost and the recording's size per chunk compression",
        kind: BenchKind::Study,
        placement: LOCKSTEP,
        run: logger_compression,
    },
    BenchEntry {
        name: "zenoh_one_way",
        about: "state and plan through two bridges of a realtime split run on this machine",
        kind: BenchKind::Study,
        placement: "a realtime split run of seed 000 on this machine: the plant side (plant, fast, logger, bridge) and the MPC side (slow, bridge) as two launchers in namespaces of their own, their bridges on tcp/127.0.0.1; each process on its loop's core, the bridges on core 1; the runs' grants are in their report.json → machine",
        run: |cx| zenoh_one_way(cx, 5.0),
    },
];

/// Let this process (and what it starts) run on every online core: a lockstep run places its
/// processes itself, and its launcher must not inherit the benchmark's pinning to core 0.
fn unpin() {
    // SAFETY: a zeroed cpu_set_t is an empty set; CPU_SET writes inside it for cores below
    // CPU_SETSIZE; pid 0 is this thread.
    unsafe {
        let online = libc::sysconf(libc::_SC_NPROCESSORS_ONLN).max(1) as usize;
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        for c in 0..online.min(libc::CPU_SETSIZE as usize) {
            libc::CPU_SET(c, &mut set);
        }
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set);
    }
}

/// The `cadence` binary beside this one.
fn cadence_exe() -> Result<PathBuf, String> {
    let me = std::env::current_exe().map_err(|e| e.to_string())?;
    let exe = me.with_file_name("cadence");
    if exe.exists() {
        Ok(exe)
    } else {
        Err(format!("{} not found (build the workspace)", exe.display()))
    }
}

/// Simulated seconds per wall second of `runs` lockstep runs of the default scenario (MPC/ISM,
/// every process separate) lasting `duration_s`: wall time is `report.json` → `wall_s`, from
/// the start barrier to the last tick. Not µs: a ratio.
/// A state-sized message (the state) and a plan through two bridges on loopback: a realtime
/// split run of seed 000, the ages from each receiving bridge's histogram (the message's
/// publication on one side to its publication on the other).
fn zenoh_one_way(cx: &BenchContext<'_>, duration_s: f64) -> Result<Value, BenchError> {
    let dir = cx.config_dir;
    let exe = cadence_exe()?;
    unpin();
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .map_err(|e| format!("no free port: {e}"))?;
    let base = std::env::temp_dir().join(format!("cadence-bench-zenoh-{}", std::process::id()));
    let (pa, pb) = (base.join("plant-side"), base.join("mpc-side"));
    let _ = std::fs::remove_dir_all(&base);
    let side = |out: &std::path::Path, roles: &str, ns: &str, sets: &[String]| {
        let mut c = std::process::Command::new(&exe);
        c.args(["run", "--clock", "realtime", "--duration"])
            .arg(duration_s.to_string())
            .arg("--config")
            .arg(dir.join("default.toml"))
            .arg("--out")
            .arg(out)
            .args(["--roles", roles, "--namespace", ns])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null());
        for s in sets {
            c.arg("--set").arg(s);
        }
        c.spawn()
            .map_err(|e| format!("cannot start {}: {e}", exe.display()))
    };
    let mut a = side(
        &pa,
        "plant,fast,logger,bridge",
        "bench-plant",
        &[
            format!("bridge.listen=[\"tcp/127.0.0.1:{port}\"]"),
            "bridge.connect=[]".into(),
            r#"bridge.export=["state", "heartbeat", "lifecycle"]"#.into(),
            r#"bridge.import=["plan", "heartbeat"]"#.into(),
        ],
    )?;
    let mut b = match side(
        &pb,
        "slow,bridge",
        "bench-mpc",
        &[
            "bridge.listen=[]".into(),
            format!("bridge.connect=[\"tcp/127.0.0.1:{port}\"]"),
            r#"bridge.export=["plan", "heartbeat"]"#.into(),
            r#"bridge.import=["state", "lifecycle", "heartbeat"]"#.into(),
        ],
    ) {
        Ok(b) => b,
        Err(e) => {
            let _ = a.kill();
            let _ = a.wait();
            return Err(e.into());
        }
    };
    let sa = a.wait().map_err(|e| e.to_string())?;
    let sb = b.wait().map_err(|e| e.to_string())?;
    core_affinity::set_for_current(core_affinity::CoreId { id: 0 });
    if !(sa.success() && sb.success()) {
        return Err(fail(format!(
            "the split run failed (plant side {sa}, MPC side {sb}); see {}",
            base.display()
        )));
    }
    let read = |d: &std::path::Path| crate::reports::read(&d.join("report.json")).map_err(fail);
    let (ra, rb) = (read(&pa)?, read(&pb)?);
    let pick = |p: &cadence::stats::Percentiles| json!({"p50": p.p50, "p99": p.p99, "max": p.max, "mean": p.mean, "samples": p.count});
    let age = |r: &Report, channel: &str| -> Result<Value, BenchError> {
        let b = r
            .bridge
            .as_ref()
            .ok_or_else(|| fail("a side's report has no bridge"))?;
        let c = b
            .imported
            .get(channel)
            .ok_or_else(|| fail(format!("the bridge imported no {channel}")))?;
        Ok(pick(&c.age_us))
    };
    let (state, plan) = (age(&rb, "state")?, age(&ra, "plan")?);
    crate::note!(
        "  zenoh_one_way: state through two bridges p50 {} µs, p99 {} µs, max {} µs; plan p50 {} µs, p99 {} µs, max {} µs",
        state["p50"], state["p99"], state["max"], plan["p50"], plan["p99"], plan["max"]
    );
    let _ = std::fs::remove_dir_all(&base);
    let fast = ra
        .fast
        .as_ref()
        .ok_or_else(|| fail("the plant side has no fast loop"))?;
    Ok(json!({
        "unit": "µs, publication on one side to publication on the other, through both bridges",
        "state": state,
        "plan": plan,
        "plan_age_at_fast_us": pick(&fast.plan_age_us),
        "plans_adopted": fast.plans_adopted,
        "rms_error": ra.tracking.as_ref().map(|t| t.rms_error.clone()),
        "duration_s": duration_s,
    }))
}

fn lockstep_factor(
    cx: &BenchContext<'_>,
    duration_s: f64,
    runs: usize,
) -> Result<Value, BenchError> {
    let dir = cx.config_dir;
    let exe = cadence_exe()?;
    // The machine's speed at this moment, beside the factor (a shared VM's speed varies from
    // day to day): the plant's period, measured as its own benchmark is, just before the runs.
    let speed = super::micro::plant_period(cx, 5000)?;
    unpin();
    let out = std::env::temp_dir().join(format!("cadence-bench-lockstep-{}", std::process::id()));
    let mut factors = Vec::new();
    let mut last = None;
    for _ in 0..runs {
        let (r, wall) = lockstep_run(&exe, dir, duration_s, &out, &[])?;
        factors.push(duration_s / wall);
        last = Some(r);
    }
    let last = last.ok_or_else(|| fail("no run"))?;
    let plant = last
        .plant
        .as_ref()
        .ok_or_else(|| fail("the run has no plant"))?;
    let logger = last
        .logger
        .as_ref()
        .ok_or_else(|| fail("the run has no logger"))?;
    let lp = |role: &str| {
        last.loops
            .get(role)
            .ok_or_else(|| fail(format!("the run has no {role} loop")))
    };
    let (slow, plant_loop, fast_loop, logger_loop) =
        (lp("slow")?, lp("plant")?, lp("fast")?, lp("logger")?);
    let _ = std::fs::remove_dir_all(&out);
    // back on core 0 for whatever runs next
    core_affinity::set_for_current(core_affinity::CoreId { id: 0 });
    factors.sort_by(f64::total_cmp);
    let median = factors[factors.len() / 2];
    crate::note!(
        "  lockstep_realtime_factor {duration_s} s: median {median:.1}× real time (min {:.1}, max {:.1}, {runs} runs); plant waited for the logger {} times in the last",
        factors[0],
        factors[factors.len() - 1],
        plant.recorder_waits
    );
    // CPU per tick of the two cores' processes (plant and fast loop on core 0, slow loop and
    // logger on core 1, setup included): where the wall time per tick goes.
    let ticks = duration_s * 1e9 / cx.scenario("default.toml")?.plant.timing.period_ns() as f64;
    let cpu_per_tick = |roles: [&str; 2]| {
        roles
            .iter()
            .map(|r| last.loops.get(*r).and_then(|l| l.cpu_s).unwrap_or(0.0))
            .sum::<f64>()
            * 1e6
            / ticks
    };
    Ok(json!({
        "median": median, "min": factors[0], "max": factors[factors.len() - 1], "runs": runs,
        "duration_s": duration_s, "unit": "simulated s per wall s",
        "plant_period_mean_us_before": speed["mean"],
        "last_run": {
            "wall_us_per_tick": last.wall_s * 1e6 / ticks,
            "core0_cpu_us_per_tick": cpu_per_tick(["plant", "fast"]),
            "core1_cpu_us_per_tick": cpu_per_tick(["slow", "logger"]),
            "slow_input_age_mean_us": slow.input_age_us.mean,
            "plant_compute_mean_us": plant_loop.compute_us.mean,
            "fast_compute_mean_us": fast_loop.compute_us.mean,
            "logger_compute_total_ms": logger_loop.compute_us.mean * logger_loop.cycles as f64 / 1e3,
            "plant_waited_for_logger_ms": plant.recorder_wait_ms,
            "logger_lost": logger.lost_total,
        },
    }))
}

/// One lockstep run of the default scenario in `out` (cleared first), with `--set` overrides:
/// its `report.json` and its wall time (start barrier to last tick), s.
fn lockstep_run(
    exe: &std::path::Path,
    dir: &std::path::Path,
    duration_s: f64,
    out: &std::path::Path,
    sets: &[String],
) -> Result<(Report, f64), String> {
    let mut cmd = std::process::Command::new(exe);
    cmd.args(["run", "--clock", "lockstep", "--force", "--duration"])
        .arg(duration_s.to_string())
        .arg("--config")
        .arg(dir.join("default.toml"))
        .arg("--out")
        .arg(out);
    for set in sets {
        cmd.arg("--set").arg(set);
    }
    let st = cmd
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .map_err(|e| format!("cannot start {}: {e}", exe.display()))?;
    if !st.success() {
        return Err(format!(
            "the lockstep run failed ({st}); see {}",
            out.display()
        ));
    }
    let r = crate::reports::read(&out.join("report.json")).map_err(|e| e.to_string())?;
    let wall = Some(r.wall_s)
        .filter(|w| *w > 0.0)
        .ok_or("report.json says the run took no wall time")?;
    Ok((r, wall))
}

/// The recording's chunk compression against the logger's CPU, the file's size and the
/// lockstep factor: 5 s lockstep runs of the default scenario, the three settings of
/// `logger.compression` taken in turn, five rounds; medians per setting.
fn logger_compression(cx: &BenchContext<'_>) -> Result<Value, BenchError> {
    let dir = cx.config_dir;
    const MODES: [&str; 3] = ["zstd", "lz4", "none"];
    const ROUNDS: usize = 5;
    let duration_s = 5.0;
    let exe = cadence_exe()?;
    unpin();
    let out =
        std::env::temp_dir().join(format!("cadence-bench-compression-{}", std::process::id()));
    // per mode: (factor, logger CPU ms, bytes, plant's wait for the recording ms, the
    // logger's drain work ms)
    let mut runs: Vec<Vec<[f64; 5]>> = vec![Vec::new(); MODES.len()];
    for _ in 0..ROUNDS {
        for (m, mode) in MODES.iter().enumerate() {
            let set = format!("logger.compression=\"{mode}\"");
            let (r, wall) = lockstep_run(&exe, dir, duration_s, &out, &[set])?;
            if r.recording.compression != *mode {
                return Err(fail(format!(
                    "the run recorded with {} instead of {mode}",
                    r.recording.compression
                )));
            }
            let logger = r
                .loops
                .get("logger")
                .ok_or_else(|| fail("the run has no logger loop"))?;
            runs[m].push([
                duration_s / wall,
                logger.cpu_s.unwrap_or(f64::NAN) * 1e3,
                r.recording.bytes as f64,
                r.plant.as_ref().map_or(f64::NAN, |p| p.recorder_wait_ms),
                logger.compute_us.mean * logger.cycles as f64 / 1e3,
            ]);
        }
    }
    let _ = std::fs::remove_dir_all(&out);
    core_affinity::set_for_current(core_affinity::CoreId { id: 0 });
    let median = |v: &[[f64; 5]], k: usize| {
        let mut x: Vec<f64> = v.iter().map(|r| r[k]).collect();
        x.sort_by(f64::total_cmp);
        x[x.len() / 2]
    };
    let mut rows = Map::new();
    for (m, mode) in MODES.iter().enumerate() {
        let v = &runs[m];
        let row = json!({
            "lockstep_factor_median": median(v, 0),
            "logger_cpu_ms_median": median(v, 1),
            "logger_drain_ms_median": median(v, 4),
            "logger_drain_ms_range": [
                v.iter().map(|r| r[4]).fold(f64::INFINITY, f64::min),
                v.iter().map(|r| r[4]).fold(0.0, f64::max),
            ],
            "bytes_median": median(v, 2),
            "plant_waited_for_recording_ms_median": median(v, 3),
            "runs": v.len(),
        });
        crate::note!(
            "  logger_compression {mode:>4}: logger CPU {:.0} ms per 5 s run (drains {:.0} ms), {:.2} MB, lockstep {:.1}× (medians of {})",
            median(v, 1),
            median(v, 4),
            median(v, 2) / 1e6,
            median(v, 0),
            v.len()
        );
        rows.insert((*mode).into(), row);
    }
    Ok(json!({
        "unit": "medians over the runs of each setting; logger CPU in ms per run (set-up included), its drains' compute in ms per run, bytes of log.mcap",
        "duration_s": duration_s,
        "by_compression": rows,
    }))
}

/// The lockstep factor against the run's length (1, 5, 20 s; 3 runs each).
fn lockstep_by_duration(cx: &BenchContext<'_>) -> Result<Value, BenchError> {
    let mut rows = Map::new();
    for d in [1.0, 5.0, 20.0] {
        rows.insert(format!("{d}"), lockstep_factor(cx, d, 3)?);
    }
    Ok(Value::Object(rows))
}
