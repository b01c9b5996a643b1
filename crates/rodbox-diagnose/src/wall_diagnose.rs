//! Where a simulated retaining-wall test differs from a recorded one ("locate the mismatch").
//!
//! The direct shear diagnosis ([`crate::diagnose()`]) compares region features through standardised
//! residuals, calibrates μ and fits candidate physics. The retaining-wall test had a reader
//! ([`crate::wall_recording`]) but nothing that said *where* the model misses a wall recording;
//! this module is that first step, with the same residual conventions, so a wall recording can be
//! read against the base model before any candidate is fitted to it:
//!
//! 1. For each recording (one wall movement) the **branch** is the one declared
//!    ([`WallDiagnoseConfig::branches`], the CLI's `--branch`), else [`infer_branch`]: the sign of
//!    the displacement where it carries one (+ away from the backfill is active), K's shape
//!    against its at-rest record where every displacement is ≥ 0 (a magnitude), refused where
//!    neither tells. How each was read is noted.
//! 2. The scenario's base model is run in that mode to the recording's largest |u| on
//!    `scatter_seeds` packing realisations (the packing's own seed where it has one — random,
//!    deposited, imperfect square — else `jitter_seed` with a 1e-4 d jitter), in parallel and
//!    collected in order, so results do not depend on the thread count. The wall travel is sized
//!    on a lower bound of the settled height (the rods' area over the box width) and the curve is
//!    cut at the recording's largest |u|.
//! 3. Each simulated curve starts with its settled at-rest state and is turned into what the
//!    recording's instrument would have recorded ([`Instrument`]: the recording's |u|, each
//!    record the mean over its window, its K quantum). Features of each realisation and of the
//!    recording on the recording's branch (K0 — the at-rest state, see
//!    [`crate::wall_recording::wall_features`] —,
//!    mobilisation displacement, active plateau or passive peak, residual), the realisations'
//!    mean and sample sd per region, and `z = (sim_mean − rec) / sd` with
//!    `sd² = sd_sim²·(1 + 1/n) + sd_rec² + (tol·|rec|)² + q²/12`: `sd_sim` the realisations'
//!    sample sd (the recording is one more realisation; `1/n` is the error of the mean of n),
//!    `sd_rec` the recording's noise (robust MAD scatter of K about its 5-sample running mean,
//!    [`noise_sd`]) propagated to each region by the number of samples it averages, as
//!    [`crate::features::feature_sd`] does for direct shear, `tol` the model-form tolerance and q
//!    the quantisation (the recording's K quantum, or for the displacement the record spacing,
//!    once per side).
//! 4. Regions with |z| > 2 are the **mismatch**, with their size (simulation − recording) in the
//!    recording's units. **Rig notes** where the rig is the likelier cause: K0 within 2 sd but the
//!    mobilisation displacement off by more than 3 sd (wall compliance, how the wall is driven);
//!    every K region off in the same direction, at least two of them by more than 2 sd, by ratios
//!    simulation / recording within 15 % of each other (a common factor: the force-to-K
//!    normalisation γ, H, t, or the load cell, as much as the particles).
//!
//! 5. With recordings on both branches, candidate physics is fitted to one branch and validated
//!    on the other ([`crate::wall_fit`]): `missing_physics` is `none` or the accepted candidate,
//!    with the residuals of the final model beside the base model's. With one branch only there is
//!    nothing to validate a fit on: `missing_physics` is `"not_diagnosed"` and `not_modelled`
//!    says why.
//!
//! The report is `diagnosis.json`, `diagnosis.md` and one SVG overlay of K against the wall
//! displacement per recording, with the final model where one was fitted ([`WallDiagnosis::write`]).

use crate::diagnose::{AlsoConsistent, Candidate, CandidateResult, DiagnoseError, Errors, FittedParameter};
use crate::features::{mean_var, noise_sd, quantum, running_mean, Instrument};
use crate::wall_recording::{
    at_rest_records, k0_records, starts_at_rest, WallNorm, WallRecording, WALL_FEATURE_NAMES, WALL_FEATURE_UNITS,
};
use rayon::prelude::*;
use rodbox_plot::{Chart, Series};
use rodbox_scenarios::wall::{self, BackfillPacking, WallMode, WallTestSpec};
use rodbox_scenarios::Control;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Jitter (in rod diameters) that makes a realisation of a packing without a seed of its own.
const JITTER_D: f64 = 1e-4;
/// |z| beyond which a region is a mismatch.
pub const MISMATCH_Z: f64 = 2.0;
/// |z| of the mobilisation displacement beyond which, with K0 matched, the rig is suspected.
pub const RIG_Z: f64 = 3.0;

