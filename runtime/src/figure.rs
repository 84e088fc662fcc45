//! A figure as plain data: the lines and marks of a plot with its labels, and a figure's id and
//! caption. An experiment describes its plots with these; the report draws them
//! (`report::plots`), so no part that computes a figure needs the plotting library.

/// How a line is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Stroke {
    /// A signal: solid, 1.5 px.
    #[default]
    Solid,
    /// A reference: dashed, 2 px (drawn first, beneath the signal).
    Dashed,
    /// An envelope: solid, light.
    Light,
}

/// One line of a plot.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// Legend text.
    pub label: String,
    /// Points (x, y); non-finite ones are left out.
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub stroke: Stroke,
}

impl Line {
    /// A solid line.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Line {
            label: label.into(),
            points,
            stroke: Stroke::Solid,
        }
    }

    /// The same line drawn with `stroke`.
    pub fn drawn(mut self, stroke: Stroke) -> Self {
        self.stroke = stroke;
        self
    }
}

/// A horizontal mark across the plot: a deadline or a bound.
#[derive(Debug, Clone, PartialEq)]
pub struct Mark {
    /// Legend text.
    pub label: String,
    /// Its value on the y axis.
    pub y: f64,
}

/// A plot: title, axes, lines.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Plot {
    /// Title above the plot.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Lines, in drawing and legend order (the first beneath).
    pub lines: Vec<Line>,
    /// Horizontal marks, drawn over the lines.
    pub marks: Vec<Mark>,
    /// Logarithmic x axis (the percentile plots' 1/(1−p)).
    pub log_x: bool,
    /// Logarithmic y axis (latencies, a Lyapunov function over decades); points with y ≤ 0
    /// are left out.
    pub log_y: bool,
    /// Draw the legend inside the SVG (upper right), for a figure that stands alone.
    pub svg_legend: bool,
}

/// A plot in a page: its element id, the plot, its caption and its height (px, `None`: the
/// page's default).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Figure {
    /// Element id in the page (`seed002-lyapunov`): stable, tests and readers find it by this.
    pub id: String,
    /// The plot.
    pub plot: Plot,
    /// One sentence under it.
    pub caption: String,
    /// Height, px (`None`: the page's default).
    pub height: Option<u32>,
}

impl Plot {
    /// A plot of signals over simulated time, titled, with a y-axis label.
    pub fn over_time(
        title: impl Into<String>,
        y_label: impl Into<String>,
        lines: Vec<Line>,
    ) -> Plot {
        Plot {
            title: title.into(),
            x_label: "simulated time (s)".into(),
            y_label: y_label.into(),
            lines,
            ..Plot::default()
        }
    }
}

impl Figure {
    /// A figure of the page's default height.
    pub fn new(id: impl Into<String>, plot: Plot, caption: impl Into<String>) -> Figure {
        Figure {
            id: id.into(),
            plot,
            caption: caption.into(),
            height: None,
        }
    }
}
