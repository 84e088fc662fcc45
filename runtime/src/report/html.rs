//! `report.html`: one self-contained page (inline SVG, inline CSS, no network) with the machine
//! conditions, the tables, and the plots: tracking, error, v / u_MPC / u_ISM, σ, plan compute
//! time, and latency percentile plots per loop on HdrHistogram's 1/(1−p) axis.
//!
//! A small inline script checks, in the browser, that every plot holds a drawn line and writes
//! the result to `body[data-plots-ok]` (and `console.error` for a plot without one), so a
//! headless browser can tell a rendered page from a broken one.

use super::document::Report;
use super::plots::{drawn_series, legend_html, render, Line, Mark, Plot, Stroke};
use crate::config::Scenario;
use crate::recording::RunSeries;
use crate::section::ExperimentSection;
use std::fmt::Write as _;
use std::path::Path;

const WIDTH: u32 = 900;
const HEIGHT: u32 = 340;
/// Height of the small per-joint plots (σ).
const SMALL_HEIGHT: u32 = 240;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A number as the page shows it (four decimals, scientific beyond 1e4 and below 1e-3).
fn num(x: f64) -> String {
    match x.is_finite() {
        false => "–".into(),
        true if x.abs() >= 1e4 || (x != 0.0 && x.abs() < 1e-3) => format!("{x:.3e}"),
        true => format!("{x:.4}"),
    }
}

fn opt(x: Option<f64>) -> String {
    x.map(num).unwrap_or_else(|| "–".into())
}

fn joints(v: &[f64]) -> String {
    match v.is_empty() {
        true => "–".into(),
        false => v.iter().map(|x| num(*x)).collect::<Vec<_>>().join(" / "),
    }
}

fn table(out: &mut String, head: &[&str], rows: &[Vec<String>]) {
    out.push_str("<table><tr>");
    for h in head {
        let _ = write!(out, "<th>{}</th>", esc(h));
    }
    out.push_str("</tr>");
    for r in rows {
        out.push_str("<tr>");
        for c in r {
            let _ = write!(out, "<td>{c}</td>");
        }
        out.push_str("</tr>");
    }
    out.push_str("</table>\n");
}

/// A percentile distribution read back from an `.hgrm` file: (1/(1−p), value µs), the last
/// point (p = 1, the maximum) placed at the total count, as HdrHistogram's plotter does.
pub fn read_hgrm(text: &str) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut last_count = 0.0;
    for line in text.lines() {
        let cols: Vec<f64> = line
            .split_whitespace()
            .map_while(|c| c.parse::<f64>().ok())
            .collect();
        match cols.as_slice() {
            [value, _p, count, inv] => {
                out.push((*inv, *value));
                last_count = *count;
            }
            [value, p, count] if *p >= 1.0 => {
                out.push((count.max(last_count).max(1.0), *value));
            }
            _ => {}
        }
    }
    out
}

struct Figures {
    html: String,
    count: usize,
}

impl Figures {
    fn add(&mut self, id: &str, plot: &Plot, caption: &str) {
        self.add_sized(id, plot, caption, HEIGHT)
    }

    /// A figure: the SVG, its legend in HTML under it (off the data), the caption; the
    /// number of series it must show drawn goes to `data-series` for the browser check.
    fn add_sized(&mut self, id: &str, plot: &Plot, caption: &str, height: u32) {
        match render(plot, WIDTH, height) {
            Ok(svg) => {
                self.count += 1;
                let _ = writeln!(
                    self.html,
                    "<figure class=\"plot\" id=\"{id}\" data-series=\"{}\">{svg}{}<figcaption>{}</figcaption></figure>",
                    drawn_series(plot),
                    legend_html(plot),
                    esc(caption)
                );
            }
            Err(e) => {
                let _ = writeln!(
                    self.html,
                    "<p class=\"missing\">{}: {}</p>",
                    esc(&plot.title),
                    esc(&e)
                );
            }
        }
    }
}

