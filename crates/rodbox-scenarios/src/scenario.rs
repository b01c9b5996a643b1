//! The one shape every scenario has: [`Scenario`] (a spec that can be validated, run, slowed down
//! and jittered) and [`Outcome`] (its result: partial or not, headline, the numbers a
//! certification compares and a study tabulates, curves, report files).
//!
//! ## Why a trait
//! The command line, the certification, the reports and the studies need the same five things of
//! every scenario. Written as one `match` per consumer, a new scenario had to be added in each of
//! them by hand, and a consumer that forgot it compiled anyway (`--certify` silently did nothing).
//! As a trait, a new scenario is one module implementing [`Scenario`] and [`Outcome`] plus one line
//! in the registry ([`crate::ScenarioSpec`]); the compiler names every method it still lacks.
//!
//! ## One certification
//! [`certify`] is the only quasi-static certification: the run is compared with the same spec at
//! half speed ([`Scenario::at_speed`]) and, where the scenario can jitter its packing
//! ([`Scenario::jittered`]), with a twin whose rods were moved by 1e-6 d, so that a rate effect can
//! be told from the chaotic scatter of one run; with `members` ≥ 2 it adds an ensemble of paired
//! runs whose mean change has a Student-t interval. Every certified quantity uses the same
//! relative change ([`relative_change`]: undefined at a zero or non-finite base).
//!
//! Drivers never write files: [`Outcome::report`] returns the report as named texts and the caller
//! writes them.

use crate::common::{mean, Curve, RunControl, ScenarioError};
use rodbox_core::{InputError, Real};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// A named number of a result (`None`: not measured in this run, e.g. a branch not run).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Quantity {
    /// Name with its unit where it has one (e.g. `K_a`, `φ_peak (deg)`).
    pub name: String,
    /// The value.
    pub value: Option<Real>,
}

impl Quantity {
    /// A named value.
    pub fn new(name: impl Into<String>, value: Option<Real>) -> Self {
        Self { name: name.into(), value }
    }
}

/// One file of a scenario's report: its name in the output folder and its text.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportFile {
    /// File name (e.g. `report.md`, `k_h.svg`).
    pub name: String,
    /// Its contents.
    pub text: String,
}

impl ReportFile {
    /// A named text.
    pub fn new(name: impl Into<String>, text: impl Into<String>) -> Self {
        Self { name: name.into(), text: text.into() }
    }
}

/// A scenario's result.
pub trait Outcome: Clone + Send + Sync + Serialize + DeserializeOwned {
    /// True when the run was interrupted and the result holds only what was recorded so far.
    fn partial(&self) -> bool;
    /// The one-line summary printed after a run.
    fn headline(&self) -> String;
    /// The headline numbers, for studies and summaries.
    fn numbers(&self) -> Vec<Quantity>;
    /// The numbers the half-speed certification compares, in a fixed order (a result with fewer
    /// of them, e.g. a cancelled rerun, gives the leading ones).
    fn certified(&self) -> Vec<Quantity>;
    /// The measured curves.
    fn curves(&self) -> Vec<&Curve>;
    /// The report files besides `result.json` (`curves.csv`, `report.md`, figures).
    fn report(&self) -> Vec<ReportFile>;
}

/// A scenario: the spec of one numerical experiment.
pub trait Scenario: Clone + Send + Sync + Serialize + DeserializeOwned {
    /// Its result.
    type Outcome: Outcome;
    /// Checks the whole spec, naming the field on error.
    fn validate(&self) -> Result<(), ScenarioError>;
    /// Runs it, reporting progress through `ctl` and honouring its cancel flag.
    fn run(&self, ctl: &RunControl) -> Result<Self::Outcome, ScenarioError>;
    /// The same test with every loading speed multiplied by `factor` (certification: 0.5).
    fn at_speed(&self, factor: Real) -> Self;
    /// The same test with every rod of the initial packing moved by up to 1e-6 d, jitter seed
    /// `+ k`; `None` for a scenario without a jitter option (then it is certified against half
    /// speed only).
    fn jittered(&self, k: u64) -> Option<Self>;
}

/// |b − a| / |a|, the relative change of a certified quantity from `a` (the run) to `b` (its
/// half-speed or jittered rerun); `None` when `a` is zero or either is not finite, so no
/// certification divides by zero or passes on an undefined change.
pub fn relative_change(a: Real, b: Real) -> Option<Real> {
    (a != 0.0 && a.is_finite() && b.is_finite()).then(|| (b - a).abs() / a.abs())
}

