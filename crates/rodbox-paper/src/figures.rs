//! The paper's figures as SVG text, each panel on its own axes (small multiples) so that no curve
//! is flattened by another's scale: Fig. 3 (direct shear), Fig. 5 (K_h against wall
//! displacement), Figs. 6 to 8 (K_a and K_p against the studied parameter, 95 % intervals and
//! Coulomb's curve).

use crate::plan::{Real, Role, PAPER_PHI_DEG};
use crate::summary::{Paper, PaperData, ShearData};
use rodbox_plot::{grid, Chart, Series};

/// A figure: its file stem and its SVG.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File stem (`fig3_direct_shear` → `fig3_direct_shear.svg` / `.png`).
    pub stem: String,
    /// What it shows, for paper.md.
    pub caption: String,
    /// The SVG document.
    pub svg: String,
}

fn shear_panels(d: &ShearData) -> Option<[Chart; 2]> {
    let r = d.result.as_ref()?;
    let mut tau =
        Chart::new(format!("Shear stress, {}", d.case.name), "shear displacement (mm)", "τ (kPa)").size(560, 380);
    let mut dil =
        Chart::new(format!("Dilation, {}", d.case.name), "shear displacement (mm)", "vertical displacement (mm)")
            .size(560, 380);
    for t in &r.tests {
        let x = t.curve.column("shear_displacement_mm").unwrap_or_default();
        let y = t.curve.column("shear_stress_kpa").unwrap_or_default();
        let v = t.curve.column("vertical_displacement_mm").unwrap_or_default();
        let name = format!("σ {:.2} kPa", t.normal_stress_kpa);
        tau = tau.series(Series::line(name.clone(), x.iter().copied().zip(y)));
        dil = dil.series(Series::line(name, x.into_iter().zip(v)));
    }
    Some([tau, dil])
}

fn envelope(data: &PaperData) -> Chart {
    let mut c = Chart::new("Peak envelope (Mohr–Coulomb)", "normal stress σ (kPa)", "peak τ (kPa)").size(560, 380);
    let mut smax: Real = 0.0;
    for d in &data.shear {
        let Some(r) = &d.result else { continue };
        let pts: Vec<(Real, Real)> = r.tests.iter().map(|t| (t.normal_stress_kpa, t.peak_stress_kpa)).collect();
        smax = pts.iter().map(|p| p.0).fold(smax, Real::max);
        c = c.series(Series::markers(format!("rodbox, {}", d.case.name), pts));
        if let Some(l) = &d.lammps_peaks {
            c = c.series(Series::markers(format!("LAMMPS, {}", d.case.name), l.clone()));
        }
    }
    let t = PAPER_PHI_DEG.to_radians().tan();
    c.series(Series::dashed(format!("paper: τ = σ tan {PAPER_PHI_DEG}°"), [(0.0, 0.0), (smax, smax * t)]))
}

fn fig3(data: &PaperData) -> Figure {
    let mut panels = Vec::new();
    for name in ["paper-rig", "gap-1mm"] {
        if let Some(p) = data.shear.iter().find(|d| d.case.name == name).and_then(shear_panels) {
            panels.extend(p);
        }
    }
    panels.push(envelope(data));
    Figure {
        stem: "fig3_direct_shear".into(),
        caption: "Fig. 3: shear stress and dilation against shear displacement at each normal stress (paper rig, and with a 1 mm gap), and the peak envelope of every rig beside the paper's eq. (4)".into(),
        svg: grid("Direct shear of the dense (hexagonal) packing", &panels, 2),
    }
}

fn trend_figure(data: &PaperData, role: Role, stem: &str, what: &str) -> Option<Figure> {
    let s = data.study(role)?;
    let [ka, kp] = rodbox_study::plots::trend_charts(&s.spec, &s.output.rows);
    let mut panels = vec![ka.size(560, 380), kp.size(560, 380)];
    if let Some(o) = rodbox_study::plots::ordered_kp_chart(&s.spec, &s.output.rows) {
        panels.push(o.size(560, 380));
    }
    Some(Figure {
        stem: stem.into(),
        caption: format!(
            "{}: K_a and K_p (peak) against {what}, mean of the random seeds with 95 % intervals, the ordered packing, and Coulomb's value",
            role.figure()
        ),
        svg: grid(&format!("{}: earth pressure against {what}", role.figure()), &panels, 2),
    })
}

/// Every figure the data allow, in the paper's order, then the failure wedges (`paper` holds the
/// detected surfaces).
pub fn figures(data: &PaperData, paper: &Paper) -> Vec<Figure> {
    let mut out = vec![fig3(data)];
    if let Some(s) = data.study(Role::Packing) {
        out.push(Figure {
            stem: "fig5_kh_curves".into(),
            caption: "Fig. 5: K_h against wall displacement, ordered and random packing, active and passive, each panel on its own axes, with Coulomb's K for φ = 45.9°".into(),
            svg: rodbox_study::plots::curves_svg(&s.spec, &s.runs, &s.results),
        });
    }
    for (role, stem, what) in [
        (Role::Friction, "fig6_friction", "the inter-rod friction angle"),
        (Role::Stiffness, "fig7_stiffness", "the contact stiffness factor"),
        (Role::Diameter, "fig8_diameter", "the rod diameter"),
    ] {
        out.extend(trend_figure(data, role, stem, what));
    }
    for (input, wedge) in data.wedges.iter().zip(&paper.wedges) {
        out.push(Figure {
            stem: format!("wedge_{}", input.direction),
            caption: format!(
                "The backfill at the {} peak: rods coloured by their motion in the wall's direction over the wall's, contacts above the mean force as lines (width ∝ force), the detected failure surface (red, with its slice crossings) and Coulomb's (dashed)",
                input.direction
            ),
            svg: crate::wedge::picture_svg(input, wedge),
        });
    }
    out
}