/// The envelope of a chattering signal: its minimum and maximum over windows of `window_s`
/// (the slow loop's period), as two light lines.
fn envelope(label: &str, points: &[(f64, f64)], window_s: f64) -> [Line; 2] {
    let (mut lo, mut hi) = (Vec::new(), Vec::new());
    let mut i = 0;
    while i < points.len() {
        let t0 = points[i].0;
        let mut j = i;
        let (mut a, mut b) = (f64::INFINITY, f64::NEG_INFINITY);
        while j < points.len() && points[j].0 < t0 + window_s {
            a = a.min(points[j].1);
            b = b.max(points[j].1);
            j += 1;
        }
        let t = 0.5 * (t0 + points[j - 1].0);
        lo.push((t, a));
        hi.push((t, b));
        i = j;
    }
    [
        Line::new(format!("{label} max over {:.0} ms", window_s * 1e3), hi).drawn(Stroke::Light),
        Line::new(format!("{label} min"), lo).drawn(Stroke::Light),
    ]
}

fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Line {
    Line::new(label, points)
}

fn plot(title: &str, y: &str, lines: Vec<Line>) -> Plot {
    Plot {
        title: title.into(),
        x_label: "simulated time (s)".into(),
        y_label: y.into(),
        lines,
        ..Plot::default()
    }
}

/// The page for the report `r` of the run in `dir`, with its recording `series` and the
/// experiments' sections.
pub fn page(
    r: &Report,
    info: &super::RunInfo<'_>,
    series: &RunSeries,
    dir: &Path,
    sections: &[ExperimentSection],
) -> String {
    let s = info.scenario;
    let mut body = String::new();
    let _ = write!(
        body,
        "<h1>Run report: {}</h1>\n<p>{}</p>\n",
        esc(&r.scenario),
        esc(&r.description)
    );
    conditions(&mut body, r);
    loops(&mut body, r);
    tracking(&mut body, r);
    faults(&mut body, r);
    let mut figs = Figures {
        html: String::new(),
        count: 0,
    };
    tracking_figures(&mut figs, info, series);
    for f in sections.iter().flat_map(|x| &x.figures) {
        figs.add_sized(&f.id, &f.plot, &f.caption, f.height.unwrap_or(HEIGHT));
    }
    let replaced = |id: &str| {
        sections
            .iter()
            .flat_map(|x| x.replaces)
            .any(|prefix| id.starts_with(prefix))
    };
    if !replaced("inputs") {
        input_figures(&mut figs, s, series);
    }
    sigma_figures(&mut figs, s, series);
    plan_compute_figure(&mut figs, series);
    latency_figures(&mut figs, r, dir);
    body.push_str("<h2>Plots</h2>\n");
    body.push_str(&figs.html);

    format!(
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>Cadence: {title}</title>\n<style>{CSS}</style></head>\n<body data-plots=\"{n}\">\n{body}<script>{SCRIPT}</script>\n</body></html>\n",
        title = esc(&r.scenario),
        n = figs.count,
    )
}

/// Per joint, the measured position against the reference, and the tracking errors together.
fn tracking_figures(figs: &mut Figures, info: &super::RunInfo<'_>, series: &RunSeries) {
    let dof = info.scenario.robot.dof;
    let reference = info.reference;
    let st = &series.states;
    for i in 0..dof {
        let q: Vec<(f64, f64)> = st
            .iter()
            .filter_map(|x| Some((x.t, *x.q.get(i)?)))
            .collect();
        let q_ref: Vec<(f64, f64)> = st.iter().map(|x| (x.t, reference(i, x.t))).collect();
        figs.add(
            &format!("tracking-{}", i + 1),
            &plot(
                &format!("Joint {}: q and q_ref", i + 1),
                "rad",
                vec![
                    line("q_ref", q_ref).drawn(Stroke::Dashed),
                    line("q (measured)", q),
                ],
            ),
            "Measured position (solid) against the reference trajectory (dashed, beneath).",
        );
    }
    let errors = (0..dof)
        .map(|i| {
            line(
                format!("joint {}", i + 1),
                st.iter()
                    .filter_map(|x| Some((x.t, x.q.get(i)? - reference(i, x.t))))
                    .collect(),
            )
        })
        .collect();
    figs.add(
        "tracking-error",
        &plot("Tracking error q − q_ref", "rad", errors),
        "Per joint, against the reference.",
    );
}

