//! # rodbox-study
//!
//! rodbox's main job: a study file names a scenario (the retaining wall unless it says otherwise),
//! one parameter and its values; [`plan`] expands it into independent runs (every value × ordered
//! and random packing × seeds), each keyed by a hash of its full spec so that a finished run is
//! recognised and never redone. For the wall test, [`aggregate`] turns the finished runs into one
//! row per run plus mean and 95 % interval rows, and [`conclusions`] checks the paper's findings
//! against the data (sign of a fitted slope and whether its 95 % interval excludes zero); any other
//! scenario is summarised from its headline numbers by [`numbers`]. What differs per scenario is
//! the [`Studied`] trait.
//!
//! The planning and summarising modules are pure: they decide *what* to run and *what it means*,
//! so the same plan can be spread over a cluster by an existing scheduler (`rodbox study plan` /
//! `run-one`). Only [`runner`] touches files: running a plan in parallel and resumably is a
//! matter of managing one results folder (a lock, one atomic `result.json` per run, the
//! aggregate), and it lives here so that the command line, the cluster scripts, the paper and
//! the Python module share it instead of each owning a copy.
#![warn(missing_docs)]

mod markdown;
pub mod numbers;
pub mod plots;
pub mod runner;
mod studied;

pub use studied::{Studied, StudyReport};

use rodbox_core::Real;
use rodbox_scenarios::biaxial::BiaxialSpec;
use rodbox_scenarios::wall::{BackfillPacking, WallTestResult, WallTestSpec};
use serde::{Deserialize, Serialize};
use std::marker::PhantomData;

/// Errors of study handling.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StudyError {
    /// The study file is wrong.
    #[error("study field `{field}`: {message}")]
    Invalid {
        /// Field.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// The scenario cannot vary the parameter.
    #[error("study field `parameter`: `{}` cannot be varied in a `{scenario}` study (allowed: {allowed})", parameter.name())]
    NotStudied {
        /// The scenario.
        scenario: &'static str,
        /// The parameter asked for.
        parameter: Parameter,
        /// The parameters it can vary.
        allowed: String,
    },
    /// The study file names a scenario that cannot be studied.
    #[error("study field `scenario`: `{0}` cannot be studied (allowed: {allowed})", allowed = STUDIED_SCENARIOS.join(", "))]
    UnknownScenario(String),
    /// The study file is not a study of its scenario.
    #[error("{0}")]
    Input(#[from] rodbox_core::InputError),
}

/// The parameter a study varies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Parameter {
    /// Inter-rod friction angle φ_interior (deg); μ = tan φ.
    FrictionDeg,
    /// Stiffness multiplier of Table 1's kn and ks (both scaled).
    StiffnessFactor,
    /// Rod diameter (mm).
    DiameterMm,
    /// Packing only (ordered vs random at Table 1).
    Packing,
}

impl Parameter {
    /// Its name in a study file.
    pub fn name(&self) -> &'static str {
        match self {
            Parameter::FrictionDeg => "friction_deg",
            Parameter::StiffnessFactor => "stiffness_factor",
            Parameter::DiameterMm => "diameter_mm",
            Parameter::Packing => "packing",
        }
    }

    /// Label with unit.
    pub fn label(&self) -> &'static str {
        match self {
            Parameter::FrictionDeg => "φ_interior (deg)",
            Parameter::StiffnessFactor => "kn / 10.35 MN/m (-)",
            Parameter::DiameterMm => "d (mm)",
            Parameter::Packing => "packing",
        }
    }
}

/// How the diameter study sizes the domain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Domain {
    /// Keep the rod count (the domain scales with d).
    #[default]
    Scaled,
    /// Keep the 0.6 m × 0.12 m box (rod count scales with 1/d²).
    Fixed,
}

/// The `"scenario"` of a study file: the tag of `S` ([`Studied::SCENARIO`]), nothing else. It is
/// left out of a wall study's JSON, so a wall study reads and writes as it did before studies
/// named their scenario.
pub struct ScenarioTag<S>(PhantomData<fn() -> S>);

impl<S> ScenarioTag<S> {
    /// The tag of `S`.
    pub fn new() -> Self {
        ScenarioTag(PhantomData)
    }
}
impl<S> Default for ScenarioTag<S> {
    fn default() -> Self {
        Self::new()
    }
}
impl<S> Clone for ScenarioTag<S> {
    fn clone(&self) -> Self {
        Self::new()
    }
}
impl<S> PartialEq for ScenarioTag<S> {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}
impl<S: Studied> std::fmt::Debug for ScenarioTag<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(S::SCENARIO)
    }
}
impl<S: Studied> ScenarioTag<S> {
    /// True for the retaining wall, whose study files need not name it.
    pub fn is_wall(&self) -> bool {
        S::SCENARIO == WallTestSpec::SCENARIO
    }
}
impl<S: Studied> Serialize for ScenarioTag<S> {
    fn serialize<Z: serde::Serializer>(&self, z: Z) -> Result<Z::Ok, Z::Error> {
        z.serialize_str(S::SCENARIO)
    }
}
impl<'de, S: Studied> Deserialize<'de> for ScenarioTag<S> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let tag = String::deserialize(d)?;
        if tag == S::SCENARIO {
            Ok(Self::new())
        } else {
            Err(serde::de::Error::custom(format!("`{tag}` where `{}` was expected", S::SCENARIO)))
        }
    }
}

