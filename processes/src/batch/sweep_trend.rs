//! A figure against a swept value, several sweeps overlaid: the robustness map of a control
//! engineer (tracking error against disturbance amplitude, one curve per strategy).
//!
//! Each series is one sweep over a single parameter; its grid points are placed at the given
//! x values (the parameter's values are TOML and may be arrays, so the x axis is named by the
//! caller: "a / U_max"). Per point the mean is drawn as a marker on a line and the seeds'
//! spread as a whisker from the smallest to the largest run. A per-joint figure
//! (`rms_error` → `rms_error[0]`, `[1]`, ...) gets one panel per joint. A logarithmic y axis
//! is used when the values span more than a factor of 30 (errors from 1e-4 to 1 rad).
//! Written as SVG (offline, no script) and as a Markdown table of mean ± std [max].

use crate::batch::sweep::{io, SweepError, SweepSummary};
use std::fmt::Write as _;
use std::path::Path;

/// One curve: a label and its sweep.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// The sweep (one parameter, its grid points in order).
    pub sweep: SweepSummary,
}

/// What to draw.
#[derive(Debug, Clone)]
pub struct Trend {
    /// The curves.
    pub series: Vec<Series>,
    /// Figure name, or a per-joint figure's base name (`rms_error`).
    pub figure: String,
    /// x value of each grid point, in grid order.
    pub x: Vec<f64>,
    /// x axis label.
    pub x_label: String,
    /// y axis label (the figure's unit).
    pub y_label: String,
}

/// Per point of one panel and series: (mean, std, min, max).
type Cells = Vec<Option<(f64, f64, f64, f64)>>;

const COLOURS: [&str; 6] = [
    "#1f5fa8", "#c0392b", "#2e8b57", "#8e44ad", "#d68910", "#555",
];

// The picture's layout (px): panel width and height, the left margin for the y labels, the
// top margin for the titles, the gap between panels.
const PANEL_W: f64 = 300.0;
const PANEL_H: f64 = 220.0;
const LEFT: f64 = 62.0;
const TOP: f64 = 30.0;
const GAP: f64 = 40.0;

/// One panel's axes: its left edge, the x range, and the y range `a..b` (decades on a log
/// axis).
struct Axes {
    x0: f64,
    x_lo: f64,
    x_span: f64,
    log: bool,
    a: f64,
    b: f64,
}

impl Axes {
    fn x(&self, v: f64) -> f64 {
        self.x0 + 12.0 + (PANEL_W - 24.0) * (v - self.x_lo) / self.x_span
    }

    fn y(&self, v: f64) -> f64 {
        let tv = if self.log { v.log10() } else { v };
        TOP + PANEL_H * (1.0 - (tv - self.a) / (self.b - self.a))
    }

    /// Decades on a log axis, quarters (rounded to a nice step) on a linear one.
    fn ticks(&self) -> Vec<f64> {
        if self.log {
            (self.a as i32..=self.b as i32)
                .map(|e| 10f64.powi(e))
                .collect()
        } else {
            let step = nice_step((self.b - self.a) / 4.0);
            let first = (self.a / step).ceil() as i64;
            (first..)
                .map(|i| i as f64 * step)
                .take_while(|t| *t <= self.b + 1e-12 * step)
                .collect()
        }
    }

