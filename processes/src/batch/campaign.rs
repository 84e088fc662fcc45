//! Fault campaigns: the whole catalogue of faults on the default scenario, several seeds each,
//! one run per (fault, seed), summarised per kind in `campaign.json` and `campaign.md`.
//!
//! A seed changes the plant (its perturbed constants and noise) and the fault time, drawn in
//! the fault's window; the run directory of every run stays for inspection.

use crate::batch::shard::Shard;
use crate::launcher::{self, RunRequest};
use cadence::config::ClockMode;
use cadence::report::verdicts::{FaultOutcome, Outcome};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

/// One entry of the catalogue.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// Fault kind (the config name).
    pub kind: &'static str,
    /// A short name for the run directory.
    pub name: &'static str,
    /// The fault, as on the command line (`window_s` for a seeded time).
    pub fault: &'static str,
    /// Extra config overrides the entry needs.
    pub overrides: &'static [&'static str],
    /// Clocks it runs in.
    pub realtime_only: bool,
    /// The run lasts at least this long, s (a long outage and the recovery after it).
    pub min_duration_s: f64,
    /// A fault of the link between two hosts: the run is split (the plant's side runs `fault`,
    /// the MPC's side this), two launchers on this machine joined by their bridges.
    pub link: Option<LinkEntry>,
}

/// The MPC's side of a split campaign run.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkEntry {
    /// The fault its launcher carries out (`None`: nothing on that side).
    pub fault: Option<&'static str>,
}

/// The plant's side of a split run: plant, fast loop, logger and bridge; the bridge listens.
const PLANT_SIDE: &[&str] = &[
    "bridge.export=[\"state\", \"heartbeat\", \"lifecycle\"]",
    "bridge.import=[\"plan\", \"heartbeat\"]",
];

/// The MPC's side: the slow loop and its bridge, which connects.
const MPC_SIDE: &[&str] = &[
    "bridge.listen=[]",
    "bridge.export=[\"plan\", \"heartbeat\"]",
    "bridge.import=[\"state\", \"lifecycle\", \"heartbeat\"]",
];

const CHAIN_PLANT: &[&str] = &[
    "robot.model=\"serial_chain\"",
    "robot.chain_file=\"robots/puma560-akb.toml\"",
    "nominal.model=\"puma560_3dof\"",
];