/// Tolerance of the half-speed certification (3 %).
pub const CERTIFY_TOLERANCE: Real = 0.03;

/// Largest ensemble of a certification.
pub const MAX_MEMBERS: usize = 1000;

/// One certified quantity: the run, its half-speed rerun and its jittered twin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CertifiedChange {
    /// The quantity ([`Outcome::certified`]).
    pub name: String,
    /// Its value in the run.
    pub full: Option<Real>,
    /// Its value at half speed.
    pub half_speed: Option<Real>,
    /// Relative change at half speed.
    pub change: Option<Real>,
    /// Its value in the jittered twin (`None` without a twin).
    pub twin: Option<Real>,
    /// Relative difference between the run and its jittered twin at the same speed.
    pub scatter: Option<Real>,
}

/// Quasi-static certification of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Certification<O> {
    /// One entry per certified quantity.
    pub changes: Vec<CertifiedChange>,
    /// Tolerance (0.03).
    pub tolerance: Real,
    /// True when every defined half-speed change is within the tolerance.
    pub passed: bool,
    /// With a twin: true when every change is within max(tolerance, 2 × the twin's difference),
    /// i.e. the half-speed run differs no more than the run differs from its own jittered twin, so
    /// no rate effect is visible above the chaotic scatter (which a single run cannot get below).
    /// `None` for a scenario without a twin.
    pub within_scatter: Option<bool>,
    /// The half-speed result.
    pub half_speed: Box<O>,
    /// The jittered full-speed twin, for a scenario that can jitter.
    pub twin: Option<Box<O>>,
    /// The ensemble certification (`members` ≥ 2 paired runs), when asked for.
    pub ensemble: Option<EnsembleCertification>,
}

/// Certification of a chaotic run by an ensemble: `members` pairs of runs (full speed, half
/// speed) of the same packing, pair k with its rods moved by 1e-6 d (jitter seed + k; pair 0 is
/// the run itself and the plain half-speed run). One random-packing run cannot be certified to
/// 3 %: a 1e-6 d jitter alone moves a wall test's K_p by 6-10 % (docs/validation.md). The paired
/// mean change averages that chaotic scatter out, and its Student-t interval says how well.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnsembleCertification {
    /// Number of pairs.
    pub members: usize,
    /// One entry per certified quantity (`change` is `None` when a member did not measure it).
    pub changes: Vec<NamedEnsembleChange>,
    /// Tolerance on the mean change (0.03).
    pub tolerance: Real,
    /// True when every 95 % interval of the mean change lies inside ±tolerance: certified.
    pub passed: bool,
    /// True when some 95 % interval excludes 0: a rate effect is detected.
    pub rate_effect_detected: bool,
}

/// One quantity's paired change over an ensemble.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NamedEnsembleChange {
    /// The quantity.
    pub name: String,
    /// Its paired change.
    pub change: Option<EnsembleChange>,
}

/// One quantity's paired change over an ensemble.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnsembleChange {
    /// Mean at full speed.
    pub mean_full: Real,
    /// Mean at half speed.
    pub mean_half: Real,
    /// Mean paired change (half − full) / mean_full (-).
    pub change: Real,
    /// Its 95 % Student-t interval (-).
    pub ci95: [Real; 2],
    /// Relative sd of the full-speed members: the chaotic scatter of one run (-).
    pub scatter_sd: Real,
    /// The members' values at full speed.
    pub full: Vec<Real>,
    /// The members' values at half speed.
    pub half: Vec<Real>,
}

impl EnsembleChange {
    /// From paired values (`full[k]`, `half[k]`); `None` with fewer than 2 pairs or a zero mean.
    pub fn from_pairs(full: &[Real], half: &[Real]) -> Option<Self> {
        let n = full.len().min(half.len());
        if n < 2 {
            return None;
        }
        let (full, half) = (&full[..n], &half[..n]);
        let m0 = mean(full);
        if m0 == 0.0 || !m0.is_finite() {
            return None;
        }
        let d: Vec<Real> = full.iter().zip(half).map(|(a, b)| (b - a) / m0).collect();
        let ci = rodbox_theory::mean_ci95(&d).ok()?;
        let sd = rodbox_theory::sample_std(full).ok()? / m0.abs();
        Some(EnsembleChange {
            mean_full: m0,
            mean_half: mean(half),
            change: ci.mean,
            ci95: [ci.lo, ci.hi],
            scatter_sd: sd,
            full: full.to_vec(),
            half: half.to_vec(),
        })
    }
}