    fn tick_label(&self, t: f64) -> String {
        if self.log {
            format!("1e{:.0}", t.log10())
        } else {
            let s = sig(t);
            if s.contains('.') {
                s.trim_end_matches('0').trim_end_matches('.').to_string()
            } else {
                s
            }
        }
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

impl Trend {
    /// Checks that every series has one point per x value and holds the figure; returns the
    /// panel names (the figure itself, or its joints).
    pub fn panels(&self) -> Result<Vec<String>, SweepError> {
        let bad = SweepError::Trend;
        let first = self
            .series
            .first()
            .ok_or_else(|| bad("no --series given".into()))?;
        for s in &self.series {
            if s.sweep.points.len() != self.x.len() {
                return Err(bad(format!(
                    "series '{}' has {} grid points, --x gives {} values",
                    s.label,
                    s.sweep.points.len(),
                    self.x.len()
                )));
            }
            if s.sweep.plan.params.len() > 1 {
                return Err(bad(format!(
                    "series '{}' sweeps {} parameters; a trend is over one",
                    s.label,
                    s.sweep.plan.params.len()
                )));
            }
        }
        let names = first.sweep.figure_names();
        let panels: Vec<String> = if names.contains(&self.figure.as_str()) {
            vec![self.figure.clone()]
        } else {
            (0..)
                .map(|j| format!("{}[{j}]", self.figure))
                .take_while(|n| names.contains(&n.as_str()))
                .collect()
        };
        if panels.is_empty() {
            return Err(bad(format!(
                "no figure '{}' in series '{}' (it has {})",
                self.figure,
                first.label,
                names.join(", ")
            )));
        }
        Ok(panels)
    }

    fn cells(&self, s: &Series, panel: &str) -> Cells {
        s.sweep
            .points
            .iter()
            .map(|p| {
                p.figures
                    .get(panel)
                    .map(|st| (st.mean, st.std, st.min, st.max))
            })
            .collect()
    }

    /// The SVG picture: one panel per joint, a curve per series.
    pub fn svg(&self) -> Result<String, SweepError> {
        let panels = self.panels()?;
        let width = LEFT + panels.len() as f64 * (PANEL_W + GAP) + 10.0;
        let height = TOP + PANEL_H + 70.0 + 16.0 * self.series.len() as f64;
        let mut svg = String::new();
        let _ = write!(
            svg,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{height:.0}\" \
             font-family=\"sans-serif\" role=\"img\" aria-label=\"{} against {}\">\
             <rect width=\"100%\" height=\"100%\" fill=\"#fff\"/>",
            esc(&self.figure),
            esc(&self.x_label)
        );
        let (x_lo, x_hi) = self
            .x
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                (a.min(*x), b.max(*x))
            });
        let x_span = if x_hi > x_lo { x_hi - x_lo } else { 1.0 };
        for (k, panel) in panels.iter().enumerate() {
            let axes = self.axes(panel, LEFT + k as f64 * (PANEL_W + GAP), x_lo, x_span);
            self.frame(&mut svg, &axes, panel, k == 0);
            for (si, s) in self.series.iter().enumerate() {
                self.curve(&mut svg, &axes, si, s, panel);
            }
        }
        self.legend(&mut svg);
        svg.push_str("</svg>\n");
        Ok(svg)
    }

    /// One panel's axes: its place, and a log axis when the values span more than 30×.
    fn axes(&self, panel: &str, x0: f64, x_lo: f64, x_span: f64) -> Axes {
        let all: Vec<f64> = self
            .series
            .iter()
            .flat_map(|s| self.cells(s, panel))
            .flatten()
            .flat_map(|(m, _, lo, hi)| [m, lo, hi])
            .filter(|v| v.is_finite())
            .collect();
        let lo = all.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = all.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let log = lo > 0.0 && hi / lo > 30.0;
        let (a, b) = if log {
            (lo.log10().floor(), hi.log10().ceil())
        } else {
            let span = if hi > lo {
                hi - lo
            } else {
                hi.abs().max(1e-12)
            };
            // errors and efforts are ≥ 0: their axis starts at 0
            let a = if lo >= 0.0 { 0.0 } else { lo - 0.05 * span };
            (a, hi + 0.05 * span)
        };
        Axes {
            x0,
            x_lo,
            x_span,
            log,
            a,
            b,
        }
    }

    /// The panel's box, title, y ticks, x values and axis labels (the y label on the first).
    fn frame(&self, svg: &mut String, ax: &Axes, panel: &str, first: bool) {
        let x0 = ax.x0;
        let _ = write!(
            svg,
            "<rect x=\"{x0:.1}\" y=\"{TOP}\" width=\"{PANEL_W}\" height=\"{PANEL_H}\" fill=\"none\" stroke=\"#999\"/>\
             <text x=\"{:.1}\" y=\"{:.1}\" font-size=\"13\" text-anchor=\"middle\">{}</text>",
            x0 + PANEL_W / 2.0,
            TOP - 10.0,
            esc(&panel_title(panel))
        );
        for t in ax.ticks() {
            let _ = write!(
                svg,
                "<line x1=\"{x0:.1}\" x2=\"{:.1}\" y1=\"{:.1}\" y2=\"{:.1}\" stroke=\"#eee\"/>\
                 <text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\" text-anchor=\"end\">{}</text>",
                x0 + PANEL_W,
                ax.y(t),
                ax.y(t),
                x0 - 4.0,
                ax.y(t) + 3.5,
                ax.tick_label(t)
            );
        }
        for xv in &self.x {
            let _ = write!(
                svg,
                "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\" text-anchor=\"middle\">{xv}</text>",
                ax.x(*xv),
                TOP + PANEL_H + 14.0
            );
        }
        let _ = write!(
            svg,
            "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\" text-anchor=\"middle\">{}</text>",
            x0 + PANEL_W / 2.0,
            TOP + PANEL_H + 32.0,
            esc(&self.x_label)
        );
        if first {
            let _ = write!(
                svg,
                "<text x=\"14\" y=\"{:.1}\" font-size=\"11\" text-anchor=\"middle\" \
                 transform=\"rotate(-90 14 {:.1})\">{}</text>",
                TOP + PANEL_H / 2.0,
                TOP + PANEL_H / 2.0,
                esc(&self.y_label)
            );
        }
    }

