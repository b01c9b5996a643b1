//! The summary of a study of any scenario but the retaining wall: each run's headline numbers
//! ([`Outcome::numbers`], e.g. the biaxial test's φ_peak), their mean and 95 % interval per value
//! and packing, and a fitted slope of every number against the parameter with its 95 % interval.
//!
//! There is no paper claim to check for these scenarios, so the verdict of a trend is only the
//! sign the data support: `up` or `down` when the slope's interval excludes zero, `inconclusive`
//! otherwise. The fit is the one the wall study's conclusions use ([`crate::conclusions`]).

use crate::{Conclusion, Parameter, RunSpec, Studied, StudyReport, StudySpec};
use rodbox_core::Real;
use rodbox_plot::{Chart, Series};
use rodbox_scenarios::Outcome;
use serde::{Deserialize, Serialize};

/// One headline number of a row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Number {
    /// Its name ([`rodbox_scenarios::Quantity::name`]).
    pub name: String,
    /// The value (a run's) or the mean over seeds (an aggregate's); `None`: not measured.
    pub value: Option<Real>,
    /// 95 % Student-t interval of the mean (aggregates over ≥ 2 seeds).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ci95: Option<(Real, Real)>,
}

/// One row of a scenario study's study.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioRow {
    /// `run` for a single run, `mean` for an aggregate over seeds.
    pub kind: String,
    /// Parameter name.
    pub parameter: Parameter,
    /// Value.
    pub value: Real,
    /// `ordered` / `random`.
    pub packing: String,
    /// Seed (runs) or number of seeds (aggregates).
    pub seed: u64,
    /// Run key (runs only).
    pub key: Option<String>,
    /// The scenario's headline numbers.
    pub numbers: Vec<Number>,
    /// True when a run was partial.
    pub partial: bool,
}

impl ScenarioRow {
    /// The value of the number called `name`, if measured.
    pub fn number(&self, name: &str) -> Option<Real> {
        self.numbers.iter().find(|n| n.name == name).and_then(|n| n.value)
    }
}

/// The fitted trend of one number against the parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trend {
    /// The number.
    pub number: String,
    /// Fitted slope per unit of the parameter's axis (per decade for the stiffness).
    pub slope: Option<Real>,
    /// Its 95 % interval.
    pub slope_ci95: Option<(Real, Real)>,
    /// Runs in the fit.
    pub n: usize,
}

/// study.json of a scenario study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(bound(serialize = "S: Studied", deserialize = "S: Studied"))]
pub struct ScenarioStudyOutput<S: Studied> {
    /// The study (defaults filled in).
    pub study: StudySpec<S>,
    /// Runs planned.
    pub planned: usize,
    /// Runs finished.
    pub finished: usize,
    /// Rows (runs, then means).
    pub rows: Vec<ScenarioRow>,
    /// One fitted slope per number (random packings when there are any).
    pub trends: Vec<Trend>,
    /// The trends as verdicts (`up`, `down`, `inconclusive`).
    pub conclusions: Vec<Conclusion>,
}

impl<S: Studied> StudyReport for ScenarioStudyOutput<S> {
    fn planned(&self) -> usize {
        self.planned
    }
    fn finished(&self) -> usize {
        self.finished
    }
    fn conclusions(&self) -> &[Conclusion] {
        &self.conclusions
    }
}

/// A run's row.
fn run_row<S: Studied>(r: &RunSpec<S>, x: &S::Outcome) -> ScenarioRow {
    let numbers = x.numbers().into_iter().map(|q| Number { name: q.name, value: q.value, ci95: None }).collect();
    ScenarioRow {
        kind: "run".into(),
        parameter: r.parameter,
        value: r.value,
        packing: r.packing.clone(),
        seed: r.seed,
        key: Some(r.key.clone()),
        numbers,
        partial: x.partial(),
    }
}