/// A study file. `S` is the studied scenario: the retaining wall (the default, and the scenario of
/// every study file that names none) or any other [`Studied`] scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, bound(serialize = "S: Studied", deserialize = "S: Studied"))]
pub struct StudySpec<S: Studied = WallTestSpec> {
    /// Name (used for the output folder).
    pub name: String,
    /// The scenario (`retaining_wall` when left out).
    #[serde(default, skip_serializing_if = "ScenarioTag::is_wall")]
    pub scenario: ScenarioTag<S>,
    /// What a reader should know.
    #[serde(default)]
    pub description: String,
    /// The varied parameter.
    pub parameter: Parameter,
    /// Its values (unit as in [`Parameter::label`]); ignored for `packing`.
    #[serde(default)]
    pub values: Vec<Real>,
    /// Random-packing seeds (at least 3 for intervals).
    #[serde(default = "default_seeds")]
    pub seeds: Vec<u64>,
    /// Include the ordered (square-lattice) packing.
    #[serde(default = "included_by_default")]
    pub ordered: bool,
    /// Include random packings.
    #[serde(default = "included_by_default")]
    pub random: bool,
    /// Diameter study: domain sizing.
    #[serde(default)]
    pub domain: Domain,
    /// The base test every run starts from (default: the scenario's defaults, for the wall the
    /// paper's wall test).
    #[serde(default)]
    pub base: S,
}

fn default_seeds() -> Vec<u64> {
    vec![1, 2, 3]
}
fn included_by_default() -> bool {
    true
}

/// The first pair of indices `(a, b)`, `a < b`, whose values are equal.
fn first_repeat<T: PartialEq>(v: &[T]) -> Option<(usize, usize)> {
    (1..v.len()).find_map(|b| v[..b].iter().position(|x| *x == v[b]).map(|a| (a, b)))
}

impl<S: Studied> StudySpec<S> {
    /// Checks the study.
    pub fn validate(&self) -> Result<(), StudyError> {
        let bad = |f: &str, m: String| Err(StudyError::Invalid { field: f.into(), message: m });
        if !S::PARAMETERS.contains(&self.parameter) {
            return Err(StudyError::NotStudied {
                scenario: S::SCENARIO,
                parameter: self.parameter,
                allowed: S::PARAMETERS.iter().map(|p| p.name()).collect::<Vec<_>>().join(", "),
            });
        }
        if self.parameter != Parameter::Packing && self.values.is_empty() {
            return bad("values", "at least one value is needed".into());
        }
        for (k, &v) in self.values.iter().enumerate() {
            let ok = match self.parameter {
                Parameter::FrictionDeg => v > 0.0 && v < 89.0,
                Parameter::StiffnessFactor => v > 0.0 && v <= 1e4,
                Parameter::DiameterMm => v > 0.0 && v <= 1e3,
                Parameter::Packing => true,
            };
            if !ok || !v.is_finite() {
                return bad(
                    &format!("values[{k}]"),
                    format!("{v} is outside the allowed range for {}", self.parameter.label()),
                );
            }
        }
        if let Some((a, b)) = first_repeat(&self.values) {
            return bad(
                &format!("values[{b}]"),
                format!(
                    "{} repeats values[{a}]: each grid value is run once (a repeat would count one run as two)",
                    self.values[b]
                ),
            );
        }
        if let Some((a, b)) = first_repeat(&self.seeds) {
            return bad(&format!("seeds[{b}]"), format!("seed {} repeats seeds[{a}]", self.seeds[b]));
        }
        if !self.ordered && !self.random {
            return bad("ordered", "at least one of `ordered` and `random` must be true".into());
        }
        if self.random && self.seeds.is_empty() {
            return bad("seeds", "random packings need at least one seed".into());
        }
        rodbox_scenarios::Scenario::validate(&self.base)
            .map_err(|e| StudyError::Invalid { field: "base".into(), message: e.to_string() })
    }

    /// The `--quick` version: the scenario's small and short base ([`Studied::quick`]), for smoke
    /// runs and tests.
    pub fn quick(&self) -> StudySpec<S> {
        let mut s = self.clone();
        s.base = self.base.quick();
        s.name = format!("{}-quick", self.name);
        s
    }
}

