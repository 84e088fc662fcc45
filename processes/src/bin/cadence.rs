//! `cadence`: run a scenario, validate a config, or clean stale shared memory.

use cadence_processes::launcher::{self, RunOutcome, RunRequest};
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "cadence",
    version,
    about = "Cadence: multi-rate control runs as separate processes"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

/// The arguments of every merge: shard directories in, one directory out.
#[derive(clap::Args)]
struct MergeArgs {
    /// The shards' output directories.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Where the combined output goes (new, or cleared with --force).
    #[arg(long)]
    out: PathBuf,
    /// Clear a used --out first.
    #[arg(long)]
    force: bool,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scenario end to end and write its report.
    Run {
        /// Scenario file.
        #[arg(long)]
        config: PathBuf,
        /// realtime or lockstep (default: the scenario's).
        #[arg(long, value_parser = cadence_processes::parse_clock)]
        clock: Option<cadence::config::ClockMode>,
        /// Simulated duration, s (default: the scenario's).
        #[arg(long, allow_negative_numbers = true)]
        duration: Option<f64>,
        /// Run directory (default: runs/<scenario>-<time>). A used one is refused.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Clear a used --out directory first instead of refusing it.
        #[arg(long)]
        force: bool,
        /// Override a config value: --set dotted.key=VALUE (TOML syntax), repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
        /// Add a fault to the plan: --fault kind=kill,target=slow,at_s=2,restart_after_s=1
        /// (the keys of a [[faults]] entry), repeatable.
        #[arg(long = "fault", value_name = "SPEC")]
        faults: Vec<String>,
        /// Serve the run live to Foxglove over WebSocket on this port (the live-view
        /// process; `--set live.port=PORT`).
        #[arg(long, value_name = "PORT")]
        live: Option<u16>,
        /// Address the live view binds to (default 127.0.0.1: this machine only).
        #[arg(long, value_name = "ADDR")]
        live_bind: Option<String>,
        /// Start only these roles, comma-separated (plant, fast, slow, logger, bridge, live): one
        /// side of a split run; the others run under a launcher on another host, joined through
        /// the bridges (plant and fast always together). Default: every role.
        #[arg(long, value_name = "LIST")]
        roles: Option<String>,
        /// Name the run's channels in a namespace of their own, so two launchers on one machine
        /// see each other only through their bridges.
        #[arg(long, value_name = "NAME", default_value = "")]
        namespace: String,
    },
    /// Run the fault catalogue on a scenario, several seeds each; writes campaign.json and
    /// campaign.md. Exits non-zero if any expected outcome failed.
    FaultCampaign {
        /// lockstep (default) or realtime.
        #[arg(long, value_parser = cadence_processes::parse_clock)]
        clock: Option<cadence::config::ClockMode>,
        /// Seeds per fault (each changes the plant and the fault time).
        #[arg(long, default_value_t = 3)]
        seeds: u64,
        /// Only this fault kind (kill, pause, delay, drop, delay_msgs, corrupt, freeze,
        /// noise_burst, payload, disturbance, cpu_load).
        #[arg(long)]
        only: Option<String>,
        /// Output directory (default: runs/campaign-<time>). A used one is refused.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Clear a used --out directory first instead of refusing it.
        #[arg(long)]
        force: bool,
        /// Scenario every run starts from.
        #[arg(long, default_value = "config/default.toml")]
        config: PathBuf,
        /// Simulated duration of each run, s.
        #[arg(long, default_value_t = 3.0)]
        duration: f64,
        /// Run only part I of N of the campaign (run k, entry outermost then seed, belongs to
        /// shard k mod N + 1); combine the parts with fault-campaign-merge.
        #[arg(long, value_name = "I/N")]
        shard: Option<cadence_processes::batch::shard::Shard>,
    },
    /// Combine the shard directories of one fault campaign into exactly the campaign.json and
    /// campaign.md one unsharded campaign writes. Exits non-zero if any expected outcome failed.
    FaultCampaignMerge(MergeArgs),
    /// Rebuild a run's reports (report.json, report.md, report.html) from its recording alone.
    Report {
        /// The run directory (its log.mcap segments are read).
        run_dir: PathBuf,
        /// Write the rebuilt run here (the log is copied in) instead of over RUN_DIR. A used
        /// directory is refused.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Clear a used --out directory first instead of refusing it.
        #[arg(long)]
        force: bool,
    },
    /// Guard a run (the launcher starts it): when the launcher ends without saying it is done,
    /// stop every process of the run by PID (SIGCONT + SIGTERM, SIGKILL after 3 s) and remove
    /// the run's shared memory.
    Guard {
        /// The run directory (its pids.json names the processes).
        #[arg(long)]
        run_dir: PathBuf,
        /// The run id, hexadecimal.
        #[arg(long, value_parser = cadence_processes::parse_hex)]
        run_id: u64,
    },
    /// A busy process pinned to a core, until killed (the cpu_load fault).
    Burn {
        /// Core to load.
        #[arg(long)]
        core: usize,
    },
    /// Validate a scenario file and print the resolved configuration.
    Validate {
        /// Scenario file.
        #[arg(long)]
        config: PathBuf,
    },
    /// Remove shared memory left by dead runs.
    Clean,
    /// Write one CSV per channel of a run's recording (RUN_DIR/log.mcap) into RUN_DIR/csv/ (a
    /// restarted logger's segment log.N.mcap into RUN_DIR/csv/log.N/).
    ExportCsv {
        /// The run directory.
        run_dir: PathBuf,
        /// Write the CSV files here instead of RUN_DIR/csv (created if missing; a restarted
        /// logger's segment n goes to OUT/log.n/).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// What a recording holds: its time base (and the run it belongs to), and per channel
    /// the message count and the first and last log time, as JSON.
    RecordingInfo {
        /// A recording (log.mcap or a restarted logger's log.N.mcap).
        file: PathBuf,
    },
    /// Run a scenario over a grid of config values × seeds 1..N, each run a lockstep run of
    /// separate processes, several at once; resumable; writes sweep.json, sweep.csv and
    /// sweep.html (box plots per figure and grid point).
    Sweep {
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
        #[arg(long, default_value_t = cadence_processes::batch::sweep::DEFAULT_JOBS)]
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
    },
    /// Combine the shard directories of one sweep into exactly what one unsharded sweep
    /// writes (sweep.json, sweep.csv, sweep.html).
    SweepMerge(MergeArgs),
    /// A figure against a swept value, several one-parameter sweeps overlaid (a robustness
    /// map): writes OUT.svg (a panel per joint; mean and the seeds' smallest to largest) and
    /// OUT.md (mean ± std [max] per point).
    SweepTrend {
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
    },
    /// Seed 000's experiment: MPC/ISM and MPC alone on the same plant, with the paper's tables.
    Compare {
        /// lockstep (default) or realtime.
        #[arg(long, value_parser = cadence_processes::parse_clock)]
        clock: Option<cadence::config::ClockMode>,
        /// Output directory (default: runs/compare-<time>). A used one is refused.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Clear a used --out directory first instead of refusing it.
        #[arg(long)]
        force: bool,
        /// Directory with default.toml and mpc-only.toml.
        #[arg(long, default_value = "config")]
        config_dir: PathBuf,
        /// Override a config value in both runs: --set dotted.key=VALUE, repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
        /// Run both strategies on seeds 1..N (realisations of the uncertain plant) and report
        /// mean ± std and the worst case.
        #[arg(long)]
        seeds: Option<u64>,
        /// Run only part I of N of the runs (run k, seed outermost then MPC/ISM before MPC
        /// alone, belongs to shard k mod N + 1); writes compare-part.json for compare-merge.
        #[arg(long, value_name = "I/N")]
        shard: Option<cadence_processes::batch::shard::Shard>,
    },
    /// Combine the shard directories of one comparison into exactly the compare.json and
    /// compare.md one unsharded comparison writes.
    CompareMerge(MergeArgs),
    /// Seed 004's parallel manipulator: inverse and forward position, velocity and
    /// acceleration, stiffness, as JSON in SI units.
    Pm {
        #[command(subcommand)]
        cmd: cadence_processes::pm::PmCmd,
    },
    /// Seed 001's rigid maneuver for case 1 or 2: the redundancy resolved by global
    /// optimisation (shooting with continuation); writes maneuver-caseN.json and fig3-caseN.svg
    /// into --out and prints the summary as JSON.
    SpaceRobotPlan {
        /// 1 or 2 (section VII.A's initial configurations).
        #[arg(long, default_value_t = 1)]
        case: usize,
        /// Output directory (created).
        #[arg(long, default_value = ".")]
        out: PathBuf,
        /// RK4 step of the shooting, s.
        #[arg(long, default_value_t = 1e-3)]
        step: f64,
        /// Also build the perturbation controller (TV-LQR, period twice --step: use 0.0005 for
        /// 1 kHz) and fly the flexible robot under Q0 alone and under the controller.
        #[arg(long)]
        controller: bool,
    },
    /// Seed 001's experiment: the docking maneuver flown as separate processes under the
    /// feedforward alone and under the TV-LQR, the paper's Fig. 4 quantities side by side;
    /// writes space-robot.json, space-robot.md and both run directories into --out.
    SpaceRobot {
        /// 1 or 2.
        #[arg(long, default_value_t = 1)]
        case: usize,
        /// lockstep (default) or realtime.
        #[arg(long, value_parser = cadence_processes::parse_clock)]
        clock: Option<cadence::config::ClockMode>,
        /// Output directory (default: runs/space-robot-<time>). A used one is refused.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Clear a used --out directory first instead of refusing it.
        #[arg(long)]
        force: bool,
        /// Directory with space-robot-case1.toml and space-robot-case2.toml.
        #[arg(long, default_value = "config")]
        config_dir: PathBuf,
    },
    /// Evaluate a scenario's robot model (or a D-H file's chain) at a state and print JSON:
    /// M, C·q̇, g, τ.
    Model {
        /// Scenario file.
        #[arg(long, required_unless_present = "chain", conflicts_with = "chain")]
        config: Option<PathBuf>,
        /// A D-H file (config/robots/*.toml) evaluated as it is written: unperturbed, the
        /// locked joints at 0, no friction.
        #[arg(long)]
        chain: Option<PathBuf>,
        /// With --chain: a point-mass payload at the tool, kg.
        #[arg(
            long,
            requires = "chain",
            default_value_t = 0.0,
            allow_hyphen_values = true
        )]
        payload: f64,
        /// Which model: the controller's `nominal` one, or the `plant` as simulated (perturbed,
        /// with payload; friction and disturbances are not part of the rigid-body model).
        #[arg(long, default_value = "nominal", value_parser = ["nominal", "plant"])]
        which: String,
        /// Positions, comma-separated (default zeros).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        q: Vec<f64>,
        /// Velocities, comma-separated (default zeros).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        qd: Vec<f64>,
        /// Accelerations, comma-separated (default zeros).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        qdd: Vec<f64>,
        /// Inverse kinematics instead: tool target x,y,z,phi (lift + planar 3R arms, seed 003).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        ik: Vec<f64>,
        /// Elbow branch for --ik.
        #[arg(long, default_value = "up", value_parser = ["up", "down"])]
        elbow: String,
    },
}