/// The catalogue: every kind of the fault plan, on the default scenario (seed 000), timed
/// inside the quintic move so the arm is moving when the fault hits.
pub const CATALOGUE: &[Entry] = &[
    Entry { kind: "kill", name: "kill-slow", fault: "kind=kill,target=slow,window_s=[0.8, 1.6],restart_after_s=0.5", overrides: &[], realtime_only: false, min_duration_s: 0.0, link: None },
    Entry { kind: "kill", name: "kill-fast", fault: "kind=kill,target=fast,window_s=[0.8, 1.6],restart_after_s=0.3", overrides: &[], realtime_only: false, min_duration_s: 0.0, link: None },
    Entry { kind: "kill", name: "kill-logger", fault: "kind=kill,target=logger,window_s=[0.8, 1.6],restart_after_s=0.5", overrides: &[], realtime_only: false, min_duration_s: 0.0, link: None },
    Entry { kind: "pause", name: "pause-slow", fault: "kind=pause,target=slow,window_s=[0.8, 1.6],duration_s=0.5", overrides: &[], realtime_only: false, min_duration_s: 0.0, link: None },
    Entry { kind: "pause", name: "pause-fast", fault: "kind=pause,target=fast,window_s=[0.8, 1.6],duration_s=0.2", overrides: &[], realtime_only: false, min_duration_s: 0.0, link: None },
    Entry { kind: "pause", name: "pause-logger", fault: "kind=pause,target=logger,window_s=[0.8, 1.6],duration_s=0.5", overrides: &[], realtime_only: false, min_duration_s: 0.0, link: None },
    Entry { kind: "delay", name: "delay-slow", fault: "kind=delay,target=slow,window_s=[0.8, 1.6],duration_s=0.5,delay_ms=30", overrides: &[], realtime_only: false, min_duration_s: 0.0, link: None },
    Entry { kind: "delay", name: "delay-fast", fault: "kind=delay,target=fast,window_s=[0.8, 1.6],duration_s=0.2,delay_ms=2", overrides: &[], realtime_only: true, min_duration_s: 0.0, link: None },
    Entry { kind: "drop", name: "drop-command", fault: "kind=drop,target=command,window_s=[0.8, 1.6],duration_s=0.5,share=0.2", overrides: &[], realtime_only: false, min_duration_s: 0.0, link: None },
    Entry { kind: "drop", name: "drop-state", fault: "kind=drop,target=state,window_s=[0.8, 1.6],duration_s=0.5,share=0.2", overrides: &[], realtime_only: false, min_duration_s: 0.0, link: None },
    Entry { kind: "drop", name: "drop-plan", fault: "kind=drop,target=plan,window_s=[0.8, 1.6],duration_s=0.5,share=0.5", overrides: &[], realtime_only: false, min_duration_s: 0.0, link: None },
    Entry { kind: "delay_msgs", name: "delay-command", fault: "kind=delay_msgs,target=command,window_s=[0.8, 1.6],duration_s=0.5,share=0.3,delay_ms=3", overrides: &[], realtime_only: false, min_duration_s: 0.0, link: None },
    Entry { kind: "delay_msgs", name: "delay-plan", fault: "kind=delay_msgs,target=plan,window_s=[0.8, 1.6],duration_s=0.5,delay_ms=50", overrides: &[], realtime_only: false, min_duration_s: 0.0, link: None },
    Entry { kind: "corrupt", name: "corrupt-command-nan", fault: "kind=corrupt,target=command,window_s=[0.8, 1.6],duration_s=0.5,share=0.1,corruption=nan", overrides: &[], realtime_only: false, min_duration_s: 0.0, link: None },
    Entry { kind: "corrupt", name: "corrupt-state-huge", fault: "kind=corrupt,target=state,window_s=[0.8, 1.6],duration_s=0.5,share=0.1,corruption=huge", overrides: &[], realtime_only: false, min_duration_s: 0.0, link: None },
    Entry { kind: "corrupt", name: "corrupt-plan-dof", fault: "kind=corrupt,target=plan,window_s=[0.8, 1.6],duration_s=0.5,share=0.3,corruption=wrong_dof", overrides: &[], realtime_only: false, min_duration_s: 0.0, link: None },
    Entry { kind: "corrupt", name: "corrupt-command-replay", fault: "kind=corrupt,target=command,window_s=[0.8, 1.6],duration_s=0.5,share=0.1,corruption=stale_seq", overrides: &[], realtime_only: false, min_duration_s: 0.0, link: None },
    Entry { kind: "freeze", name: "freeze", fault: "kind=freeze,target=plant,window_s=[0.8, 1.6],duration_s=0.2", overrides: &[], realtime_only: false, min_duration_s: 0.0, link: None },
    Entry { kind: "noise_burst", name: "noise-burst", fault: "kind=noise_burst,target=plant,window_s=[0.8, 1.6],duration_s=0.3,magnitude=[0.001, 0.001, 0.001]", overrides: &[], realtime_only: false, min_duration_s: 0.0, link: None },
    Entry { kind: "payload", name: "payload-1kg", fault: "kind=payload,target=plant,window_s=[0.8, 1.6],magnitude=[1.0]", overrides: CHAIN_PLANT, realtime_only: false, min_duration_s: 0.0, link: None },
    Entry { kind: "disturbance", name: "disturbance-step", fault: "kind=disturbance,target=plant,window_s=[0.8, 1.6],duration_s=0.5,magnitude=[10.0, 10.0, 10.0]", overrides: &[], realtime_only: false, min_duration_s: 0.0, link: None },
    Entry { kind: "disturbance", name: "disturbance-sine", fault: "kind=disturbance,target=plant,window_s=[0.8, 1.6],duration_s=0.5,magnitude=[10.0, 10.0, 10.0],frequency_hz=5", overrides: &[], realtime_only: false, min_duration_s: 0.0, link: None },
    // Long outages: commands gone for 0.5–2 s, whatever the cause. The plant's safe stop
    // brakes and holds the arm; it resumes when valid commands return.
    Entry { kind: "kill", name: "kill-fast-2s", fault: "kind=kill,target=fast,window_s=[0.8, 1.6],restart_after_s=2", overrides: &[], realtime_only: false, min_duration_s: 5.0, link: None },
    Entry { kind: "pause", name: "pause-fast-2s", fault: "kind=pause,target=fast,window_s=[0.8, 1.6],duration_s=2", overrides: &[], realtime_only: false, min_duration_s: 5.0, link: None },
    Entry { kind: "corrupt", name: "corrupt-command-all-1s", fault: "kind=corrupt,target=command,window_s=[0.8, 1.6],duration_s=1,share=1,corruption=nan", overrides: &[], realtime_only: false, min_duration_s: 5.0, link: None },
    Entry { kind: "drop", name: "drop-state-all-0.5s", fault: "kind=drop,target=state,window_s=[0.8, 1.6],duration_s=0.5,share=1", overrides: &[], realtime_only: false, min_duration_s: 5.0, link: None },
    Entry { kind: "cpu_load", name: "cpu-load-core0", fault: "kind=cpu_load,target=core0,window_s=[0.8, 1.6],duration_s=0.5", overrides: &[], realtime_only: false, min_duration_s: 0.0, link: None },
    // The link between hosts (`--only link`): the MPC on another host, its bridge paused or
    // killed and restarted, or the plant side's bridge paused (the link cut), for 0.5 s. To
    // the fast loop each is a plan outage: its fallback within one horizon, then the MPC again.
    Entry { kind: "pause", name: "link-pause-remote-bridge", fault: "kind=pause,target=remote_bridge,window_s=[0.8, 1.6],duration_s=0.5", overrides: PLANT_SIDE, realtime_only: true, min_duration_s: 4.0, link: Some(LinkEntry { fault: Some("kind=pause,target=bridge,window_s=[0.8, 1.6],duration_s=0.5") }) },
    Entry { kind: "kill", name: "link-kill-remote-bridge", fault: "kind=kill,target=remote_bridge,window_s=[0.8, 1.6],restart_after_s=0.5", overrides: PLANT_SIDE, realtime_only: true, min_duration_s: 4.0, link: Some(LinkEntry { fault: Some("kind=kill,target=bridge,window_s=[0.8, 1.6],restart_after_s=0.5") }) },
    Entry { kind: "pause", name: "link-cut", fault: "kind=pause,target=bridge,window_s=[0.8, 1.6],duration_s=0.5", overrides: PLANT_SIDE, realtime_only: true, min_duration_s: 4.0, link: Some(LinkEntry { fault: None }) },
];

