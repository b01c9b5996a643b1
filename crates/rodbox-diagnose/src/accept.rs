//! Judging the candidates: the held-out rule, BIC, which candidates the data cannot tell apart,
//! and the realisation error of the accepted magnitude.
//!
//! Why these live apart from the fits: the rule is the same for the direct shear and the wall
//! diagnoses (a verdict means the same in both), so the result types ([`CandidateResult`],
//! [`FittedParameter`], [`Errors`]) and the rule ([`CandidateResult::passes_acceptance`],
//! [`paired_gain`], [`also_consistent`]) sit below both.
//!
//! The rule: the best candidate by fitted loss is accepted only if the **held-out** loss improves
//! by more than two standard errors (ΔL = Σ z²_base − z²_cand over the held-out regions,
//! SE = 2·sqrt(Σ (z_base − z_cand)²), the change of ΔL under a 1-sd change of the data) **and**
//! BIC (χ² + k ln n) improves.

use crate::candidate::{Candidate, Params};
use crate::config::DiagnoseConfig;
use crate::error::DiagnoseError;
use crate::evaluate::{loss_of, Scorer};
use crate::features::NF;
use crate::optimise::{interp, realisation_interval};
use serde::{Deserialize, Serialize};

fn one() -> f64 {
    1.0
}

/// The fit of one candidate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CandidateResult {
    /// Candidate name.
    pub name: String,
    /// Parameter name.
    pub parameter: String,
    /// Unit of the parameter.
    pub unit: String,
    /// Fitted magnitude.
    pub value: f64,
    /// Interval of the magnitude (about 95 %): the profile loss (min over μ) below
    /// `min + Δ·max(1, χ²/dof)` (Δ = `interval_delta_chi2`, scaled by the fit's reduced
    /// chi-square), widened to the search's resolution (half the log-spacing to the evaluated
    /// neighbours of the best point), and, for the accepted candidate, by the realisation error
    /// measured by refitting on other packing seeds ([`crate::optimise::realisation_interval`]).
    pub interval: [f64; 2],
    /// μ fitted jointly.
    pub mu: f64,
    /// Stiffness scale (on the scenario's kn and ks) fitted jointly.
    #[serde(default = "one")]
    pub stiffness_scale: f64,
    /// Whether the best magnitude is at the edge of the plausible grid.
    pub at_grid_edge: bool,
    /// Fitted-set loss (sum of z²).
    pub fitted_loss: f64,
    /// Held-out loss (sum of z²).
    pub heldout_loss: f64,
    /// Held-out improvement Σ (z²_base − z²_candidate).
    pub heldout_improvement: f64,
    /// Its standard error, 2·sqrt(Σ (z_base − z_candidate)²) (from a 1-sd change of the data).
    pub heldout_se: f64,
    /// BIC (χ² + k ln n) of the base and of the candidate.
    pub bic: [f64; 2],
    /// Accepted as the missing physics.
    pub accepted: bool,
    /// (Best candidate only) other candidates whose losses are within the noise of this one's.
    #[serde(default)]
    pub indistinguishable_from: Vec<Indistinguishable>,
    /// The profile-loss interval alone (noise and misfit, before the realisation error).
    #[serde(default)]
    pub interval_profile: [f64; 2],
    /// (Accepted candidate only) the magnitudes refitted on other packing seeds, from which the
    /// realisation error in `interval` comes.
    #[serde(default)]
    pub interval_seed_estimates: Vec<f64>,
    /// Whether the joint (magnitude, μ, stiffness) refinement moved the fit (see
    /// `DiagnoseConfig::refine2d_top`).
    #[serde(default)]
    pub refined_2d: bool,
}

/// A candidate the data cannot tell apart from the best one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Indistinguishable {
    /// The other candidate.
    pub name: String,
    /// Its total loss (fitted + held out) minus the best's.
    pub loss_difference: f64,
    /// Standard error of that difference under a 1-sd change of the data.
    pub se: f64,
    /// The test that would separate the two.
    pub separating_test: String,
}