/// Settings of a wall diagnosis.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct WallDiagnoseConfig {
    /// The rig and the base model; `mode`, the branch's `*_max_ratio` and the packing's seed are
    /// replaced per recording and realisation.
    pub scenario: WallTestSpec,
    /// Packing realisations per recording (default 3, at least 2).
    pub scatter_seeds: usize,
    /// Relative model-form tolerance added to every region's sd, as a fraction of the recorded
    /// value's magnitude (default 0.02).
    pub model_tolerance: f64,
    /// First packing seed of the realisations (default 1; realisation i uses `seed + i`).
    pub seed: u64,
    /// Candidates fitted when there are recordings on both branches (default: wall friction,
    /// cohesion, rolling resistance, Hertz contact; empty: locate the mismatch only).
    #[serde(default = "default_wall_candidates")]
    pub candidates: Vec<Candidate>,
    /// The branch held out for validation (default passive).
    #[serde(default)]
    pub holdout: WallHoldout,
    /// Fit μ to the fitted branch (default false: the scenario's μ, calibrated on direct shear;
    /// see [`crate::wall_fit`]).
    #[serde(default)]
    pub calibrate_mu: bool,
    /// μ search range of `calibrate_mu` (default [0.05, 1.5]).
    #[serde(default = "default_mu_range")]
    pub mu_range: [f64; 2],
    /// Golden-section iterations of `calibrate_mu` (default 5).
    #[serde(default = "default_golden_iters")]
    pub golden_iters: usize,
    /// μ factors around the calibrated μ at which candidates are fitted (`calibrate_mu` only;
    /// default {0.85, 1, 1.15}).
    #[serde(default = "default_mu_factors")]
    pub mu_factors: Vec<f64>,
    /// Evaluations of the golden-section refinement of a candidate's magnitude (default 4).
    #[serde(default = "default_refine_iters")]
    pub refine_iters: usize,
    /// Δχ² of the magnitude interval before the reduced-chi-square scaling (default 4: 2 sd).
    #[serde(default = "default_delta_chi2")]
    pub interval_delta_chi2: f64,
    /// The branch of each recording, in order, as declared by the user (`--branch`); empty: each
    /// is inferred ([`infer_branch`]).
    #[serde(default)]
    pub branches: Vec<WallBranch>,
    /// Averaging window of every record (mm of wall displacement; `--window-mm`); None: each
    /// record's spacing ([`Instrument::of`]).
    #[serde(default)]
    pub window_mm: Option<f64>,
}

/// The branch of a wall recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum WallBranch {
    /// The wall moves away from the backfill.
    Active,
    /// The wall moves into the backfill.
    Passive,
}

impl std::str::FromStr for WallBranch {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim().to_lowercase().as_str() {
            "active" => Ok(Self::Active),
            "passive" => Ok(Self::Passive),
            o => Err(format!("branch `{o}`: expected active or passive")),
        }
    }
}

/// The branch of the wall test held out for validation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WallHoldout {
    /// Fit the active branch, validate on the passive one.
    #[default]
    Passive,
    /// Fit the passive branch, validate on the active one.
    Active,
}

fn default_wall_candidates() -> Vec<Candidate> {
    vec![Candidate::WallFriction, Candidate::Cohesion, Candidate::RollingResistance, Candidate::HertzContact]
}
fn default_mu_range() -> [f64; 2] {
    [0.05, 1.5]
}
fn default_golden_iters() -> usize {
    5
}
fn default_mu_factors() -> Vec<f64> {
    vec![0.85, 1.0, 1.15]
}
fn default_refine_iters() -> usize {
    4
}
fn default_delta_chi2() -> f64 {
    4.0
}

impl Default for WallDiagnoseConfig {
    fn default() -> Self {
        Self {
            scenario: WallTestSpec::default(),
            scatter_seeds: 3,
            model_tolerance: 0.02,
            seed: 1,
            candidates: default_wall_candidates(),
            holdout: WallHoldout::default(),
            calibrate_mu: false,
            mu_range: default_mu_range(),
            golden_iters: default_golden_iters(),
            mu_factors: default_mu_factors(),
            refine_iters: default_refine_iters(),
            interval_delta_chi2: default_delta_chi2(),
            branches: Vec::new(),
            window_mm: None,
        }
    }
}

/// One region of one recording against the base model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WallRegionRow {
    /// Recording name.
    pub curve: String,
    /// `active` or `passive` (the branch simulated).
    pub mode: String,
    /// Region (`k0`, `mobilisation_displacement`, `active_plateau`, `passive_peak`, `residual`).
    pub region: String,
    /// Unit of the values (`-` for K, `mm`).
    pub unit: String,
    /// Recorded value.
    pub recording: f64,
    /// Noise sd of the recorded value (same unit).
    pub recording_sd: f64,
    /// Mean over the realisations.
    pub simulation: f64,
    /// Sample sd over the realisations.
    pub simulation_sd: f64,
    /// simulation − recording.
    pub difference: f64,
    /// The residual's sd (see the module docs).
    pub sd: f64,
    /// Standardised residual `difference / sd`.
    pub z: f64,
}

/// A region where the base model misses (|z| > 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WallMismatch {
    /// Recording name.
    pub curve: String,
    /// Region.
    pub region: String,
    /// Unit of `difference`.
    pub unit: String,
    /// simulation − recording, in the recording's units.
    pub difference: f64,
    /// difference / |recording|.
    pub relative: f64,
    /// Standardised residual.
    pub z: f64,
}

/// A curve (wall displacement in mm, + away from the backfill, and K).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct WallCurve {
    /// Wall displacement (mm).
    pub u_mm: Vec<f64>,
    /// Earth-pressure coefficient K (-).
    pub k: Vec<f64>,
}

/// A recording and the base model's realisations of it, for the overlays.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WallCurveSet {
    /// Recording name.
    pub name: String,
    /// `active` or `passive`.
    pub mode: String,
    /// The recording.
    pub recording: WallCurve,
    /// One curve per realisation (packing seed `seeds[i]`).
    pub realisations: Vec<WallCurve>,
    /// Packing seeds of the realisations.
    pub seeds: Vec<u64>,
    /// The final model's curve (first packing seed) where candidates were fitted.
    #[serde(default)]
    pub final_model: Option<WallCurve>,
}

