//! The figures of a study, as SVG text (writing them is the caller's job): K_a and K_p against the
//! parameter with 95 % intervals and Coulomb's curve, and K_h against the wall displacement as
//! small multiples.

use crate::{Parameter, Row, RunSpec, StudySpec};
use rodbox_plot::{Chart, HLine, Series};
use rodbox_scenarios::wall::WallTestResult;

/// Palette entries that mean the same in every panel: ordered, random, Coulomb, black.
const ORDERED: usize = 0;
const RANDOM: usize = 1;
const COULOMB: usize = 2;
const BLACK: usize = 6;

type Get = fn(&Row) -> Option<f64>;
type GetCi = fn(&Row) -> Option<(f64, f64)>;

/// K_a and K_p (peak) against the study's parameter: the mean rows of each packing with their 95 %
/// intervals, and Coulomb's value (a curve when it varies with the parameter, a line otherwise).
/// A lattice's passive K can be orders of magnitude above the random packing's: when it is more
/// than ten times larger, it is left to the table and the title says so.
pub fn trend_charts(study: &StudySpec, rows: &[Row]) -> [Chart; 2] {
    let ka: (&str, Get, GetCi, Get) = ("Active coefficient K_a", |r| r.ka, |r| r.ka_ci95, |r| r.coulomb_ka);
    let kp: (&str, Get, GetCi, Get) =
        ("Passive coefficient K_p (peak)", |r| r.kp_peak, |r| r.kp_peak_ci95, |r| r.coulomb_kp);
    [trend_chart(study, rows, ka), trend_chart(study, rows, kp)]
}

fn trend_chart(study: &StudySpec, rows: &[Row], (title, get, getci, coul): (&str, Get, GetCi, Get)) -> Chart {
    let means = |packing: &str| rows.iter().filter(|r| r.kind == "mean" && r.packing == packing).collect::<Vec<_>>();
    let max_of = |packing: &str| means(packing).into_iter().filter_map(get).fold(0.0_f64, f64::max);
    let (max_ordered, max_random) = (max_of("ordered"), max_of("random"));
    let omit_ordered = max_random > 0.0 && max_ordered > 10.0 * max_random;
    let title = if omit_ordered { format!("{title}, ordered off scale") } else { title.to_string() };
    let mut c =
        Chart::new(title, study.parameter.label(), "K (-)").log_x(study.parameter == Parameter::StiffnessFactor);
    for packing in ["ordered", "random"] {
        let m = means(packing);
        if m.is_empty() || (packing == "ordered" && omit_ordered) {
            continue;
        }
        let pts: Vec<(f64, f64)> = m.iter().map(|r| (r.value, get(r).unwrap_or(f64::NAN))).collect();
        let errs: Vec<(f64, f64)> =
            m.iter().map(|r| getci(r).unwrap_or((get(r).unwrap_or(f64::NAN), get(r).unwrap_or(f64::NAN)))).collect();
        let colour = if packing == "ordered" { ORDERED } else { RANDOM };
        c = c.series(Series::line_markers(format!("DEM {packing}"), pts).with_errors(errs).with_colour(colour));
    }
    let cpts: Vec<(f64, f64)> = means("random").into_iter().filter_map(|r| Some((r.value, coul(r)?))).collect();
    if cpts.len() > 1 {
        c = c.series(Series::dashed("Coulomb", cpts).with_colour(COULOMB));
    } else if let Some(&(_, v)) = cpts.first() {
        c = c.hline(HLine::dashed(format!("Coulomb {v:.3}"), v).with_colour(COULOMB));
    }
    c
}

/// The ordered packing's K_p (peak) on its own axes, with Coulomb's value, when [`trend_charts`]
/// left it off the shared scale (more than ten times the random packing's).
pub fn ordered_kp_chart(study: &StudySpec, rows: &[Row]) -> Option<Chart> {
    fn of<'a>(rows: &'a [Row], p: &'a str) -> impl Iterator<Item = &'a Row> + 'a {
        rows.iter().filter(move |r| r.kind == "mean" && r.packing == p)
    }
    let max_ordered = of(rows, "ordered").filter_map(|r| r.kp_peak).fold(0.0_f64, f64::max);
    let max_random = of(rows, "random").filter_map(|r| r.kp_peak).fold(0.0_f64, f64::max);
    if !(max_random > 0.0 && max_ordered > 10.0 * max_random) {
        return None;
    }
    let pts: Vec<(f64, f64)> = of(rows, "ordered").map(|r| (r.value, r.kp_peak.unwrap_or(f64::NAN))).collect();
    let mut c = Chart::new("Passive coefficient K_p (peak), ordered packing", study.parameter.label(), "K (-)")
        .log_x(study.parameter == Parameter::StiffnessFactor)
        .series(Series::line_markers("DEM ordered", pts).with_colour(ORDERED));
    let cpts: Vec<(f64, f64)> = of(rows, "ordered").filter_map(|r| Some((r.value, r.coulomb_kp?))).collect();
    if cpts.len() > 1 {
        c = c.series(Series::dashed("Coulomb", cpts).with_colour(COULOMB));
    } else if let Some(&(_, v)) = cpts.first() {
        c = c.hline(HLine::dashed(format!("Coulomb {v:.3}"), v).with_colour(COULOMB));
    }
    Some(c)
}

/// K_h against |dH/H| as small multiples: ordered and random, active and passive, each on its own
/// axes (a lattice's passive K can be a hundred times a random packing's), one colour per value,
/// or per seed when the study has a single value; then Coulomb's K_a / K_p is drawn in each panel.
pub fn curves_svg(study: &StudySpec, runs: &[RunSpec], results: &[Option<WallTestResult>]) -> String {
    let per_seed = runs.windows(2).all(|w| w[0].value == w[1].value);
    let mut panels = Vec::new();
    for packing in ["ordered", "random"] {
        for direction in ["active", "passive"] {
            let mut c = Chart::new(format!("{packing} packing, {direction}"), "|dH/H| (-)", "K_h (-)").size(560, 380);
            let mut coulomb = None;
            for (run, res) in runs.iter().zip(results) {
                let Some(res) = res else { continue };
                if run.packing != packing || (!per_seed && packing == "random" && run.seed != study.seeds[0]) {
                    continue;
                }
                coulomb = if direction == "active" { res.coulomb_ka } else { res.coulomb_kp };
                for b in res.branches.iter().filter(|b| b.direction == direction) {
                    let x = b.curve.column("displacement_ratio").unwrap_or_default();
                    let y = b.curve.column("k_h").unwrap_or_default();
                    let name = if per_seed && packing == "random" {
                        format!("seed {}", run.seed)
                    } else if per_seed {
                        packing.to_string()
                    } else {
                        format!("{} = {}", study.parameter.label(), run.value)
                    };
                    c = c.series(Series::line(name, x.into_iter().map(f64::abs).zip(y)));
                }
            }
            if let (true, Some(k)) = (per_seed, coulomb) {
                let label = format!("Coulomb {k:.3} (φ {:.1}°)", study.base.theory.phi_deg);
                c = c.hline(HLine::dashed(label, k).with_colour(BLACK));
            }
            if !c.series.is_empty() {
                panels.push(c);
            }
        }
    }
    let seeds = if per_seed { "every seed".to_string() } else { format!("random: seed {}", study.seeds[0]) };
    rodbox_plot::grid(&format!("K_h against wall displacement ({seeds})"), &panels, 2)
}
