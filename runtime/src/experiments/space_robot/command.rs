//! `cadence space-robot-plan`: seed 001's rigid maneuver for case 1 or 2 (the redundancy
//! resolved by global optimisation, the boundary-value problem by shooting with continuation),
//! with its figures: `maneuver-caseN.json` (the trajectory and the rigid inverse dynamics'
//! forces and torques Q0 of eq. 38, every 10 ms), `fig3-caseN.svg`
//! (a time-lapse picture of the configuration, the paper's Fig. 3) and a summary on stdout.
//! With `--controller`, also the perturbation controller along it (eq. 45–56, period twice the
//! plan's step) and the flexible robot flown in-process under Q0 alone and under the
//! controller: the paper's Fig. 4 quantities, peak and RMS, and their ratios.
//! `cadence space-robot` ([`run_both`]): the same maneuver flown as separate processes (the
//! host's launcher), uncontrolled and controlled.

use super::report::{Deviations, Seed001, KEY};
use crate::config::{ClockMode, Scenario};
use crate::control::flight::{fly, Flight, PeakRms};
use crate::control::perturbation::ZeroOrder;
use crate::control::redundancy::{
    initial_configuration, plan, rigid_forces, DockingPath, Maneuver, ManeuverSettings,
};
use crate::control::tvlqr::{schedule, Weights};
use crate::experiments::command::{parsed, CommandEntry, CommandError, Host, HostRun};
use crate::figure::{Line, Plot};
use crate::model::space_robot::{SpaceRobot, SpaceRobotParams};
use crate::tasks::Setup;
use clap::{CommandFactory, Parser};
use serde_json::json;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// `cadence space-robot-plan`.
pub const PLAN: CommandEntry = CommandEntry {
    name: "space-robot-plan",
    args: PlanArgs::command,
    run: plan_command,
};

/// `cadence space-robot`.
pub const FLY: CommandEntry = CommandEntry {
    name: "space-robot",
    args: FlyArgs::command,
    run: fly_command,
};

/// Seed 001's rigid maneuver for case 1 or 2: the redundancy resolved by global optimisation
/// (shooting with continuation); writes maneuver-caseN.json and fig3-caseN.svg into --out and
/// prints the summary as JSON.
#[derive(Parser, Debug)]
#[command(name = "space-robot-plan")]
pub struct PlanArgs {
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
}

/// Seed 001's experiment: the docking maneuver flown as separate processes under the
/// feedforward alone and under the TV-LQR, the paper's Fig. 4 quantities side by side; writes
/// space-robot.json, space-robot.md and both run directories into --out.
#[derive(Parser, Debug)]
#[command(name = "space-robot")]
pub struct FlyArgs {
    /// 1 or 2.
    #[arg(long, default_value_t = 1)]
    case: usize,
    /// lockstep (default) or realtime.
    #[arg(long, value_parser = clock_of)]
    clock: Option<ClockMode>,
    /// Output directory (default: runs/space-robot-<time>). A used one is refused.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Clear a used --out directory first instead of refusing it.
    #[arg(long)]
    force: bool,
    /// Directory with space-robot-case1.toml and space-robot-case2.toml.
    #[arg(long, default_value = "config")]
    config_dir: PathBuf,
}

fn clock_of(s: &str) -> Result<ClockMode, String> {
    ClockMode::from_name(s).ok_or_else(|| format!("'{s}': realtime or lockstep"))
}

fn plan_command(m: &clap::ArgMatches, _host: &dyn Host) -> Result<String, CommandError> {
    let a: PlanArgs = parsed(m)?;
    run(a.case, &a.out, a.step, a.controller).map_err(CommandError::Usage)
}

fn fly_command(m: &clap::ArgMatches, host: &dyn Host) -> Result<String, CommandError> {
    let a: FlyArgs = parsed(m)?;
    if !(1..=2).contains(&a.case) {
        return Err(CommandError::Usage(format!(
            "--case {}: the paper has cases 1 and 2",
            a.case
        )));
    }
    let out = a.out.unwrap_or_else(|| {
        let secs = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0);
        PathBuf::from("runs").join(format!("space-robot-{secs}-{}", std::process::id()))
    });
    crate::layout::prepare_run_dir(&out, a.force)
        .map_err(|e| CommandError::Usage(format!("--out {e}")))?;
    let clock = a.clock.unwrap_or(ClockMode::Lockstep);
    run_both(host, a.case, clock, &a.config_dir, &out).map_err(CommandError::Failed)
}