/// One run of a study, as a line of `rodbox study plan`: its spec is written under the scenario's
/// [`Studied::RUN_FIELD`] (`wall` for the wall test, as before studies were generic).
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec<S: Studied = WallTestSpec> {
    /// Key: FNV-1a 64 of the canonical (compact) JSON of `spec`, in hex.
    pub key: String,
    /// Parameter name.
    pub parameter: Parameter,
    /// Parameter value (unit as in the label); NaN-free.
    pub value: Real,
    /// `ordered` or `random`.
    pub packing: String,
    /// Seed (0 for ordered).
    pub seed: u64,
    /// The full scenario spec of the run.
    pub spec: S,
}

impl<S: Studied> Serialize for RunSpec<S> {
    fn serialize<Z: serde::Serializer>(&self, z: Z) -> Result<Z::Ok, Z::Error> {
        use serde::ser::SerializeStruct;
        let mut st = z.serialize_struct("RunSpec", 6)?;
        st.serialize_field("key", &self.key)?;
        st.serialize_field("parameter", &self.parameter)?;
        st.serialize_field("value", &self.value)?;
        st.serialize_field("packing", &self.packing)?;
        st.serialize_field("seed", &self.seed)?;
        st.serialize_field(S::RUN_FIELD, &self.spec)?;
        st.end()
    }
}

impl<'de, S: Studied> Deserialize<'de> for RunSpec<S> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        struct Raw {
            key: String,
            parameter: Parameter,
            value: Real,
            packing: String,
            seed: u64,
            #[serde(flatten)]
            rest: serde_json::Map<String, serde_json::Value>,
        }
        let mut raw = Raw::deserialize(d)?;
        let spec = raw
            .rest
            .remove(S::RUN_FIELD)
            .ok_or_else(|| serde::de::Error::missing_field(S::RUN_FIELD))
            .and_then(|v| S::deserialize(v).map_err(serde::de::Error::custom))?;
        Ok(RunSpec {
            key: raw.key,
            parameter: raw.parameter,
            value: raw.value,
            packing: raw.packing,
            seed: raw.seed,
            spec,
        })
    }
}

/// FNV-1a 64-bit hash, hex.
pub fn fnv_hex(text: &str) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}

fn run_key<S: Serialize>(spec: &S) -> String {
    fnv_hex(&serde_json::to_string(spec).expect("spec serialises"))
}

/// Expands a study into its runs, in a fixed order.
pub fn plan<S: Studied>(study: &StudySpec<S>) -> Result<Vec<RunSpec<S>>, StudyError> {
    study.validate()?;
    let values: Vec<Real> = if study.parameter == Parameter::Packing { vec![0.0] } else { study.values.clone() };
    let mut runs = Vec::new();
    for &v in &values {
        let base = study.base.vary(study.parameter, v, study.domain);
        for (packing, seed, p) in packing_variants(study, base.packing()) {
            let spec = base.with_packing(p);
            runs.push(RunSpec { key: run_key(&spec), parameter: study.parameter, value: v, packing, seed, spec });
        }
    }
    Ok(runs)
}

/// The ordered lattice and one random packing per seed (keeping the base's porosity and
/// dispersion), as the study asks.
fn packing_variants<S: Studied>(study: &StudySpec<S>, base: &BackfillPacking) -> Vec<(String, u64, BackfillPacking)> {
    let mut variants: Vec<(String, u64, BackfillPacking)> = Vec::new();
    if study.ordered {
        variants.push(("ordered".into(), 0, BackfillPacking::Square { diameter_spread_m: 0.0, seed: 0 }));
    }
    if study.random {
        let (porosity, dispersion) = match *base {
            BackfillPacking::Random { porosity, dispersion, .. } => (porosity, dispersion),
            _ => (0.207, 0.0),
        };
        for &seed in &study.seeds {
            variants.push(("random".into(), seed, BackfillPacking::Random { porosity, seed, dispersion }));
        }
    }
    variants
}

/// One row of study.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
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
    /// K_a.
    pub ka: Option<Real>,
    /// K_p peak.
    pub kp_peak: Option<Real>,
    /// K_p at large displacement.
    pub kp_residual: Option<Real>,
    /// K0.
    pub k0: Real,
    /// Largest inertial number of the run's branches.
    pub inertial_number: Real,
    /// True when a branch broke the quasi-static limit.
    pub flagged: bool,
    /// Coulomb K_a.
    pub coulomb_ka: Option<Real>,
    /// Coulomb K_p.
    pub coulomb_kp: Option<Real>,
    /// 95 % interval of K_a (aggregates).
    pub ka_ci95: Option<(Real, Real)>,
    /// 95 % interval of K_p peak (aggregates).
    pub kp_peak_ci95: Option<(Real, Real)>,
    /// 95 % interval of K_p residual (aggregates).
    pub kp_residual_ci95: Option<(Real, Real)>,
    /// True when the run was partial.
    pub partial: bool,
}

