//! Writing scenario results: result.json, curves.csv, report.md and SVG plots.
//!
//! Files are written atomically (temporary file, then rename), so an interrupted run never
//! leaves a half-written file behind.

use anyhow::{Context, Result};
use rodbox_plot::{Chart, HLine, Series};
use rodbox_scenarios::biaxial::BiaxialResult;
use rodbox_scenarios::direct_shear::DirectShearResult;
use rodbox_scenarios::wall::WallTestResult;
use rodbox_scenarios::ScenarioResult;
use serde::Serialize;
use std::path::Path;

/// Writes `text` to `path` atomically.
pub fn write_atomic(path: &Path, text: &str) -> Result<()> {
    let tmp = path.with_extension(format!("{}.tmp", path.extension().and_then(|e| e.to_str()).unwrap_or("")));
    std::fs::write(&tmp, text).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))?;
    Ok(())
}

/// The envelope of every result.json: the rodbox version beside the result's own fields (which
/// include `partial` and `wall_s`).
#[derive(Serialize)]
pub struct Envelope<'a, T: Serialize> {
    /// rodbox version.
    pub rodbox_version: &'a str,
    /// The result (inputs echoed inside).
    #[serde(flatten)]
    pub result: &'a T,
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("n/a".into(), |x| format!("{x:.3}"))
}

/// Writes every output of a scenario into `dir`.
pub fn write_scenario(dir: &Path, res: &ScenarioResult) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    match res {
        ScenarioResult::RetainingWall(r) => write_wall(dir, res, r),
        ScenarioResult::DirectShear(r) => write_shear(dir, res, r),
        ScenarioResult::Biaxial(r) => write_biaxial(dir, res, r),
    }
}

/// The text of a scenario's result.json.
pub fn envelope_json(res: &ScenarioResult) -> Result<String> {
    Ok(serde_json::to_string_pretty(&Envelope { rodbox_version: env!("CARGO_PKG_VERSION"), result: res })?)
}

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

fn write_wall(dir: &Path, res: &ScenarioResult, r: &WallTestResult) -> Result<()> {
    write_atomic(&dir.join("result.json"), &envelope_json(res)?)?;
    let mut csv = String::from("branch,displacement_ratio,k_h,wall_force_n,resultant_height_ratio\n");
    for b in &r.branches {
        for row in &b.curve.rows {
            csv.push_str(&format!("{},{:.6e},{:.6e},{:.6e},{:.6e}\n", b.direction, row[0], row[1], row[2], row[3]));
        }
    }
    write_atomic(&dir.join("curves.csv"), &csv)?;
    write_atomic(
        &dir.join("k_h.svg"),
        &wall_chart(r, "Lateral earth pressure coefficient vs wall displacement").to_svg(),
    )?;
    let mut prof = Chart::new("Horizontal pressure on the wall", "σ_h (kPa)", "depth below the backfill surface (m)");
    let pts = |c: &rodbox_scenarios::Curve| {
        let d = c.column("depth_m").unwrap_or_default();
        let s = c.column("sigma_h_kpa").unwrap_or_default();
        s.into_iter().zip(d.into_iter().map(|z| -z)).collect::<Vec<_>>()
    };
    prof = prof.series(Series::line_markers("at rest", pts(&r.k0_profile)));
    for b in &r.branches {
        prof = prof.series(Series::line_markers(format!("end of {}", b.direction), pts(&b.profile)));
    }
    write_atomic(&dir.join("profile.svg"), &prof.to_svg())?;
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
    if !r.notes.is_empty() {
        md.push_str("\n## Notes\n\n");
        for n in &r.notes {
            md.push_str(&format!("- {n}\n"));
        }
    }
    write_atomic(&dir.join("report.md"), &md)
}

/// Short name of a backfill packing (wall and biaxial tests).
pub fn packing_name(p: &rodbox_scenarios::wall::BackfillPacking) -> String {
    use rodbox_scenarios::wall::BackfillPacking as P;
    match p {
        P::Square { diameter_spread_m, seed } => {
            if *diameter_spread_m > 0.0 {
                format!("square lattice, rod diameters in [d - {:.3} mm, d], seed {seed}", diameter_spread_m * 1e3)
            } else {
                "square lattice (exact)".into()
            }
        }
        P::Hexagonal => "hexagonal lattice".into(),
        P::Random { seed, porosity, dispersion } => {
            if *dispersion > 0.0 {
                format!("random {:.1} % seed {seed}, size dispersion {dispersion}", porosity * 100.0)
            } else {
                format!("random {:.1} % seed {seed}", porosity * 100.0)
            }
        }
        P::Deposited { seed, .. } => format!("gravity deposition, seed {seed}"),
        P::Disks { disks } => format!("{} disks from file", disks.len()),
    }
}