/// What a campaign was asked to do.
#[derive(Debug, Clone)]
pub struct CampaignRequest {
    /// The scenario every run starts from.
    pub config: PathBuf,
    /// Clock of every run.
    pub clock: ClockMode,
    /// Seeds per entry (seeds 1..=N).
    pub seeds: u64,
    /// Only this kind (all when `None`).
    pub only: Option<String>,
    /// Output directory.
    pub out: PathBuf,
    /// Directory of the binaries.
    pub bin_dir: PathBuf,
    /// Simulated duration of each run, s.
    pub duration_s: f64,
    /// Clear a used output directory instead of refusing it.
    pub force: bool,
    /// This command's part of the runs (`None`: all of them).
    pub shard: Option<Shard>,
}

/// What decides a campaign's runs, kept in `campaign.json`: shards merge only when these agree.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CampaignPlan {
    /// Clock of every run.
    pub clock: ClockMode,
    /// Seeds per entry.
    pub seeds: u64,
    /// Simulated duration of each run, s.
    pub duration_s: f64,
    /// Only this kind.
    pub only: Option<String>,
    /// FNV-1a of the scenario file's bytes.
    pub config_digest: String,
}

/// One run of a campaign.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CampaignRun {
    /// Fault kind.
    pub kind: String,
    /// Entry name.
    pub name: String,
    /// Seed.
    pub seed: u64,
    /// Run directory.
    pub dir: PathBuf,
    /// Every fault of the run passed and the run completed.
    pub passed: bool,
    /// The fault's judgement (report.json → faults[0]); `None` where the run left no report
    /// or judged no fault.
    pub fault: Option<FaultOutcome>,
    /// Problems of the run.
    pub problems: Vec<String>,
    /// Position among all runs of the campaign (entry outermost, then seed): shards keep it.
    #[serde(default)]
    pub index: usize,
}

