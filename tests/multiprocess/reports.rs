//! Reports: a realtime run's complete report, the reports rebuilt from the recording alone, `report.html` in a headless browser, and the comparison script.

use crate::common::*;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn check_percentiles(v: &Value, what: &str) {
    for k in ["p50", "p90", "p99", "p999", "max"] {
        assert!(v[k].as_f64().is_some(), "{what}.{k} missing in {v}");
    }
    let (p50, p99, max) = (
        v["p50"].as_f64().unwrap(),
        v["p99"].as_f64().unwrap(),
        v["max"].as_f64().unwrap(),
    );
    assert!(
        p50 <= p99 && p99 <= max,
        "{what}: percentiles out of order {v}"
    );
}

#[test]
fn a_short_realtime_run_writes_a_complete_report() {
    let _lock = shared();
    let (r, guard) = run_scenario("realtime", "double-integrator", "realtime", Some("2"));
    let dir = guard.dir.clone();
    for k in [
        "schema",
        "scenario",
        "clock",
        "duration_s",
        "machine",
        "loops",
        "ipc",
        "tracking",
    ] {
        assert!(!r[k].is_null(), "report lacks {k}");
    }
    assert_eq!(r["clock"], "realtime");
    assert_eq!(r["duration_s"], 2.0);
    for k in [
        "kernel",
        "cpus",
        "sched_fifo",
        "mlockall",
        "cpu_dma_latency",
    ] {
        assert!(!r["machine"][k].is_null(), "machine lacks {k}");
    }
    for role in ["plant", "fast", "slow", "logger"] {
        let l = &r["loops"][role];
        for k in [
            "period_us",
            "core",
            "policy",
            "cycles",
            "deadline_misses",
            "overruns",
        ] {
            assert!(l.get(k).is_some(), "loops.{role} lacks {k}");
        }
        for h in [
            "wakeup_latency_us",
            "compute_us",
            "response_us",
            "input_age_us",
        ] {
            check_percentiles(&l[h], &format!("loops.{role}.{h}"));
            let file = dir
                .join("hgrm")
                .join(format!("{role}_{}.hgrm", h.trim_end_matches("_us")));
            let text = std::fs::read_to_string(&file)
                .unwrap_or_else(|_| panic!("{} missing", file.display()));
            assert!(
                text.contains("Value") && text.contains("#[Mean"),
                "{} is not an hgrm file",
                file.display()
            );
        }
    }
    // Time-resolved jitter: one interval log per loop and metric, tagged, 100 ms intervals.
    for role in ["plant", "fast", "slow", "logger"] {
        for m in ["wakeup_latency", "response"] {
            let file = dir.join("hgrm").join(format!("{role}_{m}.hlog"));
            let text = std::fs::read_to_string(&file)
                .unwrap_or_else(|_| panic!("{} missing", file.display()));
            let intervals = text
                .lines()
                .filter(|l| l.contains(&format!("Tag={role}.{m}")))
                .count();
            assert!(
                (18..=24).contains(&intervals),
                "{}: {intervals} intervals\n{text}",
                file.display()
            );
        }
    }
    // Every release of the plant was either run or skipped after an overrun, never lost.
    let plant = &r["loops"]["plant"];
    let cycles = plant["cycles"].as_u64().unwrap();
    let skipped = plant["skipped_releases"].as_u64().unwrap();
    // (An overrun of one of the last cycles may count releases past the end as skipped.)
    assert!((2001..2001 + 50).contains(&(cycles + skipped)), "{plant}");
    assert_eq!(
        r["plant"]["ticks"], 2000,
        "the plant integrates to the end of the run"
    );
    let slow = &r["loops"]["slow"];
    let slow_total = slow["cycles"].as_u64().unwrap() + slow["skipped_releases"].as_u64().unwrap();
    assert!((101..101 + 5).contains(&slow_total), "{slow}");
    check_percentiles(&r["ipc"]["sense_to_actuate_us"], "ipc.sense_to_actuate_us");
    assert_eq!(r["tracking"]["rms_error"].as_array().unwrap().len(), 3);
    assert!(dir.join("config.toml").exists());
    assert_all_gone(&guard);
}