pub(crate) fn ci(values: &[Real]) -> (Option<Real>, Option<(Real, Real)>) {
    match rodbox_theory::mean_ci95(values) {
        Ok(i) if i.is_defined() => (Some(i.mean), Some((i.lo, i.hi))),
        Ok(i) => (Some(i.mean), None),
        Err(_) => (None, None),
    }
}

/// Rows for finished runs (in plan order) plus one `mean` row per (value, packing) with ≥ 1 run.
pub fn aggregate(runs: &[RunSpec], results: &[Option<WallTestResult>]) -> Vec<Row> {
    let mut rows = Vec::new();
    for (r, res) in runs.iter().zip(results) {
        let Some(x) = res else { continue };
        let inertial = x.branches.iter().map(|b| b.quasi_static.inertial_number).fold(0.0, Real::max);
        rows.push(Row {
            kind: "run".into(),
            parameter: r.parameter,
            value: r.value,
            packing: r.packing.clone(),
            seed: r.seed,
            key: Some(r.key.clone()),
            ka: x.ka,
            kp_peak: x.kp_peak,
            kp_residual: x.kp_residual,
            k0: x.k0,
            inertial_number: inertial,
            flagged: x.branches.iter().any(|b| b.quasi_static.flagged),
            coulomb_ka: x.coulomb_ka,
            coulomb_kp: x.coulomb_kp,
            ka_ci95: None,
            kp_peak_ci95: None,
            kp_residual_ci95: None,
            partial: x.partial,
        });
    }
    let mut groups: Vec<(Real, String)> = Vec::new();
    for r in rows.iter() {
        if !groups.iter().any(|(v, p)| *v == r.value && *p == r.packing) {
            groups.push((r.value, r.packing.clone()));
        }
    }
    let mut agg = Vec::new();
    for (v, p) in groups {
        let g: Vec<&Row> = rows.iter().filter(|r| r.value == v && r.packing == p).collect();
        let col = |f: fn(&Row) -> Option<Real>| g.iter().filter_map(|r| f(r)).collect::<Vec<Real>>();
        let (ka, ka_ci) = ci(&col(|r| r.ka));
        let (kpp, kpp_ci) = ci(&col(|r| r.kp_peak));
        let (kpr, kpr_ci) = ci(&col(|r| r.kp_residual));
        let k0s: Vec<Real> = g.iter().map(|r| r.k0).collect();
        agg.push(Row {
            kind: "mean".into(),
            parameter: g[0].parameter,
            value: v,
            packing: p,
            seed: g.len() as u64,
            key: None,
            ka,
            kp_peak: kpp,
            kp_residual: kpr,
            k0: k0s.iter().sum::<Real>() / k0s.len() as Real,
            inertial_number: g.iter().map(|r| r.inertial_number).fold(0.0, Real::max),
            flagged: g.iter().any(|r| r.flagged),
            coulomb_ka: g[0].coulomb_ka,
            coulomb_kp: g[0].coulomb_kp,
            ka_ci95: ka_ci,
            kp_peak_ci95: kpp_ci,
            kp_residual_ci95: kpr_ci,
            partial: g.iter().any(|r| r.partial),
        });
    }
    rows.extend(agg);
    rows
}

/// One of the paper's findings, checked against the data.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Conclusion {
    /// The paper's claim.
    pub claim: String,
    /// `yes`, `no` (significant opposite sign or difference), or `inconclusive`.
    pub reproduced: String,
    /// The numbers behind the verdict.
    pub evidence: String,
}

/// The fitted slope of `y` against `x` as a [`Conclusion`] about `claim`, its verdict given by
/// `verdict` from the sign the 95 % interval supports (`None`: the interval contains zero).
pub(crate) fn fit_trend(
    claim: &str,
    x: &[Real],
    y: &[Real],
    xname: &str,
    verdict: impl Fn(Option<rodbox_theory::Sign>) -> &'static str,
) -> (Option<rodbox_theory::LinearFit>, Conclusion) {
    match rodbox_theory::linear_fit(x, y) {
        Ok(f) => {
            let reproduced = verdict(rodbox_theory::slope_sign_significant(&f));
            let c = Conclusion {
                claim: claim.into(),
                reproduced: reproduced.into(),
                evidence: format!(
                    "slope {:.4} per {xname}, 95 % CI [{:.4}, {:.4}], n = {}",
                    f.slope, f.slope_ci95.0, f.slope_ci95.1, f.n
                ),
            };
            (Some(f), c)
        }
        Err(e) => (
            None,
            Conclusion { claim: claim.into(), reproduced: "inconclusive".into(), evidence: format!("no fit: {e}") },
        ),
    }
}