/// The value of the `k`-th certified quantity of a result, if it has one.
fn certified_at(q: &[Quantity], k: usize) -> Option<Real> {
    q.get(k).and_then(|q| q.value)
}

/// The changes of the run's certified quantities at half speed and in the twin.
fn changes<O: Outcome>(full: &O, half: &O, twin: Option<&O>) -> Vec<CertifiedChange> {
    let (h, t) = (half.certified(), twin.map(|t| t.certified()));
    let rel = |a: Option<Real>, b: Option<Real>| relative_change(a?, b?);
    full.certified()
        .into_iter()
        .enumerate()
        .map(|(k, q)| {
            let half_speed = certified_at(&h, k);
            let twin = t.as_deref().and_then(|t| certified_at(t, k));
            CertifiedChange {
                change: rel(q.value, half_speed),
                scatter: rel(q.value, twin),
                full: q.value,
                half_speed,
                twin,
                name: q.name,
            }
        })
        .collect()
}

/// The two verdicts of a half-speed certification: `passed` when every defined change is within
/// [`CERTIFY_TOLERANCE`]; with a twin, `within_scatter` when every change is within
/// max(tolerance, 2 × the twin's difference).
fn verdicts(changes: &[CertifiedChange], has_twin: bool) -> (bool, Option<bool>) {
    let tol = CERTIFY_TOLERANCE;
    let passed = changes.iter().all(|c| c.change.is_none_or(|v| v <= tol));
    let within_scatter = changes.iter().all(|c| match (c.change, c.scatter) {
        (Some(c), Some(s)) => c <= tol.max(2.0 * s),
        (Some(c), None) => c <= tol,
        _ => true,
    });
    (passed, has_twin.then_some(within_scatter))
}

/// Certifies `full`, the result of `spec`: reruns it at half speed and, where the scenario can
/// jitter, as a jittered twin at full speed; with `members` ≥ 2 (scenarios that can jitter) also
/// the ensemble certification, whose runs go in parallel on the current rayon pool (the results
/// do not depend on the thread count).
pub fn certify<S: Scenario>(
    spec: &S,
    full: &S::Outcome,
    members: usize,
    ctl: &RunControl,
) -> Result<Certification<S::Outcome>, ScenarioError> {
    check_members(spec, members)?;
    let half = spec.at_speed(0.5).run(ctl)?;
    let twin = spec.jittered(1).map(|t| t.run(ctl)).transpose()?;
    let changes = changes(full, &half, twin.as_ref());
    let (passed, within_scatter) = verdicts(&changes, twin.is_some());
    let mut c = Certification {
        changes,
        tolerance: CERTIFY_TOLERANCE,
        passed,
        within_scatter,
        half_speed: Box::new(half),
        twin: twin.map(Box::new),
        ensemble: None,
    };
    if members >= 2 {
        c.ensemble = Some(ensemble(spec, full, &c, members, ctl)?);
    }
    Ok(c)
}

/// Refuses an ensemble larger than [`MAX_MEMBERS`] or one of a scenario that cannot jitter.
fn check_members<S: Scenario>(spec: &S, members: usize) -> Result<(), ScenarioError> {
    let invalid = |message: String| -> ScenarioError {
        InputError::OutOfRange { field: "certify members".into(), value: members as Real, allowed: message }.into()
    };
    if members > MAX_MEMBERS {
        return Err(invalid(format!("1 ..= {MAX_MEMBERS}")));
    }
    if members >= 2 && spec.jittered(1).is_none() {
        return Err(invalid("1: this scenario has no jitter option, so it has no ensemble of jittered twins".into()));
    }
    Ok(())
}