/// campaign.json: the plan, its totals per kind and every run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CampaignSummary {
    /// Runs.
    pub total_runs: usize,
    /// Runs that passed.
    pub total_passed: usize,
    /// Clock of every run.
    pub clock: ClockMode,
    /// Seeds per fault.
    pub seeds: u64,
    /// Simulated seconds per run.
    pub duration_s: f64,
    /// The scenario every run starts from.
    pub config: PathBuf,
    /// What decides the runs (shards merge only when these agree).
    pub plan: CampaignPlan,
    /// Which part, for a shard's campaign.json.
    pub shard: Option<String>,
    /// Totals per kind.
    pub kinds: BTreeMap<String, KindSummary>,
    /// Every run.
    pub runs: Vec<CampaignRun>,
}

/// Per-kind summary.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct KindSummary {
    /// Runs.
    pub runs: u64,
    /// Passed.
    pub passed: u64,
    /// Longest detection time, ms (null when nothing was detected with a time).
    pub worst_detection_ms: Option<f64>,
    /// Largest tracking error during a fault, rad.
    pub worst_error: Option<f64>,
}

impl KindSummary {
    /// A Markdown table row: name, runs, passed, worst detection, worst error.
    fn row(&self, name: &str) -> String {
        format!(
            "| {name} | {} | {} | {} | {} |\n",
            self.runs,
            self.passed,
            fmt_opt(self.worst_detection_ms, 1),
            fmt_opt(self.worst_error, 4)
        )
    }

    fn count(&mut self, r: &CampaignRun) {
        self.runs += 1;
        self.passed += r.passed as u64;
        let f = r.fault.as_ref();
        self.worst_detection_ms =
            max_opt(self.worst_detection_ms, f.and_then(|f| f.detected_after_ms));
        self.worst_error = max_opt(self.worst_error, f.and_then(|f| f.max_error_during));
    }
}

/// Errors of a campaign itself (a failing fault is a result, not an error).
#[derive(Debug, thiserror::Error)]
pub enum CampaignError {
    /// `--only` names no kind of the catalogue.
    #[error("--only {0}: no such fault kind; the catalogue has {1}")]
    UnknownKind(String, String),
    /// `--seeds` is zero.
    #[error("--seeds must be at least 1")]
    NoSeeds,
    /// File system.
    #[error("cannot write {0}: {1}")]
    Io(String, String),
    /// A run could not start (bad config: nothing was run).
    #[error("run {0}: {1}")]
    Launch(String, launcher::LaunchError),
    /// The output directory is used or unusable (nothing was run).
    #[error("--out {0}")]
    OutDir(cadence::layout::RunDirError),
    /// The scenario file cannot be read.
    #[error("--config {0}")]
    Scenario(String),
    /// `merge` was given shards of different campaigns, or not all of them.
    #[error("merge: {0}")]
    Merge(String),
}

/// `x` with `digits` decimals, or a dash.
fn fmt_opt(x: Option<f64>, digits: usize) -> String {
    x.map(|v| format!("{v:.digits$}"))
        .unwrap_or_else(|| "–".into())
}

fn max_opt(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(x), Some(y)) => Some(x.max(y)),
        (x, None) => x,
        (None, y) => y,
    }
}

/// The catalogue entries a request selects.
pub fn selection(req: &CampaignRequest) -> Result<Vec<&'static Entry>, CampaignError> {
    if let Some(k) = &req.only {
        if k != "link" && !CATALOGUE.iter().any(|e| e.kind == k) {
            let mut kinds: Vec<&str> = CATALOGUE.iter().map(|e| e.kind).collect();
            kinds.dedup();
            return Err(CampaignError::UnknownKind(
                k.clone(),
                format!(
                    "{} (and link, the faults of the link between hosts)",
                    kinds.join(", ")
                ),
            ));
        }
    }
    Ok(CATALOGUE
        .iter()
        .filter(|e| {
            req.only
                .as_ref()
                .is_none_or(|k| k == e.kind || (k == "link" && e.link.is_some()))
        })
        .filter(|e| !e.realtime_only || req.clock == ClockMode::Realtime)
        .collect())
}

