//! Rendering tests: well-formed output, escaping, gaps, determinism, error bars.

use rodbox_plot::{escape_xml, Chart, HLine, Series, Style};

/// Minimal structural XML check: balanced, properly nested tags, quoted
/// attributes, no stray `<` or `&` in text. Returns the element names in
/// document order.
fn check_xml(doc: &str) -> Result<Vec<String>, String> {
    let mut stack: Vec<String> = Vec::new();
    let mut names = Vec::new();
    let mut rest = doc;
    let mut seen_root = false;
    while !rest.is_empty() {
        let Some(lt) = rest.find('<') else {
            check_text(rest)?;
            if !rest.trim().is_empty() {
                return Err("text after root".into());
            }
            break;
        };
        let text = &rest[..lt];
        check_text(text)?;
        if stack.is_empty() && !text.trim().is_empty() {
            return Err(format!("text outside root: {text:?}"));
        }
        rest = &rest[lt..];
        let gt = rest.find('>').ok_or("unterminated tag")?;
        let tag = &rest[1..gt];
        rest = &rest[gt + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            let open = stack.pop().ok_or_else(|| format!("unopened </{name}>"))?;
            if open != name.trim() {
                return Err(format!("<{open}> closed by </{name}>"));
            }
            continue;
        }
        if tag.starts_with('?') || tag.starts_with('!') {
            continue;
        }
        let self_closing = tag.ends_with('/');
        let body = tag.trim_end_matches('/');
        let name_end = body.find(char::is_whitespace).unwrap_or(body.len());
        let name = &body[..name_end];
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-') {
            return Err(format!("bad element name in <{tag}>"));
        }
        check_attrs(&body[name_end..])?;
        if stack.is_empty() {
            if seen_root {
                return Err("second root element".into());
            }
            seen_root = true;
        }
        names.push(name.to_string());
        if !self_closing {
            stack.push(name.to_string());
        }
    }
    if let Some(open) = stack.pop() {
        return Err(format!("<{open}> never closed"));
    }
    if !seen_root {
        return Err("no root".into());
    }
    Ok(names)
}

fn check_text(t: &str) -> Result<(), String> {
    let mut rest = t;
    while let Some(i) = rest.find('&') {
        rest = &rest[i + 1..];
        let end = rest.find(';').ok_or("& without ;")?;
        let ent = &rest[..end];
        let ok = matches!(ent, "amp" | "lt" | "gt" | "quot" | "apos") || (ent.starts_with('#') && ent.len() > 1);
        if !ok {
            return Err(format!("unknown entity &{ent};"));
        }
    }
    if t.contains('>') {
        // Legal in XML text, but our writer always escapes it.
        return Err("raw > in text".into());
    }
    Ok(())
}

fn check_attrs(mut s: &str) -> Result<(), String> {
    let mut seen = Vec::new();
    loop {
        s = s.trim_start();
        if s.is_empty() {
            return Ok(());
        }
        let eq = s.find('=').ok_or_else(|| format!("attribute without value: {s}"))?;
        let name = s[..eq].trim();
        if name.is_empty() || name.contains(char::is_whitespace) {
            return Err(format!("bad attribute name {name:?}"));
        }
        if seen.contains(&name.to_string()) {
            return Err(format!("duplicate attribute {name}"));
        }
        seen.push(name.to_string());
        let after = &s[eq + 1..];
        let q = after.chars().next().ok_or("missing value")?;
        if q != '"' && q != '\'' {
            return Err(format!("unquoted attribute {name}"));
        }
        let close = after[1..].find(q).ok_or("unterminated attribute")?;
        let value = &after[1..1 + close];
        if value.contains('<') {
            return Err(format!("< in attribute {name}"));
        }
        check_text(value)?;
        s = &after[close + 2..];
    }
}

fn full_chart() -> Chart {
    let pts: Vec<(f64, f64)> = (0..20).map(|i| (i as f64 * 0.1, (i as f64).sqrt())).collect();
    Chart::new("K_h vs dH/H", "dH/H", "K_h")
        .series(Series::line("DEM", pts.clone()))
        .series(Series::dashed("theory", pts.iter().map(|&(x, y)| (x, 0.9 * y))))
        .series(Series::markers("runs", pts.iter().step_by(3).copied()))
        .series(Series::line_markers("fit", pts.iter().map(|&(x, y)| (x, y + 0.5))))
        .hline(HLine::dashed("Coulomb K_a", 1.5))
        .hline(HLine::new("K_0", 2.0))
}