/// Per joint, the commanded acceleration's envelope, the MPC's part and its equivalent.
fn input_figures(figs: &mut Figures, s: &Scenario, series: &RunSeries) {
    let dof = s.robot.dof;
    let tl = &series.telemetry;
    let slow_period_s = s.slow.timing.period_ns() as f64 * 1e-9;
    for i in 0..dof {
        let v: Vec<(f64, f64)> = tl
            .iter()
            .filter_map(|x| Some((x.t, *x.v.get(i)?)))
            .collect();
        let u_mpc: Vec<(f64, f64)> = tl
            .iter()
            .filter_map(|x| {
                let u_ism = x.signal("u_ism").and_then(|s| s.get(i)).unwrap_or(&0.0);
                Some((x.t, x.v.get(i)? - u_ism))
            })
            .collect();
        let v_eq: Vec<(f64, f64)> = tl
            .iter()
            .filter_map(|x| Some((x.t, *x.v_eq.get(i)?)))
            .collect();
        let [hi, lo] = envelope("v", &v, slow_period_s);
        let mut lines = vec![hi, lo, line("u_MPC", u_mpc)];
        if !v_eq.is_empty() {
            lines.push(line("u_MPC + ũ_eq", v_eq));
        }
        figs.add(
            &format!("inputs-{}", i + 1),
            &plot(
                &format!("Joint {}: v = u_MPC + u_ISM, its envelope and its equivalent", i + 1),
                "rad/s²",
                lines,
            ),
            "The commanded acceleration switches every cycle (the sign law): its envelope per slow period (light), the MPC's part u_MPC, and u_MPC + ũ_eq, the switching term replaced by its filtered equivalent control.",
        );
    }
}

/// Per joint, the sliding variable σ.
fn sigma_figures(figs: &mut Figures, s: &Scenario, series: &RunSeries) {
    let dof = s.robot.dof;
    let tl = &series.telemetry;
    // σ where the law publishes it and the sliding mode is on (off, it is 0: no plot).
    let ism = s.fast.ism.as_ref().is_some_and(|m| m.enabled);
    if ism && tl.iter().any(|x| x.signal("sigma").is_some()) {
        for i in 0..dof {
            let sigma: Vec<(f64, f64)> = tl
                .iter()
                .filter_map(|x| Some((x.t, *x.signal("sigma")?.get(i)?)))
                .collect();
            figs.add_sized(
                &format!("sigma-{}", i + 1),
                &plot(
                    &format!("Joint {}: sliding variable σ{}", i + 1, i + 1),
                    "rad/s",
                    vec![line(format!("σ{}", i + 1), sigma)],
                ),
                "The integral sliding surface of the joint.",
                SMALL_HEIGHT,
            );
        }
    }
}

/// The slow loop's compute time per plan.
fn plan_compute_figure(figs: &mut Figures, series: &RunSeries) {
    let solve: Vec<(f64, f64)> = series
        .plans
        .iter()
        .filter(|p| p.solve_us > 0.0)
        .map(|p| (p.t, p.solve_us))
        .collect();
    figs.add(
        "plan-compute",
        &plot(
            "Slow loop: plan compute time (MPC solve)",
            "µs",
            vec![line("compute per plan", solve)],
        ),
        "Wall-clock time of each plan, all joints.",
    );
}