/// Run the campaign; returns the runs and the path of `campaign.json`.
pub fn run(req: &CampaignRequest) -> Result<(Vec<CampaignRun>, PathBuf), CampaignError> {
    if req.seeds == 0 {
        return Err(CampaignError::NoSeeds);
    }
    let entries = selection(req)?;
    let plan = CampaignPlan {
        clock: req.clock,
        seeds: req.seeds,
        duration_s: req.duration_s,
        only: req.only.clone(),
        config_digest: crate::batch::shard::digest_file(&req.config)
            .map_err(CampaignError::Scenario)?,
    };
    // A campaign directory holds one campaign: its runs are never mixed with an older one's.
    cadence::layout::prepare_run_dir(&req.out, req.force).map_err(CampaignError::OutDir)?;
    // Entry outermost, then seed: run k of that order belongs to shard k mod N + 1.
    let mine: Vec<(usize, &Entry, u64)> = entries
        .iter()
        .flat_map(|e| (1..=req.seeds).map(move |seed| (*e, seed)))
        .enumerate()
        .filter(|(i, _)| crate::batch::shard::holds(req.shard, *i))
        .map(|(i, (e, seed))| (i, e, seed))
        .collect();
    let total = mine.len();
    let tty = std::io::stderr().is_terminal();
    let mut runs = Vec::new();
    launcher::set_quiet(true);
    for (index, e, seed) in mine {
        {
            let label = format!("{} seed {seed}", e.name);
            crate::batch::progress::bar(runs.len(), total, &label, tty);
            let dir = req.out.join(format!("{}-seed{seed}", e.name));
            let mut overrides: Vec<String> = vec![
                format!("scenario.seed={seed}"),
                // An absent peer is declared quickly; the outage itself is paced.
                "lockstep.timeout_ms=500".into(),
            ];
            overrides.extend(e.overrides.iter().map(|s| s.to_string()));
            let run_req = RunRequest {
                config: req.config.clone(),
                clock: Some(req.clock),
                duration_s: Some(req.duration_s.max(e.min_duration_s)),
                out: dir.clone(),
                bin_dir: req.bin_dir.clone(),
                overrides,
                faults: vec![e.fault.to_string()],
                force: false,
                split: Default::default(),
            };
            let outcome = match &e.link {
                Some(link) => split_run(&run_req, link),
                None => launcher::run(&run_req),
            };
            let (problems, report) = match outcome {
                Ok((o, path)) => {
                    let problems = match o {
                        launcher::RunOutcome::Completed => Vec::new(),
                        launcher::RunOutcome::Failed(p) => p,
                        launcher::RunOutcome::Interrupted => {
                            launcher::set_quiet(false);
                            return Err(CampaignError::Io(
                                path.display().to_string(),
                                "interrupted".into(),
                            ));
                        }
                    };
                    (problems, crate::reports::read(&path).ok())
                }
                Err(err) => {
                    launcher::set_quiet(false);
                    return Err(CampaignError::Launch(e.name.to_string(), err));
                }
            };
            let fault = report.and_then(|r| r.faults.into_iter().next());
            let passed =
                problems.is_empty() && fault.as_ref().is_some_and(|f| f.outcome == Outcome::Pass);
            runs.push(CampaignRun {
                kind: e.kind.to_string(),
                name: e.name.to_string(),
                seed,
                dir,
                passed,
                fault,
                problems,
                index,
            });
            if !passed {
                let r = runs
                    .last()
                    .map(|r| r.problems.join("; "))
                    .unwrap_or_default();
                if tty {
                    crate::note!();
                }
                crate::note!("cadence: FAILED {label}: {r}");
            }
        }
    }
    crate::batch::progress::bar(runs.len(), total, "done", tty);
    launcher::set_quiet(false);
    let path = write_summary(&req.out, &plan, req.shard, &req.config, &runs)?;
    Ok((runs, path))
}

