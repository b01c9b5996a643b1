//! The paper's five conclusions (section 6, with the Fig. 5 finding on Coulomb's theory), each
//! judged from the studies' numbers: a trend is reproduced when the fitted slope over the random
//! packings has the paper's sign and its 95 % interval excludes zero (the study crate's rule), a
//! comparison with Coulomb when the 95 % interval of the relative difference lies inside ±25 %.

use crate::plan::{Real, Role};
use crate::summary::{ElementTest, PaperConclusion, PaperData, Verdict};
use rodbox_study::{Conclusion, Row};

/// How far from Coulomb's value a mean K may be and still count as "close" (relative).
pub const COULOMB_TOLERANCE: Real = 0.25;

fn study_parts(d: &PaperData, role: Role) -> Option<Vec<&Conclusion>> {
    let s = d.study(role)?;
    let parts: Vec<&Conclusion> =
        s.output.conclusions.iter().filter(|c| c.claim.contains("(random packings)")).collect();
    (!parts.is_empty()).then_some(parts)
}

fn reason_of(parts: &[&Conclusion]) -> String {
    let mut r = Vec::new();
    for c in parts {
        match c.reproduced.as_str() {
            "no" => r.push(format!("{}: the slope is significant with the opposite sign", c.claim)),
            "inconclusive" => r.push(format!(
                "{}: the 95 % interval of the slope contains zero (seed-to-seed scatter; more seeds would tell)",
                c.claim
            )),
            _ => {}
        }
    }
    r.join("; ")
}

fn trend(d: &PaperData, number: u8, role: Role, claim: &str) -> PaperConclusion {
    let Some(parts) = study_parts(d, role) else {
        return PaperConclusion {
            number,
            claim: claim.into(),
            verdict: Verdict::NotRun,
            effect: "-".into(),
            reason: format!("the {} study has no finished runs", role.figure()),
        };
    };
    let verdicts: Vec<Verdict> = parts.iter().map(|c| verdict_of(c)).collect();
    PaperConclusion {
        number,
        claim: claim.into(),
        verdict: Verdict::all(&verdicts),
        effect: parts.iter().map(|c| format!("{}: {}", c.claim, c.evidence)).collect::<Vec<_>>().join("; "),
        reason: reason_of(&parts),
    }
}

fn verdict_of(c: &Conclusion) -> Verdict {
    Verdict::from_study_word(&c.reproduced)
}

fn packing(d: &PaperData) -> PaperConclusion {
    let claim = "(3) An ordered (dense) packing gives much larger lateral pressure than a random one";
    let found = d
        .study(Role::Packing)
        .and_then(|s| s.output.conclusions.iter().find(|c| c.claim.starts_with("ordered packing")));
    match found {
        Some(c) => PaperConclusion {
            number: 4,
            claim: claim.into(),
            verdict: verdict_of(c),
            effect: c.evidence.clone(),
            reason: if c.reproduced == "yes" { String::new() } else { format!("{}: {}", c.claim, c.evidence) },
        },
        None => PaperConclusion {
            number: 4,
            claim: claim.into(),
            verdict: Verdict::NotRun,
            effect: "-".into(),
            reason: "the packing study has no finished ordered and random runs".into(),
        },
    }
}

/// The relative difference of `k` from `coulomb` over runs, with the verdict "close" (inside
/// ±[`COULOMB_TOLERANCE`]), "far" (outside) or undecided (the interval straddles the bound).
fn closeness(
    rows: &[&Row],
    k: fn(&Row) -> Option<Real>,
    coulomb: fn(&Row) -> Option<Real>,
) -> Option<(Verdict, String)> {
    let rel: Vec<Real> = rows.iter().filter_map(|r| Some((k(r)? - coulomb(r)?) / coulomb(r)?)).collect();
    if rel.is_empty() {
        return None;
    }
    let i = rodbox_theory::mean_ci95(&rel).ok()?;
    let (lo, hi) = if i.is_defined() { (i.lo, i.hi) } else { (i.mean, i.mean) };
    let v = if lo >= -COULOMB_TOLERANCE && hi <= COULOMB_TOLERANCE {
        Verdict::Reproduced
    } else if hi < -COULOMB_TOLERANCE || lo > COULOMB_TOLERANCE {
        Verdict::NotReproduced
    } else {
        Verdict::Inconclusive
    };
    let ci =
        if i.is_defined() { format!(", 95 % CI [{:+.0} %, {:+.0} %]", 100.0 * lo, 100.0 * hi) } else { String::new() };
    Some((v, format!("{:+.0} %{ci} over {} run(s)", 100.0 * i.mean, i.n)))
}

