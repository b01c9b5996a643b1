//! `paper.md`: the answer to "does rodbox reproduce the paper?", figure by figure, with the five
//! conclusions first. Units on every number; verdicts copied from [`Paper`], never recomputed.

use crate::figures::Figure;
use crate::plan::{Real, Role};
use crate::summary::{Paper, ShearRow, StudySummary};
use std::fmt::Write as _;

/// Where the report came from (printed at the top of paper.md, kept out of paper.json so that a
/// resumed run ends with the same paper.json as an uninterrupted one).
#[derive(Debug, Clone, Default)]
pub struct Provenance {
    /// The command line.
    pub command: String,
    /// `git describe` or commit of the binary, if known.
    pub commit: String,
    /// Wall-clock time of this invocation (s).
    pub wall_s: Real,
    /// The machine (cores, CPU).
    pub machine: String,
}

fn f(v: Option<Real>, digits: usize) -> String {
    v.map_or("-".into(), |x| format!("{x:.digits$}"))
}

fn ci(v: Option<Real>, c: Option<(Real, Real)>) -> String {
    match (v, c) {
        (Some(v), Some((lo, hi))) => format!("{v:.3} [{lo:.3}, {hi:.3}]"),
        (Some(v), None) => format!("{v:.3}"),
        _ => "-".into(),
    }
}

fn conclusions_table(p: &Paper, md: &mut String) {
    md.push_str("## The five conclusions\n\n| # | the paper's claim | rodbox | effect (95 % intervals) | why, where not reproduced |\n|---|---|---|---|---|\n");
    for c in &p.conclusions {
        let _ = writeln!(md, "| {} | {} | **{}** | {} | {} |", c.number, c.claim, c.verdict.word(), c.effect, c.reason);
    }
    md.push_str("\nA trend counts as reproduced when the slope fitted over the random packings' runs has the paper's sign and its 95 % interval excludes zero; \"close to Coulomb\" means the 95 % interval of the relative difference lies within ±25 %.\n\n");
}

fn shear_section(p: &Paper, md: &mut String) {
    md.push_str("## Fig. 3 and eq. (4): direct shear of the dense packing\n\n");
    let _ = writeln!(
        md,
        "Verdict on eq. (4) (φ = 45.9°, c ≈ 0 with Table 1): **{}**. {}\n",
        p.shear_verdict.verdict.word(),
        p.shear_verdict.evidence
    );
    md.push_str("| rig | peaks τ (kPa) at σ (kPa) | φ through the origin | φ, c (free fit) | max inertial number |\n|---|---|---|---|---|\n");
    for r in &p.shear {
        let peaks: Vec<String> = r
            .peaks
            .iter()
            .map(|k| format!("{:.1} at {:.2} ({:.2} mm)", k.peak_kpa, k.normal_stress_kpa, k.peak_displacement_mm))
            .collect();
        let _ = writeln!(
            md,
            "| {} | {} | {}° | {}° / {} kPa | {} |",
            r.label,
            peaks.join("; "),
            f(r.phi_origin_deg, 2),
            f(r.phi_free_deg, 1),
            f(r.c_free_kpa, 1),
            r.max_inertial_number.map_or("-".into(), |i| format!("{i:.1e}"))
        );
    }
    lammps_table(&p.shear, md);
    if let Some(e) = &p.element_test {
        let _ = writeln!(
            md,
            "\n**Element test** (biaxial, random Table 1 assembly, {} rods): φ mobilised {:.1}° at the peak, {:.1}° at the end; Coulomb (smooth wall) at the peak angle: K_a {}, K_p {}.\n",
            e.particles,
            e.phi_peak_deg,
            e.phi_residual_deg,
            f(e.coulomb_ka_at_phi_peak, 3),
            f(e.coulomb_kp_at_phi_peak, 2)
        );
    }
    md.push_str("\n![Fig. 3](fig3_direct_shear.svg)\n\n");
}

