//! The failure wedge behind the wall, from the rods' displacement field at the active and passive
//! peaks — what the paper does not show and no DEM package gives built in.
//!
//! A wedge that slides on a plane moves with the wall while the soil beyond the plane stays put,
//! so along each horizontal slice of the backfill the rods' displacement in the wall's direction,
//! divided by the wall's own displacement, falls from about 1 to about 0 across the band. The
//! detected surface is the straight line fitted through those half-way crossings, slice by slice;
//! its inclination to the horizontal is compared with Coulomb's 45° + φ/2 (active) or 45° − φ/2
//! (passive), at the paper's φ and at the φ the element test mobilises. A fit with fewer than four
//! crossings or R² below [`MIN_R2`] is reported as no planar band.

use crate::plan::Real;
use rodbox_plot::escape_xml;
use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// Horizontal slices of the backfill in which the crossing is sought.
pub const SLICES: usize = 10;
/// The fraction of the wall's displacement that marks the band.
pub const CROSSING: Real = 0.5;
/// Smallest R² of the line fit for a planar band.
pub const MIN_R2: Real = 0.6;

/// Rod centres and radii (m).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Rods {
    /// x (m), the retaining wall on the right.
    pub x: Vec<Real>,
    /// y (m), the floor at 0.
    pub y: Vec<Real>,
    /// Radii (m).
    pub r: Vec<Real>,
}

/// One branch's states: at rest and at the peak.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WedgeInput {
    /// `active` or `passive`.
    pub direction: String,
    /// The rods at rest (before the wall moves).
    pub at_rest: Rods,
    /// The rods at the branch's peak (active: smallest K, passive: largest).
    pub peak: Rods,
    /// Wall displacement at the peak over the backfill height (signed dH/H).
    pub ratio_at_peak: Real,
    /// K_h at the peak.
    pub k_at_peak: Real,
    /// Backfill height H (m).
    pub height_m: Real,
    /// Box width: the wall's position at rest (m).
    pub width_m: Real,
}

impl WedgeInput {
    fn active(&self) -> bool {
        self.direction == "active"
    }
    /// The wall's displacement at the peak (m, magnitude).
    pub fn wall_displacement_m(&self) -> Real {
        (self.ratio_at_peak * self.height_m).abs()
    }
    /// Each rod's displacement in the wall's direction of motion over the wall's (−).
    pub fn relative_motion(&self) -> Vec<Real> {
        let sign = if self.active() { 1.0 } else { -1.0 };
        let u = self.wall_displacement_m().max(Real::MIN_POSITIVE);
        self.peak.x.iter().zip(&self.at_rest.x).map(|(p, r)| sign * (p - r) / u).collect()
    }
}

/// The detected failure surface of one branch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Wedge {
    /// `active` or `passive`.
    pub direction: String,
    /// |dH/H| at the peak.
    pub ratio_at_peak: Real,
    /// Half-way crossings (distance from the wall m, height m), one per slice where found.
    pub crossings: Vec<(Real, Real)>,
    /// Inclination of the fitted surface to the horizontal (deg), when the band is planar.
    pub inclination_deg: Option<Real>,
    /// R² of the line fit.
    pub r2: Option<Real>,
    /// Where the surface reaches the top: distance from the wall over H.
    pub surface_distance_ratio: Option<Real>,
    /// Where the surface meets the base: distance from the wall over H (0 for a plane through
    /// the wall's toe, as Coulomb's; a band that starts away from the toe is a diffuse decay of
    /// the motion rather than a wedge sliding on a plane from the toe).
    #[serde(default)]
    pub base_distance_ratio: Option<Real>,
    /// Coulomb's inclination at the paper's φ (45° ± φ/2).
    pub coulomb_deg: Real,
    /// Coulomb's inclination at the element test's φ, when it ran.
    pub coulomb_element_deg: Option<Real>,
}

/// Coulomb's inclination of the failure plane to the horizontal (deg).
pub fn coulomb_inclination_deg(active: bool, phi_deg: Real) -> Real {
    if active {
        45.0 + 0.5 * phi_deg
    } else {
        45.0 - 0.5 * phi_deg
    }
}

