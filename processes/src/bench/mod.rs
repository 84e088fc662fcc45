//! `cadence-bench`: the benchmarks behind `scripts/bench`, declared once in one table (the
//! runtime's own here, each experiment's in its folder), each writing its figures and the
//! conditions it ran under into `DIR/bench.json`. Speed goals live here, never in pass/fail
//! tests.

mod channels;
mod ipc_peer;
pub mod meter;
mod micro;
mod runs;
mod studies;

use cadence::experiments::bench::{BenchContext, BenchEntry, BenchError, BenchKind};
use clap::Parser;
use meter::{Allocations, CountingMeter};
use serde_json::{json, Map, Value};
use std::path::PathBuf;
use std::process::ExitCode;

/// A failure of a benchmark's own, in words.
pub(crate) fn fail(e: impl std::fmt::Display) -> BenchError {
    BenchError::Failed(e.to_string())
}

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
    /// Directory of the scenario files (the model benchmarks use `default.toml` and
    /// `puma560-chain.toml` from it).
    #[arg(long, default_value = "config")]
    config_dir: PathBuf,
    /// List the benchmarks and what each measures, and exit.
    #[arg(long)]
    list: bool,
    #[command(flatten)]
    echo: ipc_peer::EchoArgs,
}

/// Every benchmark, in run order: the runtime's operations and channels, each experiment's,
/// then the studies and the whole runs.
pub fn table() -> Vec<&'static BenchEntry> {
    let experiments = cadence::experiments::EXPERIMENTS
        .iter()
        .flat_map(|e| e.benches().iter());
    channels::BENCHES
        .iter()
        .chain(micro::BENCHES)
        .chain(experiments)
        .chain(studies::BENCHES)
        .chain(runs::BENCHES)
        .collect()
}

/// The benchmark `name` of the table.
pub fn find(name: &str) -> Option<&'static BenchEntry> {
    table().into_iter().find(|b| b.name == name)
}

/// One benchmark's result with the conditions it ran under.
fn measure(b: &BenchEntry, cx: &BenchContext<'_>, conditions: &Value) -> Result<Value, BenchError> {
    let mut v = (b.run)(cx)?;
    if let Value::Object(m) = &mut v {
        let mut c = conditions.clone();
        c["placement"] = json!(b.placement);
        m.insert("conditions".into(), c);
    }
    if b.kind == BenchKind::Latency {
        crate::note!(
            "{:<24} mean {:>8.3} µs  p50 {:>8.2}  p99 {:>8.2}  p99.9 {:>8.2}  max {:>9.2}  samples {}  allocations {}",
            b.name,
            v["mean"].as_f64().unwrap_or(0.0),
            v["p50"].as_f64().unwrap_or(0.0),
            v["p99"].as_f64().unwrap_or(0.0),
            v["p999"].as_f64().unwrap_or(0.0),
            v["max"].as_f64().unwrap_or(0.0),
            v["samples"],
            v["allocations"]
        );
    }
    Ok(v)
}

/// Merge `results` into `DIR/bench.json` (the benchmarks not run keep their last figures).
fn write(out: &std::path::Path, results: Map<String, Value>) -> Result<PathBuf, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let path = out.join("bench.json");
    let mut all = std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| serde_json::from_str::<Map<String, Value>>(&t).ok())
        .unwrap_or_default();
    all.extend(results);
    cadence::layout::write_file(
        &path,
        serde_json::to_string_pretty(&Value::Object(all))
            .unwrap_or_default()
            .as_bytes(),
    )
    .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    Ok(path)
}

/// The bench binary's main, with its allocation counter.
pub fn main(allocations: &dyn Allocations) -> ExitCode {
    cadence::channels::quiet_iceoryx_logging();
    let cli = Cli::parse();
    if let Some(code) = cli.echo.serve() {
        return code;
    }
    let table = table();
    if cli.list {
        for b in &table {
            crate::out!("{:<32} {}", b.name, b.about);
        }
        return ExitCode::SUCCESS;
    }
    if let Some(only) = cli.only.as_deref().filter(|o| find(o).is_none()) {
        let known: Vec<&str> = table.iter().map(|b| b.name).collect();
        crate::note!(
            "cadence-bench: unknown benchmark '{only}'; known: {}",
            known.join(", ")
        );
        return ExitCode::from(2);
    }
    // Single-process benchmarks run on core 0 with the idle states held off, as the fast loop
    // does; what was granted goes beside every number.
    let session = cadence::rt::apply(&cadence::rt::RtRequest {
        core: Some(0),
        cpu_dma_latency: true,
        timer_slack_ns: Some(1),
        ..Default::default()
    });
    for refusal in session.grants.refusals() {
        crate::note!("cadence-bench: WARNING: {refusal}: figures are not representative");
    }
    // SAFETY: sysconf has no preconditions.
    let cores = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) }.max(1);
    let conditions = json!({
        "cores_online": cores,
        "this_process": serde_json::to_value(&session.grants).unwrap_or(Value::Null),
        "build": if cfg!(debug_assertions) { "debug" } else { "release" },
    });
    let catalog = cadence::experiments::catalog();
    let meter = CountingMeter { allocations };
    let cx = BenchContext {
        config_dir: &cli.config_dir,
        samples: cli.samples,
        meter: &meter,
        catalog: &catalog,
    };
    let mut results = Map::new();
    let mut failed = false;
    for b in table
        .iter()
        .filter(|b| cli.only.as_deref().is_none_or(|o| o == b.name))
    {
        match measure(b, &cx, &conditions) {
            Ok(v) => {
                results.insert(b.name.into(), v);
            }
            Err(e) => {
                crate::note!("cadence-bench: {} failed: {e}", b.name);
                failed = true;
            }
        }
    }
    match write(&cli.out, results) {
        Ok(path) => crate::note!("cadence-bench: wrote {}", path.display()),
        Err(e) => {
            crate::note!("cadence-bench: {e}");
            return ExitCode::FAILURE;
        }
    }
    match failed {
        true => ExitCode::FAILURE,
        false => ExitCode::SUCCESS,
    }
}
