//! study.md of a wall study (any other scenario's is [`crate::numbers::markdown`]).

use crate::{Domain, Parameter, StudyOutput};

fn f3(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{x:.3}"))
}

/// A value with its 95 % interval (3 decimals), the value alone without one, `-` when missing.
pub(crate) fn with_ci(v: Option<f64>, ci: Option<(f64, f64)>) -> String {
    match (v, ci) {
        (Some(v), Some((lo, hi))) => format!("{v:.3} [{lo:.3}, {hi:.3}]"),
        (Some(v), None) => format!("{v:.3}"),
        _ => "-".into(),
    }
}

/// study.md of a wall study: the K table by value and packing, the paper's conclusions, the plots
/// and every run.
pub(crate) fn wall_markdown(o: &StudyOutput) -> String {
    let s = &o.study;
    let mut md = format!("# Study `{}`\n\n{}\n\n", s.name, s.description);
    if o.finished < o.planned {
        md.push_str(&format!(
            "> **Incomplete**: {} of {} runs finished. Run the same command again to resume.\n\n",
            o.finished, o.planned
        ));
    }
    if s.parameter == Parameter::DiameterMm {
        md.push_str(&format!(
            "Domain: **{:?}** ({}).\n\n",
            s.domain,
            if s.domain == Domain::Scaled {
                "rod count kept, the box scales with d"
            } else {
                "the box is kept, the rod count scales"
            }
        ));
    }
    md.push_str(&format!(
        "Backfill {} × {} rods, wall speeds {:.1} mm/s (active, to dH/H = {}) and {:.1} mm/s (passive, to dH/H = {}); random packings: {} seeds, mean and 95 % interval (Student t). Coulomb with δ = atan(μ_wall) = {:.1}°.\n\n",
        s.base.columns, s.base.layers, s.base.active_speed_m_per_s * 1e3, s.base.active_max_ratio, s.base.passive_speed_m_per_s * 1e3, s.base.passive_max_ratio, s.seeds.len(), s.base.wall_friction.atan().to_degrees()
    ));
    md.push_str(&format!("| {} | packing | n | K0 | K_a | Coulomb K_a | K_p peak | K_p residual | Coulomb K_p | max inertial number |\n|---|---|---|---|---|---|---|---|---|---|\n", s.parameter.label()));
    for r in o.rows.iter().filter(|r| r.kind == "mean") {
        md.push_str(&format!(
            "| {} | {} | {} | {:.3} | {} | {} | {} | {} | {} | {:.1e}{} |\n",
            r.value,
            r.packing,
            r.seed,
            r.k0,
            with_ci(r.ka, r.ka_ci95),
            f3(r.coulomb_ka),
            with_ci(r.kp_peak, r.kp_peak_ci95),
            with_ci(r.kp_residual, r.kp_residual_ci95),
            f3(r.coulomb_kp),
            r.inertial_number,
            if r.flagged { " **flagged**" } else { "" }
        ));
    }
    md.push_str("\nFlagged rows broke the quasi-static limit (inertial number > 1e-3) in at least one run; they are kept, not hidden, and should be rerun slower. I ≤ 1e-3 is necessary, not sufficient: `rodbox run FILE --certify --members N` measures a run's rate effect (half speed) against its own chaotic scatter. Single runs of a random packing scatter from chaos alone: read the intervals, not single runs.\n\n");
    md.push_str("## Paper conclusions\n\n| finding | reproduced here | evidence |\n|---|---|---|\n");
    for c in &o.conclusions {
        md.push_str(&format!("| {} | {} | {} |\n", c.claim, c.reproduced, c.evidence));
    }
    md.push_str("\nVerdicts are computed from the data: a trend counts as reproduced when the fitted slope has the paper's sign and its 95 % interval excludes zero.\n\n");
    md.push_str("## Plots\n\n![K_a](ka.svg)\n\n![K_p](kp.svg)\n\n![K_h curves](curves.svg)\n\n## Runs\n\n| value | packing | seed | K0 | K_a | K_p peak | K_p residual | inertial number | key |\n|---|---|---|---|---|---|---|---|---|\n");
    for r in o.rows.iter().filter(|r| r.kind == "run") {
        md.push_str(&format!(
            "| {} | {} | {} | {:.3} | {} | {} | {} | {:.1e} | `{}` |\n",
            r.value,
            r.packing,
            r.seed,
            r.k0,
            f3(r.ka),
            f3(r.kp_peak),
            f3(r.kp_residual),
            r.inertial_number,
            r.key.clone().unwrap_or_default()
        ));
    }
    md
}
