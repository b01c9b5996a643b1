//! The report of a retaining-wall test: the K_h curves, the pressure profiles and a table of
//! K0, K_a, K_p beside Coulomb, Rankine and Jaky.

use super::{fmt_opt, notes, opt3, packing_name};
use crate::scenario::{Outcome, Quantity, ReportFile};
use crate::wall::WallTestResult;
use crate::Curve;
use rodbox_plot::{Chart, HLine, Series};

/// The K_h–dH/H chart of a wall test.
pub fn wall_chart(r: &WallTestResult, title: &str) -> Chart {
    let mut c = Chart::new(title, "wall displacement ratio dH/H (-)", "K_h = 2F/(γH²t) (-)");
    for b in &r.branches {
        let x = b.curve.column("displacement_ratio").unwrap_or_default();
        let y = b.curve.column("k_h").unwrap_or_default();
        c = c.series(Series::line(format!("DEM {}", b.direction), x.into_iter().zip(y)));
    }
    if let Some(ka) = r.coulomb_ka {
        c = c.hline(HLine::dashed(
            format!("Coulomb K_a = {ka:.3} (φ = {:.1}°, δ = {:.1}°)", r.spec.theory.phi_deg, r.delta_deg),
            ka,
        ));
    }
    if let Some(kp) = r.coulomb_kp {
        if r.branches.iter().any(|b| b.direction == "passive") {
            c = c.hline(HLine::dashed(format!("Coulomb K_p = {kp:.2}"), kp));
        }
    }
    c.hline(HLine::new(format!("DEM K0 = {:.3}", r.k0), r.k0))
}

