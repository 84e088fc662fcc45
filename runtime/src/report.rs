//! The run report: `report.json` assembled from what each process left in `stats/`.
//!
//! Keys are stable (`schema` says which layout): scenario, clock, duration, the machine and what
//! it granted, per-loop timing percentiles and counts, IPC latency, tracking, and each process's
//! role-specific results.

use crate::config::{ClockMode, Scenario};
use crate::process::STATS_DIR;
use crate::wire::Role;
use serde_json::{json, Map, Value};
use std::path::Path;

/// Layout version of `report.json`.
pub const REPORT_SCHEMA: u32 = 1;

/// How each process ended, as the launcher saw it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ProcessExit {
    /// Role.
    pub role: Role,
    /// OS process id.
    pub pid: u32,
    /// Exit code, if it exited.
    pub code: Option<i32>,
    /// Signal that killed it, if one did.
    pub signal: Option<i32>,
}

impl ProcessExit {
    /// Exited with status 0.
    pub fn success(&self) -> bool {
        self.code == Some(0)
    }

    /// How it ended, in words.
    pub fn describe(&self) -> String {
        match (self.code, self.signal) {
            (Some(c), _) => format!("exited with status {c}"),
            (None, Some(s)) => format!("was killed by signal {s} ({})", signal_name(s)),
            (None, None) => "did not exit".into(),
        }
    }
}

/// Conventional name of a signal number.
pub fn signal_name(sig: i32) -> &'static str {
    match sig {
        libc::SIGKILL => "SIGKILL",
        libc::SIGTERM => "SIGTERM",
        libc::SIGINT => "SIGINT",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGABRT => "SIGABRT",
        libc::SIGBUS => "SIGBUS",
        libc::SIGSTOP => "SIGSTOP",
        _ => "signal",
    }
}

/// What the launcher knows about the run besides the stats files.
#[derive(Debug, Clone)]
pub struct RunInfo<'a> {
    /// The scenario.
    pub scenario: &'a Scenario,
    /// Clock used.
    pub clock: ClockMode,
    /// Run id.
    pub run_id: u64,
    /// Wall-clock seconds from start barrier to the last exit.
    pub wall_s: f64,
    /// Process exits.
    pub exits: &'a [ProcessExit],
    /// The run was interrupted (signal) or a process failed.
    pub complete: bool,
    /// Why not complete.
    pub problems: &'a [String],
}

fn read_stats(dir: &Path, role: Role) -> Option<Value> {
    let text = std::fs::read_to_string(dir.join(STATS_DIR).join(format!("{role}.json"))).ok()?;
    serde_json::from_str(&text).ok()
}

fn kernel() -> String {
    std::fs::read_to_string("/proc/sys/kernel/osrelease")
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "unknown".into())
}

/// The machine's CPU count as the process sees it.
pub fn cpus() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// Summarise one kind of grant over the processes: "granted" if every process that asked got
/// it, "refused" if any was refused, "not_requested" if none asked.
fn grant_summary(stats: &[Value], key: &str) -> Value {
    let mut asked = 0;
    let mut refused = Vec::new();
    for s in stats {
        let g = &s["grants"][key];
        match g["status"].as_str() {
            Some("granted") => asked += 1,
            Some("refused") => {
                asked += 1;
                refused.push(json!({"role": s["role"], "errno": g["errno"], "error": g["error"]}));
            }
            _ => {}
        }
    }
    if !refused.is_empty() {
        json!({"status": "refused", "refusals": refused})
    } else if asked > 0 {
        json!({"status": "granted"})
    } else {
        json!({"status": "not_requested"})
    }
}

const PERCENTILE_KEYS: [&str; 5] = ["p50", "p90", "p99", "p999", "max"];

fn percentiles(v: &Value) -> Value {
    let mut m = Map::new();
    for k in PERCENTILE_KEYS {
        m.insert(k.into(), v.get(k).cloned().unwrap_or(json!(0.0)));
    }
    for k in ["mean", "count"] {
        if let Some(x) = v.get(k) {
            m.insert(k.into(), x.clone());
        }
    }
    Value::Object(m)
}