/// The result of [`diagnose_wall`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WallDiagnosis {
    /// Recording names.
    pub recordings: Vec<String>,
    /// Per-region residuals, in recording order.
    pub residuals: Vec<WallRegionRow>,
    /// Regions with |z| > 2.
    pub mismatch: Vec<WallMismatch>,
    /// Where the rig (wall drive, compliance, normalisation) is the likelier cause.
    pub rig_notes: Vec<String>,
    /// `none`, the accepted candidate's name, or `"not_diagnosed"` where no candidate could be
    /// fitted and validated (recordings on one branch only, or no candidates).
    pub missing_physics: String,
    /// Recordings held out for validation (empty where nothing was fitted).
    #[serde(default)]
    pub heldout: Vec<String>,
    /// μ of the base model (the scenario's, or fitted with `calibrate_mu`).
    #[serde(default)]
    pub base_mu: Option<FittedParameter>,
    /// Candidate fits, best (lowest fitted loss) first.
    #[serde(default)]
    pub candidates: Vec<CandidateResult>,
    /// Candidates as consistent with the data as the accepted one.
    #[serde(default)]
    pub also_consistent_with: Vec<AlsoConsistent>,
    /// Parameters of the final model with intervals.
    #[serde(default)]
    pub fitted: Vec<FittedParameter>,
    /// Losses (Σ z², one realisation per recording) of the base and final models on the fitted
    /// and held-out recordings.
    #[serde(default)]
    pub errors: Option<Errors>,
    /// Per-region residuals of the final model (one realisation, its evaluation sd).
    #[serde(default)]
    pub residuals_after: Vec<WallRegionRow>,
    /// What this diagnosis does not do.
    pub not_modelled: Vec<String>,
    /// Anything else a reader must know (branch readings, scenario notes).
    pub notes: Vec<String>,
    /// Realisations per recording.
    pub scatter_seeds: usize,
    /// Model-form tolerance used (fraction).
    pub model_tolerance: f64,
    /// Simulations run (recordings with the same branch and travel share theirs).
    pub simulations: usize,
    /// Wall-clock seconds.
    pub wall_s: f64,
    /// Curves for the overlays.
    pub curves: Vec<WallCurveSet>,
}

/// Region values of a wall curve on a given branch: [`crate::wall_recording::wall_features`], with the branch-dependent
/// regions (plateau or peak, mobilisation) recomputed by the same rules when the K-based reading
/// of the branch differs from `active`. Where the running mean of K never covers 90 % of the way
/// from K0 to the branch's extreme (the extreme lies on K0's other side), the mobilisation
/// displacement is the |u| of the extreme.
pub fn branch_features(u_mm: &[f64], k: &[f64], active: bool) -> [f64; 5] {
    crate::wall_recording::wall_features_on(u_mm, k, Some(active)).values
}

/// Noise sd of each region of a recording (order of [`WALL_FEATURE_NAMES`]): the robust scatter
/// of K about its running mean ([`noise_sd`]) divided by √(records averaged) — K0's over its
/// records ([`k0_records`]), the residual's over the last third, √5 for the plateau
/// or peak. The mobilisation displacement's is half the |u| range over which the running mean lies
/// within 2 sd of its goal, at least one record spacing.
pub fn wall_feature_sd(u_mm: &[f64], k: &[f64], active: bool) -> [f64; 5] {
    let n = u_mm.len().min(k.len());
    let (u, k) = (&u_mm[..n], &k[..n]);
    let s = noise_sd(k);
    let umax = u.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let count = |pred: &dyn Fn(f64) -> bool| u.iter().filter(|x| pred(x.abs())).count().max(1) as f64;
    let n0 = k0_records(u) as f64;
    let nres = count(&|a| a >= 2.0 / 3.0 * umax);
    let ext_sd = s / 5f64.sqrt();
    let v = branch_features(u, k, active);
    let goal = v[0] + 0.9 * (if active { v[2] } else { v[3] } - v[0]);
    let run = running_mean(k, 5);
    let thr = 2.0 * ext_sd;
    let near: Vec<f64> = (0..n).filter(|&i| (run[i] - goal).abs() <= thr).map(|i| u[i].abs()).collect();
    let spacing = spacing(u);
    let mob_sd = if near.is_empty() {
        spacing
    } else {
        let (lo, hi) = near.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
        (0.5 * (hi - lo)).max(spacing)
    };
    let (plateau_sd, peak_sd) = if active { (ext_sd, f64::NAN) } else { (f64::NAN, ext_sd) };
    let k0_sd = s / n0.sqrt();
    [k0_sd, mob_sd, plateau_sd, peak_sd, s / nres.sqrt()]
}

/// Median |Δu| between samples (mm), 0 for fewer than 2 samples.
fn spacing(u: &[f64]) -> f64 {
    let mut d: Vec<f64> = u.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    if d.is_empty() {
        return 0.0;
    }
    d.sort_by(|a, b| a.total_cmp(b));
    d[d.len() / 2]
}

/// A lower bound of the settled backfill height (m): the rods' area over the box width (a
/// porosity of 0), so that a wall travel sized on it reaches any recorded displacement.
fn height_lower_bound(spec: &WallTestSpec) -> f64 {
    let d = spec.diameter;
    let w = spec.columns as f64 * d;
    let area = |n: usize, dmin: f64| n as f64 * std::f64::consts::PI * 0.25 * dmin * dmin;
    let a = match &spec.packing {
        BackfillPacking::Square { diameter_spread_m, .. } => area(spec.columns * spec.layers, d - diameter_spread_m),
        BackfillPacking::Hexagonal => area(spec.layers * (spec.columns - 1), d),
        BackfillPacking::Random { dispersion, .. } | BackfillPacking::Deposited { dispersion, .. } => {
            area(spec.columns * spec.layers, d * (1.0 - dispersion))
        }
        BackfillPacking::Disks { disks } => disks.iter().map(|k| std::f64::consts::PI * k.radius * k.radius).sum(),
    };
    a / w
}