/// Checks the state's lengths against `n` joints and that every value is finite.
fn check_state(n: usize, q: &[f64], qd: &[f64], qdd: &[f64]) -> Result<(), String> {
    for (flag, v) in [("q", q), ("qd", qd), ("qdd", qdd)] {
        if !v.is_empty() && v.len() != n {
            return Err(format!(
                "--{flag} has {} values, the robot has {n} joints",
                v.len()
            ));
        }
        if let Some(x) = v.iter().find(|x| !x.is_finite()) {
            return Err(format!("--{flag} contains {x}, which is not finite"));
        }
    }
    Ok(())
}

/// `cadence model --chain FILE`: the D-H file's chain as written, with a payload at the tool.
fn chain_command(
    file: &std::path::Path,
    payload: f64,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> Result<String, String> {
    use cadence::model::evaluate::evaluate;
    if !(payload.is_finite() && payload >= 0.0) {
        return Err(format!(
            "--payload {payload}: must be a finite mass >= 0 kg"
        ));
    }
    let section = cadence::config::ChainSection::from_file(file, "--chain")
        .map_err(|e| format!("{}: {e}", file.display()))?;
    for (field, v) in [("gravity", section.gravity), ("tool", section.tool)] {
        if v.iter().any(|x| !x.is_finite()) {
            return Err(format!(
                "{}: {field} = {v:?}: must be finite",
                file.display()
            ));
        }
    }
    let mut chain = cadence::tasks::builders::chain(&section, "--chain")
        .map_err(|e| format!("{}: {e}", file.display()))?;
    chain.set_payload(payload);
    use cadence::model::Manipulator as _;
    check_state(chain.dof(), q, qd, qdd)?;
    let e = evaluate(&chain, Some(&chain), q, qd, qdd);
    serde_json::to_string_pretty(&e).map_err(|e| e.to_string())
}

fn model_command(
    config: &std::path::Path,
    which: &str,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> Result<String, String> {
    use cadence::model::evaluate::evaluate;
    use cadence::tasks::models;
    let s = cadence::config::Scenario::load(config).map_err(|e| e.to_string())?;
    check_state(s.robot.dof, q, qd, qdd)?;
    let catalog = cadence::experiments::catalog();
    let setup = cadence::tasks::Setup::new(&s, &catalog).map_err(|e| e.to_string())?;
    let model = match which {
        "plant" => models::plant(&setup),
        _ => models::nominal(&setup),
    }
    .map_err(|e| e.to_string())?;
    // The tool's kinematics, where the arm is a chain (masses do not change it).
    let spec = match which {
        "plant" => s.robot.model_spec(),
        _ => s.nominal_model(),
    };
    let chain = match &spec.chain {
        Some(c) => Some(cadence::tasks::builders::chain(c, "robot").map_err(|e| e.to_string())?),
        None => None,
    };
    let e = evaluate(&*model, chain.as_ref(), q, qd, qdd);
    serde_json::to_string_pretty(&e).map_err(|e| e.to_string())
}

fn ik_command(config: &std::path::Path, target: &[f64], elbow: &str) -> Result<String, String> {
    use cadence::model::kinematics::{Elbow, LiftPlanar3rIk};
    let s = cadence::config::Scenario::load(config).map_err(|e| e.to_string())?;
    if target.len() != 4 {
        return Err(format!(
            "--ik takes x,y,z,phi (4 values), got {}",
            target.len()
        ));
    }
    let ik = s
        .robot
        .chain
        .as_ref()
        .and_then(|c| {
            let (convention, links) = cadence::tasks::builders::chain_table(c);
            LiftPlanar3rIk::from_table(convention, &links)
        })
        .ok_or_else(|| {
            "--ik needs a lift carrying a planar 3R arm (standard D-H, the seed-003 PRRR)"
                .to_string()
        })?;
    let elbow = if elbow == "down" {
        Elbow::Down
    } else {
        Elbow::Up
    };
    let q = ik
        .solve(target[0], target[1], target[2], target[3], elbow)
        .map_err(|e| e.to_string())?;
    serde_json::to_string_pretty(&serde_json::json!({"target": target, "elbow": format!("{elbow:?}").to_lowercase(), "q": q}))
        .map_err(|e| e.to_string())
}

fn default_out(name: &str) -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    // The scenario name is the user's text: one safe path component under runs/.
    PathBuf::from("runs").join(format!(
        "{}-{secs}-{}",
        cadence::layout::safe_component(name),
        std::process::id()
    ))
}

/// Directory of this binary: the process binaries sit beside it.
/// `cadence sweep-trend`.
fn sweep_trend(
    series: &[String],
    figure: String,
    x: &str,
    x_label: String,
    y_label: String,
    out: &std::path::Path,
) -> Result<(), String> {
    use cadence_processes::batch::sweep_trend::{Series, Trend};
    let series = series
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
            Ok(Series {
                label: label.to_string(),
                sweep,
            })
        })
        .collect::<Result<Vec<_>, String>>()?;
    let x = x
        .split(';')
        .map(|v| {
            v.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("--x '{v}': not a finite number"))
        })
        .collect::<Result<Vec<f64>, String>>()?;
    Trend {
        series,
        figure,
        x,
        x_label,
        y_label,
    }
    .write(out)
    .map_err(|e| e.to_string())
}

