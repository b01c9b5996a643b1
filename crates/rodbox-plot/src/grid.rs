//! Small multiples: several charts in one SVG, so that curves of very different magnitude (an
//! ordered lattice's passive K and a random packing's) each get an axis of their own instead of
//! one being flattened by the other's scale.

use crate::{escape_xml, Chart};
use std::fmt::Write as _;

/// Height of the figure title band (pixels).
const TITLE_BAND: u32 = 34;

/// Renders `charts` as panels of one SVG document, `columns` per row (at least 1), each panel at
/// the size of the largest chart, with `title` above them (empty: none). Every panel keeps its own
/// axes and legend.
///
/// ```
/// use rodbox_plot::{grid, Chart, Series};
/// let a = Chart::new("a", "x", "y").series(Series::line("s", [(0.0, 1.0), (1.0, 2.0)]));
/// let b = Chart::new("b", "x", "y").series(Series::line("s", [(0.0, 1e3), (1.0, 2e3)]));
/// let svg = grid("two panels", &[a, b], 2);
/// assert_eq!(svg.matches("<svg").count(), 3);
/// ```
pub fn grid(title: &str, charts: &[Chart], columns: usize) -> String {
    let cols = columns.max(1).min(charts.len().max(1));
    let rows = charts.len().div_ceil(cols).max(1);
    let cw = charts.iter().map(|c| c.width).max().unwrap_or(crate::DEFAULT_WIDTH);
    let ch = charts.iter().map(|c| c.height).max().unwrap_or(crate::DEFAULT_HEIGHT);
    let top = if title.is_empty() { 0 } else { TITLE_BAND };
    let (w, h) = (cw * cols as u32, top + ch * rows as u32);
    let mut o = String::with_capacity(64 * 1024);
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="DejaVu Sans, Verdana, Helvetica, Arial, sans-serif">"#
    );
    let _ = writeln!(o, r##"<rect width="100%" height="100%" fill="#ffffff"/>"##);
    if !title.is_empty() {
        let t = escape_xml(title);
        let _ = writeln!(o, "<title>{t}</title>");
        let _ = writeln!(
            o,
            r##"<text x="{}" y="23" font-size="17" font-weight="bold" text-anchor="middle" fill="#222222">{t}</text>"##,
            w / 2
        );
    }
    for (k, c) in charts.iter().enumerate() {
        let (x, y) = ((k % cols) as u32 * cw, top + (k / cols) as u32 * ch);
        o.push_str(&nest(&c.to_svg(), x, y));
    }
    o.push_str("</svg>\n");
    o
}

/// A chart's standalone SVG placed at (x, y) inside another: its root element gets a position.
fn nest(svg: &str, x: u32, y: u32) -> String {
    match svg.strip_prefix("<svg ") {
        Some(rest) => format!("<svg x=\"{x}\" y=\"{y}\" {rest}"),
        None => svg.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Series;

    fn chart(t: &str, scale: f64) -> Chart {
        Chart::new(t, "x", "y").series(Series::line("s", [(0.0, scale), (1.0, 2.0 * scale)]))
    }

    #[test]
    fn panels_are_placed_on_a_grid_with_their_own_axes() {
        let svg = grid("fig", &[chart("a", 1.0), chart("b", 1e3), chart("c", 0.5)], 2);
        assert!(svg.contains(r#"width="1440" height="914""#), "{}", &svg[..200]);
        assert!(svg.contains(r#"<svg x="0" y="34" "#));
        assert!(svg.contains(r#"<svg x="720" y="34" "#));
        assert!(svg.contains(r#"<svg x="0" y="474" "#));
        // each panel scales its own y axis: the 1e3 panel has a tick the others lack
        assert!(svg.contains(">2000<") || svg.contains(">2 000<") || svg.contains(">2k<"), "no own scale");
        assert!(svg.trim_end().ends_with("</svg>"));
    }

    #[test]
    fn clip_ids_stay_unique_across_panels() {
        let svg = grid("", &[chart("a", 1.0), chart("b", 1.0)], 1);
        let ids: Vec<&str> = svg.match_indices("clipPath id=\"").map(|(i, _)| &svg[i + 14..i + 25]).collect();
        assert_eq!(ids.len(), 2);
        assert_ne!(ids[0], ids[1]);
    }
}