#[test]
fn output_is_well_formed_xml() {
    let svg = full_chart().to_svg();
    let names = check_xml(&svg).unwrap_or_else(|e| panic!("{e}\n{svg}"));
    assert_eq!(names[0], "svg");
    assert!(svg.contains(r#"xmlns="http://www.w3.org/2000/svg""#));
    assert!(names.iter().any(|n| n == "polyline"));
    assert!(svg.ends_with("</svg>\n"));
}

#[test]
fn checker_rejects_broken_xml() {
    assert!(check_xml("<svg><g></svg>").is_err());
    assert!(check_xml("<svg><text>a < b</text></svg>").is_err());
    assert!(check_xml("<svg><text>a & b</text></svg>").is_err());
    assert!(check_xml(r#"<svg a=1/>"#).is_err());
    assert!(check_xml(r#"<svg a="1"/>"#).is_ok());
}

#[test]
fn default_size_is_720_by_440() {
    let c = Chart::new("", "", "");
    assert_eq!((c.width, c.height), (720, 440));
    assert!(c.to_svg().contains(r#"width="720" height="440""#));
    let svg = c.size(400, 300).to_svg();
    assert!(svg.contains(r#"viewBox="0 0 400 300""#));
}

#[test]
fn all_text_is_escaped() {
    let nasty = r#"a<b>&"c"'d"#;
    let c = Chart::new(nasty, nasty, nasty)
        .series(Series::line(nasty, vec![(0.0, 0.0), (1.0, 1.0)]))
        .hline(HLine::new(nasty, 0.5));
    let svg = c.to_svg();
    check_xml(&svg).unwrap_or_else(|e| panic!("{e}\n{svg}"));
    assert!(!svg.contains(nasty));
    let escaped = escape_xml(nasty);
    assert_eq!(escaped, "a&lt;b&gt;&amp;&quot;c&quot;&apos;d");
    // title element + title text + x label + y label + 2 legend entries
    assert_eq!(svg.matches(escaped.as_str()).count(), 6);
}

#[test]
fn unicode_labels_pass_through() {
    let svg = Chart::new("σ_h / σ_v", "φ (deg)", "τ (kPa)").to_svg();
    assert!(svg.contains("σ_h / σ_v") && svg.contains("φ (deg)") && svg.contains("τ (kPa)"));
}

#[test]
fn nan_points_split_the_line() {
    let pts = vec![(0.0, 0.0), (1.0, 1.0), (2.0, f64::NAN), (3.0, 3.0), (f64::INFINITY, 1.0), (4.0, 2.0), (5.0, 1.0)];
    let svg = Chart::new("gaps", "x", "y").series(Series::line("s", pts)).to_svg();
    check_xml(&svg).unwrap();
    assert_eq!(svg.matches("<polyline").count(), 2, "{svg}");
    // The isolated point (3, 3) is drawn as a dot, not lost.
    assert_eq!(svg.matches("<circle").count(), 1);
    assert!(!svg.contains("NaN") && !svg.contains("inf"));
}

#[test]
fn infinite_points_do_not_stretch_the_range() {
    let svg = Chart::new("", "", "")
        .series(Series::markers("m", vec![(0.0, 0.0), (1.0, f64::NEG_INFINITY), (1.0, 1.0)]))
        .to_svg();
    check_xml(&svg).unwrap();
    assert_eq!(svg.matches("<circle").count(), 2 + 1); // 2 points + legend
    assert!(svg.contains(">1.0</text>"));
}

#[test]
fn empty_and_single_point_charts_render() {
    for c in [
        Chart::new("empty", "x", "y"),
        Chart::new("empty log", "x", "y").log_x(true),
        Chart::new("one", "x", "y").series(Series::markers("p", vec![(2.0, 5.0)])),
        Chart::new("zero", "x", "y").series(Series::line("p", vec![(0.0, 0.0)])),
        Chart::new("all nan", "x", "y").series(Series::line("p", vec![(f64::NAN, f64::NAN)])),
        Chart::new("flat", "x", "y").series(Series::line("p", vec![(0.0, 1.0), (1.0, 1.0)])),
        Chart::new("one log", "x", "y").series(Series::line("p", vec![(5.0, 1.0)])).log_x(true),
        Chart::new("bad ranges", "x", "y")
            .x_range(1.0, 1.0)
            .y_range(f64::NAN, 2.0)
            .series(Series::line("p", vec![(0.0, 1.0), (1.0, 2.0)])),
        Chart::new("tiny", "x", "y").size(1, 1),
    ] {
        let svg = c.to_svg();
        check_xml(&svg).unwrap_or_else(|e| panic!("{}: {e}\n{svg}", c.title));
        assert!(svg.contains("<text"), "{}: no tick labels", c.title);
        assert!(!svg.contains("NaN") && !svg.contains("inf"), "{}", c.title);
    }
}

#[test]
fn output_is_deterministic() {
    let a = full_chart().to_svg();
    let b = full_chart().to_svg();
    assert_eq!(a, b);
    assert_eq!(a, full_chart().clone().to_svg());
    // Coordinates use at most two decimals.
    for num in a.split(|c: char| !(c.is_ascii_digit() || c == '.')).filter(|s| s.contains('.')) {
        let decimals = num.rsplit('.').next().unwrap().len();
        assert!(decimals <= 2 || num.starts_with("0.0"), "{num}");
    }
}

#[test]
fn error_bars_are_drawn() {
    let pts = vec![(20.0, 0.49), (30.0, 0.33), (40.0, 0.22)];
    let bounds = vec![(0.45, 0.53), (0.30, 0.36), (f64::NAN, 0.25)];
    let svg =
        Chart::new("K_a", "phi (deg)", "K_a").series(Series::markers("DEM", pts.clone()).with_errors(bounds)).to_svg();
    check_xml(&svg).unwrap();
    let bars = svg.lines().find(|l| l.contains(r#"class="errorbars""#)).expect("error bar path");
    // Two finite intervals, each a vertical stroke plus two caps.
    assert_eq!(bars.matches('V').count(), 2);
    assert_eq!(bars.matches('H').count(), 4);
    // The y range grows to include the bounds.
    assert!(svg.contains(">0.55</text>") || svg.contains(">0.6</text>"), "{svg}");

    let no_err = Chart::new("", "", "").series(Series::markers("DEM", pts.clone())).to_svg();
    assert!(!no_err.contains("errorbars"));

    let sym = Series::markers("s", pts).with_symmetric_errors([0.1, 0.1, 0.1]);
    assert_eq!(sym.y_err.as_ref().unwrap()[1], (0.33 - 0.1, 0.33 + 0.1));
}

#[test]
fn log_axis_labels_decades() {
    let pts: Vec<(f64, f64)> =
        [0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0].into_iter().map(|s| (s, 1.0 / (1.0 + s))).collect();
    let mut with_bad = pts.clone();
    with_bad.push((0.0, 1.0)); // not drawable on a log axis
    with_bad.push((-1.0, 1.0));
    let svg =
        Chart::new("stiffness", "k / k_ref", "K").series(Series::line_markers("DEM", with_bad)).log_x(true).to_svg();
    check_xml(&svg).unwrap();
    for label in [">0.1</text>", ">1</text>", ">10</text>", ">100</text>"] {
        assert!(svg.contains(label), "missing {label}\n{svg}");
    }
    assert_eq!(svg.matches("<circle").count(), 7 + 1); // 7 points + legend sample
    assert_eq!(svg.matches("<polyline").count(), 1);
}

#[test]
fn fixed_ranges_clip_and_filter() {
    let svg = Chart::new("", "", "")
        .series(Series::markers("m", vec![(0.0, 0.0), (0.5, 0.5), (5.0, 5.0)]))
        .x_range(0.0, 1.0)
        .y_range(0.0, 1.0)
        .to_svg();
    assert_eq!(svg.matches("<circle").count(), 2 + 1); // 2 visible + legend
    assert!(svg.contains(">0.2</text>") && svg.contains(">1.0</text>"));
    assert!(svg.contains("clip-path=\"url(#"));
}

#[test]
fn legend_lists_named_items_only() {
    let svg = Chart::new("", "", "")
        .series(Series::line("", vec![(0.0, 0.0), (1.0, 1.0)]))
        .series(Series::new("shown", vec![(0.0, 1.0), (1.0, 0.0)], Style::Dashed))
        .hline(HLine::dashed("ref", 0.5))
        .to_svg();
    let legend = &svg[svg.find("class=\"legend\"").expect("legend")..];
    assert_eq!(legend.matches("<text").count(), 2);
    assert!(legend.find(">shown<").unwrap() < legend.find(">ref<").unwrap());
    let no_legend = Chart::new("", "", "").series(Series::line("", vec![(0.0, 0.0), (1.0, 1.0)])).to_svg();
    assert!(!no_legend.contains("legend"));
}

#[test]
fn palette_cycles() {
    let mut c = Chart::new("", "", "");
    for i in 0..9 {
        c = c.series(Series::line(format!("s{i}"), vec![(0.0, i as f64), (1.0, i as f64)]));
    }
    let svg = c.to_svg();
    check_xml(&svg).unwrap();
    let first = rodbox_plot::PALETTE[0];
    // series 0 and 7 share the first colour: two polylines + two legend lines
    assert_eq!(svg.matches(&format!("stroke=\"{first}\"")).count(), 4);
}