/// Prints a campaign's (or a merged campaign's) summary table; exit 1 when a run failed.
fn campaign_outcome(
    result: Result<
        (
            Vec<cadence_processes::batch::campaign::CampaignRun>,
            PathBuf,
        ),
        cadence_processes::batch::campaign::CampaignError,
    >,
) -> ExitCode {
    match result {
        Ok((runs, path)) => {
            let passed = runs.iter().filter(|r| r.passed).count();
            cadence_processes::note!(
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
                cadence_processes::note_part!("{table}");
            }
            if passed == runs.len() {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            }
        }
        Err(e) => {
            cadence_processes::note!("cadence: {e}");
            ExitCode::from(2)
        }
    }
}

/// `cadence sweep`.
#[allow(clippy::too_many_arguments)]
fn sweep(
    config: PathBuf,
    params: Vec<String>,
    seeds: u64,
    jobs: usize,
    duration: Option<f64>,
    out: Option<PathBuf>,
    shard: Option<String>,
    force: bool,
) -> ExitCode {
    use cadence_processes::batch::sweep;
    let parsed = (|| -> Result<sweep::SweepRequest, sweep::SweepError> {
        let params = params
            .iter()
            .map(|p| p.parse())
            .collect::<Result<Vec<sweep::Param>, _>>()?;
        let shard = shard.map(|s| s.parse()).transpose()?;
        Ok(sweep::SweepRequest {
            plan: sweep::SweepPlan::new(config, params, seeds, duration, shard)?,
            jobs,
            out: out.unwrap_or_else(|| default_out("sweep")),
            bin_dir: bin_dir(),
            force,
        })
    })();
    let req = match parsed {
        Ok(r) => r,
        Err(e) => {
            cadence_processes::note!("cadence: {e}");
            return ExitCode::from(2);
        }
    };
    match sweep::run(&req).and_then(|s| {
        cadence_processes::batch::sweep_outputs::write(&req.out, &s)?;
        Ok(s)
    }) {
        Ok(s) => {
            cadence_processes::note!(
                "cadence: {} runs of {} grid points; {}/sweep.json, sweep.csv, sweep.html",
                s.runs.len(),
                s.points.len(),
                req.out.display()
            );
            ExitCode::SUCCESS
        }
        Err(e @ sweep::SweepError::Interrupted(..)) => {
            cadence_processes::note!("\ncadence: {e}");
            ExitCode::from(130)
        }
        Err(e @ (sweep::SweepError::Run(..) | sweep::SweepError::Io(..))) => {
            cadence_processes::note!("cadence: {e}");
            ExitCode::FAILURE
        }
        Err(e) => {
            cadence_processes::note!("cadence: {e}");
            ExitCode::from(2)
        }
    }
}

