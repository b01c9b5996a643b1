//! SVG writer. Everything is laid out with estimated text widths (no font
//! metrics are available without system dependencies) and printed with fixed
//! decimals so the output is byte-for-byte deterministic.

use std::fmt::{self, Write};

use crate::ticks::{
    expand_to_step, format_log_tick, format_tick, log_minor_ticks, log_ticks, nice_step, pow10, ticks_with_step,
};
use crate::{escape_xml, Chart, HLine, Series, Style, PALETTE};

const FONT: &str = "DejaVu Sans, Verdana, Helvetica, Arial, sans-serif";
const TICK_FONT: f64 = 12.0;
const LABEL_FONT: f64 = 13.0;
const TITLE_FONT: f64 = 15.0;
const LEGEND_FONT: f64 = 12.0;
/// Average glyph advance as a fraction of the font size (generous for
/// sans-serif, so estimated boxes rather overshoot than clip).
const CHAR_W: f64 = 0.6;
const TICK_LEN: f64 = 5.0;
const DASH: &str = "7 4";
const TEXT: &str = "#222222";
const FRAME: &str = "#444444";
const GRID: &str = "#e5e5e5";
const MINOR_GRID: &str = "#f3f3f3";
const LINE_W: f64 = 2.0;
const MARKER_SHAPES: usize = 5;

/// Screen coordinate, printed with at most two decimals and never as `-0`.
struct N(f64);

impl fmt::Display for N {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = if self.0.is_finite() { self.0.clamp(-1e6, 1e6) } else { 0.0 };
        let s = format!("{v:.2}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        f.write_str(if s == "-0" { "0" } else { s })
    }
}

fn text_w(s: &str, size: f64) -> f64 {
    s.chars().count() as f64 * size * CHAR_W
}

/// Resolved axis: range, labelled ticks, their labels and minor ticks.
struct Axis {
    lo: f64,
    hi: f64,
    log: bool,
    ticks: Vec<f64>,
    labels: Vec<String>,
    minor: Vec<f64>,
}

impl Axis {
    /// Position of `v` along the axis, 0 at `lo` and 1 at `hi`.
    fn frac(&self, v: f64) -> f64 {
        if self.log {
            (v.log10() - self.lo.log10()) / (self.hi.log10() - self.lo.log10())
        } else {
            (v - self.lo) / (self.hi - self.lo)
        }
    }

    /// Whether `v` can be placed on this axis at all.
    fn accepts(&self, v: f64) -> bool {
        v.is_finite() && (!self.log || v > 0.0)
    }

    /// Whether `v` lies inside the axis range (with a small tolerance).
    fn contains(&self, v: f64) -> bool {
        let f = self.frac(v);
        self.accepts(v) && (-1e-9..=1.0 + 1e-9).contains(&f)
    }

    /// Linear axis; `pad` widens a fitted range by 2 % before rounding it out
    /// to whole ticks.
    fn linear(values: &[f64], fixed: Option<(f64, f64)>, target: usize, pad: bool) -> Axis {
        let (lo, hi, step) = match valid_range(fixed, false) {
            Some((lo, hi)) => (lo, hi, nice_step(lo, hi, target)),
            None => {
                let (mut lo, mut hi) = min_max(values).unwrap_or((0.0, 1.0));
                if !(hi - lo).is_finite() {
                    (lo, hi) = (0.0, 1.0);
                }
                if hi - lo <= 1e-12 * lo.abs().max(hi.abs()) {
                    let c = 0.5 * (lo + hi);
                    let pad = if c == 0.0 { 1.0 } else { 0.1 * c.abs() };
                    (lo, hi) = (c - pad, c + pad);
                }
                if pad {
                    // Keep data and reference lines off the frame, but do not
                    // push a non-negative quantity below zero (or vice versa).
                    let m = 0.02 * (hi - lo);
                    lo = if lo >= 0.0 { (lo - m).max(0.0) } else { lo - m };
                    hi = if hi <= 0.0 { (hi + m).min(0.0) } else { hi + m };
                }
                let step = nice_step(lo, hi, target);
                let (lo, hi) = expand_to_step(lo, hi, step);
                (lo, hi, step)
            }
        };
        let ticks = ticks_with_step(lo, hi, step);
        let labels = ticks.iter().map(|&t| format_tick(t, step)).collect();
        Axis { lo, hi, log: false, ticks, labels, minor: Vec::new() }
    }