/// The mean row of a group of run rows (same value and packing).
fn mean_row(g: &[&ScenarioRow]) -> ScenarioRow {
    let numbers = g[0]
        .numbers
        .iter()
        .map(|n| {
            let vals: Vec<Real> = g.iter().filter_map(|r| r.number(&n.name)).collect();
            let (value, ci95) = crate::ci(&vals);
            Number { name: n.name.clone(), value, ci95 }
        })
        .collect();
    ScenarioRow {
        kind: "mean".into(),
        parameter: g[0].parameter,
        value: g[0].value,
        packing: g[0].packing.clone(),
        seed: g.len() as u64,
        key: None,
        numbers,
        partial: g.iter().any(|r| r.partial),
    }
}

/// Rows for finished runs (in plan order) plus one `mean` row per (value, packing).
pub fn aggregate<S: Studied>(runs: &[RunSpec<S>], results: &[Option<S::Outcome>]) -> Vec<ScenarioRow> {
    let mut rows: Vec<ScenarioRow> =
        runs.iter().zip(results).filter_map(|(r, x)| x.as_ref().map(|x| run_row(r, x))).collect();
    let mut groups: Vec<(Real, String)> = Vec::new();
    for r in &rows {
        if !groups.iter().any(|(v, p)| *v == r.value && *p == r.packing) {
            groups.push((r.value, r.packing.clone()));
        }
    }
    let means: Vec<ScenarioRow> = groups
        .iter()
        .map(|(v, p)| mean_row(&rows.iter().filter(|r| r.value == *v && r.packing == *p).collect::<Vec<_>>()))
        .collect();
    rows.extend(means);
    rows
}

/// The fitted slope of every number against the parameter, on the random packings when there are
/// any (as the wall study's trends), with the verdict of each.
pub fn trends(parameter: Parameter, rows: &[ScenarioRow]) -> (Vec<Trend>, Vec<Conclusion>) {
    let runs: Vec<&ScenarioRow> = rows.iter().filter(|r| r.kind == "run").collect();
    let random = runs.iter().any(|r| r.packing == "random");
    let fit_rows: Vec<&ScenarioRow> = runs.into_iter().filter(|r| !random || r.packing == "random").collect();
    let Some(first) = fit_rows.first() else { return (Vec::new(), Vec::new()) };
    let (axis, xname) = crate::trend_axis(parameter);
    let mut trends = Vec::new();
    let mut verdicts = Vec::new();
    for n in &first.numbers {
        let (x, y): (Vec<Real>, Vec<Real>) =
            fit_rows.iter().filter_map(|r| Some((axis(r.value), r.number(&n.name)?))).unzip();
        let claim = format!("{} against {}", n.name, parameter.label());
        let (fit, verdict) = crate::fit_trend(&claim, &x, &y, xname, |s| match s {
            Some(rodbox_theory::Sign::Positive) => "up",
            Some(rodbox_theory::Sign::Negative) => "down",
            None => "inconclusive",
        });
        trends.push(Trend {
            number: n.name.clone(),
            slope: fit.as_ref().map(|f| f.slope),
            slope_ci95: fit.as_ref().map(|f| f.slope_ci95).filter(|c| c.0.is_finite() && c.1.is_finite()),
            n: x.len(),
        });
        verdicts.push(verdict);
    }
    (trends, verdicts)
}

/// study.json of a scenario study.
pub fn summarise<S: Studied>(
    study: &StudySpec<S>,
    runs: &[RunSpec<S>],
    results: &[Option<S::Outcome>],
) -> ScenarioStudyOutput<S> {
    let rows = aggregate(runs, results);
    let (trends, conclusions) = trends(study.parameter, &rows);
    ScenarioStudyOutput {
        study: study.clone(),
        planned: runs.len(),
        finished: results.iter().filter(|r| r.is_some()).count(),
        rows,
        trends,
        conclusions,
    }
}

fn cell(n: &Number) -> String {
    crate::markdown::with_ci(n.value, n.ci95)
}