/// The branch of a wall recording whose branch was not declared (`true`: active), and how it was
/// read; `Err` with the reason where it cannot be told:
/// * displacements of both signs, or negative ones, carry the sign convention (+ away from the
///   backfill; a magnitude is never negative): the sign at the largest |u| decides;
/// * all displacements ≥ 0 may be a magnitude (both branches written positive): K's shape against
///   its at-rest record decides — K falling below it is active, rising above it passive — where
///   one excursion of the 5-record running mean exceeds 3 noise sd of that mean and twice the
///   other excursion; where neither does, the branch cannot be told (`Err`: declare it). A
///   recording without an at-rest record (its first record has already moved: K's first value is
///   not the state the branch departs from, and a model's active curve can dip at its first record
///   and rise after it) is taken as active by the sign convention, and the reason says so.
pub fn infer_branch(u_mm: &[f64], k: &[f64]) -> Result<(bool, String), String> {
    let n = u_mm.len().min(k.len());
    let (u, k) = (&u_mm[..n], &k[..n]);
    let (i, umax) =
        u.iter().enumerate().fold((0, 0.0f64), |(bi, bu), (i, &x)| if x.abs() > bu { (i, x.abs()) } else { (bi, bu) });
    if u.iter().any(|&x| x < -1e-12 * umax) {
        return Ok((u[i] > 0.0, "from the sign of the displacement (+ away from the backfill)".into()));
    }
    let rest = at_rest_records(u);
    if !starts_at_rest(u) || rest >= n {
        return Ok((
            true,
            "active by the sign convention (+ away from the backfill): every displacement is >= 0 and the recording \
             has no at-rest record to read K's shape against; declare the branch (--branch) if the displacement is a \
             magnitude"
                .into(),
        ));
    }
    let k0 = k[..rest].iter().sum::<f64>() / rest as f64;
    let run = running_mean(&k[rest..], 5);
    let s = noise_sd(&k[rest..]) / 5f64.sqrt();
    let fall = (k0 - run.iter().cloned().fold(f64::INFINITY, f64::min)).max(0.0);
    let rise = (run.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - k0).max(0.0);
    let shape = format!("K from its at-rest {k0:.4}: falls by {fall:.4}, rises by {rise:.4} (noise sd {s:.4})");
    if fall > 3.0 * s && fall > 2.0 * rise {
        Ok((true, format!("read from K's shape (every displacement is >= 0, read as a magnitude): {shape}")))
    } else if rise > 3.0 * s && rise > 2.0 * fall {
        Ok((false, format!("read from K's shape (every displacement is >= 0, read as a magnitude): {shape}")))
    } else {
        Err(format!(
            "column wall_displacement: every displacement is >= 0 (a magnitude?) and K's shape does not tell the \
             branch ({shape}; needed: one excursion above 3 noise sd and twice the other); declare it with --branch \
             active|passive"
        ))
    }
}

/// The scenario of realisation `seed` in the given branch, to a displacement of `umax_mm`.
pub(crate) fn realisation_spec(
    base: &WallTestSpec,
    active: bool,
    umax_mm: f64,
    seed: u64,
) -> Result<WallTestSpec, DiagnoseError> {
    let mut s = base.clone();
    s.mode = if active { WallMode::Active } else { WallMode::Passive };
    let ratio = 1e-3 * umax_mm / height_lower_bound(base);
    if !(1e-5..=0.5).contains(&ratio) {
        return Err(DiagnoseError::Input(format!(
            "a wall displacement of {umax_mm:.4} mm is {ratio:.2e} of the backfill height; the wall test runs 1e-5 to 0.5"
        )));
    }
    if active {
        s.active_max_ratio = ratio;
    } else {
        s.passive_max_ratio = ratio;
    }
    match &mut s.packing {
        BackfillPacking::Random { seed: ps, .. }
        | BackfillPacking::Deposited { seed: ps, .. }
        | BackfillPacking::Square { seed: ps, .. } => *ps = seed,
        BackfillPacking::Hexagonal | BackfillPacking::Disks { .. } => {
            s.initial_jitter_m = s.initial_jitter_m.max(JITTER_D * s.diameter);
            s.jitter_seed = seed;
        }
    }
    // a square lattice without a diameter spread has a seed that changes nothing: jitter it too
    if matches!(s.packing, BackfillPacking::Square { diameter_spread_m, .. } if diameter_spread_m == 0.0) {
        s.initial_jitter_m = s.initial_jitter_m.max(JITTER_D * s.diameter);
        s.jitter_seed = seed;
    }
    Ok(s)
}

/// One simulated branch: the curve (mm, K) cut at `umax_mm`, and the run's notes.
pub(crate) fn simulate(
    spec: &WallTestSpec,
    umax_mm: f64,
    ctl: &Control,
) -> Result<(WallCurve, Vec<String>), DiagnoseError> {
    if ctl.cancelled() {
        return Err(DiagnoseError::Cancelled);
    }
    let own = Control { cancel: ctl.cancel.clone(), progress: None, observer: None };
    let r = wall::run(spec, &own)?;
    if r.partial && ctl.cancelled() {
        return Err(DiagnoseError::Cancelled);
    }
    let b = r.branches.first().ok_or_else(|| DiagnoseError::Input("the wall test ran no branch".into()))?;
    let ratio = b.curve.column("displacement_ratio").unwrap_or_default();
    let k = b.curve.column("k_h").unwrap_or_default();
    let u: Vec<f64> = ratio.iter().map(|x| x * r.height_m * 1e3).collect();
    let tol = 0.5 * spacing(&u);
    let keep = u.iter().take_while(|x| x.abs() <= umax_mm + tol).count();
    let mut notes = r.notes.clone();
    let reached = u.get(keep.saturating_sub(1)).map(|x| x.abs()).unwrap_or(0.0);
    if reached + tol < umax_mm {
        notes.push(format!("the simulation reached {reached:.4} mm of the recording's {umax_mm:.4} mm"));
    }
    // the settled state before the wall moves (K0 of the at-rest window), as a recording's first record
    let mut cu = vec![0.0];
    cu.extend_from_slice(&u[..keep]);
    let mut ck = vec![r.k0];
    ck.extend_from_slice(&k[..keep]);
    Ok((WallCurve { u_mm: cu, k: ck }, notes))
}