impl CandidateResult {
    /// The fit of `cand` at `pc`, not yet judged: its magnitude, interval (also the profile part),
    /// losses, held-out gain `(Σ Δz², SE)` and BIC `[base, candidate]`.
    pub fn new(
        cand: Candidate,
        pc: &Params,
        interval: [f64; 2],
        fitted_loss: f64,
        heldout_loss: f64,
        gain: (f64, f64),
        bic: [f64; 2],
    ) -> Self {
        let grid = cand.default_grid();
        let value = cand.magnitude(pc);
        let (parameter, unit) = cand.parameter();
        Self {
            name: cand.name().into(),
            parameter: parameter.into(),
            unit: unit.into(),
            value,
            interval,
            mu: pc.mu,
            stiffness_scale: pc.stiffness_scale,
            at_grid_edge: (value - grid[0]).abs() < 1e-12 || (value - grid[grid.len() - 1]).abs() < 1e-12,
            fitted_loss,
            heldout_loss,
            heldout_improvement: gain.0,
            heldout_se: gain.1,
            bic,
            accepted: false,
            indistinguishable_from: Vec::new(),
            interval_profile: interval,
            interval_seed_estimates: Vec::new(),
            refined_2d: false,
        }
    }

    /// One row of the candidates' Markdown table (the kn/ks-scale column where `stiffness`):
    /// candidate (parameter, unit), value, interval, μ, \[scale,\] fitted loss, held-out loss,
    /// held-out gain ± SE, BIC base → candidate, accepted.
    pub fn markdown_row(&self, stiffness: bool) -> String {
        format!(
            "| {} ({}, {}) | {:.4}{} | [{:.4}, {:.4}] | {:.3} |{} {:.1} | {:.1} | {:.2} ± {:.2} | {:.1} → {:.1} | {} |",
            self.name,
            self.parameter,
            self.unit,
            self.value,
            if self.at_grid_edge { " (grid edge)" } else { "" },
            self.interval[0],
            self.interval[1],
            self.mu,
            if stiffness { format!(" {:.3} |", self.stiffness_scale) } else { String::new() },
            self.fitted_loss,
            self.heldout_loss,
            self.heldout_improvement,
            self.heldout_se,
            self.bic[0],
            self.bic[1],
            if self.accepted { "yes" } else { "no" }
        )
    }

    /// The acceptance rule: the held-out loss improves by more than 2 SE and the BIC agrees.
    pub fn passes_acceptance(&self) -> bool {
        self.heldout_improvement > 2.0 * self.heldout_se && self.heldout_improvement > 0.0 && self.bic[1] < self.bic[0]
    }
}

/// The candidates (ranked, best first) as consistent with the data as an accepted best one: in
/// its `indistinguishable_from` and passing [`CandidateResult::passes_acceptance`] themselves.
/// Empty when the best is not accepted.
pub fn also_consistent(ranked: &[CandidateResult]) -> Vec<AlsoConsistent> {
    let Some(best) = ranked.first().filter(|b| b.accepted) else { return Vec::new() };
    best.indistinguishable_from
        .iter()
        .filter_map(|o| {
            let c = ranked.iter().find(|c| c.name == o.name)?;
            c.passes_acceptance().then(|| AlsoConsistent {
                name: c.name.clone(),
                value: c.value,
                unit: c.unit.clone(),
                heldout_improvement: [c.heldout_improvement, c.heldout_se],
                separating_test: o.separating_test.clone(),
            })
        })
        .collect()
}

/// A candidate as consistent with the data as the named one (see
/// [`crate::Diagnosis::also_consistent_with`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AlsoConsistent {
    /// The candidate.
    pub name: String,
    /// Its fitted magnitude and the parameter's unit.
    pub value: f64,
    /// Unit of `value`.
    pub unit: String,
    /// Its held-out gain and that gain's SE.
    pub heldout_improvement: [f64; 2],
    /// The test that would separate it from the named one.
    pub separating_test: String,
}

/// A parameter of the final model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FittedParameter {
    /// Name.
    pub name: String,
    /// Value.
    pub value: f64,
    /// Interval (μ of the base fit: the evaluated μ whose loss is below the profile threshold
    /// min + Δ·max(1, χ²_min/dof); the
    /// candidate's magnitude: see [`CandidateResult::interval`]; NaN, written as null, where none).
    pub interval: [f64; 2],
    /// Unit.
    pub unit: String,
}

/// Losses (sums of z²) before and after.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Errors {
    /// Fitted set, base model.
    pub fitted_before: f64,
    /// Fitted set, final model.
    pub fitted_after: f64,
    /// Held-out set, base model.
    pub heldout_before: f64,
    /// Held-out set, final model.
    pub heldout_after: f64,
    /// Number of fitted features.
    pub n_fitted: usize,
    /// Number of held-out features.
    pub n_heldout: usize,
}