/// Per loop, the HdrHistogram percentile distributions and the loop's deadline.
fn latency_figures(figs: &mut Figures, r: &Report, dir: &Path) {
    for loop_name in ["plant", "fast", "slow", "logger"] {
        let deadline_us = r.loops.get(loop_name).map(|l| l.deadline_us as f64);
        let mut lines = Vec::new();
        for metric in ["wakeup_latency", "compute", "response"] {
            let path = crate::layout::hgrm_file(dir, loop_name, metric);
            if let Ok(text) = std::fs::read_to_string(&path) {
                let pts = read_hgrm(&text);
                if !pts.is_empty() {
                    lines.push(line(metric.replace('_', "-"), pts));
                }
            }
        }
        if lines.is_empty() {
            continue;
        }
        figs.add(
            &format!("latency-{loop_name}"),
            &Plot {
                title: format!("{loop_name} loop: latency by percentile"),
                x_label: "1/(1−p): 10 = p90, 100 = p99, 1000 = p99.9".into(),
                y_label: "µs (log)".into(),
                lines,
                marks: deadline_us
                    .map(|d| {
                        vec![Mark {
                            label: format!("deadline {d:.0} µs"),
                            y: d,
                        }]
                    })
                    .unwrap_or_default(),
                log_x: true,
                log_y: true,
                svg_legend: false,
            },
            "HdrHistogram percentile distribution (the .hgrm files).",
        );
    }
}

/// Machine conditions first: they say how far the timing figures can be trusted.
fn conditions(body: &mut String, r: &Report) {
    body.push_str("<h2>Machine and run</h2>\n");
    let m = &r.machine;
    let mut rows = vec![
        vec!["clock".into(), r.clock.name().into()],
        vec!["duration (s)".into(), num(r.duration_s)],
        vec!["run id".into(), esc(&r.run_id)],
        vec!["complete".into(), r.complete.to_string()],
        vec!["kernel".into(), esc(&m.kernel)],
        vec!["CPUs".into(), m.cpus.to_string()],
    ];
    for (key, g) in [
        ("sched_fifo", &m.sched_fifo),
        ("mlockall", &m.mlockall),
        ("cpu_dma_latency", &m.cpu_dma_latency),
        ("pinning", &m.pinning),
    ] {
        let st = g.status();
        let class = match st {
            "refused" => " class=\"refused\"",
            _ => "",
        };
        rows.push(vec![key.into(), format!("<span{class}>{}</span>", esc(st))]);
    }
    if !r.problems.is_empty() {
        let p: Vec<String> = r.problems.iter().map(|p| esc(p)).collect();
        rows.push(vec!["problems".into(), p.join(" / ")]);
    }
    table(body, &["condition", "value"], &rows);
}

fn loops(body: &mut String, r: &Report) {
    body.push_str("<h2>Loops (µs)</h2>\n");
    let p = |x: &super::Spread| {
        format!(
            "{} / {} / {} / {}",
            num(x.p50),
            num(x.p99),
            num(x.p999),
            num(x.max)
        )
    };
    let rows: Vec<Vec<String>> = r
        .loops
        .iter()
        .map(|(name, l)| {
            vec![
                esc(name),
                l.period_us.to_string(),
                esc(&l.policy),
                l.cycles.to_string(),
                l.deadline_misses.to_string(),
                l.overruns.to_string(),
                p(&l.wakeup_latency_us),
                p(&l.response_us),
            ]
        })
        .collect();
    table(
        body,
        &[
            "loop",
            "period",
            "policy",
            "cycles",
            "misses",
            "overruns",
            "wake-up p50 / p99 / p99.9 / max",
            "response p50 / p99 / p99.9 / max",
        ],
        &rows,
    );
}