/// A split run of `req` on this machine as two hosts: the plant's side (`req`, its bridge
/// listening on a free port of 127.0.0.1) and the MPC's side (`link`'s fault), two `cadence
/// run` launchers in namespaces of their own. The plant's side's report judges the faults;
/// the two launchers' guards clean what they started, and both are waited for.
fn split_run(
    req: &RunRequest,
    link: &LinkEntry,
) -> Result<(launcher::RunOutcome, PathBuf), launcher::LaunchError> {
    let io = |path: &Path, e: std::io::Error| launcher::LaunchError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    };
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .map_err(|e| io(Path::new("127.0.0.1:0"), e))?;
    std::fs::create_dir_all(&req.out).map_err(|e| io(&req.out, e))?;
    let exe = req.bin_dir.join("cadence");
    let tag = format!("c{}-{port}", std::process::id());
    let side = |dir: &str, roles: &str, sets: &[String], faults: &[String]| {
        let mut c = std::process::Command::new(&exe);
        c.arg("run")
            .arg("--config")
            .arg(&req.config)
            .args(["--clock", "realtime", "--duration"])
            .arg(req.duration_s.unwrap_or(5.0).to_string())
            .arg("--out")
            .arg(req.out.join(dir))
            .args(["--roles", roles, "--namespace"])
            .arg(format!("{tag}-{dir}"))
            .env("CADENCE_BIN_DIR", &req.bin_dir)
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null());
        // A campaign stopped or killed stops its launchers, which stop their runs.
        launcher::die_with_launcher(&mut c, libc::SIGTERM);
        for s in sets {
            c.arg("--set").arg(s);
        }
        for f in faults {
            c.arg("--fault").arg(f);
        }
        let log = req.out.join(format!("{dir}.log"));
        let file = std::fs::File::create(&log).map_err(|e| io(&log, e))?;
        c.stderr(file);
        c.spawn().map_err(|e| launcher::LaunchError::Spawn {
            role: cadence::wire::Role::Launcher,
            path: exe.display().to_string(),
            reason: e.to_string(),
        })
    };
    let mut plant_sets = req.overrides.clone();
    plant_sets.push(format!("bridge.listen=[\"tcp/127.0.0.1:{port}\"]"));
    let mut mpc_sets: Vec<String> = req
        .overrides
        .iter()
        .filter(|o| !PLANT_SIDE.contains(&o.as_str()))
        .cloned()
        .collect();
    mpc_sets.extend(MPC_SIDE.iter().map(|s| s.to_string()));
    mpc_sets.push(format!("bridge.connect=[\"tcp/127.0.0.1:{port}\"]"));
    let mpc_faults: Vec<String> = link.fault.iter().map(|f| f.to_string()).collect();
    let mut plant = side(
        "plant-side",
        "plant,fast,logger,bridge",
        &plant_sets,
        &req.faults,
    )?;
    let mut mpc = match side("mpc-side", "slow,bridge", &mpc_sets, &mpc_faults) {
        Ok(c) => c,
        Err(e) => {
            let _ = plant.kill();
            let _ = plant.wait();
            return Err(e);
        }
    };
    let a = plant.wait().map_err(|e| io(&req.out, e))?;
    let b = mpc.wait().map_err(|e| io(&req.out, e))?;
    let report = req
        .out
        .join("plant-side")
        .join(cadence::layout::REPORT_JSON);
    let mut problems: Vec<String> = crate::reports::read(&report)
        .map(|r| r.problems)
        .unwrap_or_default();
    for (name, status) in [("plant-side", a), ("mpc-side", b)] {
        if !status.success() && problems.is_empty() {
            problems.push(format!(
                "the {name} launcher {status} (its log: {})",
                req.out.join(format!("{name}.log")).display()
            ));
        }
    }
    let outcome = match problems.is_empty() {
        true => launcher::RunOutcome::Completed,
        false => launcher::RunOutcome::Failed(problems),
    };
    Ok((outcome, report))
}

/// Every run of a campaign's plan, as (index, entry name, seed), in the fixed order.
fn all_runs(plan: &CampaignPlan) -> Result<Vec<(usize, &'static str, u64)>, CampaignError> {
    let req = CampaignRequest {
        config: PathBuf::new(),
        clock: plan.clock,
        seeds: plan.seeds,
        only: plan.only.clone(),
        out: PathBuf::new(),
        bin_dir: PathBuf::new(),
        duration_s: plan.duration_s,
        force: false,
        shard: None,
    };
    Ok(selection(&req)?
        .iter()
        .flat_map(|e| (1..=plan.seeds).map(move |seed| (e.name, seed)))
        .enumerate()
        .map(|(i, (name, seed))| (i, name, seed))
        .collect())
}

