//! The batch commands: `fault-campaign`, `sweep`, `sweep-trend`, `compare`, and the merges of
//! their shards.

use super::args::{bin_dir, ClockArg, MergeArgs, OutArgs, SetArgs};
use super::Outcome;
use crate::batch::{campaign, compare, shard::Shard, sweep, sweep_outputs, sweep_trend};
use std::path::PathBuf;

/// Run the fault catalogue on a scenario, several seeds each; writes campaign.json and
/// campaign.md. Exits non-zero if any expected outcome failed.
#[derive(clap::Args, Debug)]
pub struct CampaignArgs {
    #[command(flatten)]
    clock: ClockArg,
    /// Seeds per fault (each changes the plant and the fault time).
    #[arg(long, default_value_t = 3)]
    seeds: u64,
    /// Only this fault kind (kill, pause, delay, drop, delay_msgs, corrupt, freeze,
    /// noise_burst, payload, disturbance, cpu_load).
    #[arg(long)]
    only: Option<String>,
    #[command(flatten)]
    out: OutArgs,
    /// Scenario every run starts from.
    #[arg(long, default_value = "config/default.toml")]
    config: PathBuf,
    /// Simulated duration of each run, s.
    #[arg(long, default_value_t = 3.0)]
    duration: f64,
    /// Run only part I of N of the campaign (run k, entry outermost then seed, belongs to
    /// shard k mod N + 1); combine the parts with fault-campaign-merge.
    #[arg(long, value_name = "I/N")]
    shard: Option<Shard>,
}

/// Run a scenario over a grid of config values × seeds 1..N, each run a lockstep run of
/// separate processes, several at once; resumable; writes sweep.json, sweep.csv and
/// sweep.html (box plots per figure and grid point).
#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    /// Scenario every run starts from.
    #[arg(long, default_value = "config/default.toml")]
    config: PathBuf,
    /// A swept key and its values in TOML, separated by ';' (TOML arrays hold commas):
    /// --param 'fast.ism.boundary_layer=[0,0,0];[0.02,0.035,0.085]'. Several make a product.
    #[arg(long = "param", value_name = "KEY=V1;V2")]
    params: Vec<String>,
    /// Seeds per grid point (scenario.seed = 1..N).
    #[arg(long, default_value_t = 1)]
    seeds: u64,
    /// Runs at once.
    #[arg(long, default_value_t = sweep::DEFAULT_JOBS)]
    jobs: usize,
    /// Simulated seconds per run (default: the scenario's own).
    #[arg(long)]
    duration: Option<f64>,
    /// Output directory (default: runs/sweep-<time>). The same command with the same
    /// --out resumes an interrupted sweep; a directory of another sweep is refused.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Run only part I of N of the sweep (deterministic: run k belongs to shard k mod N + 1).
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// Clear a --out directory that holds something else first.
    #[arg(long)]
    force: bool,
}

/// A figure against a swept value, several one-parameter sweeps overlaid (a robustness map):
/// writes OUT.svg (a panel per joint; mean and the seeds' smallest to largest) and OUT.md
/// (mean ± std [max] per point).
#[derive(clap::Args, Debug)]
pub struct TrendArgs {
    /// A curve: LABEL=SWEEP_DIR (its sweep.json), repeatable.
    #[arg(long = "series", value_name = "LABEL=DIR", required = true)]
    series: Vec<String>,
    /// Figure, or a per-joint figure's base name (rms_error → rms_error[0], [1], ...).
    #[arg(long)]
    figure: String,
    /// The x value of each grid point, separated by ';'.
    #[arg(long = "x", value_name = "X1;X2;...")]
    x: String,
    /// x axis label.
    #[arg(long, default_value = "grid point")]
    x_label: String,
    /// y axis label.
    #[arg(long, default_value = "")]
    y_label: String,
    /// Output path without extension (OUT.svg, OUT.md).
    #[arg(long)]
    out: PathBuf,
}

/// Seed 000's experiment: MPC/ISM and MPC alone on the same plant, with the paper's tables.
#[derive(clap::Args, Debug)]
pub struct CompareArgs {
    #[command(flatten)]
    clock: ClockArg,
    #[command(flatten)]
    out: OutArgs,
    /// Directory with default.toml and mpc-only.toml.
    #[arg(long, default_value = "config")]
    config_dir: PathBuf,
    #[command(flatten)]
    set: SetArgs,
    /// Run both strategies on seeds 1..N (realisations of the uncertain plant) and report
    /// mean ± std and the worst case.
    #[arg(long)]
    seeds: Option<u64>,
    /// Run only part I of N of the runs (run k, seed outermost then MPC/ISM before MPC
    /// alone, belongs to shard k mod N + 1); writes compare-part.json for compare-merge.
    #[arg(long, value_name = "I/N")]
    shard: Option<Shard>,
}

/// A campaign's (or a merged campaign's) summary table; exit 1 when a run failed.
fn campaign_outcome(
    result: Result<(Vec<campaign::CampaignRun>, PathBuf), campaign::CampaignError>,
) -> Outcome {
    let (runs, path) = match result {
        Ok(r) => r,
        Err(e) => return Outcome::refused(e),
    };
    let passed = runs.iter().filter(|r| r.passed).count();
    crate::note!(
        "cadence: {passed}/{} runs passed; {} and campaign.md",
        runs.len(),
        path.display()
    );
    if let Ok(md) = std::fs::read_to_string(path.with_file_name("campaign.md")) {
        let table: String = md
            .lines()
            .skip_while(|l| !l.starts_with("| kind"))
            .take_while(|l| l.starts_with('|'))
            .map(|l| format!("{l}\n"))
            .collect();
        crate::note_part!("{table}");
    }
    Outcome {
        code: u8::from(passed != runs.len()),
        notes: Vec::new(),
    }
}