fn bin_dir() -> PathBuf {
    std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(|d| d.to_path_buf()))
        .unwrap_or_else(|| PathBuf::from("."))
}

/// `cadence recording-info`: the time-base metadata, flattened, and per channel the count and
/// the first and last log time (ns on that base).
fn recording_info(file: &std::path::Path) -> Result<String, String> {
    let meta = cadence::recording::read_metadata(file).map_err(|e| e.to_string())?;
    let mut out = serde_json::Map::new();
    if let Some(base) = meta.get(cadence::recording::McapLog::TIME_BASE_METADATA) {
        for (k, v) in base {
            out.insert(k.clone(), serde_json::json!(v));
        }
    }
    let msgs = cadence::recording::read_messages(file).map_err(|e| e.to_string())?;
    let mut channels: std::collections::BTreeMap<String, (u64, u64, u64)> = Default::default();
    for m in &msgs {
        let c = channels.entry(m.topic.clone()).or_insert((0, u64::MAX, 0));
        c.0 += 1;
        c.1 = c.1.min(m.log_time);
        c.2 = c.2.max(m.log_time);
    }
    let channels: serde_json::Map<String, serde_json::Value> = channels
        .into_iter()
        .map(|(k, (n, a, b))| {
            (
                k,
                serde_json::json!({"messages": n, "first_log_time_ns": a, "last_log_time_ns": b}),
            )
        })
        .collect();
    out.insert("channels".into(), serde_json::Value::Object(channels));
    serde_json::to_string_pretty(&out).map_err(|e| e.to_string())
}