fn lammps_table(rows: &[ShearRow], md: &mut String) {
    let with: Vec<&ShearRow> = rows.iter().filter(|r| r.peaks.iter().any(|k| k.lammps_peak_kpa.is_some())).collect();
    if with.is_empty() {
        md.push_str("\nLAMMPS (`lmp`) was not found: the LAMMPS rig ran in rodbox only.\n");
        return;
    }
    md.push_str("\nThe same rig in LAMMPS (`shared/peers/lammps/direct-shear.in`, run by `rodbox paper` itself):\n\n| σ (kPa) | rodbox peak (kPa) | LAMMPS peak (kPa) | difference |\n|---|---|---|---|\n");
    for r in with {
        for k in &r.peaks {
            let _ = writeln!(
                md,
                "| {:.2} | {:.2} | {} | {} |",
                k.normal_stress_kpa,
                k.peak_kpa,
                f(k.lammps_peak_kpa, 2),
                k.lammps_difference_pct.map_or("-".into(), |d| format!("{d:+.2} %"))
            );
        }
    }
}

fn study_table(s: &StudySummary, md: &mut String) {
    // the packing study has no parameter value: its packing column says it all
    let label = s.means.first().map(|r| r.parameter.label()).filter(|l| *l != "packing");
    let first = |v: String| label.map_or(String::new(), |_| format!("| {v} "));
    let _ = writeln!(
        md,
        "{}| packing | runs | K0 | K_a | Coulomb K_a | K_p peak | K_p large displacement | Coulomb K_p | max I |\n{}|---|---|---|---|---|---|---|---|---|",
        first(label.unwrap_or_default().to_string()),
        if label.is_some() { "|---" } else { "" }
    );
    for r in &s.means {
        let _ = writeln!(
            md,
            "{}| {} | {} | {:.3} | {} | {} | {} | {} | {} | {:.1e}{} |",
            first(r.value.to_string()),
            r.packing,
            r.seed,
            r.k0,
            ci(r.ka, r.ka_ci95),
            f(r.coulomb_ka, 3),
            ci(r.kp_peak, r.kp_peak_ci95),
            ci(r.kp_residual, r.kp_residual_ci95),
            f(r.coulomb_kp, 3),
            r.inertial_number,
            if r.flagged { " **flagged**" } else { "" }
        );
    }
    if s.finished < s.planned {
        let _ = writeln!(md, "\n> **Incomplete**: {} of {} runs finished.", s.finished, s.planned);
    }
    md.push('\n');
    for c in &s.conclusions {
        let _ = writeln!(md, "- {}: **{}** ({})", c.claim, c.reproduced, c.evidence);
    }
    md.push('\n');
}

fn studies_section(p: &Paper, figures: &[Figure], md: &mut String) {
    for s in p.studies.iter().filter(|s| !matches!(s.role, Role::PaperSpeed | Role::PfcDamping)) {
        let _ = writeln!(md, "## {}: the `{}` study\n", s.role.figure(), s.name);
        study_table(s, md);
        let stem = match s.role {
            Role::Packing => "fig5_kh_curves",
            Role::Friction => "fig6_friction",
            Role::Stiffness => "fig7_stiffness",
            _ => "fig8_diameter",
        };
        if let Some(fig) = figures.iter().find(|f| f.stem == stem) {
            let _ = writeln!(md, "![{}]({}.svg)\n\n*{}*\n", s.role.figure(), fig.stem, fig.caption);
        }
        if s.role == Role::Packing {
            lattice_note(s, md);
        }
    }
}

/// What a reader needs to read the lattice's numbers: a square lattice's columns carry no
/// horizontal force at rest, so its K0 is zero, and its passive K is elastic.
fn lattice_note(s: &StudySummary, md: &mut String) {
    let at_rest_free = s.means.iter().filter(|r| r.packing == "ordered").any(|r| r.k0.abs() < 1e-9);
    if at_rest_free {
        md.push_str("The ordered packing is a square lattice (its porosity, 21.5 %, is the paper's \"about 20.7 %\"; a hexagonal one would be 9.3 %): its vertical columns carry no horizontal force at rest, so its K0 is 0; its active K comes only from the columns toppling once the wall has moved away (Fig. 5), and its passive K is the lattice's elastic response, proportional to kn (Fig. 7), not a failure state.\n\n");
    }
}

