//! `cadence-bench`: the benchmarks behind `scripts/bench`. Each writes its percentiles, sample
//! count and allocations (counted by this binary's global allocator during the measured part)
//! into `DIR/bench.json`. Speed goals live here, never in pass/fail tests.

use cadence::channels::{clean_run, Endpoint, ReaderDepth};
use cadence::metrics::LatencyHistogram;
use cadence::rt::{self, RtRequest};
use cadence::time::monotonic_ns;
use cadence::wire::{JointCommand, JointState, Role};
use clap::Parser;
use serde_json::{json, Map, Value};
use std::alloc::{GlobalAlloc, Layout, System};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicU64, Ordering};

struct Counting;
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[derive(Parser)]
#[command(
    name = "cadence-bench",
    about = "Cadence benchmarks; writes DIR/bench.json"
)]
struct Cli {
    /// Output directory.
    #[arg(long, default_value = "bench")]
    out: PathBuf,
    /// Run only this benchmark.
    #[arg(long)]
    only: Option<String>,
    /// Samples per benchmark.
    #[arg(long, default_value_t = 20_000)]
    samples: u64,
    /// Internal: run as the echo peer of `ipc_one_way` for this run id.
    #[arg(long, hide = true)]
    echo: Option<String>,
}

/// Names of every benchmark, in run order.
const BENCHES: [&str; 1] = ["ipc_one_way"];

fn summary(h: &LatencyHistogram, allocations: u64) -> Value {
    let s = h.summary_us();
    json!({
        "mean": s.mean, "p50": s.p50, "p99": s.p99, "p999": s.p999, "max": s.max,
        "samples": s.count, "allocations": allocations,
    })
}

/// The echo peer: pinned to core 1, answers every state with a command stamped when sent.
fn echo(run_id: u64) -> Result<(), String> {
    let _rt = rt::apply(&RtRequest {
        core: Some(1),
        cpu_dma_latency: true,
        ..Default::default()
    });
    let ep = Endpoint::create(Role::Fast, run_id).map_err(|e| e.to_string())?;
    let mut ping = ep
        .reader::<JointState>(ReaderDepth::Control, 6)
        .map_err(|e| e.to_string())?;
    let mut pong = ep.writer::<JointCommand>().map_err(|e| e.to_string())?;
    loop {
        match ping.next_valid().map_err(|e| e.to_string())? {
            Some(s) if s.header.tick == u64::MAX => return Ok(()),
            Some(s) => {
                pong.publish(JointCommand {
                    dof: 6,
                    state_seq: s.header.seq,
                    ..Default::default()
                })
                .map_err(|e| e.to_string())?;
            }
            None => core::hint::spin_loop(),
        }
    }
}