    fn log10(values: &[f64], fixed: Option<(f64, f64)>) -> Axis {
        let (lo, hi) = valid_range(fixed, true).unwrap_or_else(|| {
            let (lo, hi) = min_max(values).unwrap_or((1.0, 10.0));
            let k0 = ((lo.log10() + 1e-9).floor() as i32).clamp(-300, 299);
            let k1 = ((hi.log10() - 1e-9).ceil() as i32).clamp(k0 + 1, 300);
            (pow10(k0), pow10(k1))
        });
        let ticks = log_ticks(lo, hi);
        let labels = ticks.iter().map(|&t| format_log_tick(t)).collect();
        Axis { lo, hi, log: true, ticks, labels, minor: log_minor_ticks(lo, hi) }
    }
}

fn valid_range(r: Option<(f64, f64)>, log: bool) -> Option<(f64, f64)> {
    let (a, b) = r?;
    let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
    let ok = lo.is_finite() && hi.is_finite() && hi > lo && (!log || lo > 0.0);
    ok.then_some((lo, hi))
}

fn min_max(values: &[f64]) -> Option<(f64, f64)> {
    let mut it = values.iter().copied();
    let first = it.next()?;
    Some(it.fold((first, first), |(lo, hi), v| (lo.min(v), hi.max(v))))
}

/// Deterministic short id (FNV-1a) so several charts inlined in one HTML page
/// do not share a clip-path id.
fn chart_id(c: &Chart) -> String {
    let mut h: u32 = 0x811c_9dc5;
    for b in c.title.bytes().chain([0]).chain(c.x_label.bytes()).chain([0]).chain(c.y_label.bytes()) {
        h ^= u32::from(b);
        h = h.wrapping_mul(0x0100_0193);
    }
    format!("rbp{h:08x}")
}

/// Plot-area geometry and data-to-screen mapping.
struct Frame {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    xa: Axis,
    ya: Axis,
    /// Width of the widest y tick label, which places the y axis title.
    y_tick_w: f64,
}

impl Frame {
    fn sx(&self, x: f64) -> f64 {
        self.x0 + self.xa.frac(x) * (self.x1 - self.x0)
    }

    fn sy(&self, y: f64) -> f64 {
        self.y1 - self.ya.frac(y) * (self.y1 - self.y0)
    }

    /// Screen position of a data point, or `None` if it cannot be drawn.
    fn map(&self, (x, y): (f64, f64)) -> Option<(f64, f64)> {
        (self.xa.accepts(x) && self.ya.accepts(y)).then(|| (self.sx(x), self.sy(y)))
    }

    fn inside(&self, (x, y): (f64, f64)) -> bool {
        self.xa.contains(x) && self.ya.contains(y)
    }
}

struct LegendEntry {
    name: String,
    colour: &'static str,
    line: bool,
    dashed: bool,
    marker: Option<usize>,
}

fn colour(i: usize) -> &'static str {
    PALETTE[i % PALETTE.len()]
}

