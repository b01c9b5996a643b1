//! The report of a biaxial test: φ_mob, the stresses and the volumetric strain against the axial
//! strain, and the consolidated state.

use super::{fmt_opt, notes, opt3, packing_name};
use crate::biaxial::BiaxialResult;
use crate::scenario::{Outcome, Quantity, ReportFile};
use crate::Curve;
use rodbox_plot::{Chart, HLine, Series};

/// The report of a biaxial test: curves.csv, phi_mob.svg, stresses.svg, volumetric_strain.svg, report.md.
pub fn files(r: &BiaxialResult) -> Vec<ReportFile> {
    let mut files = Vec::new();
    files.push(ReportFile::new("curves.csv", r.curve.to_csv()));
    let eps: Vec<f64> = r.curve.column("axial_strain").unwrap_or_default();
    let col = |n: &str| r.curve.column(n).unwrap_or_default();
    let pc = |v: &[f64]| v.iter().map(|x| 100.0 * x).collect::<Vec<f64>>();
    let e = pc(&eps);
    let mut phi = Chart::new("Biaxial test: mobilised friction angle", "axial strain ε1 (%)", "φ_mob (deg)")
        .series(Series::line("DEM φ_mob = asin((σ1 − σ3)/(σ1 + σ3))", e.iter().copied().zip(col("phi_mob_deg"))))
        .hline(HLine::dashed(format!("peak {:.1}° (smoothed)", r.phi_peak_deg), r.phi_peak_deg))
        .hline(HLine::dashed(format!("residual {:.1}° (last quarter)", r.phi_residual_deg), r.phi_residual_deg));
    phi = phi.hline(HLine::new("paper's direct-shear φ = 45.9°", 45.9));
    files.push(ReportFile::new("phi_mob.svg", phi.to_svg()));
    let st = Chart::new("Biaxial test: stresses", "axial strain ε1 (%)", "stress (kPa)")
        .series(Series::line("σ1 (top wall)", e.iter().copied().zip(col("sigma1_kpa"))))
        .series(Series::line("σ1 (bottom wall)", e.iter().copied().zip(col("sigma1_bottom_kpa"))))
        .series(Series::line("σ3 (side walls)", e.iter().copied().zip(col("sigma3_kpa"))));
    files.push(ReportFile::new("stresses.svg", st.to_svg()));
    let vol = Chart::new(
        "Biaxial test: volumetric strain (compression +)",
        "axial strain ε1 (%)",
        "volumetric strain ε_v (%)",
    )
    .series(Series::line("DEM ε_v = 1 − WH/(W0H0)", e.iter().copied().zip(pc(&col("volumetric_strain")))));
    files.push(ReportFile::new("volumetric_strain.svg", vol.to_svg()));
    let c = &r.consolidation;
    let mut md = String::from("# Biaxial test\n\n");
    if r.partial {
        md.push_str("> **Partial result**: the run was interrupted before the end.\n\n");
    }
    md.push_str(&format!(
        "{} rods (d = {:.1} mm), packing `{}` (packing porosity {:.2} %, {}). Consolidated specimen W0 = {:.4} m, H0 = {:.4} m, porosity {:.2} %, coordination {:.2}; σ3 = {:.3} kPa. Time step {:.3e} s; wall-clock {:.1} s (shear {:.1} s).\n\n",
        r.particles,
        r.spec.diameter * 1e3,
        packing_name(&r.spec.packing),
        100.0 * r.packing_porosity,
        r.packing_porosity_definition,
        r.width_m,
        r.height_m,
        100.0 * c.porosity,
        c.coordination_number,
        r.spec.confining_stress_pa / 1e3,
        r.dt_s,
        r.wall_s,
        r.shear_wall_s
    ));
    md.push_str(&format!(
        "Consolidation: {} after {:.3} s ({} steps); wall stresses left / right / bottom / top = {:.3} / {:.3} / {:.3} / {:.3} kPa (largest error {:.2} %), unbalanced-force ratio {:.2e}.\n\n",
        if c.converged { "converged" } else { "**not converged**" },
        c.time_s,
        c.steps,
        c.sigma_left_kpa,
        c.sigma_right_kpa,
        c.sigma_bottom_kpa,
        c.sigma_top_kpa,
        100.0 * c.max_stress_error,
        c.unbalanced_ratio
    ));
    md.push_str("| quantity | value | implied Rankine K_a / K_p | Jaky K0 |\n|---|---|---|---|\n");
    md.push_str(&format!(
        "| φ_peak (smoothed) | {:.2}° at ε1 = {:.2} % (raw peak {:.2}°, σ1/σ3 = {:.3}) | {} / {} | {} |\n",
        r.phi_peak_deg,
        100.0 * r.axial_strain_at_peak,
        r.phi_raw_peak_deg,
        r.stress_ratio_peak,
        fmt_opt(r.rankine_ka_peak),
        fmt_opt(r.rankine_kp_peak),
        fmt_opt(r.jaky_k0_peak)
    ));
    md.push_str(&format!(
        "| φ_residual (last quarter) | {:.2}° | {} / {} | |\n",
        r.phi_residual_deg,
        fmt_opt(r.rankine_ka_residual),
        fmt_opt(r.rankine_kp_residual)
    ));
    md.push_str(&format!(
        "| dilatancy angle at the peak | {:.2}° | | |\n| volumetric strain at the end | {:.3} % (compression +) | | |\n| porosity at the end | {:.2} % | | |\n\n",
        r.dilatancy_angle_at_peak_deg,
        100.0 * r.volumetric_strain_end,
        100.0 * r.porosity_end
    ));
    md.push_str(&format!(
        "Shear: top wall at {:.3} mm/s (ε̇ = {:.3e} 1/s) to ε1 = {:.3}, {} steps; inertial number I = {:.2e} (σ3, d) — {}. Local damping α = {:.2} while consolidating, {:.2} while shearing; contact dashpots of critical ratio {:.2} where the model has none. Paper (direct-shear fit of its dense hexagonal specimen): φ = 45.9°, Rankine K_a 0.163, K_p 6.10. Run with `--certify` to compare with half speed and a jittered twin.\n",
        1e3 * r.axial_speed_m_per_s,
        r.axial_strain_rate_per_s,
        r.spec.max_axial_strain,
        r.shear_steps,
        r.quasi_static.inertial_number,
        if r.quasi_static.flagged { "**above 1e-3 (flagged)**" } else { "below 1e-3" },
        r.spec.model.local_damping,
        r.spec.loading_local_damping,
        r.spec.contact_damping_ratio
    ));
    md.push_str(
        "\n![phi_mob](phi_mob.svg)\n\n![stresses](stresses.svg)\n\n![volumetric strain](volumetric_strain.svg)\n",
    );
    notes(&mut md, &r.notes);
    files.push(ReportFile::new("report.md", md));
    files
}

