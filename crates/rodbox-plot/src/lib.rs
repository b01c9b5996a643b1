//! Dependency-free SVG line charts for rodbox reports.
//!
//! # Why this crate exists
//!
//! rodbox studies end in Markdown reports (`study.md`, `report.md`) that are
//! read on GitHub. Their figures must be readable without running a script,
//! so every chart is written as a standalone `.svg` file next to the report
//! and linked with `![...](figure.svg)`.
//!
//! * **No dependencies.** The SVG is written by hand with `std` only: no
//!   plotting library, no font or system packages, nothing to install, so the
//!   crate builds anywhere the simulator builds. Text is left to the viewer's
//!   `sans-serif` font; sizes are estimated, not measured.
//! * **Deterministic output.** The same chart gives the same bytes: all
//!   coordinates are printed with fixed decimals and nothing depends on time,
//!   hashing or the environment, so regenerated reports diff cleanly.
//! * **Just enough features** for the studies: lines, dashed theory lines,
//!   markers, error bars (e.g. 95 % intervals), horizontal reference lines
//!   (e.g. Coulomb `K_a`), automatic 1-2-5 ticks and an optional log10 x axis.
//!
//! # Example
//!
//! ```
//! use rodbox_plot::{Chart, HLine, Series};
//!
//! let dem: Vec<(f64, f64)> = (0..=10).map(|i| (i as f64 * 1e-3, 0.5 - 0.02 * i as f64)).collect();
//! let svg = Chart::new("Active earth pressure", "wall displacement dH/H", "K_h")
//!     .series(Series::line_markers("DEM", dem))
//!     .hline(HLine::dashed("Coulomb K_a", 0.33))
//!     .to_svg();
//! assert!(svg.starts_with("<svg"));
//! ```
//!
//! Non-finite points (and non-positive x on a log axis) are skipped and leave
//! a gap in the line; empty charts render an empty frame with a default range.

mod grid;
mod render;
mod ticks;

pub use grid::grid;
pub use ticks::{format_tick, log_ticks, nice_step, nice_ticks};

/// Colour palette (Okabe & Ito, colour-blind friendly), cycled over series and
/// then over horizontal reference lines. Okabe-Ito yellow is left out because
/// it is hard to see on white.
pub const PALETTE: [&str; 7] = [
    "#0072B2", // blue
    "#D55E00", // vermillion
    "#009E73", // bluish green
    "#CC79A7", // reddish purple
    "#E69F00", // orange
    "#56B4E9", // sky blue
    "#000000", // black
];

/// Default chart width in pixels.
pub const DEFAULT_WIDTH: u32 = 720;
/// Default chart height in pixels.
pub const DEFAULT_HEIGHT: u32 = 440;

/// A 2D line chart, rendered with [`Chart::to_svg`].
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    /// Title above the plot area (empty: none).
    pub title: String,
    /// Label under the x axis (empty: none).
    pub x_label: String,
    /// Label left of the y axis, rotated (empty: none).
    pub y_label: String,
    /// Data series, drawn in order (later ones on top).
    pub series: Vec<Series>,
    /// Horizontal reference lines spanning the plot, drawn under the series.
    pub hlines: Vec<HLine>,
    /// Total width in pixels.
    pub width: u32,
    /// Total height in pixels.
    pub height: u32,
    /// Fixed x range; `None` fits the data and rounds out to nice ticks
    /// (to decades on a log axis). An invalid range is ignored.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range; `None` fits the data, error bars and reference lines.
    pub y_range: Option<(f64, f64)>,
    /// Logarithmic (base 10) x axis; points with `x <= 0` are skipped.
    pub log_x: bool,
}

impl Default for Chart {
    fn default() -> Self {
        Self {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            series: Vec::new(),
            hlines: Vec::new(),
            width: DEFAULT_WIDTH,
            height: DEFAULT_HEIGHT,
            x_range: None,
            y_range: None,
            log_x: false,
        }
    }
}

impl Chart {
    /// An empty 720x440 chart with a title and axis labels.
    pub fn new(title: impl Into<String>, x_label: impl Into<String>, y_label: impl Into<String>) -> Self {
        Self { title: title.into(), x_label: x_label.into(), y_label: y_label.into(), ..Self::default() }
    }

    /// Add a data series.
    pub fn series(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }

    /// Add a horizontal reference line.
    pub fn hline(mut self, h: HLine) -> Self {
        self.hlines.push(h);
        self
    }

    /// Set the size in pixels.
    pub fn size(mut self, width: u32, height: u32) -> Self {
        self.width = width;
        self.height = height;
        self
    }

