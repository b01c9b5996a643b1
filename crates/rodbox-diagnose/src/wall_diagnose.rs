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
//! displacement per recording, with the final model where one was fitted
//! ([`WallDiagnosis::report`] makes the Markdown and the SVGs; the binary writes the files).

pub use crate::wall_model::{branch_features, WallBranch, WallCurve, WallDiagnoseConfig, WallHoldout};

use crate::accept::{AlsoConsistent, CandidateResult, Errors, FittedParameter};
use crate::error::DiagnoseError;
use crate::features::{mean_var, noise_sd, quantum, Instrument};
use crate::wall_model::{height_lower_bound, realisation_spec, recorded_features, simulate, spacing, Target};
use crate::wall_recording::{
    at_rest_records, k0_records, moving_records, starts_at_rest, WallNorm, WallRecording, FRICTION_RATIO,
    WALL_FEATURE_NAMES, WALL_FEATURE_UNITS, WALL_NF,
};
use rayon::prelude::*;
use rodbox_plot::{Chart, Series};
use rodbox_scenarios::wall::{self, WallMode, WallTestSpec};
use rodbox_scenarios::{Control, ReportFile};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// |z| beyond which a region is a mismatch.
pub const MISMATCH_Z: f64 = 2.0;
/// The finest wall friction ratio compared (its quantum's floor): below a tan δ of 1e-3 a ratio
/// is rounding (a frictionless wall's F_v/F_h is ~1e-16 in rodbox, 0 in LAMMPS) or the rig's
/// geometry, not friction. Without it a null's ratio of 5e-16 against 0 read z +7.9.
pub const RATIO_RESOLUTION: f64 = 1e-3;
/// |z| of the mobilisation displacement beyond which, with K0 matched, the rig is suspected.
pub const RIG_Z: f64 = 3.0;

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
    /// Losses (Σ z², the mean of `fit_realisations` realisations per recording) of the base and final models on the fitted
    /// and held-out recordings.
    #[serde(default)]
    pub errors: Option<Errors>,
    /// Per-region residuals of the final model (the mean of `fit_realisations` realisations, its
    /// evaluation sd).
    #[serde(default)]
    pub residuals_after: Vec<WallRegionRow>,
    /// What this diagnosis does not do.
    pub not_modelled: Vec<String>,
    /// Anything else a reader must know (branch readings, scenario notes).
    pub notes: Vec<String>,
    /// Realisations per recording.
    pub scatter_seeds: usize,
    /// Realisations whose mean the fit compared at each parameter point.
    #[serde(default)]
    pub fit_realisations: usize,
    /// Model-form tolerance used (fraction).
    pub model_tolerance: f64,
    /// Simulations run (recordings with the same branch and travel share theirs).
    pub simulations: usize,
    /// Wall-clock seconds.
    pub wall_s: f64,
    /// Curves for the overlays.
    pub curves: Vec<WallCurveSet>,
}

/// Noise sd of each region of a recording (order of [`WALL_FEATURE_NAMES`]): the robust scatter
/// of K about its running mean ([`noise_sd`]) divided by √(records averaged) — K0's over its
/// records ([`k0_records`]), the residual's over the last third, √5 for the plateau
/// or peak. The mobilisation displacement's is half the |u| range over which the running mean lies
/// within 2 sd of its goal, at least one record spacing. The wall friction ratio's (`kv`: the
/// vertical force in K's normalisation) is the noise of `F_v` and of `F_h` propagated through
/// `|Σ F_v| / Σ F_h` over the residual's records.
pub fn wall_feature_sd(u_mm: &[f64], k: &[f64], kv: &[f64], active: bool) -> [f64; WALL_NF] {
    let n = u_mm.len().min(k.len());
    let (u, k) = (&u_mm[..n], &k[..n]);
    let s = noise_sd(k);
    let umax = u.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let count = |pred: &dyn Fn(f64) -> bool| u.iter().filter(|x| pred(x.abs())).count().max(1) as f64;
    let n0 = k0_records(u) as f64;
    let nres = count(&|a| a >= 2.0 / 3.0 * umax);
    let ext_sd = s / 5f64.sqrt();
    let v = branch_features(u, k, kv, active);
    let goal = v[0] + 0.9 * (if active { v[2] } else { v[3] } - v[0]);
    let run = rodbox_theory::moving_average(k, 2);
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
    let ratio_sd = if kv.len() >= n {
        let nm = moving_records(u).len().max(1) as f64;
        (noise_sd(&kv[..n]).powi(2) + (v[FRICTION_RATIO] * s).powi(2)).sqrt() / mean_moving_k(u, k) / nm.sqrt()
    } else {
        f64::NAN
    };
    [k0_sd, mob_sd, plateau_sd, peak_sd, s / nres.sqrt(), ratio_sd]
}

