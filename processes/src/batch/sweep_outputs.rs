//! A sweep's files: `sweep.json` (the summary), `sweep.csv` (one row per run) and
//! `sweep.html`: one box plot per figure, one box per grid point (whiskers at the smallest and
//! largest run, the box from the first to the third quartile, a line at the median, a dot at
//! the mean), inline SVG, no script, nothing fetched: it opens offline.

use crate::batch::sweep::{io, SweepError, SweepSummary};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The q-quantile of sorted `xs` (linear between ranks).
fn quantile(xs: &[f64], q: f64) -> f64 {
    let pos = q * (xs.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    xs[lo] + (xs[hi] - xs[lo]) * (pos - lo as f64)
}

/// An axis value: plain where it reads well, else in exponent form.
fn tick_label(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || (1e-3..1e4).contains(&a) {
        format!("{v:.5}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    } else {
        format!("{v:.3e}")
    }
}

fn label(params: &BTreeMap<String, String>) -> String {
    if params.is_empty() {
        return "(scenario)".into();
    }
    params
        .iter()
        .map(|(k, v)| format!("{}={v}", k.rsplit('.').next().unwrap_or(k)))
        .collect::<Vec<_>>()
        .join(" ")
}

fn box_plot(name: &str, s: &SweepSummary) -> String {
    // the runs' values per point, sorted
    let mut per_point: BTreeMap<usize, Vec<f64>> = BTreeMap::new();
    for r in &s.runs {
        if let Some(v) = r.figures.get(name) {
            if v.is_finite() {
                per_point.entry(r.point).or_default().push(*v);
            }
        }
    }
    for xs in per_point.values_mut() {
        xs.sort_by(f64::total_cmp);
    }
    let all: Vec<f64> = per_point.values().flatten().copied().collect();
    let (Some(lo), Some(hi)) = (
        all.iter().copied().reduce(f64::min),
        all.iter().copied().reduce(f64::max),
    ) else {
        return String::new();
    };
    let span = if hi > lo {
        hi - lo
    } else {
        lo.abs().max(1e-12)
    };
    let (lo, hi) = (lo - 0.05 * span, hi + 0.05 * span);
    let (w_box, gap, left, top, h) = (46.0, 24.0, 90.0, 14.0, 220.0);
    let n = s.points.len().max(1) as f64;
    // room on the right for the last point's slanted label
    let width = left + n * (w_box + gap) + 170.0;
    let height = top + h + 115.0;
    let y = |v: f64| top + h * (1.0 - (v - lo) / (hi - lo));
    let mut svg = String::new();
    let _ = write!(
        svg,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{height:.0}\" \
         role=\"img\" aria-label=\"{}\"><rect x=\"{left}\" y=\"{top}\" width=\"{:.0}\" \
         height=\"{h}\" fill=\"none\" stroke=\"#999\"/>",
        esc(name),
        width - left - 170.0
    );
    for k in 0..=4 {
        let v = lo + (hi - lo) * f64::from(k) / 4.0;
        let _ = write!(
            svg,
            "<text x=\"{:.0}\" y=\"{:.1}\" font-size=\"11\" text-anchor=\"end\">{}</text>\
             <line x1=\"{left}\" x2=\"{:.0}\" y1=\"{:.1}\" y2=\"{:.1}\" stroke=\"#eee\"/>",
            left - 4.0,
            y(v) + 4.0,
            tick_label(v),
            width - 170.0,
            y(v),
            y(v)
        );
    }
    for (i, p) in s.points.iter().enumerate() {
        let x = left + gap / 2.0 + i as f64 * (w_box + gap);
        let cx = x + w_box / 2.0;
        if let Some(xs) = per_point.get(&p.point) {
            let (q1, med, q3) = (quantile(xs, 0.25), quantile(xs, 0.5), quantile(xs, 0.75));
            let mean = xs.iter().sum::<f64>() / xs.len() as f64;
            let (mn, mx) = (xs[0], xs[xs.len() - 1]);
            let _ = write!(
                svg,
                "<line x1=\"{cx:.1}\" x2=\"{cx:.1}\" y1=\"{:.1}\" y2=\"{:.1}\" stroke=\"#333\"/>\
                 <rect x=\"{x:.1}\" y=\"{:.1}\" width=\"{w_box}\" height=\"{:.1}\" fill=\"#cfe0f5\" stroke=\"#333\"/>\
                 <line x1=\"{x:.1}\" x2=\"{:.1}\" y1=\"{:.1}\" y2=\"{:.1}\" stroke=\"#000\" stroke-width=\"2\"/>\
                 <circle cx=\"{cx:.1}\" cy=\"{:.1}\" r=\"3\" fill=\"#c00\"><title>mean {mean:e}, n {}</title></circle>",
                y(mx),
                y(mn),
                y(q3),
                (y(q1) - y(q3)).max(0.5),
                x + w_box,
                y(med),
                y(med),
                y(mean),
                xs.len()
            );
        }
        let _ = write!(
            svg,
            "<text x=\"{cx:.1}\" y=\"{:.1}\" font-size=\"10\" text-anchor=\"start\" \
             transform=\"rotate(30 {cx:.1} {:.1})\">{}</text>",
            top + h + 14.0,
            top + h + 14.0,
            esc(&label(&p.params))
        );
    }
    svg.push_str("</svg>");
    svg
}

/// The page.
pub fn page(s: &SweepSummary) -> String {
    let names = s.figure_names();
    let grid: Vec<String> = s
        .plan
        .params
        .iter()
        .map(|p| {
            format!(
                "<code>{}</code> = {}",
                esc(&p.key),
                esc(&p.values.join(" ; "))
            )
        })
        .collect();
    let mut html = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>Sweep: {}</title>\
         <style>body{{font-family:sans-serif;margin:1.5em;max-width:1200px}}\
         section{{margin:1em 0}}h2{{font-size:1.05em;margin-bottom:.2em}}</style></head><body>\
         <h1>Sweep of {}</h1><p>{} runs: {} grid points × seeds 1..{} (lockstep). Grid: {}.</p>\
         <p>Per figure, one box per grid point: whiskers at the smallest and largest run, the \
         box from the first to the third quartile, the median as a line, the mean as a red \
         dot. Timing figures (MPC solve time, deadline misses) depend on the machine; the \
         others are reproduced bit for bit by a rerun.</p>",
        esc(&s.plan.config.display().to_string()),
        esc(&s.plan.config.display().to_string()),
        s.runs.len(),
        s.points.len(),
        s.plan.seeds,
        if grid.is_empty() {
            "none (seeds only)".to_string()
        } else {
            grid.join(", ")
        }
    );
    for n in names {
        let _ = write!(
            html,
            "<section><h2>{}</h2>{}</section>",
            esc(n),
            box_plot(n, s)
        );
    }
    html.push_str("</body></html>\n");
    html
}

/// Write `sweep.json`, `sweep.csv` and `sweep.html` of `s` into `out`.
pub fn write(out: &Path, s: &SweepSummary) -> Result<(), SweepError> {
    let json = serde_json::to_string_pretty(s).unwrap_or_default();
    let path = out.join("sweep.json");
    std::fs::write(&path, json + "\n").map_err(io(&path))?;
    let path = out.join("sweep.csv");
    std::fs::write(&path, csv(s)).map_err(io(&path))?;
    let path = out.join("sweep.html");
    std::fs::write(&path, page(s)).map_err(io(&path))?;
    Ok(())
}

/// One row per run: index, point, seed, the swept values, every figure.
pub fn csv(s: &SweepSummary) -> String {
    let keys: Vec<&str> = s.plan.params.iter().map(|p| p.key.as_str()).collect();
    let names = s.figure_names();
    let quote = |v: &str| {
        if v.contains([',', '"', '\n']) {
            format!("\"{}\"", v.replace('"', "\"\""))
        } else {
            v.to_string()
        }
    };
    let mut out = String::from("index,point,seed");
    for k in keys.iter().chain(names.iter()) {
        out.push(',');
        out.push_str(&quote(k));
    }
    out.push('\n');
    for r in &s.runs {
        out.push_str(&format!("{},{},{}", r.index, r.point, r.seed));
        for k in &keys {
            out.push(',');
            out.push_str(&quote(r.params.get(*k).map_or("", String::as_str)));
        }
        for n in &names {
            out.push(',');
            if let Some(v) = r.figures.get(*n) {
                out.push_str(&format!("{v}"));
            }
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_values_read_plainly_where_they_can() {
        assert_eq!(tick_label(0.00125), "0.00125");
        assert_eq!(tick_label(20.5), "20.5");
        assert_eq!(tick_label(0.0), "0");
        assert_eq!(tick_label(1.5e-7), "1.500e-7");
    }

    #[test]
    fn quartiles_interpolate_between_ranks() {
        let xs = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile(&xs, 0.5), 3.0);
        assert_eq!(quantile(&xs, 0.25), 2.0);
        assert_eq!(quantile(&[1.0, 2.0], 0.5), 1.5);
        assert_eq!(quantile(&[7.0], 0.75), 7.0);
    }
}