/// A simulated curve as the recording's instrument would have recorded it: K sampled at the
/// recording's |u| (`inst`, abscissae as magnitudes along the wall's path), each record the mean
/// over its window, quantised at `qk` ([`Instrument::record`]). Empty where the run failed.
pub(crate) fn as_recorded(c: &WallCurve, inst: &Instrument, qk: f64) -> WallCurve {
    if c.u_mm.is_empty() {
        return WallCurve::default();
    }
    let ua: Vec<f64> = c.u_mm.iter().map(|x| x.abs()).collect();
    WallCurve { u_mm: inst.at_mm.clone(), k: inst.record(&ua, &c.k, qk) }
}

/// The region values of a simulated curve on the recording's instrument (+∞ where the run failed).
pub(crate) fn recorded_features(c: &WallCurve, inst: &Instrument, qk: f64, active: bool) -> [f64; 5] {
    if c.u_mm.is_empty() {
        return [f64::INFINITY; 5];
    }
    let r = as_recorded(c, inst, qk);
    branch_features(&r.u_mm, &r.k, active)
}

/// The normalisation `K = 2F/(γ·H²·t)` of the scenario's own settled backfill (realisation
/// `seed`): the wall test run at rest, γ its bulk unit weight, H its height, t the rod length.
/// What the CLI uses to turn a recorded wall force into K.
pub fn scenario_norm(spec: &WallTestSpec, seed: u64, ctl: &Control) -> Result<WallNorm, DiagnoseError> {
    // any valid travel (1e-3 of the height): the branch is not run at rest
    let mut s = realisation_spec(spec, true, height_lower_bound(spec), seed)?;
    s.mode = WallMode::AtRest;
    let own = Control { cancel: ctl.cancel.clone(), progress: None, observer: None };
    let r = wall::run(&s, &own)?;
    Ok(WallNorm {
        unit_weight_n_per_m3: r.unit_weight_n_per_m3,
        height_m: r.height_m,
        thickness_m: s.model.material.thickness,
    })
}