fn slope_verdict(claim: &str, x: &[Real], y: &[Real], expect_positive: bool, xname: &str) -> Conclusion {
    let verdict = |sig| match sig {
        Some(rodbox_theory::Sign::Positive) if expect_positive => "yes",
        Some(rodbox_theory::Sign::Negative) if !expect_positive => "yes",
        Some(_) => "no",
        None => "inconclusive",
    };
    fit_trend(claim, x, y, xname, verdict).1
}

/// The axis a trend is fitted on (the stiffness per decade) and the unit of its slope.
pub(crate) fn trend_axis(parameter: Parameter) -> (fn(Real) -> Real, &'static str) {
    match parameter {
        Parameter::FrictionDeg => (|v| v, "deg"),
        Parameter::StiffnessFactor => (|v: Real| v.log10(), "decade of kn"),
        Parameter::DiameterMm | Parameter::Packing => (|v| v, "mm"),
    }
}

/// The paper's conclusions that this study's parameter can test, from its run rows.
pub fn conclusions(parameter: Parameter, rows: &[Row]) -> Vec<Conclusion> {
    let runs: Vec<&Row> = rows.iter().filter(|r| r.kind == "run").collect();
    // trends are fitted on the random packings (the soil-like ones) when there are any: a
    // lattice's passive K is orders of magnitude larger and would dominate a pooled fit
    let trend: Vec<&Row> = if runs.iter().any(|r| r.packing == "random") {
        runs.iter().copied().filter(|r| r.packing == "random").collect()
    } else {
        runs.clone()
    };
    let xy = |f: fn(&Row) -> Option<Real>, transform: fn(Real) -> Real| {
        let mut x = Vec::new();
        let mut y = Vec::new();
        for r in &trend {
            if let Some(v) = f(r) {
                x.push(transform(r.value));
                y.push(v);
            }
        }
        (x, y)
    };
    let mut out = Vec::new();
    let (name, up_ka, up_kp) = match parameter {
        Parameter::FrictionDeg => ("friction angle up", false, true),
        Parameter::StiffnessFactor => ("stiffness up", false, true),
        Parameter::DiameterMm => ("diameter up", true, false),
        Parameter::Packing => ("", false, false),
    };
    let (tr, xname) = trend_axis(parameter);
    if parameter != Parameter::Packing {
        let (x, y) = xy(|r| r.ka, tr);
        out.push(slope_verdict(
            &format!("{name}: K_a {} (random packings)", if up_ka { "up" } else { "down" }),
            &x,
            &y,
            up_ka,
            xname,
        ));
        let (x, y) = xy(|r| r.kp_peak, tr);
        out.push(slope_verdict(
            &format!("{name}: K_p {} (random packings)", if up_kp { "up" } else { "down" }),
            &x,
            &y,
            up_kp,
            xname,
        ));
    }
    // ordered packing gives larger pressure than random (passive peak), pooled over the study
    let ord: Vec<Real> = runs.iter().filter(|r| r.packing == "ordered").filter_map(|r| r.kp_peak).collect();
    let rnd: Vec<Real> = runs.iter().filter(|r| r.packing == "random").filter_map(|r| r.kp_peak).collect();
    if !ord.is_empty() && !rnd.is_empty() {
        // paired by value: ordered minus mean random at the same value
        let mut diffs = Vec::new();
        let values: Vec<Real> = {
            let mut v: Vec<Real> = runs.iter().map(|r| r.value).collect();
            v.dedup();
            v
        };
        for v in values {
            let o: Vec<Real> =
                runs.iter().filter(|r| r.value == v && r.packing == "ordered").filter_map(|r| r.kp_peak).collect();
            let q: Vec<Real> =
                runs.iter().filter(|r| r.value == v && r.packing == "random").filter_map(|r| r.kp_peak).collect();
            if !o.is_empty() && !q.is_empty() {
                diffs.push(o.iter().sum::<Real>() / o.len() as Real - q.iter().sum::<Real>() / q.len() as Real);
            }
        }
        let (verdict, ev) = if diffs.len() >= 2 {
            match rodbox_theory::mean_ci95(&diffs) {
                Ok(i) if i.is_defined() && i.lo > 0.0 => (
                    "yes",
                    format!(
                        "mean K_p(ordered) - K_p(random) = {:.3}, 95 % CI [{:.3}, {:.3}] over {} values",
                        i.mean, i.lo, i.hi, i.n
                    ),
                ),
                Ok(i) if i.is_defined() && i.hi < 0.0 => (
                    "no",
                    format!("mean difference {:.3}, 95 % CI [{:.3}, {:.3}]: ordered is lower", i.mean, i.lo, i.hi),
                ),
                Ok(i) => {
                    ("inconclusive", format!("mean difference {:.3}, CI [{:.3}, {:.3}] contains 0", i.mean, i.lo, i.hi))
                }
                Err(e) => ("inconclusive", e.to_string()),
            }
        } else {
            let rmean = rnd.iter().sum::<Real>() / rnd.len() as Real;
            let (rm, rci) = ci(&rnd);
            let o = ord[0];
            match rci {
                Some((lo, hi)) if o > hi => {
                    ("yes", format!("K_p ordered {o:.3} above the random 95 % CI [{lo:.3}, {hi:.3}]"))
                }
                Some((lo, hi)) if o < lo => {
                    ("no", format!("K_p ordered {o:.3} below the random 95 % CI [{lo:.3}, {hi:.3}]"))
                }
                _ => ("inconclusive", format!("K_p ordered {o:.3}, random mean {:.3}", rm.unwrap_or(rmean))),
            }
        };
        out.push(Conclusion {
            claim: "ordered packing: larger (passive) pressure than random".into(),
            reproduced: verdict.into(),
            evidence: ev,
        });
    }
    // random passive close to Coulomb (at large displacement)
    let pairs: Vec<(Real, Real)> =
        runs.iter().filter(|r| r.packing == "random").filter_map(|r| Some((r.kp_residual?, r.coulomb_kp?))).collect();
    if !pairs.is_empty() {
        let rel: Vec<Real> = pairs.iter().map(|(k, c)| (k - c) / c).collect();
        let m = rel.iter().sum::<Real>() / rel.len() as Real;
        let verdict = if m.abs() <= 0.25 { "yes" } else { "no" };
        out.push(Conclusion {
            claim: "random packing: passive K at large displacement close to Coulomb (within 25 %)".into(),
            reproduced: verdict.into(),
            evidence: format!("mean relative difference {:+.1} % over {} runs", 100.0 * m, rel.len()),
        });
    }
    out
}