/// The bodies' joints of a rigid configuration: platform centre, shoulder, elbow, wrist, tip.
fn joints(p: &SpaceRobotParams, q: &[f64; 5]) -> [(f64, f64); 5] {
    let [l1, l2] = p.arm_length;
    let c = (q[0], q[1]);
    let s = (q[0], q[1] + p.l0);
    let e = (s.0 + l1 * q[2].cos(), s.1 + l1 * q[2].sin());
    let w = (e.0 + l2 * q[3].cos(), e.1 + l2 * q[3].sin());
    let t = (w.0 + p.l3 * q[4].cos(), w.1 + p.l3 * q[4].sin());
    [c, s, e, w, t]
}

/// The time-lapse picture: the configuration every 0.5 s, light to dark, the tip's path dashed.
pub fn time_lapse_svg(p: &SpaceRobotParams, m: &Maneuver, case: usize) -> String {
    let frames: Vec<usize> = (0..=10)
        .map(|k| ((k as f64 * 0.5 / 5.0) * (m.t.len() - 1) as f64).round() as usize)
        .collect();
    let all: Vec<[(f64, f64); 5]> = frames.iter().map(|&k| joints(p, &m.q[k])).collect();
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for j in all.iter().flatten() {
        x0 = x0.min(j.0 - 1.0);
        x1 = x1.max(j.0 + 1.0);
        y0 = y0.min(j.1 - 1.0);
        y1 = y1.max(j.1 + 1.0);
    }
    let scale = 560.0 / (x1 - x0).max(y1 - y0);
    let px = |x: f64| 20.0 + (x - x0) * scale;
    let py = |y: f64| 40.0 + (y1 - y) * scale;
    let (w, h) = (px(x1) + 20.0, py(y0) + 20.0);
    let mut s = String::new();
    let _ = write!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w:.0}\" height=\"{h:.0}\" viewBox=\"0 0 {w:.0} {h:.0}\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"20\" y=\"16\" font-family=\"sans-serif\" font-size=\"13\">Case {case}: the rigid maneuver every 0.5 s</text>\n\
         <text x=\"20\" y=\"32\" font-family=\"sans-serif\" font-size=\"11\">light t = 0, dark t = 5 s; tip path dashed; platform a 2 m square; 1 m = {scale:.1} px</text>\n"
    );
    let path: Vec<String> = (0..=100)
        .map(|k| {
            let (r, _, _) = DockingPath.sample(5.0 * k as f64 / 100.0);
            format!("{:.1},{:.1}", px(r[0]), py(r[1]))
        })
        .collect();
    let _ = writeln!(
        s,
        "<polyline points=\"{}\" fill=\"none\" stroke=\"#c33\" stroke-dasharray=\"6 4\"/>",
        path.join(" ")
    );
    for (f, j) in all.iter().enumerate() {
        let shade = 200 - (f as i32 * 18);
        let colour = format!("rgb({shade},{shade},{})", (shade + 40).min(255));
        let half = 1.0;
        let _ = writeln!(
            s,
            "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"none\" stroke=\"{colour}\"/>",
            px(j[0].0 - half),
            py(j[0].1 + half),
            2.0 * half * scale,
            2.0 * half * scale
        );
        let pts: Vec<String> = j
            .iter()
            .map(|(x, y)| format!("{:.1},{:.1}", px(*x), py(*y)))
            .collect();
        let _ = writeln!(
            s,
            "<polyline points=\"{}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"2\"/>",
            pts.join(" ")
        );
    }
    s.push_str("</svg>\n");
    s
}