/// Locates where the scenario's base model misses each wall recording (see the module docs).
pub fn diagnose_wall(
    cfg: &WallDiagnoseConfig,
    recordings: &[WallRecording],
    ctl: &Control,
) -> Result<WallDiagnosis, DiagnoseError> {
    let t0 = Instant::now();
    if recordings.is_empty() {
        return Err(DiagnoseError::Input("no wall recording given".into()));
    }
    if !(0.0..1.0).contains(&cfg.model_tolerance) {
        return Err(DiagnoseError::Input(format!("model_tolerance = {} must be in [0, 1)", cfg.model_tolerance)));
    }
    cfg.scenario.validate()?;
    let ns = cfg.scatter_seeds.max(2);
    let mut notes = Vec::new();
    if cfg.scatter_seeds < 2 {
        notes.push(format!("scatter_seeds = {} raised to 2 (a sd needs two realisations)", cfg.scatter_seeds));
    }
    // branch and travel of each recording; recordings with the same pair share their simulations
    let mut keys: Vec<(bool, f64)> = Vec::new();
    let mut rec_key = Vec::new();
    if !cfg.branches.is_empty() && cfg.branches.len() != recordings.len() {
        return Err(DiagnoseError::Input(format!(
            "branches: {} given for {} recordings; give one per recording, in order, or none (inferred)",
            cfg.branches.len(),
            recordings.len()
        )));
    }
    for (ri, r) in recordings.iter().enumerate() {
        let umax = r.u_mm.iter().fold(0.0f64, |a, u| a.max(u.abs()));
        if umax <= 0.0 || !umax.is_finite() {
            return Err(DiagnoseError::Input(format!(
                "{}: column wall_displacement: largest |displacement| {umax} mm; the wall never moved",
                r.name
            )));
        }
        let active = match cfg.branches.get(ri) {
            Some(b) => *b == WallBranch::Active,
            None => {
                let (a, how) =
                    infer_branch(&r.u_mm, &r.k).map_err(|why| DiagnoseError::Input(format!("{}: {why}", r.name)))?;
                notes.push(format!("{}: {} branch, {how}", r.name, if a { "active" } else { "passive" }));
                a
            }
        };
        let key = (active, umax);
        let k = keys.iter().position(|&x| x == key).unwrap_or_else(|| {
            keys.push(key);
            keys.len() - 1
        });
        rec_key.push(k);
    }
    let seeds: Vec<u64> = (0..ns as u64).map(|s| cfg.seed + s).collect();
    let mut jobs = Vec::new();
    for &(active, umax) in &keys {
        for &s in &seeds {
            jobs.push((realisation_spec(&cfg.scenario, active, umax, s)?, umax));
        }
    }
    let done = AtomicUsize::new(0);
    let total = jobs.len();
    ctl.report(0.0, "wall realisations");
    let sims: Vec<(WallCurve, Vec<String>)> = jobs
        .par_iter()
        .map(|(spec, umax)| {
            let out = simulate(spec, *umax, ctl);
            let k = done.fetch_add(1, Ordering::Relaxed) + 1;
            ctl.report(0.3 * k as f64 / total as f64, "wall realisations");
            out
        })
        .collect::<Result<_, _>>()?;
    for (j, (_, ns_notes)) in sims.iter().enumerate() {
        for n in ns_notes {
            let (active, umax) = keys[j / ns];
            let s = format!(
                "{} to {umax:.4} mm, packing seed {}: {n}",
                if active { "active" } else { "passive" },
                seeds[j % ns]
            );
            if !notes.contains(&s) {
                notes.push(s);
            }
        }
    }
    let mut residuals = Vec::new();
    let mut mismatch = Vec::new();
    let mut rig_notes = Vec::new();
    let mut curves = Vec::new();
    let mut targets = Vec::new();
    for (r, &key) in recordings.iter().zip(&rec_key) {
        let (active, _) = keys[key];
        let mode = if active { "active" } else { "passive" };
        let real: Vec<&WallCurve> = sims[key * ns..(key + 1) * ns].iter().map(|s| &s.0).collect();
        let fr = branch_features(&r.u_mm, &r.k, active);
        let sdr = wall_feature_sd(&r.u_mm, &r.k, active);
        let qk = quantum(&r.k);
        let ua: Vec<f64> = r.u_mm.iter().map(|x| x.abs()).collect();
        let inst = Instrument::of(&ua, cfg.window_mm);
        let fs: Vec<[f64; 5]> = real.iter().map(|c| recorded_features(c, &inst, qk, active)).collect();
        // both sides are sampled at the recording's abscissae: its spacing on each
        let qu2 = 2.0 * spacing(&r.u_mm).powi(2);
        let mut zs = [f64::NAN; 5];
        let mut sd_eval = [f64::NAN; 5];
        let mut var_sim = [f64::NAN; 5];
        for j in 0..5 {
            if (active && j == 3) || (!active && j == 2) {
                continue; // the other branch's extreme
            }
            let vals: Vec<f64> = fs.iter().map(|f| f[j]).filter(|v| v.is_finite()).collect();
            let (m, var) = mean_var(&vals);
            let q2 = if WALL_FEATURE_UNITS[j] == "mm" { qu2 } else { qk * qk };
            let tol = cfg.model_tolerance * fr[j].abs();
            let nv = vals.len().max(1) as f64;
            let sd = (var * (1.0 + 1.0 / nv) + sdr[j].powi(2) + tol * tol + q2 / 12.0).sqrt();
            // one realisation against the recording (another realisation): 2·var
            sd_eval[j] = (2.0 * var + sdr[j].powi(2) + tol * tol + q2 / 12.0).sqrt();
            var_sim[j] = var;
            let diff = m - fr[j];
            let z = diff / sd;
            zs[j] = z;
            if vals.len() < fs.len() || !fr[j].is_finite() {
                notes.push(format!(
                    "{}: region {} is undefined on {} of {} realisations and {} the recording",
                    r.name,
                    WALL_FEATURE_NAMES[j],
                    fs.len() - vals.len(),
                    fs.len(),
                    if fr[j].is_finite() { "defined on" } else { "undefined on" }
                ));
            }
            residuals.push(WallRegionRow {
                curve: r.name.clone(),
                mode: mode.into(),
                region: WALL_FEATURE_NAMES[j].into(),
                unit: WALL_FEATURE_UNITS[j].into(),
                recording: fr[j],
                recording_sd: sdr[j],
                simulation: m,
                simulation_sd: var.sqrt(),
                difference: diff,
                sd,
                z,
            });
            if z.abs() > MISMATCH_Z {
                mismatch.push(WallMismatch {
                    curve: r.name.clone(),
                    region: WALL_FEATURE_NAMES[j].into(),
                    unit: WALL_FEATURE_UNITS[j].into(),
                    difference: diff,
                    relative: diff / fr[j].abs(),
                    z,
                });
            }
        }
        // rig: K0 right, mobilisation wrong
        if zs[0].abs() <= MISMATCH_Z && zs[1].abs() > RIG_Z {
            let row = residuals.iter().rev().find(|w| w.curve == r.name && w.region == WALL_FEATURE_NAMES[1]);
            if let Some(w) = row {
                rig_notes.push(format!(
                    "{}: K0 matches (z {:+.1}) but the mobilisation displacement misses by {:+.3} mm (z {:+.1}; \
                     recording {:.3} mm, simulation {:.3} mm): the likelier cause is the rig — the wall's compliance \
                     or how it is driven (speed, rotation, seating) — not the particles",
                    r.name, zs[0], w.difference, w.z, w.recording, w.simulation
                ));
            }
        }
        // rig: every K region off by a common factor
        let kidx: Vec<usize> = [0, 2, 3, 4].into_iter().filter(|&j| zs[j].is_finite()).collect();
        let ratios: Vec<f64> = residuals
            .iter()
            .filter(|w| w.curve == r.name && w.unit == "-" && w.z.is_finite())
            .map(|w| w.simulation / w.recording)
            .collect();
        let flagged = kidx.iter().filter(|&&j| zs[j].abs() > MISMATCH_Z).count();
        let all_off_same_sign =
            flagged >= 2 && (kidx.iter().all(|&j| zs[j] > 0.0) || kidx.iter().all(|&j| zs[j] < 0.0));
        if all_off_same_sign && ratios.len() >= 2 {
            let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
            let (lo, hi) = ratios.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
            if (hi - lo) / mean.abs() < 0.15 {
                rig_notes.push(format!(
                    "{}: every K region is off by a common factor (simulation / recording {:.3}, range {:.3}–{:.3}): \
                     a scale on K points at the force-to-K normalisation (γ, H, t) or the load cell's calibration as \
                     much as at the particles",
                    r.name, mean, lo, hi
                ));
            }
        }
        curves.push(WallCurveSet {
            name: r.name.clone(),
            mode: mode.into(),
            recording: WallCurve { u_mm: r.u_mm.clone(), k: r.k.clone() },
            realisations: real.into_iter().cloned().collect(),
            seeds: seeds.clone(),
            final_model: None,
        });
        let ok = |x: f64| x.is_finite() && x > 0.0;
        targets.push(crate::wall_fit::Target {
            key,
            active,
            inst,
            qk,
            features: fr,
            sd: std::array::from_fn(|j| if ok(sd_eval[j]) && fr[j].is_finite() { sd_eval[j] } else { f64::NAN }),
            var_sim,
        });
    }
    // 5. candidates, where both branches were recorded
    let branches = (targets.iter().any(|t| t.active), targets.iter().any(|t| !t.active));
    let mut not_modelled = Vec::new();
    let fit = if cfg.candidates.is_empty() {
        not_modelled.push(
            "no candidates were asked for (candidates = []): the mismatch is located, nothing is named missing — \
             this is not a verdict of \"none\""
                .to_string(),
        );
        None
    } else if !(branches.0 && branches.1) {
        not_modelled.push(format!(
            "candidate physics ({}) was not fitted: every recording is on the {} branch, so a fit would have nothing \
             to be validated on; record the {} branch too (the fit uses one branch and holds the other out) — this \
             is not a verdict of \"none\"",
            cfg.candidates.iter().map(|c| c.name()).collect::<Vec<_>>().join(", "),
            if branches.0 { "active" } else { "passive" },
            if branches.0 { "passive" } else { "active" },
        ));
        None
    } else {
        Some(crate::wall_fit::fit_wall(cfg, &keys, &targets, ctl)?)
    };
    not_modelled.push(
        "not tested on the wall: end friction (the wall rig has no side-plate model) and the loading rate (no slower \
         rerun yet)"
            .to_string(),
    );
    let mut residuals_after = Vec::new();
    if let Some(f) = &fit {
        notes.extend(f.notes.iter().cloned());
        for (ti, ((r, t), cs)) in recordings.iter().zip(&targets).zip(curves.iter_mut()).enumerate() {
            let c = &f.final_curves[t.key];
            cs.final_model = Some(c.clone());
            let ff = if c.u_mm.is_empty() { [f64::NAN; 5] } else { recorded_features(c, &t.inst, t.qk, t.active) };
            let sd = f.sd[ti];
            for j in (0..5).filter(|&j| sd[j].is_finite()) {
                let base = residuals.iter().find(|w| w.curve == r.name && w.region == WALL_FEATURE_NAMES[j]);
                residuals_after.push(WallRegionRow {
                    curve: r.name.clone(),
                    mode: cs.mode.clone(),
                    region: WALL_FEATURE_NAMES[j].into(),
                    unit: WALL_FEATURE_UNITS[j].into(),
                    recording: t.features[j],
                    recording_sd: base.map_or(f64::NAN, |w| w.recording_sd),
                    simulation: ff[j],
                    simulation_sd: base.map_or(f64::NAN, |w| w.simulation_sd),
                    difference: ff[j] - t.features[j],
                    sd: sd[j],
                    z: (ff[j] - t.features[j]) / sd[j],
                });
            }
        }
    }
    ctl.report(1.0, "done");
    Ok(WallDiagnosis {
        recordings: recordings.iter().map(|r| r.name.clone()).collect(),
        residuals,
        mismatch,
        rig_notes,
        missing_physics: fit.as_ref().map_or("not_diagnosed".to_string(), |f| f.missing_physics.clone()),
        heldout: fit.as_ref().map_or(Vec::new(), |f| f.heldout.iter().map(|&i| recordings[i].name.clone()).collect()),
        base_mu: fit.as_ref().map(|f| f.base_mu.clone()),
        candidates: fit.as_ref().map_or(Vec::new(), |f| f.candidates.clone()),
        also_consistent_with: fit.as_ref().map_or(Vec::new(), |f| f.also_consistent_with.clone()),
        fitted: fit.as_ref().map_or(Vec::new(), |f| f.fitted.clone()),
        errors: fit.as_ref().map(|f| f.errors),
        residuals_after,
        not_modelled,
        notes,
        scatter_seeds: ns,
        model_tolerance: cfg.model_tolerance,
        simulations: total + fit.as_ref().map_or(0, |f| f.simulations),
        wall_s: t0.elapsed().as_secs_f64(),
        curves,
    })
}