    /// Fix the x range instead of fitting the data.
    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }

    /// Fix the y range instead of fitting the data.
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }

    /// Use a logarithmic (base 10) x axis, with labelled ticks at decades.
    pub fn log_x(mut self, on: bool) -> Self {
        self.log_x = on;
        self
    }

    /// Render as a standalone SVG document (UTF-8, ends with a newline).
    pub fn to_svg(&self) -> String {
        render::render(self)
    }

    /// Render and write to `path` (conventionally `*.svg`).
    pub fn save(&self, path: impl AsRef<std::path::Path>) -> std::io::Result<()> {
        std::fs::write(path, self.to_svg())
    }
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Style {
    /// Solid line.
    #[default]
    Line,
    /// Dashed line (theory curves).
    Dashed,
    /// Markers only (measurements); the marker shape cycles with the series.
    Markers,
    /// Solid line with markers.
    LineMarkers,
}

impl Style {
    /// Whether the style draws a line through the points.
    pub fn has_line(self) -> bool {
        !matches!(self, Style::Markers)
    }

    /// Whether the style draws a marker at each point.
    pub fn has_markers(self) -> bool {
        matches!(self, Style::Markers | Style::LineMarkers)
    }
}

/// One named data series.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry (empty: not listed in the legend).
    pub name: String,
    /// `(x, y)` points in drawing order; non-finite points leave a gap.
    pub points: Vec<(f64, f64)>,
    /// Line / marker style.
    pub style: Style,
    /// Optional `(lower, upper)` absolute y bounds per point, drawn as
    /// vertical error bars with caps. Matched to `points` by index; extra
    /// entries are ignored and non-finite bounds skipped.
    pub y_err: Option<Vec<(f64, f64)>>,
    /// Palette index ([`PALETTE`], cycled) when the colour must mean the same thing in every panel
    /// of a figure; `None`: the series' position in the chart.
    pub colour: Option<usize>,
}

impl Series {
    /// A series with an explicit style.
    pub fn new(name: impl Into<String>, points: impl IntoIterator<Item = (f64, f64)>, style: Style) -> Self {
        Self { name: name.into(), points: points.into_iter().collect(), style, y_err: None, colour: None }
    }

    /// Solid line.
    pub fn line(name: impl Into<String>, points: impl IntoIterator<Item = (f64, f64)>) -> Self {
        Self::new(name, points, Style::Line)
    }

    /// Dashed line, e.g. a theory curve.
    pub fn dashed(name: impl Into<String>, points: impl IntoIterator<Item = (f64, f64)>) -> Self {
        Self::new(name, points, Style::Dashed)
    }

    /// Markers only.
    pub fn markers(name: impl Into<String>, points: impl IntoIterator<Item = (f64, f64)>) -> Self {
        Self::new(name, points, Style::Markers)
    }

    /// Solid line with markers.
    pub fn line_markers(name: impl Into<String>, points: impl IntoIterator<Item = (f64, f64)>) -> Self {
        Self::new(name, points, Style::LineMarkers)
    }

    /// Attach error bars as `(lower, upper)` absolute y bounds per point
    /// (e.g. a 95 % confidence interval).
    pub fn with_errors(mut self, bounds: Vec<(f64, f64)>) -> Self {
        self.y_err = Some(bounds);
        self
    }

    /// Attach symmetric error bars `y - h ..= y + h` from half-widths `h`.
    pub fn with_symmetric_errors(self, half_widths: impl IntoIterator<Item = f64>) -> Self {
        let bounds = self.points.iter().zip(half_widths).map(|(&(_, y), h)| (y - h, y + h)).collect();
        self.with_errors(bounds)
    }

    /// Change the style.
    pub fn with_style(mut self, style: Style) -> Self {
        self.style = style;
        self
    }

    /// Fix the colour to palette entry `index` (cycled), e.g. "random packing" in every panel.
    pub fn with_colour(mut self, index: usize) -> Self {
        self.colour = Some(index);
        self
    }
}

/// A horizontal reference line across the whole plot (e.g. Coulomb `K_a`),
/// with its own legend entry.
#[derive(Debug, Clone, PartialEq)]
pub struct HLine {
    /// Legend entry (empty: not listed).
    pub name: String,
    /// Height in data units.
    pub y: f64,
    /// Dashed instead of solid.
    pub dashed: bool,
    /// Palette index ([`PALETTE`], cycled); `None`: after the chart's series.
    pub colour: Option<usize>,
}

impl HLine {
    /// Solid reference line.
    pub fn new(name: impl Into<String>, y: f64) -> Self {
        Self { name: name.into(), y, dashed: false, colour: None }
    }

    /// Dashed reference line.
    pub fn dashed(name: impl Into<String>, y: f64) -> Self {
        Self { dashed: true, ..Self::new(name, y) }
    }

    /// Fix the colour to palette entry `index` (cycled).
    pub fn with_colour(mut self, index: usize) -> Self {
        self.colour = Some(index);
        self
    }
}

/// Escape `&`, `<`, `>`, `"` and `'` for XML text and attribute values.
/// Control characters that XML 1.0 forbids are dropped.
///
/// ```
/// assert_eq!(rodbox_plot::escape_xml("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
/// ```
pub fn escape_xml(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\t' | '\n' | '\r' => out.push(' '),
            c if (c as u32) < 0x20 => {}
            c => out.push(c),
        }
    }
    out
}