/// Mean K over the moving records ([`moving_records`]): what the wall friction ratio divides by.
fn mean_moving_k(u_mm: &[f64], k: &[f64]) -> f64 {
    let m = moving_records(&u_mm[..u_mm.len().min(k.len())]);
    (k[m.clone()].iter().sum::<f64>() / m.len().max(1) as f64).abs()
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
    let run = rodbox_theory::moving_average(&k[rest..], 2);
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
    let (keys, rec_key) = branch_keys(cfg, recordings, &mut notes)?;
    let seeds: Vec<u64> = (0..ns as u64).map(|s| cfg.seed + s).collect();
    let sims = realisations(cfg, &keys, &seeds, ctl, &mut notes)?;
    let mut loc = Located::default();
    for (r, &key) in recordings.iter().zip(&rec_key) {
        let real: Vec<&WallCurve> = sims[key * ns..(key + 1) * ns].iter().collect();
        loc.add(cfg, r, key, keys[key].0, &real, &seeds, &mut notes);
    }
    let mut not_modelled = Vec::new();
    let base = crate::wall_fit::BaseRuns { seeds: &seeds, curves: &sims };
    let fit = fit_if_validatable(cfg, &keys, &loc.targets, base, ctl, &mut not_modelled)?;
    not_modelled.push(
        "not tested on the wall: end friction (the wall rig has no side-plate model) and the loading rate (no slower \
         rerun yet)"
            .to_string(),
    );
    let residuals_after = match &fit {
        Some(f) => {
            notes.extend(f.notes.iter().cloned());
            final_residuals(recordings, &loc, f)
        }
        None => Vec::new(),
    };
    if let Some(f) = &fit {
        for (t, cs) in loc.targets.iter().zip(loc.curves.iter_mut()) {
            cs.final_model = Some(f.final_curves[t.key].clone());
        }
    }
    ctl.report(1.0, "done");
    Ok(WallDiagnosis {
        recordings: recordings.iter().map(|r| r.name.clone()).collect(),
        residuals: loc.residuals,
        mismatch: loc.mismatch,
        rig_notes: loc.rig_notes,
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
        fit_realisations: cfg.fit_realisations.clamp(1, ns),
        model_tolerance: cfg.model_tolerance,
        simulations: keys.len() * ns + fit.as_ref().map_or(0, |f| f.simulations),
        wall_s: t0.elapsed().as_secs_f64(),
        curves: loc.curves,
    })
}

/// The distinct (active, largest |u|) pairs of the recordings, and each recording's index into them.
type BranchKeys = (Vec<(bool, f64)>, Vec<usize>);

/// The branch and travel of each recording: the distinct (active, largest |u|) pairs, and each
/// recording's index into them (recordings with the same pair share their simulations). A branch
/// not declared is inferred ([`infer_branch`]) and the reading noted.
fn branch_keys(
    cfg: &WallDiagnoseConfig,
    recordings: &[WallRecording],
    notes: &mut Vec<String>,
) -> Result<BranchKeys, DiagnoseError> {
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
    Ok((keys, rec_key))
}