pub(crate) fn render(c: &Chart) -> String {
    let w = f64::from(c.width.max(200));
    let h = f64::from(c.height.max(150));
    let (xa, ya) = axes(c, w, h);
    let fr = layout(c, w, h, xa, ya);
    let id = chart_id(c);

    let mut o = String::with_capacity(16 * 1024);
    header(&mut o, c, &fr, &id, w, h);
    grid_lines(&mut o, &fr);

    // Data, clipped to the plot area; markers are drawn after it, unclipped.
    let mut data = DataLayer::default();
    let _ = writeln!(o, r#"<g clip-path="url(#{id})" fill="none">"#);
    for (k, l) in c.hlines.iter().enumerate() {
        draw_hline(&mut o, l, c.series.len() + k, &fr, &mut data);
    }
    for (k, s) in c.series.iter().enumerate() {
        draw_series(&mut o, s, k, &fr, &mut data);
    }
    let _ = writeln!(o, "</g>");
    for layer in &data.markers {
        o.push_str(layer);
    }
    // Reference lines come first in the data, but read better listed last.
    data.legend.rotate_left(c.hlines.iter().filter(|l| !l.name.is_empty()).count());

    frame_and_ticks(&mut o, &fr);
    let xl_y = tick_labels(&mut o, &fr);
    axis_labels(&mut o, c, &fr, xl_y);
    draw_legend(&mut o, &fr, &data.legend, &data.occupied);
    o.push_str("</svg>\n");
    o
}

/// The x axis fits every finite point; the y axis fits what is visible in x:
/// points, error bounds and reference lines.
fn axes(c: &Chart, w: f64, h: f64) -> (Axis, Axis) {
    let xs: Vec<f64> = c
        .series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(|&(x, y)| x.is_finite() && y.is_finite() && (!c.log_x || x > 0.0))
        .map(|p| p.0)
        .collect();
    let xa = if c.log_x {
        Axis::log10(&xs, c.x_range)
    } else {
        let target = ((w - 120.0) / 100.0).round().clamp(2.0, 10.0) as usize;
        Axis::linear(&xs, c.x_range, target, false)
    };
    let mut ys: Vec<f64> = Vec::new();
    for s in &c.series {
        for (i, &(x, y)) in s.points.iter().enumerate() {
            if !(xa.contains(x) && y.is_finite()) {
                continue;
            }
            ys.push(y);
            if let Some(&(lo, hi)) = s.y_err.as_ref().and_then(|e| e.get(i)) {
                ys.extend([lo, hi].into_iter().filter(|v| v.is_finite()));
            }
        }
    }
    ys.extend(c.hlines.iter().map(|l| l.y).filter(|y| y.is_finite()));
    let y_target = ((h - 100.0) / 70.0).round().clamp(2.0, 10.0) as usize;
    let ya = Axis::linear(&ys, c.y_range, y_target, true);
    (xa, ya)
}

/// Margins sized from the estimated widths of the tick labels and the axis titles.
fn layout(c: &Chart, w: f64, h: f64, xa: Axis, ya: Axis) -> Frame {
    let y_tick_w = ya.labels.iter().map(|l| text_w(l, TICK_FONT)).fold(0.0, f64::max);
    let first_x_w = xa.labels.first().map_or(0.0, |l| text_w(l, TICK_FONT));
    let last_x_w = xa.labels.last().map_or(0.0, |l| text_w(l, TICK_FONT));
    let y_label_band = if c.y_label.is_empty() { 0.0 } else { 8.0 + LABEL_FONT + 2.0 };
    let left = (TICK_LEN + 4.0 + y_tick_w + y_label_band + 8.0).max(first_x_w / 2.0 + 6.0);
    let right = (last_x_w / 2.0 + 6.0).max(18.0);
    let top = if c.title.is_empty() { 14.0 } else { 42.0 };
    let x_label_band = if c.x_label.is_empty() { 0.0 } else { 8.0 + LABEL_FONT };
    let bottom = TICK_LEN + 3.0 + TICK_FONT + x_label_band + 10.0;
    let x0 = left;
    let x1 = (w - right).max(x0 + 20.0);
    let y0 = top;
    let y1 = (h - bottom).max(y0 + 20.0);
    Frame { x0, x1, y0, y1, xa, ya, y_tick_w }
}

/// The `<svg>` element, the title, the white background and the plot area's clip path.
fn header(o: &mut String, c: &Chart, fr: &Frame, id: &str, w: f64, h: f64) {
    let title = escape_xml(&c.title);
    // `write!` into a String cannot fail; results are ignored on purpose.
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="{FONT}">"#,
        w = N(w),
        h = N(h)
    );
    if !title.is_empty() {
        let _ = writeln!(o, "<title>{title}</title>");
    }
    let _ = writeln!(o, r##"<rect width="100%" height="100%" fill="#ffffff"/>"##);
    let _ = writeln!(
        o,
        r#"<defs><clipPath id="{id}"><rect x="{}" y="{}" width="{}" height="{}"/></clipPath></defs>"#,
        N(fr.x0),
        N(fr.y0),
        N(fr.x1 - fr.x0),
        N(fr.y1 - fr.y0)
    );
}

/// Minor (log) grid lines, then the grid at every labelled tick.
fn grid_lines(o: &mut String, fr: &Frame) {
    let (x0, x1, y0, y1) = (fr.x0, fr.x1, fr.y0, fr.y1);
    if !fr.xa.minor.is_empty() {
        let _ = writeln!(o, r#"<g stroke="{MINOR_GRID}" stroke-width="1">"#);
        for &t in &fr.xa.minor {
            let x = fr.sx(t);
            let _ = writeln!(o, r#"<line x1="{0}" y1="{1}" x2="{0}" y2="{2}"/>"#, N(x), N(y0), N(y1));
        }
        let _ = writeln!(o, "</g>");
    }
    let _ = writeln!(o, r#"<g stroke="{GRID}" stroke-width="1">"#);
    for &t in &fr.xa.ticks {
        let x = fr.sx(t);
        let _ = writeln!(o, r#"<line x1="{0}" y1="{1}" x2="{0}" y2="{2}"/>"#, N(x), N(y0), N(y1));
    }
    for &t in &fr.ya.ticks {
        let y = fr.sy(t);
        let _ = writeln!(o, r#"<line x1="{1}" y1="{0}" x2="{2}" y2="{0}"/>"#, N(y), N(x0), N(x1));
    }
    let _ = writeln!(o, "</g>");
}

/// What drawing the data leaves for later: the legend entries, the screen
/// points occupied by data (to place the legend) and the unclipped marker layers.
#[derive(Default)]
struct DataLayer {
    legend: Vec<LegendEntry>,
    occupied: Vec<(f64, f64)>,
    markers: Vec<String>,
}

fn draw_hline(o: &mut String, l: &HLine, default_colour: usize, fr: &Frame, data: &mut DataLayer) {
    let col = colour(l.colour.unwrap_or(default_colour));
    let (x0, x1) = (fr.x0, fr.x1);
    if l.y.is_finite() {
        let y = fr.sy(l.y);
        let dash = if l.dashed { format!(r#" stroke-dasharray="{DASH}""#) } else { String::new() };
        let _ = writeln!(
            o,
            r#"<line x1="{1}" y1="{0}" x2="{2}" y2="{0}" stroke="{col}" stroke-width="1.6"{dash}/>"#,
            N(y),
            N(x0),
            N(x1)
        );
        if fr.ya.contains(l.y) {
            let n = ((x1 - x0) / 8.0).ceil() as usize;
            data.occupied.extend((0..=n).map(|i| (x0 + (x1 - x0) * i as f64 / n as f64, y)));
        }
    }
    if !l.name.is_empty() {
        data.legend.push(LegendEntry { name: l.name.clone(), colour: col, line: true, dashed: l.dashed, marker: None });
    }
}

fn draw_series(o: &mut String, s: &Series, k: usize, fr: &Frame, data: &mut DataLayer) {
    let col = colour(s.colour.unwrap_or(k));
    let shape = s.colour.unwrap_or(k) % MARKER_SHAPES;
    if let Some(err) = &s.y_err {
        draw_error_bars(o, s, err, col, fr, &mut data.occupied);
    }
    if s.style.has_line() {
        draw_lines(o, s, col, fr, &mut data.occupied);
    }
    data.occupied.extend(s.points.iter().filter(|&&p| fr.inside(p)).filter_map(|&p| fr.map(p)));

    // Markers are drawn unclipped (so points on the frame show whole),
    // but only for points inside the axis ranges.
    if s.style.has_markers() {
        let mut m = String::new();
        for &p in s.points.iter().filter(|&&p| fr.inside(p)) {
            if let Some((x, y)) = fr.map(p) {
                marker(&mut m, shape, x, y);
            }
        }
        if !m.is_empty() {
            data.markers.push(format!("<g fill=\"{col}\" stroke=\"#ffffff\" stroke-width=\"0.8\">\n{m}</g>\n"));
        }
    }

    if !s.name.is_empty() {
        data.legend.push(LegendEntry {
            name: s.name.clone(),
            colour: col,
            line: s.style.has_line(),
            dashed: s.style == Style::Dashed,
            marker: s.style.has_markers().then_some(shape),
        });
    }
}

fn draw_error_bars(
    o: &mut String,
    s: &Series,
    err: &[(f64, f64)],
    col: &str,
    fr: &Frame,
    occupied: &mut Vec<(f64, f64)>,
) {
    let mut bars = String::new();
    for (&(x, _), &(lo, hi)) in s.points.iter().zip(err) {
        if !(fr.xa.contains(x) && lo.is_finite() && hi.is_finite()) {
            continue;
        }
        let sx = fr.sx(x);
        let (a, b) = (fr.sy(lo), fr.sy(hi));
        let _ = write!(bars, "M{0},{1}V{2}M{3},{1}H{4}M{3},{2}H{4}", N(sx), N(a), N(b), N(sx - 4.0), N(sx + 4.0));
        occupied.extend([(sx, a), (sx, b), (sx, 0.5 * (a + b))]);
    }
    if !bars.is_empty() {
        let _ = writeln!(o, r#"<path class="errorbars" stroke="{col}" stroke-width="1.3" d="{bars}"/>"#);
    }
}

/// One polyline per run of drawable points.
fn draw_lines(o: &mut String, s: &Series, col: &str, fr: &Frame, occupied: &mut Vec<(f64, f64)>) {
    let screen: Vec<Option<(f64, f64)>> = s.points.iter().map(|&p| fr.map(p)).collect();
    let dash = if s.style == Style::Dashed { format!(r#" stroke-dasharray="{DASH}""#) } else { String::new() };
    for run in screen.split(|p| p.is_none()) {
        let run: Vec<(f64, f64)> = run.iter().flatten().copied().collect();
        match run.len() {
            0 => {}
            1 if !s.style.has_markers() => {
                // An isolated point would be invisible as a line.
                let _ = writeln!(o, r#"<circle cx="{}" cy="{}" r="2.2" fill="{col}"/>"#, N(run[0].0), N(run[0].1));
            }
            1 => {}
            _ => {
                let pts: Vec<String> = run.iter().map(|&(x, y)| format!("{},{}", N(x), N(y))).collect();
                let _ = writeln!(
                    o,
                    r#"<polyline stroke="{col}" stroke-width="{LINE_W}" stroke-linejoin="round" stroke-linecap="round"{dash} points="{}"/>"#,
                    pts.join(" ")
                );
                for pair in run.windows(2) {
                    let ((ax, ay), (bx, by)) = (pair[0], pair[1]);
                    let n = (((bx - ax).hypot(by - ay) / 8.0).ceil() as usize).min(500);
                    occupied.extend((1..n).map(|i| {
                        let t = i as f64 / n as f64;
                        (ax + t * (bx - ax), ay + t * (by - ay))
                    }));
                }
            }
        }
    }
}

/// The plot frame and the tick marks (minor ones shorter).
fn frame_and_ticks(o: &mut String, fr: &Frame) {
    let (x0, x1, y0, y1) = (fr.x0, fr.x1, fr.y0, fr.y1);
    let _ = writeln!(
        o,
        r#"<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="{FRAME}" stroke-width="1"/>"#,
        N(x0),
        N(y0),
        N(x1 - x0),
        N(y1 - y0)
    );
    let mut tick_path = String::new();
    for &t in &fr.xa.ticks {
        let _ = write!(tick_path, "M{},{}v{}", N(fr.sx(t)), N(y1), N(TICK_LEN));
    }
    for &t in &fr.xa.minor {
        let _ = write!(tick_path, "M{},{}v{}", N(fr.sx(t)), N(y1), N(TICK_LEN * 0.6));
    }
    for &t in &fr.ya.ticks {
        let _ = write!(tick_path, "M{},{}h{}", N(x0), N(fr.sy(t)), N(-TICK_LEN));
    }
    if !tick_path.is_empty() {
        let _ = writeln!(o, r#"<path stroke="{FRAME}" stroke-width="1" fill="none" d="{tick_path}"/>"#);
    }
}

/// Tick labels (x labels thinned if they would collide); returns the baseline
/// of the x tick labels, below which the x axis title goes.
fn tick_labels(o: &mut String, fr: &Frame) -> f64 {
    let (x0, x1, y1) = (fr.x0, fr.x1, fr.y1);
    let max_xw = fr.xa.labels.iter().map(|l| text_w(l, TICK_FONT)).fold(0.0, f64::max);
    let n_x = fr.xa.ticks.len().max(1) as f64;
    let every = (((max_xw + 10.0) * n_x / (x1 - x0)).ceil() as usize).max(1);
    let _ = writeln!(o, r#"<g font-size="{}" fill="{TEXT}">"#, N(TICK_FONT));
    let xl_y = y1 + TICK_LEN + 3.0 + TICK_FONT;
    for (i, (&t, l)) in fr.xa.ticks.iter().zip(&fr.xa.labels).enumerate() {
        if i % every == 0 {
            let _ = writeln!(
                o,
                r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
                N(fr.sx(t)),
                N(xl_y),
                escape_xml(l)
            );
        }
    }
    for (&t, l) in fr.ya.ticks.iter().zip(&fr.ya.labels) {
        let _ = writeln!(
            o,
            r#"<text x="{}" y="{}" text-anchor="end">{}</text>"#,
            N(x0 - TICK_LEN - 4.0),
            N(fr.sy(t) + 0.35 * TICK_FONT),
            escape_xml(l)
        );
    }
    let _ = writeln!(o, "</g>");
    xl_y
}

/// The x and y axis titles and the chart title.
fn axis_labels(o: &mut String, c: &Chart, fr: &Frame, xl_y: f64) {
    let (x0, x1, y0, y1) = (fr.x0, fr.x1, fr.y0, fr.y1);
    if !c.x_label.is_empty() {
        let _ = writeln!(
            o,
            r#"<text x="{}" y="{}" font-size="{}" fill="{TEXT}" text-anchor="middle">{}</text>"#,
            N(0.5 * (x0 + x1)),
            N(xl_y + 8.0 + LABEL_FONT),
            N(LABEL_FONT),
            escape_xml(&c.x_label)
        );
    }
    if !c.y_label.is_empty() {
        let bx = x0 - TICK_LEN - 4.0 - fr.y_tick_w - 8.0 - 0.25 * LABEL_FONT;
        let by = 0.5 * (y0 + y1);
        let _ = writeln!(
            o,
            r#"<text transform="translate({},{}) rotate(-90)" font-size="{}" fill="{TEXT}" text-anchor="middle">{}</text>"#,
            N(bx),
            N(by),
            N(LABEL_FONT),
            escape_xml(&c.y_label)
        );
    }
    let title = escape_xml(&c.title);
    if !title.is_empty() {
        let _ = writeln!(
            o,
            r#"<text x="{}" y="{}" font-size="{}" font-weight="bold" fill="{TEXT}" text-anchor="middle">{title}</text>"#,
            N(0.5 * (x0 + x1)),
            N(14.0 + 0.8 * TITLE_FONT),
            N(TITLE_FONT)
        );
    }
}

/// Append one marker of the given shape centred at `(x, y)`.
fn marker(o: &mut String, shape: usize, x: f64, y: f64) {
    let _ = match shape % MARKER_SHAPES {
        0 => writeln!(o, r#"<circle cx="{}" cy="{}" r="3.6"/>"#, N(x), N(y)),
        1 => writeln!(o, r#"<rect x="{}" y="{}" width="6.6" height="6.6"/>"#, N(x - 3.3), N(y - 3.3)),
        2 => writeln!(
            o,
            r#"<path d="M{},{}L{},{}L{},{}Z"/>"#,
            N(x),
            N(y - 4.4),
            N(x + 4.2),
            N(y + 2.8),
            N(x - 4.2),
            N(y + 2.8)
        ),
        3 => writeln!(
            o,
            r#"<path d="M{},{}L{},{}L{},{}L{},{}Z"/>"#,
            N(x),
            N(y - 4.6),
            N(x + 4.0),
            N(y),
            N(x),
            N(y + 4.6),
            N(x - 4.0),
            N(y)
        ),
        _ => writeln!(
            o,
            r#"<path d="M{},{}L{},{}L{},{}Z"/>"#,
            N(x),
            N(y + 4.4),
            N(x + 4.2),
            N(y - 2.8),
            N(x - 4.2),
            N(y - 2.8)
        ),
    };
}

/// Legend box in whichever corner of the plot area covers the fewest data
/// points (ties: top-right, top-left, bottom-right, bottom-left).
fn draw_legend(o: &mut String, fr: &Frame, entries: &[LegendEntry], occupied: &[(f64, f64)]) {
    if entries.is_empty() {
        return;
    }
    const ROW: f64 = 18.0;
    const PAD: f64 = 8.0;
    const SAMPLE: f64 = 28.0;
    const INSET: f64 = 8.0;
    let text_max = entries.iter().map(|e| text_w(&e.name, LEGEND_FONT)).fold(0.0, f64::max);
    let bw = PAD + SAMPLE + 6.0 + text_max + PAD;
    let bh = entries.len() as f64 * ROW + 8.0;
    let corners = [
        (fr.x1 - INSET - bw, fr.y0 + INSET),
        (fr.x0 + INSET, fr.y0 + INSET),
        (fr.x1 - INSET - bw, fr.y1 - INSET - bh),
        (fr.x0 + INSET, fr.y1 - INSET - bh),
    ];
    let covered = |(bx, by): (f64, f64)| {
        occupied
            .iter()
            .filter(|&&(x, y)| x >= bx - 4.0 && x <= bx + bw + 4.0 && y >= by - 4.0 && y <= by + bh + 4.0)
            .count()
    };
    let mut best = corners[0];
    let mut best_n = covered(best);
    for &c in &corners[1..] {
        let n = covered(c);
        if n < best_n {
            best = c;
            best_n = n;
        }
    }
    let (bx, by) = best;
    let _ = writeln!(o, r#"<g class="legend" font-size="{}">"#, N(LEGEND_FONT));
    let _ = writeln!(
        o,
        r##"<rect x="{}" y="{}" width="{}" height="{}" rx="3" fill="#ffffff" fill-opacity="0.9" stroke="#bbbbbb" stroke-width="1"/>"##,
        N(bx),
        N(by),
        N(bw),
        N(bh)
    );
    for (i, e) in entries.iter().enumerate() {
        let cy = by + 4.0 + ROW * (i as f64 + 0.5);
        let sx0 = bx + PAD;
        if e.line {
            let dash = if e.dashed { format!(r#" stroke-dasharray="{DASH}""#) } else { String::new() };
            let _ = writeln!(
                o,
                r#"<line x1="{0}" y1="{2}" x2="{1}" y2="{2}" stroke="{3}" stroke-width="{LINE_W}"{dash}/>"#,
                N(sx0),
                N(sx0 + SAMPLE),
                N(cy),
                e.colour
            );
        }
        if let Some(shape) = e.marker {
            let mut m = String::new();
            marker(&mut m, shape, sx0 + SAMPLE / 2.0, cy);
            let _ =
                writeln!(o, "<g fill=\"{}\" stroke=\"#ffffff\" stroke-width=\"0.8\">{}</g>", e.colour, m.trim_end());
        }
        let _ = writeln!(
            o,
            r#"<text x="{}" y="{}" fill="{TEXT}">{}</text>"#,
            N(sx0 + SAMPLE + 6.0),
            N(cy + 0.35 * LEGEND_FONT),
            escape_xml(&e.name)
        );
    }
    let _ = writeln!(o, "</g>");
}