#[test]
fn the_reports_rebuild_from_the_recording_alone_with_identical_tables() {
    let _lock = shared();
    let (r, guard) = run_scenario("rebuild", "default", "lockstep", Some("2"));
    let dir = guard.dir.clone();
    for f in [
        "log.mcap",
        "report.json",
        "report.md",
        "report.html",
        "run.json",
    ] {
        assert!(dir.join(f).exists(), "{f} written");
    }
    // Only the recording goes to the new directory; everything else comes out of it.
    let again = out_dir("rebuilt");
    let out = run(&[
        "report",
        dir.to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let md = |d: &Path| std::fs::read_to_string(d.join("report.md")).unwrap();
    assert_eq!(md(&dir), md(&again), "report.md rebuilt identically");
    let rebuilt = report(&again);
    for key in [
        "loops",
        "tracking",
        "constraints",
        "mpc",
        "plant",
        "fast",
        "slow",
        "logger",
        "machine",
    ] {
        assert_eq!(r[key], rebuilt[key], "{key}");
    }
    for h in [
        "plant_wakeup_latency.hgrm",
        "fast_response.hgrm",
        "slow_mpc_solve.hgrm",
    ] {
        assert_eq!(
            std::fs::read(dir.join("hgrm").join(h)).unwrap(),
            std::fs::read(again.join("hgrm").join(h)).unwrap(),
            "{h}"
        );
    }
    // A directory without a recording is refused, naming it.
    let empty = out_dir("rebuild-empty");
    std::fs::create_dir_all(&empty).unwrap();
    let out = run(&["report", empty.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no recording"));
}

fn browser() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .flat_map(|b| std::env::split_paths(&path).map(move |d| d.join(b)))
        .find(|p| p.is_file())
}

/// Run the browser with `args` on `page`, killed after 120 s; returns (stdout, stderr).
fn headless(browser: &Path, profile: &Path, args: &[String], page: &Path) -> (String, String) {
    let mut child = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--disable-background-networking",
            "--enable-logging=stderr",
            "--v=0",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(args)
        .arg(format!("file://{}", page.display()))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("browser starts");
    let (mut so, mut se) = (child.stdout.take().unwrap(), child.stderr.take().unwrap());
    let t_out = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut so, &mut s);
        s
    });
    let t_err = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut se, &mut s);
        s
    });
    let t0 = Instant::now();
    loop {
        if child.try_wait().expect("try_wait").is_some() {
            break;
        }
        if t0.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("browser still running after 120 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    (
        t_out.join().unwrap_or_default(),
        t_err.join().unwrap_or_default(),
    )
}