/// Plans `case`, writes its files into `out`, returns the summary JSON.
pub fn run(case: usize, out: &Path, step_s: f64, controller: bool) -> Result<String, String> {
    let q0 = initial_configuration(case)
        .ok_or_else(|| format!("--case {case}: the paper has cases 1 and 2"))?;
    if !(step_s.is_finite() && step_s > 0.0 && step_s <= 0.01) {
        return Err(format!("--step {step_s}: must be in (0, 0.01] s"));
    }
    let p = SpaceRobotParams::default();
    let start = std::time::Instant::now();
    let m = plan(
        &p,
        q0,
        &ManeuverSettings {
            step_s,
            ..ManeuverSettings::default()
        },
    )
    .map_err(|e| e.to_string())?;
    let wall = start.elapsed().as_secs_f64();
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let every = ((0.01 / step_s).round() as usize).max(1);
    let forces = rigid_forces(&p, &m);
    let trajectory: Vec<_> = (0..m.t.len())
        .step_by(every)
        .map(|k| json!({"t": m.t[k], "q": m.q[k], "qd": m.qd[k], "qdd": m.qdd[k], "Q0": forces[k]}))
        .collect();
    let peak: Vec<f64> = (0..5)
        .map(|i| forces.iter().fold(0.0f64, |a, f| a.max(f[i].abs())))
        .collect();
    let file = |name: String, text: String| -> Result<(), String> {
        let path = out.join(name);
        crate::layout::write_file(&path, text.as_bytes())
            .map_err(|e| format!("{}: {e}", path.display()))
    };
    file(
        format!("maneuver-case{case}.json"),
        json!({"case": case, "coordinates": ["x0", "y0", "theta1", "theta2", "theta3"],
               "inputs": ["F_x0 (N)", "F_y0 (N)", "tau1 (N m)", "tau2 (N m)", "tau3 (N m)"],
               "samples": trajectory})
        .to_string(),
    )?;
    file(format!("fig3-case{case}.svg"), time_lapse_svg(&p, &m, case))?;
    let perturbation = if controller {
        Some(controlled_flight(&p, &m, &forces)?)
    } else {
        None
    };
    let summary = json!({
        "case": case,
        "initial_configuration": q0,
        "initial_velocity": m.initial_velocity,
        "final_configuration": m.q.last(),
        "boundary_residual": m.boundary_residual,
        "path_error_max_m": m.path_error,
        "cost": m.cost,
        "feedforward_peak": {"F_x0": peak[0], "F_y0": peak[1], "tau1": peak[2], "tau2": peak[3], "tau3": peak[4]},
        "continuation_steps": m.continuation_steps,
        "newton_iterations": m.newton_iterations,
        "step_s": step_s,
        "wall_time_s": wall,
        "files": [format!("maneuver-case{case}.json"), format!("fig3-case{case}.svg")],
        "perturbation_control": perturbation,
    });
    serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())
}

fn flight_json(f: &Flight) -> serde_json::Value {
    json!({"tip_path_error": {"rms": f.tip_path.rms, "max": f.tip_path.peak},
           "perturbations": f.perturbations, "peak_input": f.peak_input, "diverged": f.diverged})
}

/// The perturbation controller along the maneuver (the paper's weights, its open-loop part,
/// an actuator per mode on each arm) and the two flights.
fn controlled_flight(
    p: &SpaceRobotParams,
    m: &Maneuver,
    forces: &[[f64; 5]],
) -> Result<serde_json::Value, String> {
    let robot = SpaceRobot::new(*p);
    let zero = ZeroOrder {
        maneuver: m,
        forces,
    };
    let w = Weights::default();
    let start = std::time::Instant::now();
    let s = schedule(&robot, &zero, &w).map_err(|e| format!("the TV-LQR schedule: {e}"))?;
    let schedule_s = start.elapsed().as_secs_f64();
    let open = fly(&robot, &zero, None, s.period_s);
    let closed = fly(&robot, &zero, Some(&s), s.period_s);
    let ratio = |a: PeakRms, b: PeakRms| json!({"peak": a.peak / b.peak, "rms": a.rms / b.rms});
    let (o, c) = (&open.perturbations, &closed.perturbations);
    Ok(json!({
        "period_s": s.period_s,
        "stations_per_arm": robot.params().stations,
        "weights": {"Q_displacement": w.displacement, "Q_rate": w.rate, "R": w.input, "H_f": 0.0,
                    "open_loop": w.open_loop},
        "schedule_wall_time_s": schedule_s,
        "uncontrolled": flight_json(&open),
        "controlled": flight_json(&closed),
        "uncontrolled_over_controlled": {
            "tip_path_error": ratio(open.tip_path, closed.tip_path),
            "translation": ratio(o.translation, c.translation),
            "rotation_0_1": ratio(o.rotation_0_1, c.rotation_0_1),
            "rotation_2_3": ratio(o.rotation_2_3, c.rotation_2_3),
            "tip_elastic_arm1": ratio(o.tip_elastic_arm1, c.tip_elastic_arm1),
            "tip_elastic_arm2": ratio(o.tip_elastic_arm2, c.tip_elastic_arm2),
        },
    }))
}

