//! Line plots as SVG text (plotters' SVG backend: no font files, text stays `<text>`), for the
//! HTML report. Long series are thinned to the minimum and maximum of each bucket, so chattering
//! signals (σ, u_ISM) keep their envelope.

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;

/// One line of a plot.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// Legend text.
    pub label: String,
    /// Points (x, y); non-finite ones are left out.
    pub points: Vec<(f64, f64)>,
}

/// A plot: title, axes, lines.
#[derive(Debug, Clone, PartialEq)]
pub struct Plot {
    /// Title above the plot.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Lines, in legend order.
    pub lines: Vec<Line>,
    /// Logarithmic x axis (the percentile plots' 1/(1−p)).
    pub log_x: bool,
    /// Logarithmic y axis (a Lyapunov function over decades); points with y ≤ 0 are left out.
    pub log_y: bool,
}

/// Most points drawn per line.
pub const MAX_POINTS: usize = 2000;

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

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

fn bounds(lines: &[Line], log_x: bool, log_y: bool) -> Option<((f64, f64), (f64, f64))> {
    let pts = lines.iter().flat_map(|l| l.points.iter()).filter(|(x, y)| {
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
    let ((x0, x1), (y0, y1)) = bounds(&plot.lines, plot.log_x, plot.log_y)
        .ok_or_else(|| format!("plot '{}' has no data", plot.title))?;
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
    Ok(svg)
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
        .caption(&plot.title, ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(x, y)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.08))
        .x_desc(plot.x_label.as_str())
        .y_desc(plot.y_label.as_str())
        .label_style(("sans-serif", 11))
        .draw()
        .map_err(|e| e.to_string())?;
    for (i, line) in plot.lines.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let pts: Vec<(f64, f64)> = thin(&line.points)
            .into_iter()
            .filter(|(x, y)| (!plot.log_x || *x > 0.0) && (!plot.log_y || *y > 0.0))
            .collect();
        chart
            .draw_series(LineSeries::new(pts, color.stroke_width(1)))
            .map_err(|e| e.to_string())?
            .label(line.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .label_font(("sans-serif", 11))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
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
            lines: vec![Line {
                label: "q".into(),
                points: (0..5000)
                    .map(|i| (i as f64 * 1e-3, (i as f64 * 1e-2).sin()))
                    .collect(),
            }],
            log_x: false,
            log_y: false,
        };
        let svg = render(&plot, 600, 300).unwrap();
        assert!(svg.starts_with("<svg"), "{}", &svg[..100]);
        assert_eq!(data_lines(&svg), 1);
        assert!(svg.contains("sine\n</text>"), "the title is text");
        let log = Plot {
            log_x: true,
            log_y: false,
            lines: vec![Line {
                label: "p".into(),
                points: vec![(1.0, 2.0), (10.0, 3.0), (1000.0, 9.0)],
            }],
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