fn write_shear(dir: &Path, res: &ScenarioResult, r: &DirectShearResult) -> Result<()> {
    write_atomic(&dir.join("result.json"), &envelope_json(res)?)?;
    crate::shear_report::write(dir, r)
}

fn write_biaxial(dir: &Path, res: &ScenarioResult, r: &BiaxialResult) -> Result<()> {
    write_atomic(&dir.join("result.json"), &envelope_json(res)?)?;
    write_atomic(&dir.join("curves.csv"), &r.curve.to_csv())?;
    let eps: Vec<f64> = r.curve.column("axial_strain").unwrap_or_default();
    let col = |n: &str| r.curve.column(n).unwrap_or_default();
    let pc = |v: &[f64]| v.iter().map(|x| 100.0 * x).collect::<Vec<f64>>();
    let e = pc(&eps);
    let mut phi = Chart::new("Biaxial test: mobilised friction angle", "axial strain ε1 (%)", "φ_mob (deg)")
        .series(Series::line("DEM φ_mob = asin((σ1 − σ3)/(σ1 + σ3))", e.iter().copied().zip(col("phi_mob_deg"))))
        .hline(HLine::dashed(format!("peak {:.1}° (smoothed)", r.phi_peak_deg), r.phi_peak_deg))
        .hline(HLine::dashed(format!("residual {:.1}° (last quarter)", r.phi_residual_deg), r.phi_residual_deg));
    phi = phi.hline(HLine::new("paper's direct-shear φ = 45.9°", 45.9));
    write_atomic(&dir.join("phi_mob.svg"), &phi.to_svg())?;
    let st = Chart::new("Biaxial test: stresses", "axial strain ε1 (%)", "stress (kPa)")
        .series(Series::line("σ1 (top wall)", e.iter().copied().zip(col("sigma1_kpa"))))
        .series(Series::line("σ1 (bottom wall)", e.iter().copied().zip(col("sigma1_bottom_kpa"))))
        .series(Series::line("σ3 (side walls)", e.iter().copied().zip(col("sigma3_kpa"))));
    write_atomic(&dir.join("stresses.svg"), &st.to_svg())?;
    let vol = Chart::new(
        "Biaxial test: volumetric strain (compression +)",
        "axial strain ε1 (%)",
        "volumetric strain ε_v (%)",
    )
    .series(Series::line("DEM ε_v = 1 − WH/(W0H0)", e.iter().copied().zip(pc(&col("volumetric_strain")))));
    write_atomic(&dir.join("volumetric_strain.svg"), &vol.to_svg())?;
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
    if !r.notes.is_empty() {
        md.push_str("\n## Notes\n\n");
        for n in &r.notes {
            md.push_str(&format!("- {n}\n"));
        }
    }
    write_atomic(&dir.join("report.md"), &md)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn biaxial_outputs_are_written() {
        let mut s = rodbox_scenarios::biaxial::BiaxialSpec::default();
        s.columns = 8;
        s.layers = 8;
        s.confining_stress_pa = 10e3;
        s.axial_strain_rate = 0.2;
        s.max_axial_strain = 0.005;
        s.samples = 10;
        let r = rodbox_scenarios::biaxial::run(&s, &rodbox_scenarios::Control::default()).unwrap();
        let dir = std::env::temp_dir().join(format!("rodbox-biaxial-out-{}", std::process::id()));
        write_scenario(&dir, &ScenarioResult::Biaxial(r)).unwrap();
        for f in ["result.json", "curves.csv", "report.md", "phi_mob.svg", "stresses.svg", "volumetric_strain.svg"] {
            assert!(dir.join(f).exists(), "{f} missing");
        }
        let csv = std::fs::read_to_string(dir.join("curves.csv")).unwrap();
        assert!(csv.starts_with("axial_strain,sigma1_kpa,sigma1_bottom_kpa,sigma3_kpa,"), "{csv}");
        assert_eq!(csv.lines().count(), 12, "header, the consolidated state and 10 records");
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("result.json")).unwrap()).unwrap();
        assert_eq!(v["scenario"], "biaxial");
        assert!(v["phi_peak_deg"].is_number() && v["rankine_ka_residual"].is_number());
        let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
        assert!(md.contains("φ_peak") && md.contains("Consolidation: converged"), "{md}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