/// `s` as a TOML string literal (JSON's string escapes are TOML's).
fn toml_string(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_else(|_| format!("{s:?}"))
}

fn main() -> ExitCode {
    cadence_processes::init_logging();
    let cli = Cli::parse();
    match cli.command {
        Cmd::Validate { config } => match cadence::config::Scenario::load(&config).and_then(|s| {
            let catalog = cadence::experiments::catalog();
            cadence::tasks::check(&cadence::tasks::Setup::new(&s, &catalog)?)?;
            Ok(s)
        }) {
            Ok(s) => {
                cadence_processes::out_part!("{}", s.to_toml());
                ExitCode::SUCCESS
            }
            Err(e) => {
                cadence_processes::note!("cadence: {e}");
                ExitCode::from(2)
            }
        },
        Cmd::SpaceRobotPlan {
            case,
            out,
            step,
            controller,
        } => match cadence_processes::space_robot::run(case, &out, step, controller) {
            Ok(json) => {
                cadence_processes::out!("{json}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                cadence_processes::note!("cadence space-robot-plan: {e}");
                ExitCode::from(2)
            }
        },
        Cmd::Pm { cmd } => match cadence_processes::pm::run(&cmd) {
            Ok(json) => {
                cadence_processes::out!("{json}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                cadence_processes::note!("cadence pm: {e}");
                ExitCode::from(2)
            }
        },
        Cmd::Model {
            config,
            chain,
            payload,
            which,
            q,
            qd,
            qdd,
            ik,
            elbow,
        } => match match (&config, &chain) {
            (_, Some(file)) if ik.is_empty() => chain_command(file, payload, &q, &qd, &qdd),
            (Some(config), None) if ik.is_empty() => model_command(config, &which, &q, &qd, &qdd),
            (Some(config), None) => ik_command(config, &ik, &elbow),
            _ => Err("--ik needs --config (a scenario with a lift and planar 3R arm)".into()),
        } {
            Ok(json) => {
                cadence_processes::out!("{json}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                cadence_processes::note!("cadence: {e}");
                ExitCode::from(2)
            }
        },
        Cmd::SpaceRobot {
            case,
            clock,
            out,
            force,
            config_dir,
        } => {
            let out = out.unwrap_or_else(|| default_out("space-robot"));
            let clock = clock.unwrap_or(cadence::config::ClockMode::Lockstep);
            match cadence_processes::space_robot::run_both(
                case,
                clock,
                &config_dir,
                &bin_dir(),
                &out,
                force,
            ) {
                Ok(_) => {
                    cadence_processes::note!(
                        "cadence: wrote {}/space-robot.md and space-robot.json",
                        out.display()
                    );
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    cadence_processes::note!("cadence: space-robot failed: {e}");
                    ExitCode::from(1)
                }
            }
        }
        Cmd::Compare {
            clock,
            out,
            force,
            config_dir,
            overrides,
            seeds,
            shard,
        } => {
            let req = cadence_processes::batch::compare::CompareRequest {
                config_dir,
                bin_dir: bin_dir(),
                clock: clock.unwrap_or(cadence::config::ClockMode::Lockstep),
                out: out.unwrap_or_else(|| default_out("compare")),
                overrides,
                force,
                seeds,
                shard,
            };
            match cadence_processes::batch::compare::run(&req) {
                Ok(_) => {
                    if shard.is_none() {
                        cadence_processes::note!(
                            "cadence: wrote {}/compare.md and compare.json",
                            req.out.display()
                        );
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    cadence_processes::note!("cadence: compare failed: {e}");
                    ExitCode::FAILURE
                }
            }
        }
        Cmd::SweepTrend {
            series,
            figure,
            x,
            x_label,
            y_label,
            out,
        } => match sweep_trend(&series, figure, &x, x_label, y_label, &out) {
            Ok(()) => {
                cadence_processes::note!(
                    "cadence: wrote {} and {}",
                    out.with_extension("svg").display(),
                    out.with_extension("md").display()
                );
                ExitCode::SUCCESS
            }
            Err(e) => {
                cadence_processes::note!("cadence: {e}");
                ExitCode::from(2)
            }
        },
        Cmd::CompareMerge(MergeArgs { dirs, out, force }) => {
            match cadence_processes::batch::compare::merge(&dirs, &out, force) {
                Ok(_) => {
                    cadence_processes::note!(
                        "cadence: merged into {}/compare.md and compare.json",
                        out.display()
                    );
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    cadence_processes::note!("cadence: compare merge: {e}");
                    ExitCode::from(2)
                }
            }
        }
        Cmd::Sweep {
            config,
            params,
            seeds,
            jobs,
            duration,
            out,
            shard,
            force,
        } => sweep(config, params, seeds, jobs, duration, out, shard, force),
        Cmd::SweepMerge(MergeArgs { dirs, out, force }) => {
            match cadence_processes::batch::sweep::merge(&dirs, &out, force).and_then(|s| {
                cadence_processes::batch::sweep_outputs::write(&out, &s)?;
                Ok(s)
            }) {
                Ok(s) => {
                    cadence_processes::note!(
                        "cadence: merged {} runs of {} grid points into {}/sweep.json, sweep.csv, sweep.html",
                        s.runs.len(),
                        s.points.len(),
                        out.display()
                    );
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    cadence_processes::note!("cadence: {e}");
                    ExitCode::from(2)
                }
            }
        }
        Cmd::RecordingInfo { file } => match recording_info(&file) {
            Ok(json) => {
                cadence_processes::out!("{json}");
                ExitCode::SUCCESS
            }
            Err(e) => {
                cadence_processes::note!("cadence: {e}");
                ExitCode::FAILURE
            }
        },
        Cmd::ExportCsv { run_dir, out } => {
            // Segment 0 into csv/ (or OUT/), a restarted logger's segment n into csv/log.n/.
            let segments = cadence::layout::segments(&run_dir);
            if segments.is_empty() {
                cadence_processes::note!(
                    "cadence: no recording (log.mcap) in {}",
                    run_dir.display()
                );
                return ExitCode::FAILURE;
            }
            for (n, log) in segments.iter().enumerate() {
                let made = match &out {
                    Some(base) => {
                        let dir = match n {
                            0 => base.clone(),
                            n => base.join(format!("log.{n}")),
                        };
                        std::fs::create_dir_all(&dir)
                            .map(|()| dir.clone())
                            .map_err(|e| format!("--out {}: {e}", dir.display()))
                    }
                    None => {
                        let dir = cadence::layout::csv_dir(&run_dir, n);
                        // Inside the run directory, never through a planted link.
                        let rel = dir.strip_prefix(&run_dir).unwrap_or(&dir).to_path_buf();
                        cadence::layout::make_dirs(&run_dir, &rel)
                            .map(|_| dir)
                            .map_err(|e| e.to_string())
                    }
                };
                let out = match made {
                    Ok(dir) => dir,
                    Err(e) => {
                        cadence_processes::note!("cadence: {e}");
                        return ExitCode::FAILURE;
                    }
                };
                match cadence::recording::export_csv(log, &out) {
                    Ok(rows) => {
                        for (topic, k) in rows {
                            cadence_processes::note!(
                                "cadence: {}/{topic}.csv: {k} rows",
                                out.display()
                            );
                        }
                    }
                    Err(e) => {
                        cadence_processes::note!("cadence: {e}");
                        return ExitCode::FAILURE;
                    }
                }
            }
            ExitCode::SUCCESS
        }
        Cmd::FaultCampaign {
            clock,
            seeds,
            only,
            out,
            force,
            config,
            duration,
            shard,
        } => {
            let req = cadence_processes::batch::campaign::CampaignRequest {
                config,
                clock: clock.unwrap_or(cadence::config::ClockMode::Lockstep),
                seeds,
                only,
                out: out.unwrap_or_else(|| default_out("campaign")),
                bin_dir: bin_dir(),
                duration_s: duration,
                force,
                shard,
            };
            campaign_outcome(cadence_processes::batch::campaign::run(&req))
        }
        Cmd::FaultCampaignMerge(MergeArgs { dirs, out, force }) => campaign_outcome(
            cadence_processes::batch::campaign::merge(&dirs, &out, force),
        ),
        Cmd::Report {
            run_dir,
            out,
            force,
        } => {
            let to = out.unwrap_or_else(|| run_dir.clone());
            // Another directory receives a whole rebuilt run: never mixed into an older one.
            let (from_c, to_c) = (run_dir.canonicalize().ok(), to.canonicalize().ok());
            let same = from_c.is_some() && from_c == to_c;
            if let (Some(f), Some(t), false) = (&from_c, &to_c, same) {
                if f.starts_with(t) {
                    cadence_processes::note!(
                        "cadence: --out {} contains the run directory {}: refused",
                        to.display(),
                        run_dir.display()
                    );
                    return ExitCode::from(2);
                }
            }
            if !same {
                if let Err(e) = cadence::layout::prepare_run_dir(&to, force) {
                    cadence_processes::note!("cadence: --out {e}");
                    return ExitCode::from(2);
                }
            }
            match cadence::report::rebuild::rebuild(
                &run_dir,
                &to,
                &cadence_processes::reports::write,
            ) {
                Ok(r) => {
                    cadence_processes::note!(
                        "cadence: rebuilt {0}/report.json, report.md and report.html from the recording",
                        to.display()
                    );
                    if !r.json.complete {
                        cadence_processes::note!("cadence: the run is incomplete:");
                        for p in &r.json.problems {
                            cadence_processes::note!("cadence:   {p}");
                        }
                    } else {
                        for f in &r.failed_faults {
                            cadence_processes::note!("cadence: FAILED: {f}");
                        }
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    cadence_processes::note!("cadence: {e}");
                    ExitCode::FAILURE
                }
            }
        }
        Cmd::Burn { core } => cadence_processes::fault_driver::burn(core),
        Cmd::Guard { run_dir, run_id } => cadence_processes::guard::watch(run_dir, run_id),
        Cmd::Clean => {
            let lines = launcher::clean_stale_runs();
            if lines.is_empty() {
                cadence_processes::note!("cadence: no stale shared memory");
            }
            for l in lines {
                cadence_processes::note!("cadence: {l}");
            }
            ExitCode::SUCCESS
        }
        Cmd::Run {
            config,
            clock,
            duration,
            out,
            force,
            mut overrides,
            faults,
            live,
            live_bind,
            roles,
            namespace,
        } => {
            let bin_dir = bin_dir();
            let roles = match roles
                .as_deref()
                .map(launcher::Split::parse_roles)
                .transpose()
            {
                Ok(r) => r,
                Err(why) => {
                    cadence_processes::note!(
                        "cadence: --roles {}: {why}",
                        roles.unwrap_or_default()
                    );
                    return ExitCode::from(2);
                }
            };
            // The live view is config like the rest: checked, resolved into config.toml.
            if let Some(port) = live {
                overrides.push(format!("live.port={port}"));
            }
            if let Some(addr) = live_bind {
                overrides.push(format!("live.bind={}", toml_string(&addr)));
            }
            // Named as the run will be (an override of the name included).
            let name = cadence::config::Scenario::load_with(&config, &overrides)
                .map(|s| s.scenario.name)
                .unwrap_or_else(|_| "run".into());
            let req = RunRequest {
                config,
                clock,
                duration_s: duration,
                out: out.unwrap_or_else(|| default_out(&name)),
                bin_dir,
                overrides,
                faults,
                force,
                split: launcher::Split { roles, namespace },
            };
            match launcher::run(&req) {
                Ok((RunOutcome::Completed, path)) => {
                    cadence_processes::note!("cadence: report: {}", path.display());
                    ExitCode::SUCCESS
                }
                Ok((RunOutcome::Failed(problems), path)) => {
                    for p in problems {
                        cadence_processes::note!("cadence: FAILED: {p}");
                    }
                    cadence_processes::note!("cadence: partial report: {}", path.display());
                    ExitCode::FAILURE
                }
                Ok((RunOutcome::Interrupted, path)) => {
                    cadence_processes::note!(
                        "cadence: interrupted; partial report (marked incomplete): {}",
                        path.display()
                    );
                    ExitCode::from(130)
                }
                Err(e) => {
                    cadence_processes::note!("cadence: {e}");
                    ExitCode::from(e.exit_code())
                }
            }
        }
    }
}