/// The half-way crossing along one slice: rods sorted by distance from the wall, their relative
/// motion averaged over bins two mean diameters wide, and the first bin below [`CROSSING`] that
/// the next two bins confirm (linearly interpolated from the bin before).
fn crossing(mut pts: Vec<(Real, Real)>, bin: Real) -> Option<Real> {
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let last = pts.last()?.0;
    let nb = (last / bin).ceil().max(1.0) as usize;
    let mut sum = vec![0.0; nb];
    let mut cnt = vec![0usize; nb];
    for (s, m) in &pts {
        let k = ((s / bin) as usize).min(nb - 1);
        sum[k] += m;
        cnt[k] += 1;
    }
    let mean: Vec<Option<Real>> = sum.iter().zip(&cnt).map(|(s, &c)| (c > 0).then(|| s / c as Real)).collect();
    let below = |k: usize| mean.get(k).copied().flatten().is_some_and(|m| m < CROSSING);
    let first_above = mean.iter().position(|m| m.is_some_and(|m| m >= CROSSING))?;
    let k =
        (first_above + 1..nb).find(|&k| below(k) && (k + 1 >= nb || below(k + 1)) && (k + 2 >= nb || below(k + 2)))?;
    let (m1, m0) = (mean[k]?, mean[k - 1].unwrap_or(1.0));
    let t = if m0 > m1 { ((m0 - CROSSING) / (m0 - m1)).clamp(0.0, 1.0) } else { 0.5 };
    Some(bin * ((k - 1) as Real + 0.5 + t))
}

/// Least squares y = a + b·s: (a, b, R²).
fn line_fit(p: &[(Real, Real)]) -> Option<(Real, Real, Real)> {
    let n = p.len() as Real;
    let (ms, my) = (p.iter().map(|q| q.0).sum::<Real>() / n, p.iter().map(|q| q.1).sum::<Real>() / n);
    let sss: Real = p.iter().map(|q| (q.0 - ms).powi(2)).sum();
    let syy: Real = p.iter().map(|q| (q.1 - my).powi(2)).sum();
    let ssy: Real = p.iter().map(|q| (q.0 - ms) * (q.1 - my)).sum();
    (sss > 0.0 && syy > 0.0).then(|| (my - ssy / sss * ms, ssy / sss, ssy * ssy / (sss * syy)))
}

/// Detects the failure surface of one branch.
pub fn detect(input: &WedgeInput, phi_paper_deg: Real, phi_element_deg: Option<Real>) -> Wedge {
    let h = input.height_m;
    let motion = input.relative_motion();
    let d_mean = 2.0 * input.at_rest.r.iter().sum::<Real>() / input.at_rest.r.len().max(1) as Real;
    let mut crossings = Vec::new();
    for slice in 0..SLICES {
        let (lo, hi) = (h * slice as Real / SLICES as Real, h * (slice + 1) as Real / SLICES as Real);
        let pts: Vec<(Real, Real)> = (0..motion.len())
            .filter(|&i| (lo..hi).contains(&input.at_rest.y[i]))
            .map(|i| (input.width_m - input.at_rest.x[i], motion[i]))
            .collect();
        if let Some(s) = crossing(pts, 2.0 * d_mean) {
            crossings.push((s, 0.5 * (lo + hi)));
        }
    }
    let fit = (crossings.len() >= 4).then(|| line_fit(&crossings)).flatten();
    let planar = fit.filter(|f| f.2 >= MIN_R2 && f.1 > 0.0);
    let active = input.active();
    Wedge {
        direction: input.direction.clone(),
        ratio_at_peak: input.ratio_at_peak.abs(),
        inclination_deg: planar.map(|f| f.1.atan().to_degrees()),
        r2: fit.map(|f| f.2),
        surface_distance_ratio: planar.map(|(a, b, _)| (h - a) / b / h),
        base_distance_ratio: planar.map(|(a, b, _)| -a / b / h),
        crossings,
        coulomb_deg: coulomb_inclination_deg(active, phi_paper_deg),
        coulomb_element_deg: phi_element_deg.map(|p| coulomb_inclination_deg(active, p)),
    }
}