fn coulomb(d: &PaperData, element: Option<&ElementTest>) -> PaperConclusion {
    let claim = "(Fig. 5) Coulomb's theory (φ = 45.9°) suits the random packing (K at large displacement close to it) but underestimates the ordered packing's passive K";
    let runs: Vec<&Row> =
        d.study(Role::Packing).map(|s| s.output.rows.iter().filter(|r| r.kind == "run").collect()).unwrap_or_default();
    let random: Vec<&Row> = runs.iter().copied().filter(|r| r.packing == "random").collect();
    let ordered: Vec<&Row> = runs.iter().copied().filter(|r| r.packing == "ordered").collect();
    let rp = closeness(&random, |r| r.kp_residual, |r| r.coulomb_kp);
    let ra = closeness(&random, |r| r.ka, |r| r.coulomb_ka);
    let above = ordered.iter().filter_map(|r| Some((r.kp_peak?, r.coulomb_kp?))).collect::<Vec<_>>();
    let (Some((vp, ep)), Some((va, ea)), Some(&(kpo, kpc))) = (rp, ra, above.first()) else {
        return PaperConclusion {
            number: 5,
            claim: claim.into(),
            verdict: Verdict::NotRun,
            effect: "-".into(),
            reason: "the packing study has no finished ordered and random runs".into(),
        };
    };
    let vo = if kpo > (1.0 + COULOMB_TOLERANCE) * kpc { Verdict::Reproduced } else { Verdict::NotReproduced };
    let verdict = Verdict::all(&[vp, va, vo]);
    let effect = format!(
        "random K_p (large displacement) vs Coulomb: {ep}; random K_a vs Coulomb: {ea}; ordered K_p peak {kpo:.2} vs Coulomb {kpc:.2}"
    );
    let mut reason = Vec::new();
    if vp != Verdict::Reproduced || va != Verdict::Reproduced {
        match element {
            Some(e) => reason.push(format!(
                "the random Table 1 assembly mobilises φ {:.1}° at the peak of the biaxial element test, not 45.9°: Coulomb at that angle gives K_a {} and K_p {}",
                e.phi_peak_deg,
                e.coulomb_ka_at_phi_peak.map_or("-".into(), |k| format!("{k:.3}")),
                e.coulomb_kp_at_phi_peak.map_or("-".into(), |k| format!("{k:.2}"))
            )),
            None => reason.push("random K is not close to Coulomb(45.9°); the element test did not run".into()),
        }
    }
    if vo != Verdict::Reproduced {
        reason.push("the ordered packing's passive peak is not above Coulomb(45.9°)".into());
    }
    PaperConclusion { number: 5, claim: claim.into(), verdict, effect, reason: reason.join("; ") }
}

/// The five conclusions, in the paper's order.
pub fn five(d: &PaperData, element: Option<&ElementTest>) -> Vec<PaperConclusion> {
    vec![
        trend(d, 1, Role::Friction, "(1) A larger inter-rod friction angle lowers K_a and raises K_p"),
        trend(d, 2, Role::Stiffness, "(2) A stiffer contact lowers K_a and raises K_p"),
        trend(d, 3, Role::Diameter, "(2) Larger rods raise K_a and lower K_p"),
        packing(d),
        coulomb(d, element),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn verdicts(v: &[&str]) -> Verdict {
        Verdict::all(&v.iter().map(|s| Verdict::from_study_word(s)).collect::<Vec<_>>())
    }

    #[test]
    fn parts_combine_as_the_rule_says() {
        assert_eq!(verdicts(&["yes", "yes"]), Verdict::Reproduced);
        assert_eq!(verdicts(&["yes", "inconclusive"]), Verdict::Inconclusive);
        assert_eq!(verdicts(&["yes", "no"]), Verdict::NotReproduced);
        assert_eq!(verdicts(&["inconclusive", "no"]), Verdict::NotReproduced);
        assert_eq!(Verdict::all(&[]), Verdict::NotRun);
    }

    fn refs(v: &[Row]) -> Vec<&Row> {
        v.iter().collect()
    }

    fn row(k: Real, c: Real) -> Row {
        let mut r: Row = serde_json::from_str(ROW).unwrap();
        r.kp_residual = Some(k);
        r.coulomb_kp = Some(c);
        r
    }

    const ROW: &str = r#"{"kind":"run","parameter":"packing","value":0,"packing":"random","seed":1,"key":null,
        "ka":null,"kp_peak":null,"kp_residual":null,"k0":0.5,"inertial_number":1e-4,"flagged":false,
        "coulomb_ka":null,"coulomb_kp":null,"ka_ci95":null,"kp_peak_ci95":null,"kp_residual_ci95":null,"partial":false}"#;

    #[test]
    fn closeness_follows_the_interval_against_the_bound() {
        let k = |r: &Row| r.kp_residual;
        let c = |r: &Row| r.coulomb_kp;
        let close = [row(5.9, 6.0), row(6.1, 6.0), row(6.0, 6.0)];
        let far = [row(2.0, 6.0), row(2.2, 6.0), row(1.9, 6.0)];
        let wide = [row(2.0, 6.0), row(6.0, 6.0), row(9.0, 6.0)];
        assert_eq!(closeness(&refs(&close), k, c).unwrap().0, Verdict::Reproduced);
        assert_eq!(closeness(&refs(&far), k, c).unwrap().0, Verdict::NotReproduced);
        assert_eq!(closeness(&refs(&wide), k, c).unwrap().0, Verdict::Inconclusive);
        assert!(closeness(&[], k, c).is_none());
    }
}