/// Held-out improvement ΔL = Σ (z_a² − z_b²) over the residuals both define (finite), and its
/// standard error with respect to the noise: a unit (1 sd) change of the recording moves ΔL by
/// 2 (z_a − z_b), so SE = 2·sqrt(Σ (z_a − z_b)²).
pub fn paired_gain(za: &[f64], zb: &[f64]) -> (f64, f64) {
    let pairs = || za.iter().zip(zb).filter(|(a, b)| a.is_finite() && b.is_finite());
    let md: f64 = pairs().map(|(a, b)| a * a - b * b).sum();
    let se = 2.0 * pairs().map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
    (md, se)
}

/// BIC (χ² + k ln n) of the base model (`k_base` fitted parameters, loss `base`) and of a
/// candidate (one parameter more, loss `cand`) on `n` residuals.
pub fn bic(base: f64, cand: f64, k_base: f64, n: usize) -> [f64; 2] {
    let ln_n = (n.max(1) as f64).ln();
    [base + k_base * ln_n, cand + (k_base + 1.0) * ln_n]
}

/// A candidate's fit as the judging sees it: its result, fitted point, and z of every curve
/// (fitted curves first, then the held-out ones).
pub(crate) trait Judged {
    /// The result.
    fn result(&mut self) -> &mut CandidateResult;
    /// The candidate.
    fn candidate(&self) -> Candidate;
    /// Its z on every curve.
    fn z(&self) -> &[[f64; NF]];
}

/// Marks on the best of `ranked` (sorted, best first) the candidates the data cannot tell apart
/// from it: the difference of their total losses (fitted + held out) within 2 SE of the noise,
/// SE = 2·sqrt(Σ (z_best − z_other)²).
pub(crate) fn mark_indistinguishable<T: Judged>(ranked: &mut [T]) {
    let Some((best, rest)) = ranked.split_first_mut() else { return };
    let lb: f64 = best.z().iter().map(loss_of).sum();
    let cb = best.candidate();
    for other in rest.iter_mut() {
        let z = other.z();
        let lo: f64 = z.iter().map(loss_of).sum();
        let se = 2.0
            * best
                .z()
                .iter()
                .zip(z)
                .flat_map(|(a, b)| a.iter().zip(b).filter(|(x, y)| x.is_finite() && y.is_finite()))
                .map(|(x, y)| (x - y).powi(2))
                .sum::<f64>()
                .sqrt();
        if lo - lb < 2.0 * se {
            let (name, c) = (other.result().name.clone(), other.candidate());
            best.result().indistinguishable_from.push(Indistinguishable {
                name,
                loss_difference: lo - lb,
                se,
                separating_test: cb.separating_test(c).into(),
            });
        }
    }
}

/// The magnitudes a realisation refit of candidate `cand` evaluates around its best magnitude
/// `mb`: `mb`, its grid neighbours and the log-midpoints between them, ascending.
pub(crate) fn refit_magnitudes(cand: Candidate, mb: f64) -> Vec<f64> {
    let grid = cand.default_grid();
    let below = grid.iter().cloned().filter(|&g| g < mb * (1.0 - 1e-9)).fold(f64::NAN, f64::max);
    let above = grid.iter().cloned().filter(|&g| g > mb * (1.0 + 1e-9)).fold(f64::NAN, f64::min);
    let mut mags = vec![mb];
    for g in [below, above] {
        if g.is_finite() {
            mags.push(g);
            mags.push((g * mb).sqrt());
        }
    }
    mags.sort_by(|a, b| a.total_cmp(b));
    mags
}

/// Realisation error of an accepted fit: the magnitude refitted on `interval_seeds` other packing
/// seeds (μ from the fit's profile `mu_at` (ln magnitude, μ) at each magnitude) over the best
/// magnitude, its grid neighbours and the log-midpoints between them; the spread of those fits
/// widens the interval ([`realisation_interval`]). Sets `r.interval` and
/// `r.interval_seed_estimates`.
pub(crate) fn add_realisation_error(
    sc: &Scorer,
    cfg: &DiagnoseConfig,
    fit_idx: &[usize],
    (r, p, cand, mu_at): (&mut CandidateResult, &Params, Candidate, &[(f64, f64)]),
) -> Result<(), DiagnoseError> {
    let mb = r.value;
    let mags = refit_magnitudes(cand, mb);
    let pts: Vec<Params> = mags.iter().map(|&m| Params { mu: interp(mu_at, m.ln()), ..*p }.with(cand, m)).collect();
    let xs: Vec<f64> = mags.iter().map(|m| m.ln()).collect();
    let estimates: Vec<f64> =
        sc.refit_on_seeds(cfg.interval_seeds, fit_idx, &pts, &xs)?.into_iter().map(f64::exp).collect();
    r.interval = realisation_interval(mb, r.interval_profile, &estimates);
    r.interval_seed_estimates = estimates;
    Ok(())
}