/// The ensemble of `members` pairs: pair 0 is the run and its half-speed rerun, pair 1's full run
/// is the twin, pairs k ≥ 1 are the spec jittered with seed + k at full and half speed.
fn ensemble<S: Scenario>(
    spec: &S,
    full: &S::Outcome,
    c: &Certification<S::Outcome>,
    members: usize,
    ctl: &RunControl,
) -> Result<EnsembleCertification, ScenarioError> {
    let mut jobs: Vec<(bool, S)> = Vec::new();
    for k in 1..members {
        let j = spec.jittered(k as u64).expect("check_members: the scenario jitters");
        if k > 1 {
            jobs.push((false, j.clone()));
        }
        jobs.push((true, j.at_speed(0.5)));
    }
    let runs = run_members(&jobs, ctl);
    let mut fulls: Vec<&S::Outcome> = vec![full];
    let mut halves: Vec<&S::Outcome> = vec![&c.half_speed];
    fulls.push(c.twin.as_deref().expect("a scenario that jitters has a twin"));
    let mut partial = false;
    for ((is_half, _), r) in jobs.iter().zip(&runs) {
        let r = r.as_ref().map_err(|e| ScenarioError::Theory(format!("ensemble member: {e}")))?;
        partial |= r.partial();
        if *is_half {
            halves.push(r);
        } else {
            fulls.push(r);
        }
    }
    let changes = ensemble_changes(&fulls, &halves);
    let tol = CERTIFY_TOLERANCE;
    let defined = || changes.iter().filter_map(|c| c.change.as_ref());
    let passed = !partial && defined().all(|e| e.ci95[0] >= -tol && e.ci95[1] <= tol);
    let rate_effect_detected = defined().any(|e| e.ci95[0] > 0.0 || e.ci95[1] < 0.0);
    Ok(EnsembleCertification {
        members: fulls.len().min(halves.len()),
        changes,
        tolerance: tol,
        passed,
        rate_effect_detected,
    })
}

/// Runs the ensemble's members in parallel without their own progress, reporting the fraction of
/// members done.
fn run_members<S: Scenario>(jobs: &[(bool, S)], ctl: &RunControl) -> Vec<Result<S::Outcome, ScenarioError>> {
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    let quiet = RunControl { cancel: ctl.cancel.clone(), progress: None, observer: None };
    let done = AtomicUsize::new(0);
    let total = jobs.len();
    jobs.par_iter()
        .map(|(_, s)| {
            let r = s.run(&quiet);
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            ctl.report(d as Real / total as Real, "ensemble");
            r
        })
        .collect()
}

/// The paired change of every certified quantity of the first full-speed member; `None` where a
/// member did not measure it.
fn ensemble_changes<O: Outcome>(fulls: &[&O], halves: &[&O]) -> Vec<NamedEnsembleChange> {
    let fq: Vec<Vec<Quantity>> = fulls.iter().map(|r| r.certified()).collect();
    let hq: Vec<Vec<Quantity>> = halves.iter().map(|r| r.certified()).collect();
    let col = |qs: &[Vec<Quantity>], k: usize| -> Option<Vec<Real>> { qs.iter().map(|q| certified_at(q, k)).collect() };
    fq[0]
        .iter()
        .enumerate()
        .map(|(k, q)| NamedEnsembleChange {
            name: q.name.clone(),
            change: match (col(&fq, k), col(&hq, k)) {
                (Some(a), Some(b)) => EnsembleChange::from_pairs(&a, &b),
                _ => None,
            },
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn change(c: Option<Real>, s: Option<Real>) -> CertifiedChange {
        CertifiedChange { name: "x".into(), full: None, half_speed: None, change: c, twin: None, scatter: s }
    }

    #[test]
    fn relative_change_is_undefined_at_a_zero_or_non_finite_base() {
        assert_eq!(relative_change(2.0, 2.06), Some((2.06_f64 - 2.0).abs() / 2.0));
        assert_eq!(relative_change(-4.0, -3.0), Some(0.25));
        assert_eq!(relative_change(0.0, 0.1), None);
        assert_eq!(relative_change(Real::NAN, 1.0), None);
        assert_eq!(relative_change(1.0, Real::INFINITY), None);
        // an undefined change does not fail the certification, a defined one beyond 3 % does
        assert_eq!(verdicts(&[change(relative_change(0.0, 1.0), None)], true), (true, Some(true)));
        let c = change(relative_change(1.0, 1.04), relative_change(1.0, 1.03));
        assert_eq!(verdicts(std::slice::from_ref(&c), true), (false, Some(true)));
        assert_eq!(verdicts(&[c], false), (false, None));
    }
}