    /// Series `si` in one panel: a marker and whisker per point, joined by a line (offset a
    /// little per series so whiskers at the same x do not hide one another).
    fn curve(&self, svg: &mut String, ax: &Axes, si: usize, s: &Series, panel: &str) {
        let colour = COLOURS[si % COLOURS.len()];
        let cells = self.cells(s, panel);
        let dx = (si as f64 - (self.series.len() as f64 - 1.0) / 2.0) * 4.0;
        let mut path = String::new();
        for (xv, c) in self.x.iter().zip(&cells) {
            let Some((m, sd, mn, mx)) = c else { continue };
            if !(m.is_finite() && (!ax.log || *m > 0.0)) {
                continue;
            }
            let cx = ax.x(*xv) + dx;
            let _ = write!(
                path,
                "{}{cx:.1},{:.1}",
                if path.is_empty() { "M" } else { " L" },
                ax.y(*m)
            );
            let _ = write!(
                svg,
                "<line x1=\"{cx:.1}\" x2=\"{cx:.1}\" y1=\"{:.1}\" y2=\"{:.1}\" stroke=\"{colour}\"/>\
                 <circle cx=\"{cx:.1}\" cy=\"{:.1}\" r=\"3\" fill=\"{colour}\">\
                 <title>{}: mean {m:.3e} ± {sd:.2e}, min {mn:.3e}, max {mx:.3e}</title></circle>",
                ax.y(*mn),
                ax.y(*mx),
                ax.y(*m),
                esc(&s.label)
            );
        }
        let _ = write!(
            svg,
            "<path d=\"{path}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"1.5\"/>"
        );
    }

    /// The legend under the panels: a line per series.
    fn legend(&self, svg: &mut String) {
        for (si, s) in self.series.iter().enumerate() {
            let yl = TOP + PANEL_H + 50.0 + 16.0 * si as f64;
            let _ = write!(
                svg,
                "<line x1=\"{LEFT}\" x2=\"{:.0}\" y1=\"{yl:.1}\" y2=\"{yl:.1}\" stroke=\"{}\" stroke-width=\"2\"/>\
                 <text x=\"{:.0}\" y=\"{:.1}\" font-size=\"11\">{} (mean; whisker: smallest to largest of {} seeds)</text>",
                LEFT + 24.0,
                COLOURS[si % COLOURS.len()],
                LEFT + 30.0,
                yl + 4.0,
                esc(&s.label),
                s.sweep.plan.seeds
            );
        }
    }

    /// The Markdown table: a row per x value, per series and panel mean ± std [max].
    pub fn table(&self) -> Result<String, SweepError> {
        let panels = self.panels()?;
        let mut md = format!("| {} |", self.x_label);
        for s in &self.series {
            for p in &panels {
                let _ = write!(md, " {} {p} |", s.label);
            }
        }
        md.push_str("\n|---|");
        md.push_str(&"---|".repeat(self.series.len() * panels.len()));
        md.push('\n');
        let cells: Vec<Vec<Cells>> = self
            .series
            .iter()
            .map(|s| panels.iter().map(|p| self.cells(s, p)).collect())
            .collect();
        for (i, xv) in self.x.iter().enumerate() {
            let _ = write!(md, "| {xv} |");
            for per_panel in &cells {
                for c in per_panel {
                    match c[i] {
                        Some((m, sd, _, mx)) => {
                            let _ = write!(md, " {} ± {} [{}] |", sig(m), sig(sd), sig(mx));
                        }
                        None => md.push_str(" – |"),
                    }
                }
            }
            md.push('\n');
        }
        Ok(md)
    }