impl Outcome for BiaxialResult {
    fn partial(&self) -> bool {
        self.partial
    }
    fn headline(&self) -> String {
        format!(
            "biaxial at σ3 = {:.3} kPa: φ_peak = {:.2}° at ε1 = {:.2} %, φ_residual = {:.2}°, dilatancy at peak {:.2}°, \
             porosity {:.2} % -> {:.2} %; Rankine K_a = {} / K_p = {} (peak), {} / {} (residual), Jaky K0 = {}; I = {:.2e}",
            self.spec.confining_stress_pa / 1e3,
            self.phi_peak_deg,
            100.0 * self.axial_strain_at_peak,
            self.phi_residual_deg,
            self.dilatancy_angle_at_peak_deg,
            100.0 * self.packing_porosity,
            100.0 * self.consolidation.porosity,
            opt3(self.rankine_ka_peak),
            opt3(self.rankine_kp_peak),
            opt3(self.rankine_ka_residual),
            opt3(self.rankine_kp_residual),
            opt3(self.jaky_k0_peak),
            self.quasi_static.inertial_number,
        )
    }
    fn numbers(&self) -> Vec<Quantity> {
        let mut q = self.certified();
        q.extend([
            Quantity::new("axial_strain_at_peak", Some(self.axial_strain_at_peak)),
            Quantity::new("dilatancy_angle_at_peak_deg", Some(self.dilatancy_angle_at_peak_deg)),
            Quantity::new("rankine_ka_peak", self.rankine_ka_peak),
            Quantity::new("rankine_kp_peak", self.rankine_kp_peak),
            Quantity::new("jaky_k0_peak", self.jaky_k0_peak),
        ]);
        q
    }
    /// φ_peak and φ_residual.
    fn certified(&self) -> Vec<Quantity> {
        vec![
            Quantity::new("phi_peak_deg", Some(self.phi_peak_deg)),
            Quantity::new("phi_residual_deg", Some(self.phi_residual_deg)),
        ]
    }
    fn curves(&self) -> Vec<&Curve> {
        vec![&self.curve]
    }
    fn report(&self) -> Vec<ReportFile> {
        files(self)
    }
}