/// The report of a wall test: curves.csv, k_h.svg, profile.svg, report.md.
pub fn files(r: &WallTestResult) -> Vec<ReportFile> {
    let mut files = Vec::new();
    let mut csv =
        String::from("branch,displacement_ratio,k_h,wall_force_n,resultant_height_ratio,wall_vertical_force_n\n");
    for b in &r.branches {
        for row in &b.curve.rows {
            let fv = row.get(4).copied().unwrap_or(0.0);
            csv.push_str(&format!(
                "{},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e}\n",
                b.direction, row[0], row[1], row[2], row[3], fv
            ));
        }
    }
    files.push(ReportFile::new("curves.csv", csv));
    files.push(ReportFile::new(
        "k_h.svg",
        wall_chart(r, "Lateral earth pressure coefficient vs wall displacement").to_svg(),
    ));
    let mut prof = Chart::new("Horizontal pressure on the wall", "σ_h (kPa)", "depth below the backfill surface (m)");
    let pts = |c: &crate::Curve| {
        let d = c.column("depth_m").unwrap_or_default();
        let s = c.column("sigma_h_kpa").unwrap_or_default();
        s.into_iter().zip(d.into_iter().map(|z| -z)).collect::<Vec<_>>()
    };
    prof = prof.series(Series::line_markers("at rest", pts(&r.k0_profile)));
    for b in &r.branches {
        prof = prof.series(Series::line_markers(format!("end of {}", b.direction), pts(&b.profile)));
    }
    files.push(ReportFile::new("profile.svg", prof.to_svg()));
    let mut md = String::new();
    md.push_str("# Retaining-wall test\n\n");
    if r.partial {
        md.push_str("> **Partial result**: the run was interrupted before the end.\n\n");
    }
    md.push_str(&format!(
        "{} rods (d = {:.1} mm), packing `{}`, backfill H = {:.4} m, W = {:.3} m, γ = {:.0} N/m³, settled porosity {:.2} % (interior window), packing porosity {:.2} % ({}). Time step {:.3e} s; wall-clock {:.1} s.\n\n",
        r.particles,
        r.spec.diameter * 1e3,
        packing_name(&r.spec.packing),
        r.height_m,
        r.width_m,
        r.unit_weight_n_per_m3,
        100.0 * r.settled_porosity,
        100.0 * r.packing_porosity,
        r.packing_porosity_definition,
        r.dt_s,
        r.wall_s
    ));
    md.push_str("| quantity | DEM | theory |\n|---|---|---|\n");
    md.push_str(&format!("| K0 (at rest) | {:.3} | Jaky 1 - sin φ = {:.3} |\n", r.k0, r.jaky_k0));
    md.push_str(&format!(
        "| K_a (large displacement) | {} | Coulomb {} / Rankine {:.3} |\n",
        fmt_opt(r.ka),
        fmt_opt(r.coulomb_ka),
        r.rankine_ka
    ));
    md.push_str(&format!(
        "| K_p peak (smoothed) | {} | Coulomb {} / Rankine {:.3} |\n",
        fmt_opt(r.kp_peak),
        fmt_opt(r.coulomb_kp),
        r.rankine_kp
    ));
    md.push_str(&format!("| K_p at large displacement | {} | |\n\n", fmt_opt(r.kp_residual)));
    md.push_str(&format!(
        "Theory for φ = {:.1}° and wall friction δ = {:.1}°.\n\n",
        r.spec.theory.phi_deg, r.delta_deg
    ));
    md.push_str("| branch | speed (mm/s) | to dH/H | inertial number I | I ≤ 1e-3 | steps | wall-clock (s) |\n|---|---|---|---|---|---|---|\n");
    for b in &r.branches {
        let last = b.curve.rows.last().map_or(0.0, |x| x[0]);
        md.push_str(&format!(
            "| {} | {:.2} | {:.4} | {:.2e} | {} | {} | {:.1} |\n",
            b.direction,
            b.speed_m_per_s * 1e3,
            last,
            b.quasi_static.inertial_number,
            if b.quasi_static.flagged { "**no (flagged)**" } else { "yes" },
            b.steps,
            b.wall_s
        ));
    }
    md.push_str(&format!(
        "\nDamping: settling with local damping α = {:.2}; the branches with α = {:.2} and contact dashpots (critical ratio {:.2} where the model has none). \
         I ≤ 1e-3 is necessary, not sufficient, for a rate-independent result: with PFC's α = 0.7 while the wall moved, halving the passive speed changed K_p by a third (docs/validation.md). \
         Run with `--certify` to check this run against half speed and against its own chaotic scatter.\n",
        r.spec.model.local_damping, r.spec.loading_local_damping, r.spec.contact_damping_ratio
    ));
    md.push_str("\n![K_h vs dH/H](k_h.svg)\n\n![pressure profile](profile.svg)\n");
    notes(&mut md, &r.notes);
    files.push(ReportFile::new("report.md", md));
    files
}

impl Outcome for WallTestResult {
    fn partial(&self) -> bool {
        self.partial
    }
    fn headline(&self) -> String {
        format!(
            "K0 = {:.3}, K_a = {}, K_p peak = {}, K_p residual = {} (Coulomb K_a = {}, K_p = {})",
            self.k0,
            opt3(self.ka),
            opt3(self.kp_peak),
            opt3(self.kp_residual),
            opt3(self.coulomb_ka),
            opt3(self.coulomb_kp),
        )
    }
    fn numbers(&self) -> Vec<Quantity> {
        let mut q = vec![Quantity::new("k0", Some(self.k0))];
        q.extend(self.certified());
        q.push(Quantity::new("coulomb_ka", self.coulomb_ka));
        q.push(Quantity::new("coulomb_kp", self.coulomb_kp));
        q
    }
    /// K_a, K_p peak, K_p residual.
    fn certified(&self) -> Vec<Quantity> {
        vec![
            Quantity::new("ka", self.ka),
            Quantity::new("kp_peak", self.kp_peak),
            Quantity::new("kp_residual", self.kp_residual),
        ]
    }
    fn curves(&self) -> Vec<&Curve> {
        std::iter::once(&self.k0_profile).chain(self.branches.iter().flat_map(|b| [&b.curve, &b.profile])).collect()
    }
    fn report(&self) -> Vec<ReportFile> {
        files(self)
    }
}