/// Overlapping pairs at a state (i, j, overlap m), by a cell list of one largest diameter.
pub fn overlaps(rods: &Rods) -> Vec<(usize, usize, Real)> {
    let n = rods.x.len();
    let cell = 2.0 * rods.r.iter().copied().fold(0.0, Real::max);
    if n == 0 || cell <= 0.0 {
        return Vec::new();
    }
    let key = |i: usize| ((rods.x[i] / cell).floor() as i64, (rods.y[i] / cell).floor() as i64);
    let mut grid: std::collections::HashMap<(i64, i64), Vec<usize>> = std::collections::HashMap::new();
    for i in 0..n {
        grid.entry(key(i)).or_default().push(i);
    }
    let mut out = Vec::new();
    for i in 0..n {
        let (cx, cy) = key(i);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for &j in grid.get(&(cx + dx, cy + dy)).map_or(&[][..], |v| v.as_slice()) {
                    if j <= i {
                        continue;
                    }
                    let d = (rods.x[i] - rods.x[j]).hypot(rods.y[i] - rods.y[j]);
                    let ov = rods.r[i] + rods.r[j] - d;
                    if ov > 0.0 {
                        out.push((i, j, ov));
                    }
                }
            }
        }
    }
    out
}

/// Viridis at `t` in [0, 1] (five stops, linear between them).
fn viridis(t: Real) -> String {
    const STOPS: [(u8, u8, u8); 5] = [(68, 1, 84), (59, 82, 139), (33, 145, 140), (94, 201, 98), (253, 231, 37)];
    let t = t.clamp(0.0, 1.0) * 4.0;
    let k = (t.floor() as usize).min(3);
    let f = t - k as Real;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let mix = |x: u8, y: u8| (x as Real + f * (y as Real - x as Real)).round() as u8;
    format!("#{:02x}{:02x}{:02x}", mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The backfill at the peak: rods coloured by their motion in the wall's direction over the wall's
/// displacement (0 to 1), force chains as lines whose width grows with the contact overlap (the
/// normal force of the linear law), the detected surface (red) and Coulomb's (dashed).
pub fn picture_svg(input: &WedgeInput, wedge: &Wedge) -> String {
    let (w_m, h_m) = (input.width_m, input.height_m * 1.15);
    let scale = 1200.0 / w_m;
    let (top, left) = (48.0, 10.0);
    let (pw, ph) = (w_m * scale, h_m * scale);
    let sx = |x: Real| left + x * scale;
    let sy = |y: Real| top + ph - y * scale;
    let mut o = String::new();
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{:.0}" height="{:.0}" font-family="DejaVu Sans, sans-serif" font-size="13">"#,
        pw + 2.0 * left,
        ph + top + 64.0
    );
    let _ = writeln!(o, r##"<rect width="100%" height="100%" fill="#ffffff"/>"##);
    let title = format!(
        "Backfill at the {} peak (|dH/H| = {:.4}, K_h = {:.3})",
        input.direction,
        input.ratio_at_peak.abs(),
        input.k_at_peak
    );
    let _ = writeln!(o, r#"<text x="{left}" y="22" font-size="16" font-weight="bold">{}</text>"#, escape_xml(&title));
    let motion = input.relative_motion();
    let p = &input.peak;
    for i in 0..p.x.len() {
        let _ = writeln!(
            o,
            r#"<circle cx="{:.2}" cy="{:.2}" r="{:.2}" fill="{}"/>"#,
            sx(p.x[i]),
            sy(p.y[i]),
            p.r[i] * scale,
            viridis(motion[i])
        );
    }
    let ov = overlaps(p);
    let mean = ov.iter().map(|c| c.2).sum::<Real>() / ov.len().max(1) as Real;
    let max = ov.iter().map(|c| c.2).fold(0.0, Real::max);
    let _ = writeln!(o, r##"<g stroke="#000000" stroke-linecap="round" stroke-opacity="0.75">"##);
    for &(i, j, d) in ov.iter().filter(|c| c.2 > mean) {
        let wpx = 0.4 + 3.0 * d / max;
        let _ = writeln!(
            o,
            r#"<line x1="{:.2}" y1="{:.2}" x2="{:.2}" y2="{:.2}" stroke-width="{wpx:.2}"/>"#,
            sx(p.x[i]),
            sy(p.y[i]),
            sx(p.x[j]),
            sy(p.y[j])
        );
    }
    let _ = writeln!(o, "</g>");
    let wall_x = input.width_m + input.ratio_at_peak * input.height_m;
    let _ = writeln!(
        o,
        r##"<line x1="{0:.2}" y1="{1:.2}" x2="{0:.2}" y2="{2:.2}" stroke="#444444" stroke-width="4"/>"##,
        sx(wall_x),
        sy(0.0),
        sy(h_m)
    );
    // Coulomb's plane runs from the wall's toe; the detected one along its fitted line.
    let line = |(s0, s1): (Real, Real), style: &str| {
        format!(
            r#"<line x1="{:.2}" y1="{:.2}" x2="{:.2}" y2="{:.2}" {style}/>"#,
            sx(input.width_m - s0),
            sy(0.0),
            sx(input.width_m - s1),
            sy(input.height_m)
        )
    };
    let coulomb_run = input.height_m / wedge.coulomb_deg.to_radians().tan();
    let _ =
        writeln!(o, "{}", line((0.0, coulomb_run), r##"stroke="#000000" stroke-width="2" stroke-dasharray="8 5""##));
    if let (Some(base), Some(top)) = (wedge.base_distance_ratio, wedge.surface_distance_ratio) {
        let h = input.height_m;
        let _ = writeln!(o, "{}", line((base * h, top * h), r##"stroke="#D55E00" stroke-width="3""##));
    }
    for &(s, y) in &wedge.crossings {
        let _ = writeln!(
            o,
            r##"<circle cx="{:.2}" cy="{:.2}" r="4" fill="#D55E00" stroke="#ffffff"/>"##,
            sx(input.width_m - s),
            sy(y)
        );
    }
    legend(&mut o, wedge, left, top + ph + 22.0);
    o.push_str("</svg>\n");
    o
}

fn legend(o: &mut String, wedge: &Wedge, left: Real, y: Real) {
    for k in 0..=10 {
        let t = k as Real / 10.0;
        let _ = writeln!(
            o,
            r#"<rect x="{:.1}" y="{:.1}" width="16" height="12" fill="{}"/>"#,
            left + 16.0 * k as Real,
            y - 10.0,
            viridis(t)
        );
    }
    let detected = match wedge.inclination_deg {
        Some(t) => format!("detected surface {t:.1}° (R² {:.2})", wedge.r2.unwrap_or(Real::NAN)),
        None => "no planar band detected".into(),
    };
    let line1 = "colour: rod motion in the wall's direction / the wall's displacement, 0 (or less) to 1 (or more)";
    let line2 = format!(
        "red: {detected}; dashed: Coulomb {:.1}° (φ 45.9°); lines: contacts above the mean force, width ∝ force",
        wedge.coulomb_deg
    );
    let _ = writeln!(o, r#"<text x="{:.1}" y="{:.1}">{}</text>"#, left + 190.0, y, escape_xml(line1));
    let _ = writeln!(o, r#"<text x="{:.1}" y="{:.1}">{}</text>"#, left + 190.0, y + 18.0, escape_xml(&line2));
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A jittered lattice whose rods inside a wedge of inclination `deg` moved with the wall by
    /// `u` (plus 10 % noise) and the others not at all.
    fn synthetic(active: bool, deg: Real) -> WedgeInput {
        synthetic_from(active, deg, 0.0)
    }

    /// The same with the planted plane meeting the base `base` (m) away from the wall's toe.
    fn synthetic_from(active: bool, deg: Real, base: Real) -> WedgeInput {
        let (d, cols, rows) = (0.006, 100, 20);
        let mut rest = Rods::default();
        let mut peak = Rods::default();
        let width = cols as Real * d;
        let height = rows as Real * d * 0.87;
        let u = 0.001;
        let sign = if active { 1.0 } else { -1.0 };
        let mut seed = 12345u64;
        let mut noise = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 11) as Real / (1u64 << 53) as Real - 0.5) * 0.2
        };
        for j in 0..rows {
            for i in 0..cols {
                let x = (i as Real + 0.5 + 0.5 * (j % 2) as Real) * d;
                let y = (j as Real * 0.87 + 0.5) * d;
                if x > width {
                    continue;
                }
                let inside = y > (width - base - x) * deg.to_radians().tan();
                rest.x.push(x);
                rest.y.push(y);
                rest.r.push(0.5 * d);
                peak.x.push(x + sign * u * (if inside { 1.0 } else { 0.0 } + noise()));
                peak.y.push(y);
                peak.r.push(0.5 * d);
            }
        }
        WedgeInput {
            direction: if active { "active" } else { "passive" }.into(),
            at_rest: rest,
            peak,
            ratio_at_peak: sign * u / height,
            k_at_peak: 0.3,
            height_m: height,
            width_m: width,
        }
    }

    #[test]
    fn a_planted_wedge_is_found_at_its_angle() {
        for (active, deg) in [(true, 67.95), (false, 22.05), (true, 55.0), (false, 35.0)] {
            let w = detect(&synthetic(active, deg), 45.9, Some(22.7));
            let t = w.inclination_deg.unwrap_or_else(|| panic!("no band found for {deg}°: {w:?}"));
            assert!((t - deg).abs() < 2.5, "planted {deg}°, found {t:.2}°");
            assert!(w.r2.unwrap() > 0.95);
            // planted through the wall's toe: the fitted surface meets the base near the wall
            let base = w.base_distance_ratio.expect("a base distance with the band");
            assert!(base.abs() < 0.25, "planted from the toe, base at {base:.3} H");
        }
    }

    #[test]
    fn a_field_without_a_band_is_not_called_a_wedge() {
        let mut s = synthetic(true, 60.0);
        // every rod moves by the same noise-free fraction: no crossing anywhere
        s.peak.x = s.at_rest.x.iter().map(|x| x + 0.2 * s.wall_displacement_m()).collect();
        let w = detect(&s, 45.9, None);
        assert!(w.inclination_deg.is_none() && w.crossings.is_empty(), "{w:?}");
    }

    #[test]
    fn coulomb_planes() {
        assert!((coulomb_inclination_deg(true, 30.0) - 60.0).abs() < 1e-12);
        assert!((coulomb_inclination_deg(false, 30.0) - 30.0).abs() < 1e-12);
    }

    #[test]
    fn overlaps_match_the_all_pairs_oracle() {
        let mut s = synthetic(true, 60.0).peak;
        for (k, r) in s.r.iter_mut().enumerate() {
            *r *= 1.0 + 0.03 * ((k % 7) as Real / 7.0);
        }
        let mut fast = overlaps(&s);
        let mut naive = Vec::new();
        for i in 0..s.x.len() {
            for j in i + 1..s.x.len() {
                let ov = s.r[i] + s.r[j] - (s.x[i] - s.x[j]).hypot(s.y[i] - s.y[j]);
                if ov > 0.0 {
                    naive.push((i, j, ov));
                }
            }
        }
        fast.sort_by_key(|a| (a.0, a.1));
        assert!(!naive.is_empty());
        assert_eq!(fast, naive);
    }

    #[test]
    fn the_picture_has_every_rod_and_the_surfaces() {
        // planted away from the toe, so a surface drawn from the toe would miss the crossings
        let s = synthetic_from(false, 22.05, 0.1);
        let w = detect(&s, 45.9, None);
        let base = w.base_distance_ratio.expect("a band") * s.height_m;
        assert!((base - 0.1).abs() < 0.03, "planted 0.1 m from the toe, found {base:.3} m");
        let svg = picture_svg(&s, &w);
        assert_eq!(svg.matches("<circle").count(), s.peak.x.len() + w.crossings.len());
        assert!(svg.contains("stroke-dasharray") && svg.contains("#D55E00"));
        // the drawn surface is the fitted line: every crossing lies close to it on screen
        let red = svg.lines().find(|l| l.starts_with("<line") && l.contains("#D55E00")).expect("the detected surface");
        let num = |k: &str| -> Real {
            let a = red.find(&format!(" {k}=\"")).unwrap() + k.len() + 3;
            red[a..a + red[a..].find('"').unwrap()].parse().unwrap()
        };
        let (x1, y1, x2, y2) = (num("x1"), num("y1"), num("x2"), num("y2"));
        for c in svg.lines().filter(|l| l.starts_with("<circle") && l.contains("#D55E00")) {
            let get = |k: &str| -> Real {
                let a = c.find(&format!(" {k}=\"")).unwrap() + k.len() + 3;
                c[a..a + c[a..].find('"').unwrap()].parse().unwrap()
            };
            let (px, py) = (get("cx"), get("cy"));
            let dist = ((x2 - x1) * (y1 - py) - (x1 - px) * (y2 - y1)).abs() / (x2 - x1).hypot(y2 - y1);
            assert!(dist < 15.0, "crossing ({px}, {py}) is {dist:.1} px off the drawn surface");
        }
    }
}