/// `fault-campaign`.
pub fn fault_campaign(a: CampaignArgs) -> Outcome {
    let req = campaign::CampaignRequest {
        config: a.config,
        clock: a.clock.or_lockstep(),
        seeds: a.seeds,
        only: a.only,
        out: a.out.dir("campaign"),
        bin_dir: bin_dir(),
        duration_s: a.duration,
        force: a.out.force,
        shard: a.shard,
    };
    campaign_outcome(campaign::run(&req))
}

/// `fault-campaign-merge`.
pub fn fault_campaign_merge(a: MergeArgs) -> Outcome {
    campaign_outcome(campaign::merge(&a.dirs, &a.out, a.force))
}

/// The exit status of a sweep's error: interrupted 130, a run or the disk 1, the request 2.
fn sweep_error(e: sweep::SweepError) -> Outcome {
    let code = match e {
        sweep::SweepError::Interrupted(..) => 130,
        sweep::SweepError::Run(..) | sweep::SweepError::Io(..) => 1,
        _ => 2,
    };
    Outcome {
        code,
        notes: vec![e.to_string()],
    }
}

/// `sweep`.
pub fn sweep(a: SweepArgs) -> Outcome {
    let parsed = (|| -> Result<sweep::SweepRequest, sweep::SweepError> {
        let params = a
            .params
            .iter()
            .map(|p| p.parse())
            .collect::<Result<Vec<sweep::Param>, _>>()?;
        let shard = a.shard.map(|s| s.parse()).transpose()?;
        Ok(sweep::SweepRequest {
            plan: sweep::SweepPlan::new(a.config, params, a.seeds, a.duration, shard)?,
            jobs: a.jobs,
            out: a.out.unwrap_or_else(|| super::args::default_out("sweep")),
            bin_dir: bin_dir(),
            force: a.force,
        })
    })();
    let req = match parsed {
        Ok(r) => r,
        Err(e) => return Outcome::refused(e),
    };
    match sweep::run(&req).and_then(|s| {
        sweep_outputs::write(&req.out, &s)?;
        Ok(s)
    }) {
        Ok(s) => Outcome::done([format!(
            "{} runs of {} grid points; {}/sweep.json, sweep.csv, sweep.html",
            s.runs.len(),
            s.points.len(),
            req.out.display()
        )]),
        Err(e) => sweep_error(e),
    }
}

/// `sweep-merge`.
pub fn sweep_merge(a: MergeArgs) -> Outcome {
    match sweep::merge(&a.dirs, &a.out, a.force).and_then(|s| {
        sweep_outputs::write(&a.out, &s)?;
        Ok(s)
    }) {
        Ok(s) => Outcome::done([format!(
            "merged {} runs of {} grid points into {}/sweep.json, sweep.csv, sweep.html",
            s.runs.len(),
            s.points.len(),
            a.out.display()
        )]),
        Err(e) => Outcome::refused(e),
    }
}

/// `sweep-trend`.
pub fn sweep_trend(a: TrendArgs) -> Outcome {
    let series = a
        .series
        .iter()
        .map(|s| {
            let (label, dir) = s
                .split_once('=')
                .ok_or_else(|| format!("--series '{s}': expected LABEL=DIR"))?;
            let path = std::path::Path::new(dir).join("sweep.json");
            let text =
                std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
            let sweep =
                serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
            Ok(sweep_trend::Series {
                label: label.to_string(),
                sweep,
            })
        })
        .collect::<Result<Vec<_>, String>>();
    let x =
        a.x.split(';')
            .map(|v| {
                v.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| format!("--x '{v}': not a finite number"))
            })
            .collect::<Result<Vec<f64>, String>>();
    let written = series.and_then(|series| {
        sweep_trend::Trend {
            series,
            figure: a.figure,
            x: x?,
            x_label: a.x_label,
            y_label: a.y_label,
        }
        .write(&a.out)
        .map_err(|e| e.to_string())
    });
    match written {
        Ok(()) => Outcome::done([format!(
            "wrote {} and {}",
            a.out.with_extension("svg").display(),
            a.out.with_extension("md").display()
        )]),
        Err(e) => Outcome::refused(e),
    }
}

/// `compare`.
pub fn compare(a: CompareArgs) -> Outcome {
    let req = compare::CompareRequest {
        config_dir: a.config_dir,
        bin_dir: bin_dir(),
        clock: a.clock.or_lockstep(),
        out: a.out.dir("compare"),
        overrides: a.set.overrides,
        force: a.out.force,
        seeds: a.seeds,
        shard: a.shard,
    };
    match compare::run(&req) {
        Ok(Some(_)) => Outcome::done([format!(
            "wrote {}/compare.md and compare.json",
            req.out.display()
        )]),
        Ok(None) => Outcome::done([]),
        Err(e) => Outcome::failed(format!("compare failed: {e}")),
    }
}

/// `compare-merge`.
pub fn compare_merge(a: MergeArgs) -> Outcome {
    match compare::merge(&a.dirs, &a.out, a.force) {
        Ok(_) => Outcome::done([format!(
            "merged into {}/compare.md and compare.json",
            a.out.display()
        )]),
        Err(e) => Outcome::refused(format!("compare merge: {e}")),
    }
}
