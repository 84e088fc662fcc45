//! Sweeps as a user runs them: a grid × seeds of lockstep runs, three shards merged into
//! exactly the whole sweep, an interrupted sweep resumed, a bad value refused before any run.
//! Every run's processes and shared memory are cleaned up by PID and run id, also when a test
//! fails.

mod common;

use cadence_processes::batch::sweep::is_timing;
use common::*;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const GRID: &str = "fast.ism.boundary_layer=[0,0,0];[0.02,0.035,0.085]";

/// `cadence sweep` of the tests' grid (2 points × 3 seeds, 0.4 s runs) into `out`.
fn sweep_command(out: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(LAUNCHER);
    c.args(["sweep", "--config"])
        .arg(repo().join("config/default.toml"))
        .args([
            "--param",
            GRID,
            "--seeds",
            "3",
            "--duration",
            "0.4",
            "--out",
        ])
        .arg(out)
        .args(extra);
    c
}

fn sweep(out: &Path, extra: &[&str]) -> Output {
    sweep_command(out, extra)
        .output()
        .expect("cadence sweep runs")
}

fn summary(dir: &Path) -> Value {
    let text = std::fs::read_to_string(dir.join("sweep.json")).expect("sweep.json written");
    serde_json::from_str(&text).expect("sweep.json is JSON")
}

/// Guards for every run directory of a sweep directory (their drop stops what is left).
fn guards(dir: &Path) -> Vec<RunGuard> {
    std::fs::read_dir(dir.join("runs"))
        .map(|d| {
            d.filter_map(Result::ok)
                .map(|e| RunGuard::new(&e.path()))
                .collect()
        })
        .unwrap_or_default()
}

/// The runs of a summary without their timing figures (those depend on the machine).
fn deterministic(s: &Value) -> Vec<Value> {
    s["runs"]
        .as_array()
        .expect("runs")
        .iter()
        .map(|r| {
            let mut r = r.clone();
            if let Some(f) = r["figures"].as_object_mut() {
                f.retain(|k, _| !is_timing(k));
            }
            r
        })
        .collect()
}