fn fmt_value(v: f64, unit: &str) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    if unit == "mm" {
        format!("{v:.4} mm")
    } else {
        format!("{v:.4}")
    }
}

impl WallDiagnosis {
    /// A human-readable report.
    pub fn to_markdown(&self) -> String {
        let mut s = String::from("# rodbox wall-test diagnosis: where the base model misses\n\n");
        let _ = writeln!(s, "**missing physics: `{}`**\n", self.missing_physics);
        for n in &self.not_modelled {
            let _ = writeln!(s, "* {n}");
        }
        let _ = writeln!(
            s,
            "\nRecordings: {}. {} simulations ({} packing realisations per branch), {:.1} s. Model-form tolerance \
             {:.1} %. K is dimensionless (`-`), displacements in mm (+ away from the backfill).\n",
            self.recordings.join(", "),
            self.simulations,
            self.scatter_seeds,
            self.wall_s,
            100.0 * self.model_tolerance
        );
        s.push_str("## Where the base model misses (|z| > 2)\n\n");
        if self.mismatch.is_empty() {
            s.push_str("Nowhere.\n");
        }
        for m in &self.mismatch {
            let size =
                if m.unit == "mm" { format!("{:+.4} mm", m.difference) } else { format!("{:+.4}", m.difference) };
            let _ = writeln!(
                s,
                "* **{}**, {}: simulation − recording = {size} ({:+.1} % of the recording; z {:+.1})",
                m.curve,
                m.region,
                100.0 * m.relative,
                m.z
            );
        }
        if !self.rig_notes.is_empty() {
            s.push_str("\n## Rig\n\n");
            for n in &self.rig_notes {
                let _ = writeln!(s, "* {n}");
            }
        }
        s.push_str("\n## Residuals by region, base model\n\n");
        s.push_str(
            "| curve | mode | region (unit) | recording ± noise sd | simulation mean ± sd | difference | sd | z |\n",
        );
        s.push_str("|---|---|---|---|---|---|---|---|\n");
        for r in &self.residuals {
            let _ = writeln!(
                s,
                "| {} | {} | {} ({}) | {} ± {} | {} ± {} | {} | {} | {:+.2} |",
                r.curve,
                r.mode,
                r.region,
                r.unit,
                fmt_value(r.recording, &r.unit),
                fmt_value(r.recording_sd, &r.unit),
                fmt_value(r.simulation, &r.unit),
                fmt_value(r.simulation_sd, &r.unit),
                fmt_value(r.difference, &r.unit),
                fmt_value(r.sd, &r.unit),
                r.z
            );
        }
        s.push_str(
            "\nz = (simulation mean − recording) / sd, sd² = sd_sim²·(1 + 1/n) + sd_rec² + (tol·|rec|)² + q²/12 \
             (realisation scatter, recording noise, model-form tolerance, quantisation).\n",
        );
        if !self.candidates.is_empty() {
            s.push_str(&self.fit_markdown());
        }
        if !self.notes.is_empty() {
            s.push_str("\n## Notes\n\n");
            for n in &self.notes {
                let _ = writeln!(s, "* {n}");
            }
        }
        s
    }