/// study.json of a wall study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyOutput {
    /// The study (defaults filled in).
    pub study: StudySpec,
    /// Runs planned.
    pub planned: usize,
    /// Runs finished.
    pub finished: usize,
    /// Rows (runs, then means).
    pub rows: Vec<Row>,
    /// Paper conclusions checked.
    pub conclusions: Vec<Conclusion>,
}

/// The scenarios a study file may name in `"scenario"`.
pub const STUDIED_SCENARIOS: &[&str] = &[WallTestSpec::SCENARIO, BiaxialSpec::SCENARIO];

/// A study of any studied scenario, as read from a study file.
#[derive(Debug, Clone, PartialEq)]
pub enum AnyStudy {
    /// A retaining-wall study (a study file without `"scenario"`).
    Wall(StudySpec<WallTestSpec>),
    /// A biaxial-test study.
    Biaxial(StudySpec<BiaxialSpec>),
}

/// Runs `$body` with `$s` bound to the typed study inside an [`AnyStudy`] (one arm per studied
/// scenario), so code generic over [`Studied`] is written once.
#[macro_export]
macro_rules! with_study {
    ($any:expr, $s:ident => $body:expr) => {
        match $any {
            $crate::AnyStudy::Wall($s) => $body,
            $crate::AnyStudy::Biaxial($s) => $body,
        }
    };
}

fn parse_as<S: Studied>(v: serde_json::Value) -> Result<StudySpec<S>, StudyError> {
    let s: StudySpec<S> = rodbox_scenarios::input::from_value_at(v, "")?;
    s.validate()?;
    Ok(s)
}

impl AnyStudy {
    /// Reads and checks a study file's text, naming the JSON path of a wrong field.
    pub fn from_json_str(text: &str) -> Result<AnyStudy, StudyError> {
        Self::from_value(rodbox_scenarios::input::parse_value(text)?)
    }

    /// Reads and checks a parsed study file.
    pub fn from_value(v: serde_json::Value) -> Result<AnyStudy, StudyError> {
        let tag = match v.get("scenario") {
            None => WallTestSpec::SCENARIO.to_string(),
            Some(serde_json::Value::String(t)) => t.clone(),
            Some(other) => return Err(StudyError::UnknownScenario(other.to_string())),
        };
        match tag.as_str() {
            WallTestSpec::SCENARIO => parse_as(v).map(AnyStudy::Wall),
            BiaxialSpec::SCENARIO => parse_as(v).map(AnyStudy::Biaxial),
            _ => Err(StudyError::UnknownScenario(tag)),
        }
    }