/// Combine the campaign.json of every shard directory into exactly the campaign.json and
/// campaign.md one unsharded campaign writes, in `out` (new, or cleared with `force`); the
/// run directories stay with the shards. Shards of another campaign (other scenario text,
/// clock, seeds, duration or kind) and an incomplete set are refused.
pub fn merge(
    dirs: &[PathBuf],
    out: &Path,
    force: bool,
) -> Result<(Vec<CampaignRun>, PathBuf), CampaignError> {
    let bad = CampaignError::Merge;
    let mut plan: Option<(CampaignPlan, PathBuf)> = None;
    let mut runs: Vec<CampaignRun> = Vec::new();
    for d in dirs {
        let path = d.join("campaign.json");
        let text =
            std::fs::read_to_string(&path).map_err(|e| bad(format!("{}: {e}", path.display())))?;
        let v: CampaignSummary =
            serde_json::from_str(&text).map_err(|e| bad(format!("{}: {e}", path.display())))?;
        let (p, r) = (v.plan, v.runs);
        match &plan {
            None => {
                plan = Some((p, v.config));
            }
            Some((q, _)) if *q != p => {
                return Err(bad(format!(
                    "{} is a part of another campaign (scenario text, clock, seeds, duration or kind differ)",
                    d.display()
                )))
            }
            Some(_) => {}
        }
        runs.extend(r);
    }
    let Some((plan, config)) = plan else {
        return Err(bad("no directories given".into()));
    };
    runs.sort_by_key(|r| r.index);
    runs.dedup_by_key(|r| r.index);
    let expected = all_runs(&plan)?;
    let matches = runs.len() == expected.len()
        && runs
            .iter()
            .zip(&expected)
            .all(|(r, (i, name, seed))| r.index == *i && r.name == *name && r.seed == *seed);
    if !matches {
        return Err(bad(format!(
            "the shards hold {} of the campaign's {} runs",
            runs.len(),
            expected.len()
        )));
    }
    crate::batch::shard::prepare_merge_out(out, force).map_err(bad)?;
    let path = write_summary(out, &plan, None, &config, &runs)?;
    Ok((runs, path))
}

/// Per-kind summary of a campaign's runs.
pub fn summarise(runs: &[CampaignRun]) -> BTreeMap<String, KindSummary> {
    let mut kinds: BTreeMap<String, KindSummary> = BTreeMap::new();
    for r in runs {
        kinds.entry(r.kind.clone()).or_default().count(r);
    }
    kinds
}

/// The judged stretches of a run's safe stop: the slowest standstill against its allowed time,
/// and the largest hold deviation; a dash where none was long enough to judge.
fn safe_stop_cell(fault: Option<&FaultOutcome>) -> String {
    let stops = fault.map_or(&Value::Null, |f| &f.details["safe_stop"]);
    let judged: Vec<&Value> = stops
        .as_array()
        .into_iter()
        .flatten()
        .filter(|s| s["judged"] == true)
        .collect();
    if judged.is_empty() {
        return "–".into();
    }
    let worst = |key: &str| {
        judged
            .iter()
            .filter_map(|s| s[key].as_f64())
            .reduce(f64::max)
    };
    format!(
        "{} / {}, {}",
        fmt_opt(worst("standstill_after_s").map(|x| x * 1e3), 0),
        fmt_opt(worst("allowed_s").map(|x| x * 1e3), 0),
        fmt_opt(worst("hold_deviation").map(|x| x * 1e3), 1)
    )
}