    /// The candidate part of the report: fits, verdict, losses before and after, the final
    /// model's residuals.
    fn fit_markdown(&self) -> String {
        let mut s = String::from("\n## Candidate physics\n\n");
        let _ = writeln!(
            s,
            "Fitted on the recordings not held out; held out for validation: {}. One packing realisation per \
             recording and parameter point; z against the evaluation sd (2·sd_sim² + noise + tolerance + \
             quantisation).\n",
            self.heldout.join(", ")
        );
        if let Some(m) = &self.base_mu {
            let iv = if m.interval[0].is_finite() {
                format!(" [{:.4}, {:.4}]", m.interval[0], m.interval[1])
            } else {
                " (the scenario's, not fitted)".into()
            };
            let _ = writeln!(s, "Base model μ = {:.4}{iv}.\n", m.value);
        }
        s.push_str(
            "| candidate | value | interval | μ | fitted loss | held-out loss | held-out gain ± se | BIC base → cand | \
             accepted |\n|---|---|---|---|---|---|---|---|---|\n",
        );
        for c in &self.candidates {
            let _ = writeln!(s, "{}", c.markdown_row(false));
        }
        if let Some(b) = self.candidates.first() {
            for o in &b.indistinguishable_from {
                let _ = writeln!(
                    s,
                    "\n* {} is indistinguishable from {} (loss difference {:.1} ± {:.1}); to separate them: {}",
                    o.name, b.name, o.loss_difference, o.se, o.separating_test
                );
            }
        }
        if let Some(e) = &self.errors {
            let _ = writeln!(
                s,
                "\n| set | n | before (base) | after ({}) |\n|---|---|---|---|\n| fitted | {} | {:.1} | {:.1} |\n| held \
                 out | {} | {:.1} | {:.1} |",
                self.missing_physics,
                e.n_fitted,
                e.fitted_before,
                e.fitted_after,
                e.n_heldout,
                e.heldout_before,
                e.heldout_after
            );
        }
        if !self.residuals_after.is_empty() {
            s.push_str("\n## Residuals by region, final model\n\n| curve | mode | region (unit) | recording | final model | difference | sd | z |\n|---|---|---|---|---|---|---|---|\n");
            for r in &self.residuals_after {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} ({}) | {} | {} | {} | {} | {:+.2} |",
                    r.curve,
                    r.mode,
                    r.region,
                    r.unit,
                    fmt_value(r.recording, &r.unit),
                    fmt_value(r.simulation, &r.unit),
                    fmt_value(r.difference, &r.unit),
                    fmt_value(r.sd, &r.unit),
                    r.z
                );
            }
        }
        s
    }

    /// Writes `diagnosis.json`, `diagnosis.md` and one overlay `<name>_k.svg` per recording
    /// (K against the wall displacement: the recording and every base realisation) into `dir`.
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        std::fs::write(dir.join("diagnosis.json"), serde_json::to_string_pretty(self).map_err(std::io::Error::other)?)?;
        std::fs::write(dir.join("diagnosis.md"), self.to_markdown())?;
        for c in &self.curves {
            let pts = |w: &WallCurve| -> Vec<(f64, f64)> { w.u_mm.iter().copied().zip(w.k.iter().copied()).collect() };
            let mut chart = Chart::new(
                format!("{} ({})", c.name, c.mode),
                "wall displacement (mm, + away from the backfill)",
                "earth-pressure coefficient K (-)",
            )
            .series(Series::line("recording", pts(&c.recording)));
            for (w, seed) in c.realisations.iter().zip(&c.seeds) {
                chart = chart.series(Series::dashed(format!("base model, packing seed {seed}"), pts(w)));
            }
            if let Some(f) = &c.final_model {
                let seed = c.seeds.first().copied().unwrap_or(0);
                chart = chart.series(Series::line(
                    format!("final model ({}), packing seed {seed}", self.missing_physics),
                    pts(f),
                ));
            }
            let stem = c.name.trim_end_matches(".csv").replace(['/', '\\'], "_");
            chart.save(dir.join(format!("{stem}_k.svg")))?;
        }
        Ok(())
    }
}