/// A markdown table of `rows` with the columns `head` (then one per number).
fn table(rows: &[&ScenarioRow], head: &str, first: impl Fn(&ScenarioRow) -> String) -> String {
    let Some(r0) = rows.first() else { return String::new() };
    let names: Vec<&str> = r0.numbers.iter().map(|n| n.name.as_str()).collect();
    let columns = head.split(" | ").count() + names.len();
    let mut md = format!("| {head} | {} |\n|{}\n", names.join(" | "), "---|".repeat(columns));
    for r in rows {
        let cells: Vec<String> = r.numbers.iter().map(cell).collect();
        md.push_str(&format!("| {} | {} |\n", first(r), cells.join(" | ")));
    }
    md
}

/// study.md of a scenario study.
pub fn markdown<S: Studied>(o: &ScenarioStudyOutput<S>) -> String {
    let s = &o.study;
    let mut md = format!("# Study `{}` ({})\n\n{}\n\n", s.name, S::SCENARIO, s.description);
    if o.finished < o.planned {
        md.push_str(&format!(
            "> **Incomplete**: {} of {} runs finished. Run the same command again to resume.\n\n",
            o.finished, o.planned
        ));
    }
    md.push_str(&format!("Random packings: {} seeds, mean and 95 % interval (Student t).\n\n", s.seeds.len()));
    let means: Vec<&ScenarioRow> = o.rows.iter().filter(|r| r.kind == "mean").collect();
    let head = format!("{} | packing | n", s.parameter.label());
    md.push_str(&table(&means, &head, |r| format!("{} | {} | {}", r.value, r.packing, r.seed)));
    md.push_str("\n## Trends\n\n| number | slope | 95 % interval | verdict |\n|---|---|---|---|\n");
    for (t, c) in o.trends.iter().zip(&o.conclusions) {
        let slope = t.slope.map_or("-".into(), |v| format!("{v:.4}"));
        let ci = t.slope_ci95.map_or("-".into(), |(lo, hi)| format!("[{lo:.4}, {hi:.4}]"));
        md.push_str(&format!("| {} | {slope} | {ci} | {} |\n", t.number, c.reproduced));
    }
    md.push_str("\nA trend is `up` or `down` when the fitted slope's 95 % interval excludes zero.\n\n");
    md.push_str("## Plots\n\n![trends](trends.svg)\n\n## Runs\n\n");
    let runs: Vec<&ScenarioRow> = o.rows.iter().filter(|r| r.kind == "run").collect();
    let head = "value | packing | seed | key";
    md.push_str(&table(&runs, head, |r| {
        format!("{} | {} | {} | `{}`", r.value, r.packing, r.seed, r.key.clone().unwrap_or_default())
    }));
    md
}

/// One panel per number: the mean of each packing against the parameter with its 95 % interval.
pub fn trends_svg<S: Studied>(study: &StudySpec<S>, rows: &[ScenarioRow]) -> String {
    let names: Vec<String> =
        rows.first().map(|r| r.numbers.iter().map(|n| n.name.clone()).collect()).unwrap_or_default();
    let mut panels = Vec::new();
    for name in &names {
        let mut c = Chart::new(name.clone(), study.parameter.label(), name.clone())
            .size(560, 380)
            .log_x(study.parameter == Parameter::StiffnessFactor);
        for (k, packing) in ["ordered", "random"].into_iter().enumerate() {
            let m: Vec<&ScenarioRow> = rows.iter().filter(|r| r.kind == "mean" && r.packing == packing).collect();
            if m.is_empty() {
                continue;
            }
            let get = |r: &ScenarioRow| r.numbers.iter().find(|n| &n.name == name).cloned();
            let pts: Vec<(f64, f64)> =
                m.iter().map(|r| (r.value, get(r).and_then(|n| n.value).unwrap_or(f64::NAN))).collect();
            let errs: Vec<(f64, f64)> =
                m.iter().zip(&pts).map(|(r, p)| get(r).and_then(|n| n.ci95).unwrap_or((p.1, p.1))).collect();
            c = c.series(Series::line_markers(format!("DEM {packing}"), pts).with_errors(errs).with_colour(k));
        }
        if !c.series.is_empty() {
            panels.push(c);
        }
    }
    rodbox_plot::grid(
        &format!("Study {}: headline numbers against {}", study.name, study.parameter.label()),
        &panels,
        2,
    )
}