fn tracking(body: &mut String, r: &Report) {
    let Some(t) = &r.tracking else {
        return;
    };
    body.push_str("<h2>Tracking (per joint)</h2>\n");
    table(
        body,
        &[
            "RMS error",
            "max abs error",
            "final error",
            "E_c = RMS(v)",
            "E_c,eq = RMS(v_eq)",
        ],
        &[vec![
            joints(&t.rms_error),
            joints(&t.max_abs_error),
            joints(&t.final_error),
            joints(&t.control_effort),
            joints(&t.control_effort_eq),
        ]],
    );
}

fn faults(body: &mut String, r: &Report) {
    if r.faults.is_empty() {
        return;
    }
    body.push_str("<h2>Faults</h2>\n");
    let rows: Vec<Vec<String>> = r
        .faults
        .iter()
        .map(|f| {
            vec![
                f.kind.name().into(),
                esc(&f.target),
                num(f.at_s),
                opt(f.detected_after_ms),
                f.fallback.as_deref().map(esc).unwrap_or_else(|| "–".into()),
                opt(f.recovered_after_ms),
                opt(f.max_error_during),
                f.violations_during.to_string(),
                format!("<b>{}</b>: {}", f.outcome.name(), esc(&f.why)),
            ]
        })
        .collect();
    table(
        body,
        &[
            "kind",
            "target",
            "at (s)",
            "detected after (ms)",
            "fallback",
            "recovered after (ms)",
            "max error (rad)",
            "violations",
            "outcome",
        ],
        &rows,
    );
}

const CSS: &str = "body{font-family:sans-serif;margin:2em;max-width:960px;color:#222}\
table{border-collapse:collapse;margin:.5em 0 1.5em}td,th{border:1px solid #ccc;padding:3px 8px;text-align:left;font-size:13px}\
th{background:#f3f3f3}figure{margin:0 0 1.5em}figcaption{font-size:14px;color:#555}.refused{color:#b00;font-weight:bold}\
.missing{color:#b00}.legend{font-size:14px;margin:2px 0 4px 86px}.legend span{margin-right:1.2em;white-space:nowrap}\
.legend i{display:inline-block;width:22px;margin:0 5px 4px 0;vertical-align:middle}";

/// In the browser: every plot must draw each of its series (`data-series`): a coloured
/// polyline of more than two points whose drawn extent spans at least a tenth of the plot's
/// width or height, so a series squashed into a line or a dot fails. The count of plots that
/// pass goes to `body[data-plots-ok]`, a failure to `console.error` naming the plot.
const SCRIPT: &str = "(function(){var ok=0,figs=document.querySelectorAll('figure.plot');\
figs.forEach(function(f){var svg=f.querySelector('svg');var want=Number(f.getAttribute('data-series'));var seen=0;\
if(svg){var box=svg.getBoundingClientRect();if(box.width>0){svg.querySelectorAll('polyline').forEach(function(p){\
if(p.getAttribute('stroke')==='#000000'||!p.points||p.points.numberOfItems<=2){return;}\
var b=p.getBoundingClientRect();if(b.width>=0.1*box.width||b.height>=0.1*box.height){seen++;}});}}\
if(seen>=want&&want>0){ok++;}else{console.error('plot without data: '+f.id+' ('+seen+' of '+want+' series drawn with visible extent)');}});\
document.body.setAttribute('data-plots-ok',String(ok));\
if(ok!==figs.length){console.error('plots rendered: '+ok+' of '+figs.length);}})();";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hgrm_files_read_back_as_percentile_points() {
        let mut h = crate::metrics::LatencyHistogram::new();
        for v in 1..=1000u64 {
            h.record(v * 1000);
        }
        let pts = read_hgrm(&h.to_hgrm());
        assert!(pts.len() > 10);
        assert_eq!(pts[0].0, 1.0);
        let (x_max, y_max) = *pts.last().unwrap();
        assert_eq!(x_max, 1000.0, "the maximum sits at the total count");
        assert!((y_max - 1000.0).abs() < 1.0, "{y_max}");
        assert!(pts.windows(2).all(|w| w[0].1 <= w[1].1));
    }
}