/// `cadence space-robot`: seed 001's experiment — the docking maneuver of `case` flown as
/// separate processes under the feedforward Q0 alone ("uncontrolled") and under Q0 + u_o +
/// TV-LQR ("controlled"), the paper's Fig. 4 quantities side by side. Writes
/// `space-robot.json`, `space-robot.md` and the two run directories into `out`; returns the
/// table.
pub fn run_both(
    host: &dyn Host,
    case: usize,
    clock: ClockMode,
    config_dir: &Path,
    out: &Path,
) -> Result<String, String> {
    let off = vec![
        "fast.tvlqr.feedback=false".to_string(),
        "fast.tvlqr.open_loop=false".to_string(),
    ];
    let mut runs = serde_json::Map::new();
    let mut flown = Vec::new();
    for (key, overrides) in [("controlled", Vec::new()), ("uncontrolled", off)] {
        let r = host.run(&HostRun {
            config: config_dir.join(format!("space-robot-case{case}.toml")),
            clock,
            overrides,
            out: out.join(key),
        })?;
        let s: Seed001 = r
            .sections
            .get(KEY)
            .cloned()
            .filter(|v| !v.is_null())
            .ok_or_else(|| format!("{key}: report.json has no {KEY} section"))
            .and_then(|v| serde_json::from_value(v).map_err(|e| format!("{key}: {KEY}: {e}")))?;
        let plant = r
            .plant
            .ok_or_else(|| format!("{key}: report.json has no plant section"))?;
        runs.insert(
            key.into(),
            json!({"tip_path_error": s.tip_path_error, "perturbations": s.perturbations,
                   "watchdog_engagements": plant.watchdog_engagements,
                   "saturations": plant.saturations,
                   "complete": r.complete, "wall_s": r.wall_s}),
        );
        flown.push((key, r.dir.clone(), r.states));
    }
    let (c, u) = (&runs["controlled"], &runs["uncontrolled"]);
    let f = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    let mut ratios = serde_json::Map::new();
    for k in QUANTITIES.iter().map(|(k, _)| *k) {
        let (a, b) = (&u["perturbations"][k], &c["perturbations"][k]);
        ratios.insert(
            k.into(),
            json!({"peak": f(&a["peak"]) / f(&b["peak"]), "rms": f(&a["rms"]) / f(&b["rms"])}),
        );
    }
    ratios.insert(
        "tip_path_error".into(),
        json!({"peak": f(&u["tip_path_error"]["max"]) / f(&c["tip_path_error"]["max"]),
               "rms": f(&u["tip_path_error"]["rms"]) / f(&c["tip_path_error"]["rms"])}),
    );
    let figures = fig4(host, case, out, &flown)?;
    let v = json!({"case": case, "clock": clock.name(), "controlled": c, "uncontrolled": u,
                   "uncontrolled_over_controlled": ratios, "figures": figures});
    let md = markdown(&v);
    for (name, text) in [
        (
            "space-robot.json",
            serde_json::to_string_pretty(&v).unwrap_or_default(),
        ),
        ("space-robot.md", md.clone()),
    ] {
        let path = out.join(name);
        crate::layout::write_file(&path, text.as_bytes())
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    Ok(md)
}

/// The Fig. 4 quantities: report key and what it is.
const QUANTITIES: [(&str, &str); 5] = [
    ("translation", "platform translation (m)"),
    ("rotation_0_1", "θ1 (rad)"),
    ("rotation_2_3", "θ2, θ3 (rad)"),
    ("tip_elastic_arm1", "arm 1 tip elastic displacement (m)"),
    ("tip_elastic_arm2", "arm 2 tip elastic displacement (m)"),
];

fn markdown(v: &serde_json::Value) -> String {
    let mut o = String::new();
    let g = |x: &serde_json::Value| {
        x.as_f64()
            .map(|x| format!("{x:.3e}"))
            .unwrap_or_else(|| "–".into())
    };
    let r = |x: &serde_json::Value| {
        x.as_f64()
            .map(|x| format!("{x:.0}"))
            .unwrap_or_else(|| "–".into())
    };
    let _ = writeln!(
        o,
        "# Seed 001: the docking maneuver, case {}, uncontrolled and controlled\n",
        v["case"]
    );
    let _ = writeln!(o, "Clock: {}. Uncontrolled: the feedforward Q0 alone; controlled: Q0 + u_o + TV-LQR (docs/seed-001.md). Peak (RMS) over the 5 s.\n", v["clock"].as_str().unwrap_or("?"));
    let _ = writeln!(
        o,
        "| | uncontrolled | controlled | ratio of peaks (of RMS) |\n|---|---|---|---|"
    );
    let (u, c, q) = (
        &v["uncontrolled"],
        &v["controlled"],
        &v["uncontrolled_over_controlled"],
    );
    for (k, name) in QUANTITIES {
        let (a, b) = (&u["perturbations"][k], &c["perturbations"][k]);
        let _ = writeln!(
            o,
            "| {name} | {} ({}) | {} ({}) | {} ({}) |",
            g(&a["peak"]),
            g(&a["rms"]),
            g(&b["peak"]),
            g(&b["rms"]),
            r(&q[k]["peak"]),
            r(&q[k]["rms"])
        );
    }
    let (a, b) = (&u["tip_path_error"], &c["tip_path_error"]);
    let _ = writeln!(
        o,
        "| payload tip off the docking path (m) | {} ({}) | {} ({}) | {} ({}) |",
        g(&a["max"]),
        g(&a["rms"]),
        g(&b["max"]),
        g(&b["rms"]),
        r(&q["tip_path_error"]["peak"]),
        r(&q["tip_path_error"]["rms"])
    );
    let _ = writeln!(o, "\nWatchdog engagements (a late fast loop: the plant's safe stop): {} uncontrolled, {} controlled.", u["watchdog_engagements"], c["watchdog_engagements"]);
    o
}

/// The paper's Fig. 4 a–d from the two runs' recordings, controlled over uncontrolled:
/// `fig4a-caseN.svg` … `fig4d-caseN.svg` in `out`; returns their names.
fn fig4(
    host: &dyn Host,
    case: usize,
    out: &Path,
    flown: &[(&str, PathBuf, Vec<crate::samples::StateSample>)],
) -> Result<Vec<String>, String> {
    let mut series = Vec::new();
    for (key, dir, states) in flown {
        let cfg = dir.join(crate::layout::CONFIG_FILE);
        let s = Scenario::load(&cfg).map_err(|e| format!("{}: {e}", cfg.display()))?;
        let catalog = crate::tasks::Catalog::new([&super::PLUGINS]);
        let setup = Setup::new(&s, &catalog).map_err(|e| format!("{}: {e}", cfg.display()))?;
        let view: Deviations = super::report::deviations(&setup)
            .ok_or_else(|| format!("{}: not a space-robot scenario", cfg.display()))?;
        series.push((*key, view.series(states)));
    }
    // (file tag, title, unit, its curves: deviation column and name)
    type Panel<'a> = (&'a str, &'a str, &'a str, &'a [(usize, &'a str)]);
    let panels: [Panel; 4] = [
        (
            "a",
            "Fig. 4a: perturbation in the platform's translation",
            "m",
            &[(0, "|Δ(x0, y0)|")],
        ),
        (
            "b",
            "Fig. 4b: perturbation in θ1 (θ0 ≡ 0)",
            "rad",
            &[(1, "Δθ1")],
        ),
        (
            "c",
            "Fig. 4c: perturbations in θ2 and θ3",
            "rad",
            &[(2, "Δθ2"), (3, "Δθ3")],
        ),
        (
            "d",
            "Fig. 4d: tip elastic displacements of arms 1 and 2",
            "m",
            &[(4, "arm 1"), (5, "arm 2")],
        ),
    ];
    let mut names = Vec::new();
    for (tag, title, unit, cols) in panels {
        let mut lines = Vec::new();
        for (key, s) in &series {
            for (i, what) in cols.iter() {
                lines.push(Line::new(
                    format!("{what}, {key}"),
                    s.iter().map(|(t, d)| (*t, d[*i])).collect(),
                ));
            }
        }
        let plot = Plot {
            title: format!("{title} (case {case})"),
            x_label: "t (s)".into(),
            y_label: unit.into(),
            lines,
            svg_legend: true,
            ..Plot::default()
        };
        let svg = host.svg(&plot, 720, 360)?;
        let name = format!("fig4{tag}-case{case}.svg");
        let path = out.join(&name);
        crate::layout::write_file(&path, svg.as_bytes())
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        names.push(name);
    }
    Ok(names)
}