#[test]
fn the_html_report_renders_every_plot_in_a_headless_browser() {
    let _lock = shared();
    let (r, guard) = run_scenario("html", "default", "realtime", Some("2"));
    assert_eq!(r["complete"], true);
    let dir = guard.dir.clone();
    let page = dir.join("report.html");
    let html = std::fs::read_to_string(&page).expect("report.html written");
    // Self-contained: nothing is fetched from anywhere.
    for needle in ["src=\"http", "href=\"http", "@import", "<link"] {
        assert!(!html.contains(needle), "report.html references {needle}");
    }
    let figures = html.matches("<figure class=\"plot\"").count();
    // q/q_ref and v/u_MPC/u_ISM per joint, error, σ per joint, plan compute, four latency plots.
    assert_eq!(figures, 3 + 1 + 3 + 3 + 1 + 4, "{figures} plots");
    // Readable: the reference dashed beneath q, legends in HTML off the data, latency on a log
    // axis with the deadline drawn, text at 14 px and more.
    assert_eq!(html.matches("<div class=\"legend\">").count(), figures);
    assert!(
        html.matches("stroke-dasharray").count() >= 3 + 4,
        "dashed references and deadlines"
    );
    assert!(html.contains("deadline 1000 µs") && html.contains("µs (log)"));
    let smallest = html
        .split("font-size=\"")
        .skip(1)
        .filter_map(|r| r.split('"').next()?.parse::<f64>().ok())
        .fold(f64::INFINITY, f64::min);
    assert!(smallest >= 13.0, "text at {smallest} px");
    let Some(b) = browser() else {
        assert!(
            std::env::var_os("CADENCE_REQUIRE_BROWSER").is_none(),
            "CADENCE_REQUIRE_BROWSER is set but no chromium is on PATH"
        );
        eprintln!("SKIPPED the browser check: no chromium on PATH (install the Debian package `chromium`)");
        return;
    };
    let profile = dir.join("browser-profile");
    let (dom, log) = headless(&b, &profile, &["--dump-dom".into()], &page);
    let attr = |name: &str| -> Option<usize> {
        let key = format!("{name}=\"");
        let start = dom.find(&key)? + key.len();
        dom[start..].split('"').next()?.parse().ok()
    };
    assert_eq!(
        attr("data-plots"),
        Some(figures),
        "{}",
        &dom[..dom.len().min(500)]
    );
    // Every series of every plot drawn with visible extent (the page's own check, in the
    // browser's layout).
    assert_eq!(
        attr("data-plots-ok"),
        Some(figures),
        "plots with a series not drawn or squashed; browser log:\n{log}"
    );
    for bad in ["plot without data", "Uncaught", "plots rendered:"] {
        assert!(!log.contains(bad), "browser console: {bad}\n{log}");
    }
    let png = dir.join("report.png");
    headless(
        &b,
        &profile,
        &[
            format!("--screenshot={}", png.display()),
            "--window-size=1000,5000".into(),
            "--hide-scrollbars".into(),
        ],
        &page,
    );
    let shot = std::fs::read(&png).expect("screenshot written");
    assert_eq!(&shot[..8], b"\x89PNG\r\n\x1a\n", "a PNG");
    // A blank page of this size compresses to a few kB; plots and tables make it far larger.
    assert!(shot.len() > 60_000, "screenshot of {} bytes", shot.len());
}

#[test]
fn compare_runs_both_strategies_and_writes_the_tables() {
    let _lock = shared();
    let dir = out_dir("compare");
    let _guards = (
        RunGuard::new(&dir.join("mpc_ism")),
        RunGuard::new(&dir.join("mpc_only")),
    );
    let out = run(&[
        "compare",
        "--clock",
        "lockstep",
        "--config-dir",
        repo().join("config").to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let c: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("compare.json")).unwrap()).unwrap();
    for key in ["mpc_ism", "mpc_only"] {
        for k in ["rms_error", "control_effort"] {
            assert_eq!(
                c[key][k].as_array().map(|a| a.len()),
                Some(3),
                "{key}.{k}: {}",
                c[key]
            );
        }
        for k in ["q", "qd", "v"] {
            assert_eq!(
                c[key]["violations"][k].as_array().map(|a| a.len()),
                Some(3),
                "{key}.violations.{k}"
            );
        }
        for t in ["mpc_solve_us", "ism_step_us"] {
            for s in ["mean", "min", "max", "std", "p99"] {
                assert!(c[key][t][s].is_number(), "{key}.{t}.{s}: {}", c[key][t]);
            }
        }
    }
    assert_eq!(c["paper"]["mpc_ism"]["rms_error"][2], 0.0152);
    for j in 0..3 {
        assert!(
            c["rms_ratio"][j].as_f64().unwrap() >= 10.0,
            "{}",
            c["rms_ratio"]
        );
    }
    let md = std::fs::read_to_string(dir.join("compare.md")).unwrap();
    assert!(
        md.contains("MPC/ISM (paper)") && md.contains("MPC solve"),
        "{md}"
    );
}