fn mpc_section(m: &Value) -> Value {
    if m.is_null() {
        return Value::Null;
    }
    json!({
        "solve_us": m["solve_us"],
        "iterations": m["iterations"],
        "status": m["status"],
        "fallback_plans": m["fallback_plans"],
        "solves": m["solves"],
        "terminal_level": m["terminal_level"],
    })
}

/// Build `report.json` for the run in `dir`.
pub fn assemble(dir: &Path, info: &RunInfo<'_>) -> Value {
    let s = info.scenario;
    let mut stats = Vec::new();
    let mut loops = Map::new();
    let mut processes = Map::new();
    for role in Role::PROCESSES {
        let st = read_stats(dir, role);
        let exit = info.exits.iter().find(|e| e.role == role);
        processes.insert(
            role.name().into(),
            json!({
                "pid": exit.map(|e| e.pid),
                "exit": exit.map(|e| e.describe()),
                "stats_written": st.is_some(),
                "complete": st.as_ref().map(|v| v["complete"].clone()),
                "error": st.as_ref().map(|v| v["error"].clone()),
            }),
        );
        let Some(st) = st else { continue };
        let timing = match role {
            Role::Plant => s.plant.timing,
            Role::Fast => s.fast.timing,
            Role::Slow => s.slow.timing,
            _ => s.logger.timing,
        };
        let l = &st["loop"];
        loops.insert(
            role.name().into(),
            json!({
                "period_us": timing.period_us,
                "phase_us": timing.phase_us,
                "deadline_us": timing.deadline_ns() / 1000,
                "core": st["core"],
                "policy": st["policy"],
                "priority": st["grants"]["priority"],
                "cycles": l["cycles"],
                "deadline_misses": l["deadline_misses"],
                "overruns": l["overruns"],
                "skipped_releases": l["skipped_releases"],
                "wakeup_latency_us": percentiles(&l["wakeup_latency_us"]),
                "compute_us": percentiles(&l["compute_us"]),
                "response_us": percentiles(&l["response_us"]),
                "input_age_us": percentiles(&l["input_age_us"]),
                "rejects": st["rejects"],
            }),
        );
        stats.push(st);
    }
    let by_role = |r: Role| stats.iter().find(|v| v["role"] == r.name());
    let plant = by_role(Role::Plant);
    let fast = by_role(Role::Fast);
    let tracking = fast
        .map(|f| f["extra"]["tracking"].clone())
        .unwrap_or(Value::Null);
    json!({
        "schema": REPORT_SCHEMA,
        "scenario": s.scenario.name,
        "description": s.scenario.description,
        "clock": info.clock.name(),
        "duration_s": s.scenario.duration_s,
        "wall_s": info.wall_s,
        "run_id": format!("{:016x}", info.run_id),
        "complete": info.complete,
        "problems": info.problems,
        "machine": {
            "kernel": kernel(),
            "cpus": cpus(),
            "sched_fifo": grant_summary(&stats, "sched_fifo"),
            "mlockall": grant_summary(&stats, "mlockall"),
            "cpu_dma_latency": grant_summary(&stats, "cpu_dma_latency"),
            "pinning": grant_summary(&stats, "pinned"),
        },
        "loops": loops,
        "ipc": {
            "sense_to_actuate_us": plant.map(|p| percentiles(&p["extra"]["sense_to_actuate_us"])).unwrap_or(Value::Null),
        },
        "tracking": tracking,
        "constraints": fast.map(|f| f["extra"]["constraints"].clone()).unwrap_or(Value::Null),
        "mpc": by_role(Role::Slow).map(|p| mpc_section(&p["extra"]["mpc"])).unwrap_or(Value::Null),
        "ism": fast.map(|f| json!({
            "step_us": f["extra"]["law_step_us"],
            "sigma_abs_max": f["extra"]["sigma_abs_max"],
        })).unwrap_or(Value::Null),
        "plant": plant.map(|p| p["extra"].clone()).unwrap_or(Value::Null),
        "fast": fast.map(|p| p["extra"].clone()).unwrap_or(Value::Null),
        "slow": by_role(Role::Slow).map(|p| p["extra"].clone()).unwrap_or(Value::Null),
        "logger": by_role(Role::Logger).map(|p| p["extra"].clone()).unwrap_or(Value::Null),
        "processes": processes,
    })
}
