//! Line plots as SVG text (plotters' SVG backend: no font files, text stays `<text>`), for the
//! HTML report. Long series are thinned to the minimum and maximum of each bucket, so chattering
//! signals (σ, u_ISM) keep their envelope.
//!
//! Lines are drawn in order, the first beneath: a reference goes first, dashed, so the measured
//! signal on top of it stays visible. Horizontal marks (a deadline, a bound) are dashed red
//! lines across the plot. The legend is the caller's to place off the data (the report writes
//! it in HTML above the plot, [`legend_html`]); a standalone SVG can ask for one drawn inside.

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;

pub use crate::figure::{Figure, Line, Mark, Plot, Stroke};

/// Most points drawn per line.
pub const MAX_POINTS: usize = 2000;

const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];
/// Text sizes as plotters takes them; it writes 1/1.24 of that as the SVG font size in px, so
/// these give 13.7 px ticks and labels and a 17.7 px title.
const TEXT_PT: u32 = 17;
const TITLE_PT: u32 = 22;
/// Smallest font size in px anywhere in a plot: readable at 100 % zoom.
pub const MIN_FONT_PX: f64 = 13.0;

/// The colour of marks.
const MARK: RGBColor = RGBColor(200, 0, 0);

fn color_of(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

fn hex(c: RGBColor) -> String {
    format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
}

/// The legend of `plot` as HTML: one swatch per line (dashed for a reference, light for an
/// envelope) and per mark, with its label, for the report to put above the plot.
pub fn legend_html(plot: &Plot) -> String {
    let esc = |s: &str| {
        s.replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
    };
    let mut out = String::from("<div class=\"legend\">");
    for (i, l) in plot.lines.iter().enumerate() {
        let (style, opacity) = match l.stroke {
            Stroke::Solid => ("solid", 1.0),
            Stroke::Dashed => ("dashed", 1.0),
            Stroke::Light => ("solid", 0.45),
        };
        out.push_str(&format!(
            "<span><i style=\"border-top:3px {style} {};opacity:{opacity}\"></i>{}</span>",
            hex(color_of(i)),
            esc(&l.label)
        ));
    }
    for m in &plot.marks {
        out.push_str(&format!(
            "<span><i style=\"border-top:3px dashed {}\"></i>{}</span>",
            hex(MARK),
            esc(&m.label)
        ));
    }
    out.push_str("</div>");
    out
}

/// Lines of `plot` that render as a series (at least two finite points on its axes): what
/// the browser check expects to find drawn.
pub fn drawn_series(plot: &Plot) -> usize {
    plot.lines
        .iter()
        .filter(|l| {
            l.points
                .iter()
                .filter(|(x, y)| {
                    x.is_finite()
                        && y.is_finite()
                        && (!plot.log_x || *x > 0.0)
                        && (!plot.log_y || *y > 0.0)
                })
                .take(3)
                .count()
                > 2
        })
        .count()
}

/// Keep the minimum and maximum (in x order) of each of `MAX_POINTS / 2` buckets.
pub fn thin(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let finite: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    if finite.len() <= MAX_POINTS {
        return finite;
    }
    let per = finite.len().div_ceil(MAX_POINTS / 2);
    let mut out = Vec::with_capacity(MAX_POINTS);
    for chunk in finite.chunks(per) {
        let lo = chunk.iter().min_by(|a, b| a.1.total_cmp(&b.1));
        let hi = chunk.iter().max_by(|a, b| a.1.total_cmp(&b.1));
        if let (Some(lo), Some(hi)) = (lo, hi) {
            if lo.0 <= hi.0 {
                out.extend([*lo, *hi]);
            } else {
                out.extend([*hi, *lo]);
            }
        }
    }
    out
}

fn bounds(plot: &Plot) -> Option<((f64, f64), (f64, f64))> {
    let (log_x, log_y) = (plot.log_x, plot.log_y);
    let pts = plot
        .lines
        .iter()
        .flat_map(|l| l.points.iter())
        .filter(|(x, y)| {
            x.is_finite() && y.is_finite() && (!log_x || *x > 0.0) && (!log_y || *y > 0.0)
        });
    let mut b: Option<((f64, f64), (f64, f64))> = None;
    for &(x, y) in pts {
        b = Some(match b {
            None => ((x, x), (y, y)),
            Some(((x0, x1), (y0, y1))) => ((x0.min(x), x1.max(x)), (y0.min(y), y1.max(y))),
        });
    }
    let ((x0, mut x1), (mut y0, mut y1)) = b?;
    // A mark stays in view.
    for m in plot
        .marks
        .iter()
        .filter(|m| m.y.is_finite() && (!log_y || m.y > 0.0))
    {
        y0 = y0.min(m.y);
        y1 = y1.max(m.y);
    }
    if x1 <= x0 {
        x1 = if log_x { x0 * 10.0 } else { x0 + 1.0 };
    }
    if log_y {
        // A decade of margin below and a little above, at least one decade in all.
        return Some(((x0, x1), (y0 / 2.0, (y1 * 2.0).max(y0 * 10.0))));
    }
    let pad = ((y1 - y0) * 0.05).max(1e-9 * y1.abs().max(1.0));
    y0 -= pad;
    y1 += pad;
    if y1 - y0 < 1e-12 {
        y0 -= 1.0;
        y1 += 1.0;
    }
    Some(((x0, x1), (y0, y1)))
}

/// Render `plot` as an SVG document of `width` × `height` pixels. An empty plot (no finite
/// point) is an error naming it.
pub fn render(plot: &Plot, width: u32, height: u32) -> Result<String, String> {
    let ((x0, x1), (y0, y1)) =
        bounds(plot).ok_or_else(|| format!("plot '{}' has no data", plot.title))?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        match (plot.log_x, plot.log_y) {
            (true, true) => draw(&root, plot, (x0..x1).log_scale(), (y0..y1).log_scale())?,
            (true, false) => draw(&root, plot, (x0..x1).log_scale(), y0..y1)?,
            (false, true) => draw(&root, plot, x0..x1, (y0..y1).log_scale())?,
            (false, false) => draw(&root, plot, x0..x1, y0..y1)?,
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(dash(svg, plot))
}

fn draw<X, Y>(
    root: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    plot: &Plot,
    x: X,
    y: Y,
) -> Result<(), String>
where
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(root)
        .caption(&plot.title, ("sans-serif", TITLE_PT))
        .margin(10)
        .x_label_area_size(50)
        .y_label_area_size(86)
        .build_cartesian_2d(x, y)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.08))
        .x_desc(plot.x_label.as_str())
        .y_desc(plot.y_label.as_str())
        .label_style(("sans-serif", TEXT_PT))
        .axis_desc_style(("sans-serif", TEXT_PT))
        .draw()
        .map_err(|e| e.to_string())?;
    let x_span = {
        let r = chart.x_range();
        (r.start, r.end)
    };
    for (i, line) in plot.lines.iter().enumerate() {
        let color = color_of(i);
        let style = match line.stroke {
            Stroke::Solid => color.stroke_width(1),
            Stroke::Dashed => color.stroke_width(2),
            Stroke::Light => color.mix(0.45).stroke_width(1),
        };
        let pts: Vec<(f64, f64)> = thin(&line.points)
            .into_iter()
            .filter(|(x, y)| (!plot.log_x || *x > 0.0) && (!plot.log_y || *y > 0.0))
            .collect();
        chart
            .draw_series(LineSeries::new(pts, style))
            .map_err(|e| e.to_string())?
            .label(line.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color));
    }
    for m in &plot.marks {
        chart
            .draw_series(LineSeries::new(
                [(x_span.0, m.y), (x_span.1, m.y)],
                MARK.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(m.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], MARK));
    }
    if plot.svg_legend {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .label_font(("sans-serif", TEXT_PT))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// plotters draws every line solid: dash the references' and the marks' polylines, which have
/// a colour of their own in the plot.
fn dash(svg: String, plot: &Plot) -> String {
    let mut out = svg;
    let mut dashed: Vec<String> = plot
        .lines
        .iter()
        .enumerate()
        .filter(|(_, l)| l.stroke == Stroke::Dashed)
        .map(|(i, _)| hex(color_of(i)))
        .collect();
    if !plot.marks.is_empty() {
        dashed.push(hex(MARK));
    }
    for c in dashed {
        out = out.replace(
            &format!("<polyline fill=\"none\" opacity=\"1\" stroke=\"{c}\""),
            &format!(
                "<polyline fill=\"none\" opacity=\"1\" stroke-dasharray=\"7 4\" stroke=\"{c}\""
            ),
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Polylines in a data colour with more than two points (what the browser check counts).
    fn data_lines(svg: &str) -> usize {
        svg.split("<polyline")
            .skip(1)
            .map(|p| p.split('>').next().unwrap_or(""))
            .filter(|p| !p.contains("stroke=\"#000000\""))
            .filter(|p| {
                p.split("points=\"")
                    .nth(1)
                    .and_then(|r| r.split('"').next())
                    .is_some_and(|pts| pts.split_whitespace().count() > 2)
            })
            .count()
    }

    #[test]
    fn a_plot_renders_its_lines_as_polylines() {
        let plot = Plot {
            title: "sine".into(),
            x_label: "t (s)".into(),
            y_label: "rad".into(),
            lines: vec![Line::new(
                "q",
                (0..5000)
                    .map(|i| (i as f64 * 1e-3, (i as f64 * 1e-2).sin()))
                    .collect(),
            )],
            ..Plot::default()
        };
        let svg = render(&plot, 600, 300).unwrap();
        assert!(svg.starts_with("<svg"), "{}", &svg[..100]);
        assert_eq!(data_lines(&svg), 1);
        assert!(svg.contains("sine\n</text>"), "the title is text");
        let log = Plot {
            log_x: true,
            log_y: false,
            lines: vec![Line::new("p", vec![(1.0, 2.0), (10.0, 3.0), (1000.0, 9.0)])],
            ..plot.clone()
        };
        assert_eq!(data_lines(&render(&log, 600, 300).unwrap()), 1);
        let empty = Plot {
            lines: vec![],
            ..plot
        };
        assert!(render(&empty, 600, 300).unwrap_err().contains("sine"));
    }

    #[test]
    fn references_and_marks_are_dashed_and_text_is_readable() {
        let t: Vec<f64> = (0..100).map(|i| i as f64 * 0.01).collect();
        let plot = Plot {
            title: "q".into(),
            lines: vec![
                Line::new("q_ref", t.iter().map(|x| (*x, *x)).collect()).drawn(Stroke::Dashed),
                Line::new("q", t.iter().map(|x| (*x, x * 0.9)).collect()),
            ],
            marks: vec![Mark {
                label: "deadline".into(),
                y: 0.5,
            }],
            ..Plot::default()
        };
        let svg = render(&plot, 600, 300).unwrap();
        // The reference (drawn first, beneath) and the mark are dashed; the signal is not.
        assert_eq!(svg.matches("stroke-dasharray").count(), 2, "{svg}");
        assert!(svg.find("#1F77B4").unwrap() < svg.find("#FF7F0E").unwrap());
        assert_eq!(data_lines(&svg), 2);
        // No text below 13 px.
        let sizes: Vec<f64> = svg
            .split("font-size=\"")
            .skip(1)
            .filter_map(|r| r.split('"').next()?.parse().ok())
            .collect();
        assert!(!sizes.is_empty());
        assert!(sizes.iter().all(|s| *s >= MIN_FONT_PX), "{sizes:?}");
        let legend = legend_html(&plot);
        assert!(legend.contains("dashed #1F77B4") && legend.contains("deadline"));
        assert_eq!(drawn_series(&plot), 2);
    }

    #[test]
    fn thinning_keeps_the_envelope() {
        let pts: Vec<(f64, f64)> = (0..100_000)
            .map(|i| (i as f64, if i % 2 == 0 { 1.0 } else { -1.0 }))
            .collect();
        let t = thin(&pts);
        assert!(t.len() <= MAX_POINTS);
        assert!(t.iter().any(|p| p.1 == 1.0) && t.iter().any(|p| p.1 == -1.0));
        assert!(t.windows(2).all(|w| w[0].0 <= w[1].0));
    }
}