#[test]
fn three_shards_merged_equal_the_whole_sweep_figure_for_figure() {
    let _l = shared();
    let base = out_dir("sweep-shards");
    let whole = base.join("whole");
    let out = sweep(&whole, &[]);
    let _g = guards(&whole);
    succeeded(&out);
    let mut shard_dirs: Vec<PathBuf> = Vec::new();
    let mut _shard_guards = Vec::new();
    for i in 1..=3 {
        let d = base.join(format!("shard{i}"));
        let out = sweep(&d, &["--shard", &format!("{i}/3")]);
        _shard_guards.push(guards(&d));
        assert!(
            out.status.success(),
            "shard {i}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(
            summary(&d)["runs"].as_array().unwrap().len(),
            2,
            "shard {i} holds 2 of 6"
        );
        shard_dirs.push(d);
    }
    let merged = base.join("merged");
    let out = Command::new(LAUNCHER)
        .arg("sweep-merge")
        .args(&shard_dirs)
        .arg("--out")
        .arg(&merged)
        .output()
        .expect("merge runs");
    succeeded(&out);
    let (m, w) = (summary(&merged), summary(&whole));
    assert_eq!(
        m["plan"], w["plan"],
        "the merged plan is the whole's (no shard)"
    );
    let (mr, wr) = (deterministic(&m), deterministic(&w));
    assert_eq!(mr.len(), 6);
    // Lockstep runs are reproduced bit for bit: every figure but the machine's timing agrees.
    for (a, b) in mr.iter().zip(&wr) {
        for (k, v) in a["figures"].as_object().unwrap() {
            assert_eq!(
                Some(v),
                b["figures"].get(k),
                "run {} figure {k}: merged {v}, whole {}",
                a["index"],
                b["figures"][k]
            );
        }
    }
    assert_eq!(mr, wr);
    for (pm, pw) in m["points"]
        .as_array()
        .unwrap()
        .iter()
        .zip(w["points"].as_array().unwrap())
    {
        assert_eq!(pm["params"], pw["params"]);
        assert_eq!(pm["runs"], 3);
        for (name, stats) in pw["figures"].as_object().unwrap() {
            if !is_timing(name) {
                assert_eq!(&pm["figures"][name], stats, "{name}");
            }
        }
    }
    // The boundary layer shows in the statistics: joint 2's mean RMS error drops.
    let rms = |p: usize| {
        w["points"][p]["figures"]["rms_error[1]"]["mean"]
            .as_f64()
            .unwrap()
    };
    assert!(
        rms(1) < rms(0),
        "sign law {} vs boundary layer {}",
        rms(0),
        rms(1)
    );
    let csv = std::fs::read_to_string(merged.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 7, "a header and one row per run");
    let html = std::fs::read_to_string(merged.join("sweep.html")).unwrap();
    assert!(html.contains("<svg") && !html.contains("<script"));
    // A missing shard is refused.
    let out = Command::new(LAUNCHER)
        .arg("sweep-merge")
        .args(&shard_dirs[..2])
        .arg("--out")
        .arg(base.join("partial"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("4 of the sweep's 6 runs"));
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn an_interrupted_sweep_resumes_where_it_stopped() {
    let _l = shared();
    let dir = out_dir("sweep-resume");
    let mut child = sweep_command(&dir, &["--jobs", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("sweep starts");
    // Interrupt once the first run has finished.
    let t0 = Instant::now();
    let first = dir.join("runs/run00000-point000-seed1/report.json");
    while !first.exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "no first run after 60 s"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    // SAFETY: a signal to our own child.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) };
    let (status, err) = wait_child(&mut child, Duration::from_secs(60));
    let _g = guards(&dir);
    assert_eq!(status.code(), Some(130), "{err}");
    assert!(
        err.contains("run the same command again to resume"),
        "{err}"
    );
    assert!(!dir.join("sweep.json").exists());
    let kept: Vec<PathBuf> = std::fs::read_dir(dir.join("runs"))
        .unwrap()
        .filter_map(Result::ok)
        .map(|e| e.path().join("report.json"))
        .filter(|p| p.exists())
        .collect();
    assert!(
        !kept.is_empty() && kept.len() < 6,
        "{} runs done",
        kept.len()
    );
    let stamps: Vec<_> = kept
        .iter()
        .map(|p| std::fs::metadata(p).unwrap().modified().unwrap())
        .collect();
    // The same command again: only the rest runs.
    let out = sweep(&dir, &["--jobs", "1"]);
    let _g2 = guards(&dir);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains(&format!("{} of 6 runs done", kept.len())),
        "{err}"
    );
    for (p, t) in kept.iter().zip(&stamps) {
        assert_eq!(
            std::fs::metadata(p).unwrap().modified().unwrap(),
            *t,
            "{} ran again",
            p.display()
        );
    }
    assert_eq!(summary(&dir)["runs"].as_array().unwrap().len(), 6);
    for g in &_g2 {
        assert_all_gone(g);
    }
    // Another plan in the same directory is refused, and nothing runs.
    let out = sweep(&dir, &["--shard", "1/2"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("holds another sweep"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn compare_over_seeds_reports_each_seed_and_their_statistics() {
    let _l = shared();
    let dir = out_dir("compare-seeds");
    let out = Command::new(LAUNCHER)
        .arg("compare")
        .arg("--config-dir")
        .arg(repo().join("config"))
        .args(["--seeds", "2", "--set", "scenario.duration_s=1", "--out"])
        .arg(&dir)
        .output()
        .expect("compare runs");
    let _g: Vec<RunGuard> = ["seed1", "seed2"]
        .iter()
        .flat_map(|s| ["mpc_ism", "mpc_only"].map(|k| RunGuard::new(&dir.join(s).join(k))))
        .collect();
    succeeded(&out);
    let c: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("compare.json")).unwrap()).unwrap();
    let per_seed = c["per_seed"].as_array().expect("per_seed");
    assert_eq!(per_seed.len(), 2);
    assert_eq!(
        c["mpc_ism"], per_seed[0]["mpc_ism"],
        "the top level is seed 1's"
    );
    assert_eq!(c["summary"]["seeds"], 2);
    for key in ["mpc_ism", "mpc_only"] {
        let s = &c["summary"][key]["rms_error"];
        for j in 0..3 {
            let x: Vec<f64> = per_seed
                .iter()
                .map(|p| p[key]["rms_error"][j].as_f64().unwrap())
                .collect();
            assert_eq!(s["mean"][j].as_f64().unwrap(), (x[0] + x[1]) / 2.0);
            assert_eq!(s["max"][j].as_f64().unwrap(), x[0].max(x[1]));
            assert_eq!(s["min"][j].as_f64().unwrap(), x[0].min(x[1]));
            assert!(x[0] != x[1], "two seeds are two plants");
        }
        assert!(c["summary"][key]["violations"]["v"]["max"].is_array());
    }
    let md = std::fs::read_to_string(dir.join("compare.md")).unwrap();
    assert!(md.contains("Over seeds 1..2"), "{md}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Fails the test with the command's stderr unless it succeeded.
fn succeeded(out: &Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `v` without the machine's timing figures (solve and step times), anywhere in it.
fn without_timing(v: &Value) -> Value {
    match v {
        Value::Object(m) => Value::Object(
            m.iter()
                .filter(|(k, _)| !k.ends_with("_us"))
                .map(|(k, x)| (k.clone(), without_timing(x)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.iter().map(without_timing).collect()),
        x => x.clone(),
    }
}

fn json_at(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).expect("JSON")
}

fn compare_command(out: &Path, extra: &[&str]) -> Output {
    Command::new(LAUNCHER)
        .arg("compare")
        .arg("--config-dir")
        .arg(repo().join("config"))
        .args(["--seeds", "2", "--set", "scenario.duration_s=0.6", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .expect("compare runs")
}

fn compare_guards(dir: &Path) -> Vec<RunGuard> {
    ["seed1", "seed2"]
        .iter()
        .flat_map(|s| ["mpc_ism", "mpc_only"].map(|k| RunGuard::new(&dir.join(s).join(k))))
        .collect()
}

#[test]
fn three_compare_shards_merged_equal_the_whole_comparison() {
    let _l = shared();
    let base = out_dir("compare-shards");
    let whole = base.join("whole");
    let out = compare_command(&whole, &[]);
    let _g = compare_guards(&whole);
    succeeded(&out);
    let mut shards = Vec::new();
    let mut guards = Vec::new();
    for i in 1..=3 {
        let d = base.join(format!("shard{i}"));
        let out = compare_command(&d, &["--shard", &format!("{i}/3")]);
        guards.extend(compare_guards(&d));
        succeeded(&out);
        assert!(!d.join("compare.json").exists(), "a part is not the whole");
        let part = json_at(&d.join("compare-part.json"));
        // 2 seeds × 2 strategies = 4 runs: shard 1 holds runs 0 and 3, the others one each.
        let held: Vec<u64> = part["runs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["index"].as_u64().unwrap())
            .collect();
        assert_eq!(held, [vec![0, 3], vec![1], vec![2]][i - 1]);
        shards.push(d);
    }
    let merge = |dirs: &[PathBuf], out: &Path| {
        Command::new(LAUNCHER)
            .arg("compare-merge")
            .args(dirs)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap()
    };
    let merged = base.join("merged");
    let out = merge(&shards, &merged);
    succeeded(&out);
    let (a, b) = (
        json_at(&whole.join("compare.json")),
        json_at(&merged.join("compare.json")),
    );
    assert!(a["summary"]["mpc_ism"]["rms_error"]["mean"].is_array());
    assert_eq!(without_timing(&a), without_timing(&b));
    // an incomplete set is refused, naming what is missing
    let out = merge(&shards[..2], &base.join("m2"));
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("3 of the comparison's 4 runs"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn three_campaign_shards_merged_equal_the_whole_campaign() {
    let _l = shared();
    let base = out_dir("campaign-shards");
    let campaign = |out: &Path, extra: &[&str]| -> Output {
        let mut c = Command::new(LAUNCHER);
        c.args(["fault-campaign", "--config"])
            .arg(repo().join("config/default.toml"))
            .args([
                "--only",
                "freeze",
                "--seeds",
                "3",
                "--duration",
                "2.5",
                "--out",
            ])
            .arg(out)
            .args(extra);
        c.output().expect("fault-campaign runs")
    };
    let guards = |dir: &Path| -> Vec<RunGuard> {
        (1..=3)
            .map(|s| RunGuard::new(&dir.join(format!("freeze-seed{s}"))))
            .collect()
    };
    let whole = base.join("whole");
    let out = campaign(&whole, &[]);
    let _g = guards(&whole);
    succeeded(&out);
    let mut shards = Vec::new();
    let mut held = Vec::new();
    for i in 1..=3 {
        let d = base.join(format!("shard{i}"));
        let out = campaign(&d, &["--shard", &format!("{i}/3")]);
        held.extend(guards(&d));
        succeeded(&out);
        let part = json_at(&d.join("campaign.json"));
        assert_eq!(part["shard"], format!("{i}/3"));
        assert_eq!(
            part["runs"][0]["seed"], i as u64,
            "run k is in shard k mod 3 + 1"
        );
        shards.push(d);
    }
    let merged = base.join("merged");
    let out = Command::new(LAUNCHER)
        .arg("fault-campaign-merge")
        .args(&shards)
        .arg("--out")
        .arg(&merged)
        .output()
        .unwrap();
    succeeded(&out);
    let (mut a, mut b) = (
        json_at(&whole.join("campaign.json")),
        json_at(&merged.join("campaign.json")),
    );
    // The run directories stay with the shards, and the scenario's path is the first shard's.
    for v in [&mut a, &mut b] {
        for r in v["runs"].as_array_mut().unwrap() {
            r.as_object_mut().unwrap().remove("dir");
        }
    }
    assert_eq!(a["total_runs"], 3);
    assert_eq!(a, b);
    let (ma, mb) = (
        std::fs::read_to_string(whole.join("campaign.md")).unwrap(),
        std::fs::read_to_string(merged.join("campaign.md")).unwrap(),
    );
    assert_eq!(ma, mb);
    // a shard of another campaign is refused
    let other = base.join("other");
    let out = Command::new(LAUNCHER)
        .args(["fault-campaign", "--config"])
        .arg(repo().join("config/default.toml"))
        .args([
            "--only",
            "freeze",
            "--seeds",
            "3",
            "--duration",
            "2.0",
            "--shard",
            "1/3",
            "--out",
        ])
        .arg(&other)
        .output()
        .unwrap();
    held.extend(guards(&other));
    succeeded(&out);
    let out = Command::new(LAUNCHER)
        .arg("fault-campaign-merge")
        .arg(&other)
        .args(&shards[1..])
        .arg("--out")
        .arg(base.join("m2"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("another campaign"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    drop(held);
    let _ = std::fs::remove_dir_all(&base);
}

/// A script of the repository, with the test binaries.
fn script(name: &str) -> Command {
    let mut c = Command::new(repo().join("scripts").join(name));
    c.env(
        "CADENCE_BIN_DIR",
        Path::new(LAUNCHER).parent().expect("bin dir"),
    );
    c
}

#[test]
fn the_new_scripts_explain_themselves_and_refuse_unknown_arguments() {
    for (name, args) in [
        ("chatter", vec![]),
        ("robustness-maps", vec![]),
        ("compare", vec!["merge"]),
        ("fault-campaign", vec!["merge"]),
    ] {
        let help = script(name).args(&args).arg("--help").output().unwrap();
        assert!(help.status.success(), "{name} {args:?} --help");
        let text = String::from_utf8_lossy(&help.stdout);
        assert!(text.starts_with("usage:"), "{name}: {text}");
        let bad = script(name).args(&args).arg("--bogus").output().unwrap();
        assert_eq!(bad.status.code(), Some(2), "{name} {args:?} --bogus");
        assert!(String::from_utf8_lossy(&bad.stderr).contains("--bogus"));
    }
    let bad = script("chatter").args(["--seed", "x"]).output().unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--seed 'x'"));
}

#[test]
fn chatter_measures_the_sign_law_s_switching_at_the_mpc_s_sampling_instants() {
    let _l = shared();
    let dir = out_dir("chatter");
    let out = script("chatter").arg("--out").arg(&dir).output().unwrap();
    let _g = [
        RunGuard::new(&dir.join("sign")),
        RunGuard::new(&dir.join("boundary_layer")),
    ];
    succeeded(&out);
    let c = json_at(&dir.join("chatter.json"));
    let law = |name: &str, j: usize, key: &str| c["laws"][name][j][key].as_f64().unwrap();
    for j in 0..3 {
        // every plan of the 5 s run (ticks 0, 20, ..., 5000) was sampled from a recorded state
        assert_eq!(c["laws"]["sign"][j]["samples"], 251);
        for name in ["sign", "boundary_layer"] {
            assert!(law(name, j, "seen_by_mpc_rms") > law(name, j, "slow_part_rms"));
        }
        // the sign law switches at full amplitude; the layer does not
        assert!(
            law("sign", j, "chatter_rms") > 3.0 * law("boundary_layer", j, "chatter_rms"),
            "joint {j}"
        );
        assert!(law("sign", j, "e_rms") > 2.0 * law("boundary_layer", j, "e_rms"));
    }
    // e_RMS is the report's, from the same recording
    let report = json_at(&dir.join("sign/report.json"));
    let r = report["tracking"]["rms_error"][1].as_f64().unwrap();
    assert!(
        (law("sign", 1, "e_rms") - r).abs() <= 1e-9 * r.max(1e-12),
        "{r}"
    );
    let svg = std::fs::read_to_string(dir.join("chatter.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.matches("<circle").count() >= 10);
    // Without the disturbance the sign law still switches; the layer leaves no chatter.
    let calm = out_dir("chatter-calm");
    let out = script("chatter")
        .args(["--set", "robot.disturbance.eta_amplitude=[0,0,0]", "--out"])
        .arg(&calm)
        .output()
        .unwrap();
    let _h = [
        RunGuard::new(&calm.join("sign")),
        RunGuard::new(&calm.join("boundary_layer")),
    ];
    succeeded(&out);
    let c = json_at(&calm.join("chatter.json"));
    for j in 0..3 {
        let law = |name: &str| c["laws"][name][j]["chatter_rms"].as_f64().unwrap();
        assert!(law("sign") > 0.005, "joint {j}: {}", law("sign"));
        assert!(
            law("boundary_layer") < 1e-3,
            "joint {j}: {}",
            law("boundary_layer")
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&calm);
}

#[test]
fn robustness_maps_draw_every_map_from_their_sweeps() {
    let _l = shared();
    let dir = out_dir("robustness");
    // One seed, 1 s runs, one at a time: the maps' plumbing, not their figures (35 runs).
    let out = script("robustness-maps")
        .args(["--seeds", "1", "--duration", "1", "--jobs", "1", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    let _g: Vec<RunGuard> = [
        "disturbance-mpc-ism",
        "disturbance-mpc-only",
        "uncertainty-mpc-ism",
        "uncertainty-mpc-only",
        "boundary-layer",
    ]
    .iter()
    .flat_map(|s| guards(&dir.join(s)))
    .collect();
    succeeded(&out);
    for (map, rows) in [
        ("disturbance", 9),
        ("uncertainty", 5),
        ("boundary-layer", 7),
        ("boundary-layer-effort", 7),
    ] {
        let md = std::fs::read_to_string(dir.join(format!("{map}.md"))).unwrap();
        assert_eq!(md.lines().count(), 2 + rows, "{map}: {md}");
        let svg = std::fs::read_to_string(dir.join(format!("{map}.svg"))).unwrap();
        assert_eq!(svg.matches("joint ").count(), 3, "{map}: a panel per joint");
    }
    // the disturbance sweep's largest amplitude is 3·U_max, per joint
    let s = summary(&dir.join("disturbance-mpc-ism"));
    assert_eq!(
        s["points"][8]["params"]["robot.disturbance.eta_amplitude"],
        "[60,105,255]"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
