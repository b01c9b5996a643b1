//! The report of a direct shear test: shear stress and dilation against the shear displacement,
//! the Mohr-Coulomb envelope of the peaks.

use crate::direct_shear::DirectShearResult;
use crate::scenario::{Outcome, Quantity, ReportFile};
use crate::Curve;
use rodbox_plot::{Chart, Series};

/// The report of a direct shear test: curves.csv, shear_stress.svg, dilation.svg, envelope.svg, report.md.
pub fn files(r: &DirectShearResult) -> Vec<ReportFile> {
    let mut files = Vec::new();
    let mut csv = String::new();
    for (k, t) in r.tests.iter().enumerate() {
        if k == 0 {
            csv.push_str(&format!("normal_stress_kpa,{}\n", t.curve.columns.join(",")));
        }
        for row in &t.curve.rows {
            let cells: Vec<String> = row.iter().map(|v| format!("{v:.6e}")).collect();
            csv.push_str(&format!("{},{}\n", t.normal_stress_kpa, cells.join(",")));
        }
    }
    files.push(ReportFile::new("curves.csv", csv));
    let mut tau = Chart::new("Direct shear: shear stress", "shear displacement (mm)", "shear stress τ (kPa)");
    let mut dil = Chart::new(
        "Direct shear: platen displacement (+ = dilation)",
        "shear displacement (mm)",
        "vertical displacement (mm)",
    );
    for t in &r.tests {
        let u = t.curve.column("shear_displacement_mm").unwrap_or_default();
        let s = t.curve.column("shear_stress_kpa").unwrap_or_default();
        let v = t.curve.column("vertical_displacement_mm").unwrap_or_default();
        let name = format!("σ_n = {:.2} kPa", t.normal_stress_kpa);
        tau = tau.series(Series::line(name.clone(), u.iter().copied().zip(s)));
        dil = dil.series(Series::line(name, u.into_iter().zip(v)));
    }
    files.push(ReportFile::new("shear_stress.svg", tau.to_svg()));
    files.push(ReportFile::new("dilation.svg", dil.to_svg()));
    let mut env =
        Chart::new("Mohr-Coulomb envelope of the peaks", "normal stress σ_n (kPa)", "peak shear stress τ (kPa)");
    let pts: Vec<(f64, f64)> = r.tests.iter().map(|t| (t.normal_stress_kpa, t.peak_stress_kpa)).collect();
    env = env.series(Series::markers("DEM peaks", pts.clone()));
    if let Some(mc) = &r.mohr_coulomb {
        let smax = pts.iter().map(|p| p.0).fold(0.0, f64::max);
        let line = (0..=20).map(|k| {
            let s = smax * k as f64 / 20.0;
            (s, s * mc.phi_deg.to_radians().tan() + mc.c_kpa)
        });
        env = env.series(Series::dashed(format!("fit φ = {:.1}°, c = {:.1} kPa", mc.phi_deg, mc.c_kpa), line));
        let paper = (0..=20).map(|k| {
            let s = smax * k as f64 / 20.0;
            (s, s * 45.9_f64.to_radians().tan())
        });
        env = env.series(Series::dashed("paper: τ = σ tan 45.9°", paper));
    }
    files.push(ReportFile::new("envelope.svg", env.to_svg()));
    let mut md = String::from("# Direct shear test\n\n");
    if r.partial {
        md.push_str("> **Partial result**: the run was interrupted before the end.\n\n");
    }
    md.push_str(&format!(
        "{} rods in a split box of width {:.1} mm, split at {:.2} mm; wall-clock {:.1} s.\n\n",
        r.n_particles,
        r.box_width_m * 1e3,
        r.split_height_m * 1e3,
        r.wall_s
    ));
    md.push_str("| σ_n (kPa) | peak τ (kPa) | at u (mm) | residual τ (kPa) | max dilation (mm) | inertial number | quasi-static |\n|---|---|---|---|---|---|---|\n");
    for t in &r.tests {
        md.push_str(&format!(
            "| {:.2} | {:.2} | {:.2} | {:.2} | {:.3} | {:.1e} | {} |\n",
            t.normal_stress_kpa,
            t.peak_stress_kpa,
            t.peak_displacement_mm,
            t.residual_stress_kpa,
            t.max_dilation_mm,
            t.quasi_static.inertial_number,
            if t.quasi_static.flagged { "**no (flagged)**" } else { "yes" }
        ));
    }
    if let Some(mc) = &r.mohr_coulomb {
        md.push_str(&format!(
            "\nMohr-Coulomb fit of the peaks: **φ = {:.1}° ± {:.1}°, c = {:.1} kPa** (R² = {:.4}); through the origin φ = {}°. The paper reports τ = σ tan 45.9°.\n",
            mc.phi_deg,
            mc.phi_std_err_deg,
            mc.c_kpa,
            mc.r_squared,
            r.phi_origin_deg.map_or("-".into(), |v| format!("{v:.1}"))
        ));
    }
    md.push_str("\n![shear stress](shear_stress.svg)\n\n![dilation](dilation.svg)\n\n![envelope](envelope.svg)\n\nSee docs/validation.md for why the default rig does not reach the paper's 45.9°.\n");
    files.push(ReportFile::new("report.md", md));
    files
}

impl Outcome for DirectShearResult {
    fn partial(&self) -> bool {
        self.partial
    }
    fn headline(&self) -> String {
        let mc = serde_json::to_value(self.mohr_coulomb).map(|v| v.to_string()).unwrap_or_default();
        format!("Mohr-Coulomb: {mc}")
    }
    fn numbers(&self) -> Vec<Quantity> {
        vec![
            Quantity::new("phi_deg", self.mohr_coulomb.map(|m| m.phi_deg)),
            Quantity::new("c_kpa", self.mohr_coulomb.map(|m| m.c_kpa)),
            Quantity::new("phi_origin_deg", self.phi_origin_deg),
        ]
    }
    /// φ of the peak envelope, then the peak stress of each test.
    fn certified(&self) -> Vec<Quantity> {
        let peaks = self.tests.iter().map(|t| {
            Quantity::new(format!("peak_stress_kpa at {:.2} kPa", t.normal_stress_kpa), Some(t.peak_stress_kpa))
        });
        std::iter::once(Quantity::new("phi_deg", self.mohr_coulomb.map(|m| m.phi_deg))).chain(peaks).collect()
    }
    fn curves(&self) -> Vec<&Curve> {
        self.tests.iter().map(|t| &t.curve).collect()
    }
    fn report(&self) -> Vec<ReportFile> {
        files(self)
    }
}