fn sensitivity_section(p: &Paper, md: &mut String) {
    md.push_str("## Sensitivity to the paper's protocol\n\nEach variant against the base protocol's run of the same packing and seed, as the mean K over the same windows of |dH/H| (so the sampling density does not matter).\n\n| protocol | packing | seed | speeds active / passive (mm/s): base → variant | local damping while moving | K_a base → variant | K_p base → variant | ΔK_a | ΔK_p | max I |\n|---|---|---|---|---|---|---|---|---|---|\n");
    for r in &p.sensitivity {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.2} / {:.2} → {:.2} / {:.2} | {} → {} | {} → {} | {} → {} | {} | {} | {:.1e} |",
            r.protocol,
            r.packing,
            r.seed,
            r.speeds_mm_per_s[0][0],
            r.speeds_mm_per_s[0][1],
            r.speeds_mm_per_s[1][0],
            r.speeds_mm_per_s[1][1],
            r.loading_local_damping[0],
            r.loading_local_damping[1],
            f(r.ka[0], 3),
            f(r.ka[1], 3),
            f(r.kp[0], 3),
            f(r.kp[1], 3),
            r.ka_change_pct.map_or("-".into(), |d| format!("{d:+.1} %")),
            r.kp_change_pct.map_or("-".into(), |d| format!("{d:+.1} %")),
            r.max_inertial_number
        );
    }
    if let Some(r) = p.sensitivity.first() {
        let _ = writeln!(
            md,
            "\nWindows: active |dH/H| in [{}, {}], passive in [{}, {}].\n",
            r.windows[0][0], r.windows[0][1], r.windows[1][0], r.windows[1][1]
        );
    }
}

fn wedge_section(p: &Paper, figures: &[Figure], md: &mut String) {
    if p.wedges.is_empty() {
        return;
    }
    md.push_str("## Beyond the paper: the failure wedge\n\n");
    md.push_str(
        "From the rods' displacement field between rest and each branch's peak (the packing study's first random run): in each of ten horizontal slices, where the rods' motion in the wall's direction falls to half the wall's, and the straight line through those crossings (a planar band needs four crossings and R² ≥ 0.6).\n\n",
    );
    md.push_str("| branch | \\|dH/H\\| at the peak | detected inclination | R² | surface at the base / at the top (× H from the wall) | Coulomb 45° ± φ/2, φ 45.9° | at the element test's φ |\n|---|---|---|---|---|---|---|\n");
    for w in &p.wedges {
        let _ = writeln!(
            md,
            "| {} | {:.4} | {} | {} | {} | {:.1}° | {} |",
            w.direction,
            w.ratio_at_peak,
            w.inclination_deg.map_or("no planar band".into(), |t| format!("{t:.1}°")),
            w.r2.map_or("-".into(), |r| format!("{r:.2}")),
            match (w.base_distance_ratio, w.surface_distance_ratio) {
                (Some(b), Some(t)) => format!("{b:.2} / {t:.2}"),
                _ => "-".into(),
            },
            w.coulomb_deg,
            w.coulomb_element_deg.map_or("-".into(), |t| format!("{t:.1}°")),
        );
    }
    md.push('\n');
    for f in figures.iter().filter(|f| f.stem.starts_with("wedge_")) {
        let _ = writeln!(md, "![{}]({}.svg)\n\n*{}*\n", f.stem, f.stem, f.caption);
    }
}

/// Writes paper.md.
pub fn markdown(p: &Paper, figures: &[Figure], prov: &Provenance) -> String {
    let mut md = String::from("# rodbox reproduces the paper, figure by figure\n\n");
    let _ = writeln!(
        md,
        "Made by `{}` at commit `{}` on {} in {:.0} s of wall-clock for this invocation (runs and scenarios read back from an earlier invocation of the same plan are not counted; each run's own time is in its `result.json`) ({}). Paper: *lateral earth pressure of rod assemblies, PFC2D* (`shared/paper/lateral-earth-pressure-dem.txt`).\n",
        prov.command,
        prov.commit,
        prov.machine,
        prov.wall_s,
        if p.quick { "the **--quick** version: small backfills, two values and two seeds per study — a smoke run, not the paper's numbers" } else { "paper size" }
    );
    if !p.complete {
        md.push_str("> **Incomplete**: some runs did not finish; the same command resumes them.\n\n");
    }
    conclusions_table(p, &mut md);
    shear_section(p, &mut md);
    studies_section(p, figures, &mut md);
    sensitivity_section(p, &mut md);
    wedge_section(p, figures, &mut md);
    md.push_str("Every figure is an SVG (browsers, `rsvg-convert`) with a PNG beside it; `paper.json` holds every number above.\n");
    md
}