/// One-way latency between two processes on different cores: the peer stamps each reply with
/// CLOCK_MONOTONIC when it publishes; this process records (receive time − stamp) while busy
/// polling. Messages are state-sized (a 6-joint `JointCommand`/`JointState`).
fn ipc_one_way(samples: u64) -> Result<Value, String> {
    let run_id = 0xBE4C_0000_0000_0000 | (u64::from(std::process::id()) << 8);
    let _rt = rt::apply(&RtRequest {
        core: Some(0),
        cpu_dma_latency: true,
        ..Default::default()
    });
    let ep = Endpoint::create(Role::Plant, run_id).map_err(|e| e.to_string())?;
    let mut ping = ep.writer::<JointState>().map_err(|e| e.to_string())?;
    let mut pong = ep
        .reader::<JointCommand>(ReaderDepth::Control, 6)
        .map_err(|e| e.to_string())?;
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let mut child = std::process::Command::new(exe)
        .arg("--echo")
        .arg(format!("{run_id:016x}"))
        .spawn()
        .map_err(|e| format!("cannot start the echo peer: {e}"))?;
    // Handshake: ping every millisecond until the peer's first answer arrives (its ports
    // connect when it starts), for at most 10 s.
    let t0 = monotonic_ns();
    let mut connected = false;
    while !connected && monotonic_ns() - t0 < 10_000_000_000 {
        let _ = ping.publish(JointState {
            dof: 6,
            ..Default::default()
        });
        let until = monotonic_ns() + 1_000_000;
        while monotonic_ns() < until && !connected {
            connected = matches!(pong.next_valid(), Ok(Some(_)));
        }
    }
    if !connected {
        let _ = child.kill();
        let _ = child.wait();
        drop((ping, pong, ep));
        clean_run(run_id);
        return Err("echo peer did not answer within 10 s".into());
    }
    let mut hist = LatencyHistogram::new();
    let warmup = 1000;
    let mut allocations = 0;
    let mut result = Ok(());
    for i in 0..warmup + samples {
        if i == warmup {
            allocations = ALLOCATIONS.load(Ordering::Relaxed);
        }
        let sent = match ping.publish(JointState {
            dof: 6,
            header: cadence::wire::Header {
                tick: i,
                ..Default::default()
            },
            ..Default::default()
        }) {
            Ok(h) => h,
            Err(e) => {
                result = Err(e.to_string());
                break;
            }
        };
        let t0 = monotonic_ns();
        loop {
            match pong.next_valid() {
                Ok(Some(c)) if c.state_seq == sent.seq => {
                    let now = monotonic_ns();
                    if i >= warmup {
                        hist.record(now.saturating_sub(c.header.publish_ns));
                    }
                    break;
                }
                Ok(_) => {}
                Err(e) => {
                    result = Err(e.to_string());
                    break;
                }
            }
            if monotonic_ns() - t0 > 1_000_000_000 {
                result = Err(format!("echo peer did not answer sample {i} within 1 s"));
                break;
            }
            core::hint::spin_loop();
        }
        if result.is_err() {
            break;
        }
        // Pace the samples so each one starts from an idle channel.
        let until = monotonic_ns() + 20_000;
        while monotonic_ns() < until {
            core::hint::spin_loop();
        }
    }
    let allocations = ALLOCATIONS.load(Ordering::Relaxed) - allocations;
    let _ = ping.publish(JointState {
        dof: 6,
        header: cadence::wire::Header {
            tick: u64::MAX,
            ..Default::default()
        },
        ..Default::default()
    });
    let _ = child.wait();
    drop((ping, pong, ep));
    clean_run(run_id);
    result?;
    Ok(summary(&hist, allocations))
}

fn main() -> ExitCode {
    cadence::channels::quiet_iceoryx_logging();
    let cli = Cli::parse();
    if let Some(id) = cli.echo {
        let id = match cadence_processes::parse_hex(&id) {
            Ok(id) => id,
            Err(e) => {
                eprintln!("cadence-bench: {e}");
                return ExitCode::from(2);
            }
        };
        return match echo(id) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("cadence-bench echo: {e}");
                ExitCode::FAILURE
            }
        };
    }
    if let Some(only) = &cli.only {
        if !BENCHES.contains(&only.as_str()) {
            eprintln!(
                "cadence-bench: unknown benchmark '{only}'; known: {}",
                BENCHES.join(", ")
            );
            return ExitCode::from(2);
        }
    }
    let mut results = Map::new();
    let mut failed = false;
    for name in BENCHES {
        if cli.only.as_deref().is_some_and(|o| o != name) {
            continue;
        }
        let r = match name {
            "ipc_one_way" => ipc_one_way(cli.samples),
            _ => Err(format!("no runner for {name}")),
        };
        match r {
            Ok(v) => {
                eprintln!(
                    "{name:<16} mean {:>8.2} µs  p50 {:>8.2}  p99 {:>8.2}  p99.9 {:>8.2}  max {:>9.2}  samples {}  allocations {}",
                    v["mean"].as_f64().unwrap_or(0.0),
                    v["p50"].as_f64().unwrap_or(0.0),
                    v["p99"].as_f64().unwrap_or(0.0),
                    v["p999"].as_f64().unwrap_or(0.0),
                    v["max"].as_f64().unwrap_or(0.0),
                    v["samples"],
                    v["allocations"]
                );
                results.insert(name.into(), v);
            }
            Err(e) => {
                eprintln!("cadence-bench: {name} failed: {e}");
                failed = true;
            }
        }
    }
    if let Err(e) = std::fs::create_dir_all(&cli.out) {
        eprintln!("cadence-bench: cannot create {}: {e}", cli.out.display());
        return ExitCode::FAILURE;
    }
    let path = cli.out.join("bench.json");
    let mut all = std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| serde_json::from_str::<Map<String, Value>>(&t).ok())
        .unwrap_or_default();
    all.extend(results);
    if let Err(e) = std::fs::write(
        &path,
        serde_json::to_string_pretty(&Value::Object(all)).unwrap_or_default(),
    ) {
        eprintln!("cadence-bench: cannot write {}: {e}", path.display());
        return ExitCode::FAILURE;
    }
    eprintln!("cadence-bench: wrote {}", path.display());
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