    /// Writes `<stem>.svg` and `<stem>.md` (the table).
    pub fn write(&self, stem: &Path) -> Result<(), SweepError> {
        for (ext, text) in [("svg", self.svg()?), ("md", self.table()?)] {
            let path = stem.with_extension(ext);
            cadence::layout::write_file(&path, text.as_bytes()).map_err(io(&path))?;
        }
        Ok(())
    }
}

/// 1, 2 or 5 × 10^k, the smallest at least `raw`.
fn nice_step(raw: f64) -> f64 {
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let decade = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * decade)
        .find(|s| *s >= raw * (1.0 - 1e-12))
        .unwrap_or(10.0 * decade)
}

/// "joint 2 (rms_error[1])" for a per-joint figure, else the figure's name.
fn panel_title(panel: &str) -> String {
    panel
        .strip_suffix(']')
        .and_then(|p| p.rsplit_once('['))
        .and_then(|(_, j)| j.parse::<usize>().ok())
        .map_or_else(
            || panel.to_string(),
            |j| format!("joint {} ({panel})", j + 1),
        )
}

/// Three significant digits, plain.
fn sig(v: f64) -> String {
    if v.abs() < 1e-300 || !v.is_finite() {
        return format!("{}", if v.is_finite() { 0.0 } else { v });
    }
    let digits = (2 - v.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.digits$}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::batch::sweep::{points, RunFigures, SweepPlan};
    use std::collections::BTreeMap;

    fn sweep(values: &[&str], f: impl Fn(usize, u64) -> [f64; 2]) -> SweepSummary {
        let plan = SweepPlan {
            config: "x.toml".into(),
            config_digest: "0".into(),
            params: vec!["a=1".parse().unwrap()],
            seeds: 3,
            duration_s: None,
            shard: None,
        };
        let mut runs = Vec::new();
        for (p, v) in values.iter().enumerate() {
            for seed in 1..=3 {
                let [e0, e1] = f(p, seed);
                runs.push(RunFigures {
                    index: runs.len(),
                    point: p,
                    params: BTreeMap::from([("a".to_string(), v.to_string())]),
                    seed,
                    dir: String::new(),
                    figures: BTreeMap::from([
                        ("rms_error[0]".to_string(), e0),
                        ("rms_error[1]".to_string(), e1),
                    ]),
                });
            }
        }
        SweepSummary {
            schema: 1,
            points: points(&runs),
            plan,
            runs,
        }
    }

    #[test]
    fn a_per_joint_figure_gets_a_panel_per_joint_and_the_table_its_statistics() {
        let small = sweep(&["1", "2"], |p, s| [1e-3 * (p + 1) as f64 * s as f64, 2e-3]);
        let large = sweep(&["1", "2"], |p, _| [0.5 * (p + 1) as f64, 0.4]);
        let t = Trend {
            series: vec![
                Series {
                    label: "ISM".into(),
                    sweep: small,
                },
                Series {
                    label: "alone".into(),
                    sweep: large,
                },
            ],
            figure: "rms_error".into(),
            x: vec![0.5, 1.0],
            x_label: "a / U_max".into(),
            y_label: "rad".into(),
        };
        assert_eq!(t.panels().unwrap(), ["rms_error[0]", "rms_error[1]"]);
        let svg = t.svg().unwrap();
        assert!(
            svg.contains(">1e-3<") && svg.contains(">1e0<"),
            "a log axis: {svg}"
        );
        assert_eq!(
            svg.matches("<path").count(),
            4,
            "a curve per series and panel"
        );
        let md = t.table().unwrap();
        // point 2 of ISM joint 0: seeds give 2e-3, 4e-3, 6e-3
        assert!(md.contains("| 1 | 0.00400 ± 0.00200 [0.00600] |"), "{md}");
        let bad = Trend {
            x: vec![1.0],
            ..t.clone()
        };
        assert!(bad.svg().unwrap_err().to_string().contains("2 grid points"));
        let missing = Trend {
            figure: "nothing".into(),
            ..t
        };
        assert!(missing
            .table()
            .unwrap_err()
            .to_string()
            .contains("no figure 'nothing'"));
    }
}