fn write_summary(
    out: &Path,
    plan: &CampaignPlan,
    shard: Option<Shard>,
    config: &Path,
    runs: &[CampaignRun],
) -> Result<PathBuf, CampaignError> {
    let io =
        |p: &Path, e: std::io::Error| CampaignError::Io(p.display().to_string(), e.to_string());
    let kinds = summarise(runs);
    let passed = runs.iter().filter(|r| r.passed).count();
    let summary = CampaignSummary {
        total_runs: runs.len(),
        total_passed: passed,
        clock: plan.clock,
        seeds: plan.seeds,
        duration_s: plan.duration_s,
        config: config.to_path_buf(),
        plan: plan.clone(),
        shard: shard.map(|s| s.to_string()),
        kinds: kinds.clone(),
        runs: runs.to_vec(),
    };
    let path = out.join("campaign.json");
    cadence::layout::write_file(
        &path,
        serde_json::to_string_pretty(&summary)
            .unwrap_or_default()
            .as_bytes(),
    )
    .map_err(|e| io(&path, e))?;
    let mut md = format!(
        "# Fault campaign{}\n\n{} runs, {} passed; clock {}, {} seed(s), {} s each, from {}.\n\n| kind | runs | passed | worst detection (ms) | worst error (rad) |\n|---|---|---|---|---|\n",
        shard.map(|s| format!(", shard {s}")).unwrap_or_default(),
        runs.len(),
        passed,
        plan.clock.name(),
        plan.seeds,
        plan.duration_s,
        config.display()
    );
    for (k, s) in &kinds {
        md.push_str(&s.row(k));
    }
    // Per entry too: a kind mixes targets whose contracts differ (a dead slow loop is noticed
    // within a plan horizon, a dead fast loop within the watchdog time).
    let mut by_entry: Vec<(String, KindSummary)> = Vec::new();
    for r in runs {
        let pos = match by_entry.iter().position(|(n, _)| *n == r.name) {
            Some(p) => p,
            None => {
                by_entry.push((r.name.clone(), KindSummary::default()));
                by_entry.len() - 1
            }
        };
        by_entry[pos].1.count(r);
    }
    md.push_str("\n| fault | runs | passed | worst detection (ms) | worst error (rad) |\n|---|---|---|---|---|\n");
    for (name, s) in &by_entry {
        md.push_str(&s.row(name));
    }
    md.push_str("\n| run | seed | at (s) | detected after (ms) | recovered after (ms) | max error during / before (rad) | violations | safe stop: standstill / allowed (ms), hold (mrad) | outcome |\n|---|---|---|---|---|---|---|---|---|\n");
    for r in runs {
        let f = r.fault.as_ref();
        md.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} / {} | {} | {} | {} |\n",
            r.name,
            r.seed,
            fmt_opt(f.map(|f| f.at_s), 3),
            fmt_opt(f.and_then(|f| f.detected_after_ms), 1),
            fmt_opt(f.and_then(|f| f.recovered_after_ms), 1),
            fmt_opt(f.and_then(|f| f.max_error_during), 4),
            fmt_opt(f.and_then(|f| f.max_error_before), 4),
            f.map(|f| f.violations_during.to_string())
                .unwrap_or_else(|| "null".into()),
            safe_stop_cell(f),
            if r.passed {
                "pass".to_string()
            } else {
                format!(
                    "**fail**: {}",
                    f.map(|f| f.why.as_str()).unwrap_or("run failed")
                )
            }
        ));
    }
    let md_path = out.join("campaign.md");
    cadence::layout::write_file(&md_path, md.as_bytes()).map_err(|e| io(&md_path, e))?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_catalogue_fault_is_a_valid_plan_on_the_default_scenario() {
        let config = PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../config/default.toml"
        ));
        for e in CATALOGUE {
            let mut overrides: Vec<String> = e.overrides.iter().map(|s| s.to_string()).collect();
            overrides.push("scenario.seed=2".into());
            if e.link.is_some() {
                overrides.push("bridge.listen=[\"tcp/127.0.0.1:7447\"]".into());
            }
            let mut s = cadence::config::Scenario::load_with(&config, &overrides)
                .unwrap_or_else(|err| panic!("{}: {err}", e.name));
            s.scenario.duration_s = e.min_duration_s.max(3.0);
            s.add_faults(&[e.fault.to_string()])
                .unwrap_or_else(|err| panic!("{}: {err}", e.name));
            let t = s.faults[0].at_s.unwrap();
            assert!((0.8..=1.6).contains(&t), "{}: {t}", e.name);
        }
        let kinds: std::collections::BTreeSet<&str> = CATALOGUE.iter().map(|e| e.kind).collect();
        assert_eq!(kinds.len(), cadence::config::FaultKind::ALL.len());
    }

    #[test]
    fn only_selects_a_kind_and_rejects_unknown_ones() {
        let mut req = CampaignRequest {
            config: "config/default.toml".into(),
            clock: ClockMode::Lockstep,
            seeds: 1,
            only: Some("corrupt".into()),
            out: "/tmp".into(),
            bin_dir: ".".into(),
            duration_s: 3.0,
            force: false,
            shard: None,
        };
        assert_eq!(selection(&req).unwrap().len(), 5);
        req.only = Some("delay".into());
        assert_eq!(
            selection(&req).unwrap().len(),
            1,
            "fast delay is realtime only"
        );
        req.clock = ClockMode::Realtime;
        assert_eq!(selection(&req).unwrap().len(), 2);
        req.only = Some("link".into());
        let link: Vec<&str> = selection(&req).unwrap().iter().map(|e| e.name).collect();
        assert_eq!(
            link,
            [
                "link-pause-remote-bridge",
                "link-kill-remote-bridge",
                "link-cut"
            ]
        );
        req.only = Some("explode".into());
        assert!(selection(&req).unwrap_err().to_string().contains("explode"));
    }
}