    /// The study's name.
    pub fn name(&self) -> &str {
        with_study!(self, s => &s.name)
    }

    /// The `--quick` version ([`StudySpec::quick`]).
    pub fn quick(&self) -> AnyStudy {
        match self {
            AnyStudy::Wall(s) => AnyStudy::Wall(s.quick()),
            AnyStudy::Biaxial(s) => AnyStudy::Biaxial(s.quick()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study(p: Parameter, values: Vec<Real>) -> StudySpec {
        StudySpec {
            name: "t".into(),
            scenario: ScenarioTag::new(),
            description: String::new(),
            parameter: p,
            values,
            seeds: vec![1, 2, 3],
            ordered: true,
            random: true,
            domain: Domain::Scaled,
            base: WallTestSpec::default(),
        }
    }

    #[test]
    fn plan_expands_values_packings_seeds_with_distinct_keys() {
        let runs = plan(&study(Parameter::FrictionDeg, vec![15.9, 20.9])).unwrap();
        assert_eq!(runs.len(), 2 * 4);
        let mut keys: Vec<&String> = runs.iter().map(|r| &r.key).collect();
        keys.sort();
        keys.dedup();
        assert_eq!(keys.len(), 8);
        assert!((runs[0].spec.model.material.contact.mu() - 15.9_f64.to_radians().tan()).abs() < 1e-12);
        // the plan is deterministic
        assert_eq!(plan(&study(Parameter::FrictionDeg, vec![15.9, 20.9])).unwrap(), runs);
    }

    #[test]
    fn repeated_grid_values_and_seeds_are_refused() {
        let e = study(Parameter::FrictionDeg, vec![20.9, 15.9, 20.9]).validate().unwrap_err().to_string();
        assert!(e.contains("values[2]") && e.contains("values[0]") && e.contains("20.9"), "{e}");
        let mut s = study(Parameter::FrictionDeg, vec![20.9]);
        s.seeds = vec![1, 2, 1];
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains("seeds[2]") && e.contains("seeds[0]"), "{e}");
        assert!(study(Parameter::FrictionDeg, vec![15.9, 20.9]).validate().is_ok());
    }

    #[test]
    fn stiffness_and_diameter_plans() {
        let runs = plan(&study(Parameter::StiffnessFactor, vec![0.1, 10.0])).unwrap();
        assert!((runs[0].spec.model.material.contact.kn() - 1.035e6).abs() < 1e-3);
        assert!((runs[4].spec.model.material.contact.ks() - 1.95e7).abs() < 1e-3);
        let mut s = study(Parameter::DiameterMm, vec![3.0]);
        s.domain = Domain::Fixed;
        let runs = plan(&s).unwrap();
        assert_eq!(runs[0].spec.columns, 200);
        assert_eq!(runs[0].spec.layers, 40);
    }

    #[test]
    fn invalid_values_name_the_field() {
        let e = plan(&study(Parameter::FrictionDeg, vec![20.0, -3.0])).unwrap_err().to_string();
        assert!(e.contains("values[1]") && e.contains("-3"), "{e}");
        let e = plan(&study(Parameter::FrictionDeg, vec![])).unwrap_err().to_string();
        assert!(e.contains("values"), "{e}");
    }

    fn row(v: Real, packing: &str, ka: Real, kp: Real) -> Row {
        Row {
            kind: "run".into(),
            parameter: Parameter::FrictionDeg,
            value: v,
            packing: packing.into(),
            seed: 1,
            key: None,
            ka: Some(ka),
            kp_peak: Some(kp),
            kp_residual: Some(kp),
            k0: 0.5,
            inertial_number: 1e-4,
            flagged: false,
            coulomb_ka: Some(0.2),
            coulomb_kp: Some(5.0),
            ka_ci95: None,
            kp_peak_ci95: None,
            kp_residual_ci95: None,
            partial: false,
        }
    }

    #[test]
    fn conclusions_follow_the_data_not_the_paper() {
        // data where K_a falls and K_p rises with friction: reproduced
        let rows: Vec<Row> = (0..6)
            .map(|k| {
                row(
                    15.0 + 5.0 * k as Real,
                    "random",
                    0.5 - 0.03 * k as Real + 0.001 * (k % 2) as Real,
                    3.0 + 0.5 * k as Real,
                )
            })
            .collect();
        let c = conclusions(Parameter::FrictionDeg, &rows);
        assert_eq!(c[0].reproduced, "yes");
        assert_eq!(c[1].reproduced, "yes");
        // the opposite trend: not reproduced
        let rows: Vec<Row> = (0..6)
            .map(|k| {
                row(
                    15.0 + 5.0 * k as Real,
                    "random",
                    0.3 + 0.03 * k as Real + 0.001 * (k % 2) as Real,
                    3.0 - 0.2 * k as Real + 0.01 * (k % 3) as Real,
                )
            })
            .collect();
        let c = conclusions(Parameter::FrictionDeg, &rows);
        assert_eq!(c[0].reproduced, "no");
        assert_eq!(c[1].reproduced, "no");
        // flat noise: inconclusive
        let rows: Vec<Row> = (0..6)
            .map(|k| {
                row(
                    15.0 + 5.0 * k as Real,
                    "random",
                    0.3 + 0.05 * ((k * 7) % 3) as Real,
                    3.0 + 0.4 * ((k * 5) % 3) as Real,
                )
            })
            .collect();
        assert_eq!(conclusions(Parameter::FrictionDeg, &rows)[0].reproduced, "inconclusive");
    }

    #[test]
    fn mean_interval_and_packing_conclusion() {
        let runs: Vec<RunSpec> = plan(&study(Parameter::FrictionDeg, vec![20.9])).unwrap();
        assert_eq!(runs.len(), 4);
        let rows = vec![
            row(20.9, "ordered", 0.1, 9.0),
            row(20.9, "random", 0.3, 4.0),
            row(20.9, "random", 0.32, 4.4),
            row(20.9, "random", 0.34, 4.2),
        ];
        let means: Vec<Row> = rows.iter().filter(|r| r.packing == "random").cloned().collect();
        let (m, c) = ci(&means.iter().filter_map(|r| r.ka).collect::<Vec<_>>());
        assert!((m.unwrap() - 0.32).abs() < 1e-12);
        let (lo, hi) = c.unwrap();
        assert!(lo < 0.32 && hi > 0.32 && (hi - lo - 2.0 * 4.303 * 0.02 / 3f64.sqrt()).abs() < 1e-3);
        let c = conclusions(Parameter::FrictionDeg, &rows);
        assert_eq!(c.iter().find(|c| c.claim.starts_with("ordered")).unwrap().reproduced, "yes");
    }

    #[test]
    fn a_study_file_without_scenario_is_a_wall_study_and_writes_no_tag() {
        let text = r#"{"name": "f", "parameter": "friction_deg", "values": [20.9]}"#;
        let AnyStudy::Wall(s) = AnyStudy::from_json_str(text).unwrap() else { panic!("not a wall study") };
        let json = serde_json::to_string(&s).unwrap();
        assert!(!json.contains("scenario"), "{json}");
        assert_eq!(serde_json::from_str::<StudySpec>(&json).unwrap(), s);
        // the run key is the hash of the wall spec alone, as before studies named their scenario
        let runs = plan(&s).unwrap();
        assert_eq!(runs[0].key, fnv_hex(&serde_json::to_string(&runs[0].spec).unwrap()));
        let line = serde_json::to_string(&runs[0]).unwrap();
        assert!(line.contains("\"wall\":{"), "{line}");
        assert_eq!(serde_json::from_str::<RunSpec>(&line).unwrap(), runs[0]);
    }

    #[test]
    fn a_biaxial_study_names_its_scenario_and_varies_the_contact() {
        let text = r#"{"name": "b", "scenario": "biaxial", "parameter": "friction_deg", "values": [10, 30],
                       "ordered": false, "base": {"columns": 12}}"#;
        let AnyStudy::Biaxial(s) = AnyStudy::from_json_str(text).unwrap() else { panic!("not a biaxial study") };
        assert_eq!(s.base.columns, 12);
        let runs = plan(&s).unwrap();
        assert_eq!(runs.len(), 2 * 3);
        assert!((runs[3].spec.model.material.contact.mu() - 30f64.to_radians().tan()).abs() < 1e-12);
        let json = serde_json::to_string(&s).unwrap();
        assert!(json.contains(r#""scenario":"biaxial""#), "{json}");
        let line = serde_json::to_string(&runs[0]).unwrap();
        assert_eq!(serde_json::from_str::<RunSpec<BiaxialSpec>>(&line).unwrap(), runs[0]);
        // a biaxial study read as a wall study is refused by its tag
        assert!(serde_json::from_str::<StudySpec>(&json).is_err());
    }

    #[test]
    fn an_unstudied_scenario_and_a_wrong_base_are_refused_by_name() {
        let e = AnyStudy::from_json_str(r#"{"name": "d", "scenario": "direct_shear", "parameter": "packing"}"#)
            .unwrap_err()
            .to_string();
        assert!(e.contains("direct_shear") && e.contains("retaining_wall") && e.contains("biaxial"), "{e}");
        let e = AnyStudy::from_json_str(
            r#"{"name": "b", "scenario": "biaxial", "parameter": "packing", "base": {"active_max_ratio": 0.1}}"#,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("active_max_ratio"), "{e}");
    }
}