/// The base model's realisations of every key on every seed (in parallel, collected in order),
/// key-major; the runs' notes are added to `notes`.
fn realisations(
    cfg: &WallDiagnoseConfig,
    keys: &[(bool, f64)],
    seeds: &[u64],
    ctl: &Control,
    notes: &mut Vec<String>,
) -> Result<Vec<WallCurve>, DiagnoseError> {
    let ns = seeds.len();
    let mut jobs = Vec::new();
    for &(active, umax) in keys {
        for &s in seeds {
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
    Ok(sims.into_iter().map(|s| s.0).collect())
}

/// What locating the mismatch found, recording by recording.
#[derive(Default)]
struct Located {
    residuals: Vec<WallRegionRow>,
    mismatch: Vec<WallMismatch>,
    rig_notes: Vec<String>,
    curves: Vec<WallCurveSet>,
    targets: Vec<Target>,
}

impl Located {
    /// One recording `r` (branch `active`, key `key`) against the base model's realisations
    /// `real` (packing seeds `seeds`): its residual rows, mismatches, rig notes, overlay and fit
    /// target.
    fn add(
        &mut self,
        cfg: &WallDiagnoseConfig,
        r: &WallRecording,
        key: usize,
        active: bool,
        real: &[&WallCurve],
        seeds: &[u64],
        notes: &mut Vec<String>,
    ) {
        let mode = if active { "active" } else { "passive" };
        let fr = branch_features(&r.u_mm, &r.k, &r.kv, active);
        let sdr = wall_feature_sd(&r.u_mm, &r.k, &r.kv, active);
        let qk = quantum(&r.k);
        // a load cell's F_v channel that never left zero shows no quantum: its F_h channel's
        let qv = Some(quantum(&r.kv)).filter(|&q| q > 0.0).unwrap_or(qk);
        let ua: Vec<f64> = r.u_mm.iter().map(|x| x.abs()).collect();
        let inst = Instrument::of(&ua, cfg.window_mm);
        let fs: Vec<[f64; WALL_NF]> = real.iter().map(|c| recorded_features(c, &inst, [qk, qv], active)).collect();
        let n_fit = cfg.fit_realisations.clamp(1, fs.len().max(1)) as f64;
        // both sides are sampled at the recording's abscissae: its spacing on each
        let qu2 = 2.0 * spacing(&r.u_mm).powi(2);
        let mut zs = [f64::NAN; WALL_NF];
        let mut sd_eval = [f64::NAN; WALL_NF];
        let mut var_sim = [f64::NAN; WALL_NF];
        for j in 0..WALL_NF {
            if (active && j == 3) || (!active && j == 2) || (j == FRICTION_RATIO && !fr[j].is_finite()) {
                continue; // the other branch's extreme; a vertical force not recorded
            }
            let vals: Vec<f64> = fs.iter().map(|f| f[j]).filter(|v| v.is_finite()).collect();
            let (m, var) = mean_var(&vals);
            let q2 = match j {
                _ if WALL_FEATURE_UNITS[j] == "mm" => qu2,
                FRICTION_RATIO => (qv / mean_moving_k(&r.u_mm, &r.k)).max(RATIO_RESOLUTION).powi(2),
                _ => qk * qk,
            };
            let tol = cfg.model_tolerance * fr[j].abs();
            let nv = vals.len().max(1) as f64;
            let sd = (var * (1.0 + 1.0 / nv) + sdr[j].powi(2) + tol * tol + q2 / 12.0).sqrt();
            // the fit's mean of n realisations against the recording (another realisation)
            sd_eval[j] = (var * (1.0 + 1.0 / n_fit) + sdr[j].powi(2) + tol * tol + q2 / 12.0).sqrt();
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
            self.residuals.push(WallRegionRow {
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
                self.mismatch.push(WallMismatch {
                    curve: r.name.clone(),
                    region: WALL_FEATURE_NAMES[j].into(),
                    unit: WALL_FEATURE_UNITS[j].into(),
                    difference: diff,
                    relative: diff / fr[j].abs(),
                    z,
                });
            }
        }
        self.rig_notes.extend(rig_notes(&r.name, &zs, &self.residuals));
        self.curves.push(WallCurveSet {
            name: r.name.clone(),
            mode: mode.into(),
            recording: WallCurve { u_mm: r.u_mm.clone(), k: r.k.clone(), kv: r.kv.clone() },
            realisations: real.iter().map(|c| (*c).clone()).collect(),
            seeds: seeds.to_vec(),
            final_model: None,
        });
        let ok = |x: f64| x.is_finite() && x > 0.0;
        self.targets.push(Target {
            key,
            active,
            inst,
            q: [qk, qv],
            features: fr,
            sd: std::array::from_fn(|j| if ok(sd_eval[j]) && fr[j].is_finite() { sd_eval[j] } else { f64::NAN }),
            var_sim,
        });
    }
}

/// Rig notes of one recording `name` with base-model z `zs` (its rows are the last of
/// `residuals`): K0 right but the mobilisation wrong; every K region off by a common factor.
fn rig_notes(name: &str, zs: &[f64; WALL_NF], residuals: &[WallRegionRow]) -> Vec<String> {
    let mut out = Vec::new();
    if zs[0].abs() <= MISMATCH_Z && zs[1].abs() > RIG_Z {
        let row = residuals.iter().rev().find(|w| w.curve == name && w.region == WALL_FEATURE_NAMES[1]);
        if let Some(w) = row {
            out.push(format!(
                "{}: K0 matches (z {:+.1}) but the mobilisation displacement misses by {:+.3} mm (z {:+.1}; \
                 recording {:.3} mm, simulation {:.3} mm): the likelier cause is the rig — the wall's compliance \
                 or how it is driven (speed, rotation, seating) — not the particles",
                name, zs[0], w.difference, w.z, w.recording, w.simulation
            ));
        }
    }
    let kidx: Vec<usize> = [0, 2, 3, 4].into_iter().filter(|&j| zs[j].is_finite()).collect();
    let ratios: Vec<f64> = residuals
        .iter()
        .filter(|w| w.curve == name && kidx.iter().any(|&j| w.region == WALL_FEATURE_NAMES[j]) && w.z.is_finite())
        .map(|w| w.simulation / w.recording)
        .collect();
    let flagged = kidx.iter().filter(|&&j| zs[j].abs() > MISMATCH_Z).count();
    let all_off_same_sign = flagged >= 2 && (kidx.iter().all(|&j| zs[j] > 0.0) || kidx.iter().all(|&j| zs[j] < 0.0));
    if all_off_same_sign && ratios.len() >= 2 {
        let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
        let (lo, hi) = ratios.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
        if (hi - lo) / mean.abs() < 0.15 {
            out.push(format!(
                "{}: every K region is off by a common factor (simulation / recording {:.3}, range {:.3}–{:.3}): \
                 a scale on K points at the force-to-K normalisation (γ, H, t) or the load cell's calibration as \
                 much as at the particles",
                name, mean, lo, hi
            ));
        }
    }
    out
}

/// The candidates' fit ([`crate::wall_fit`]) where recordings on both branches can validate it;
/// otherwise None, with the reason in `not_modelled`.
fn fit_if_validatable(
    cfg: &WallDiagnoseConfig,
    keys: &[(bool, f64)],
    targets: &[Target],
    base: crate::wall_fit::BaseRuns,
    ctl: &Control,
    not_modelled: &mut Vec<String>,
) -> Result<Option<crate::wall_fit::WallFit>, DiagnoseError> {
    let branches = (targets.iter().any(|t| t.active), targets.iter().any(|t| !t.active));
    if cfg.candidates.is_empty() {
        not_modelled.push(
            "no candidates were asked for (candidates = []): the mismatch is located, nothing is named missing — \
             this is not a verdict of \"none\""
                .to_string(),
        );
        Ok(None)
    } else if !(branches.0 && branches.1) {
        not_modelled.push(format!(
            "candidate physics ({}) was not fitted: every recording is on the {} branch, so a fit would have nothing \
             to be validated on; record the {} branch too (the fit uses one branch and holds the other out) — this \
             is not a verdict of \"none\"",
            cfg.candidates.iter().map(|c| c.name()).collect::<Vec<_>>().join(", "),
            if branches.0 { "active" } else { "passive" },
            if branches.0 { "passive" } else { "active" },
        ));
        Ok(None)
    } else {
        Ok(Some(crate::wall_fit::fit_wall(cfg, keys, targets, base, ctl)?))
    }
}

/// The final model's residual rows (the fit's evaluation, the verdict's sd) beside the base model's.
fn final_residuals(recordings: &[WallRecording], loc: &Located, f: &crate::wall_fit::WallFit) -> Vec<WallRegionRow> {
    let mut out = Vec::new();
    for (ti, ((r, t), cs)) in recordings.iter().zip(&loc.targets).zip(&loc.curves).enumerate() {
        let ff = f.final_features[ti];
        let sd = f.sd[ti];
        for j in (0..WALL_NF).filter(|&j| sd[j].is_finite()) {
            let base = loc.residuals.iter().find(|w| w.curve == r.name && w.region == WALL_FEATURE_NAMES[j]);
            out.push(WallRegionRow {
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
    out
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
            "Fitted on the recordings not held out; held out for validation: {}. The mean of {} packing \
             realisation(s) per recording and parameter point; z against the evaluation sd ((1 + 1/{})·sd_sim² + \
             noise + tolerance + quantisation).\n",
            self.heldout.join(", "),
            self.fit_realisations,
            self.fit_realisations,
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

    /// The report files besides `diagnosis.json` (the value itself, which the caller writes):
    /// `diagnosis.md` and one overlay `<name>_k.svg` per recording (K against the wall
    /// displacement: the recording, every base realisation and the final model). Nothing is
    /// written here; the binary writes them.
    pub fn report(&self) -> Vec<ReportFile> {
        let mut files = vec![ReportFile::new("diagnosis.md", self.to_markdown())];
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
            files.push(ReportFile::new(format!("{stem}_k.svg"), chart.to_svg()));
        }
        files
    }
}
