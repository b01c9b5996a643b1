//! The first two stages of the direct shear diagnosis: the simulation's own scatter (which sets
//! the sd of every residual) and the base calibration of μ (and, optionally, a common stiffness
//! scale) on the fitted curves.
//!
//! Why the scatter comes first: a crystal's failure is chaotic, so the simulated features of the
//! same model scatter between packing realisations; that scatter, the recording's noise, a
//! model-form tolerance and the quantisation make up each residual's sd, and every later loss is
//! measured in those units.

use crate::candidate::Params;
use crate::error::DiagnoseError;
use crate::evaluate::{Engine, Scorer, SimCurve};
use crate::features::{mean_var, Features, FEATURE_NAMES, FEATURE_UNITS, NF};
use crate::optimise::{best_and_interval, golden, nelder_mead, realisation_interval};
use rayon::prelude::*;

/// The stiffness scale of the base calibration stays within exp(±this) (a factor 3 either way).
pub(crate) const STIFFNESS_LN_RANGE: f64 = 1.1;

/// The simulation scatter of the base model.
pub(crate) struct Scatter {
    /// Per case: the sd of each feature's residual (NaN: the feature is excluded).
    pub(crate) sd: Vec<[f64; NF]>,
    /// Per case: the realisations' mean of each feature.
    pub(crate) real_mean: Vec<[f64; NF]>,
    /// Per case: the realisations' variance of each feature.
    pub(crate) real_var: Vec<[f64; NF]>,
    /// Realisations per case.
    pub(crate) per_case: usize,
}

/// The mean magnitude of each feature over the recordings (the model-form tolerance's scale).
pub(crate) fn feature_scale(rec: &[Features]) -> [f64; NF] {
    let mut scale = [0.0; NF];
    for (j, s) in scale.iter_mut().enumerate() {
        let vals: Vec<f64> = rec.iter().map(|r| r.values[j].abs()).filter(|v| v.is_finite()).collect();
        *s = rodbox_theory::mean(&vals).unwrap_or(0.0);
    }
    scale
}

/// Stage 1: `scatter_seeds` perturbed packings per curve at `p0` (packing seeds at
/// `scatter_jitter_d`, then the time-step variants on the first seed), and from them the sd of
/// every residual: `sd² = var_sim/seeds_per_eval + sd_rec² + (tol·scale)² + q²/12`.
pub(crate) fn scatter(
    eng: &Engine,
    rec: &[Features],
    rec_sd: &[[f64; NF]],
    p0: &Params,
) -> Result<Scatter, DiagnoseError> {
    let cfg = eng.cfg;
    let n = eng.cases.len();
    let nseeds = cfg.scatter_seeds.max(2) as u64;
    let ns = (nseeds + cfg.scatter_dt_safety.len() as u64) as usize;
    let jobs: Vec<(usize, u64, Option<f64>)> = (0..n)
        .flat_map(|c| {
            (0..nseeds)
                .map(move |s| (c, cfg.seed + 100 + s, None))
                .chain(cfg.scatter_dt_safety.iter().map(move |&f| (c, cfg.seed + 100, Some(f))))
        })
        .collect();
    let runs: Vec<SimCurve> =
        jobs.par_iter().map(|&(c, s, dt)| eng.realisation(c, p0, s, dt)).collect::<Result<_, _>>()?;
    let scale = feature_scale(rec);
    let mut out = Scatter {
        sd: vec![[0.0; NF]; n],
        real_mean: vec![[f64::NAN; NF]; n],
        real_var: vec![[f64::NAN; NF]; n],
        per_case: ns,
    };
    for c in 0..n {
        let fs: Vec<Features> = runs[c * ns..(c + 1) * ns].iter().map(|x| eng.feat(c, x)).collect();
        for j in 0..NF {
            // failed scatter runs (+∞) carry no scatter: the variance is over the others
            let vals: Vec<f64> = fs.iter().map(|f| f.values[j]).filter(|v| v.is_finite()).collect();
            let (m, var_sim) = mean_var(&vals);
            let var_sim = if var_sim.is_finite() { var_sim } else { 0.0 };
            out.real_mean[c][j] = m;
            out.real_var[c][j] = var_sim;
            let var_sim = var_sim / cfg.seeds_per_eval.max(1) as f64;
            let tol = cfg.model_tolerance.max(cfg.model_form[j]) * scale[j];
            let q = if FEATURE_UNITS[j] == "mm" { 0.01 } else { 0.3 };
            out.sd[c][j] = if cfg.excluded_features.iter().any(|x| x == FEATURE_NAMES[j]) {
                f64::NAN // not compared: its z is NaN, left out of every loss
            } else {
                (var_sim + rec_sd[c][j].powi(2) + tol * tol + q * q / 12.0).sqrt()
            };
        }
    }
    Ok(out)
}

/// The base calibration.
pub(crate) struct Base {
    /// The calibrated base model.
    pub(crate) params: Params,
    /// μ's interval.
    pub(crate) mu_interval: [f64; 2],
    /// The stiffness scale and its interval, where it was fitted.
    pub(crate) stiffness: Option<(f64, [f64; 2])>,
}

/// Stage 2: μ by golden section on `mu_range` (loss over the fitted curves `fit_idx`), its
/// interval where the loss is below min + Δ·max(1, χ²_min/dof), widened by the realisation
/// error ([`mu_realisation_error`]); then, with `stiffness_evals`, the joint (μ, stiffness)
/// refinement ([`joint_stiffness`]), whose μ interval is widened the same way.
pub(crate) fn base(sc: &Scorer, fit_idx: &[usize], p0: Params) -> Result<Base, DiagnoseError> {
    let mut b = base_profile(sc, fit_idx, p0)?;
    let estimates = mu_realisation_error(sc, fit_idx, &b)?;
    b.mu_interval = realisation_interval(b.params.mu, b.mu_interval, &estimates);
    Ok(b)
}

/// μ refitted on `interval_seeds` other packing seeds: the loss at μ·e^(−h), μ and μ·e^h on each
/// seed (h twice the profile interval's half-width in ln μ, at least 2 %), the parabola's vertex
/// (within those points) its estimate. Why: the profile interval measures the noise of one realisation's loss; another
/// code's recording is another realisation, whose best μ moves with the packing (a LAMMPS null:
/// μ 0.3927 in [0.3903, 0.3951] against the truth 0.3819). The spread of these refits is that
/// realisation term, as the candidates' magnitudes carry it ([`crate::accept`]).
fn mu_realisation_error(sc: &Scorer, fit_idx: &[usize], b: &Base) -> Result<Vec<f64>, DiagnoseError> {
    let cfg = sc.eng.cfg;
    let mu = b.params.mu;
    let h = (b.mu_interval[1].ln() - b.mu_interval[0].ln()).max(0.02);
    let pts: Vec<Params> = [-h, 0.0, h].iter().map(|d| Params { mu: mu * d.exp(), ..b.params }).collect();
    let xs: Vec<f64> = pts.iter().map(|q| q.mu.ln()).collect();
    Ok(sc.refit_on_seeds(cfg.interval_seeds, fit_idx, &pts, &xs)?.into_iter().map(f64::exp).collect())
}

/// [`base`] without the realisation error: μ's profile interval only.
fn base_profile(sc: &Scorer, fit_idx: &[usize], p0: Params) -> Result<Base, DiagnoseError> {
    let cfg = sc.eng.cfg;
    let evals = golden(cfg.mu_range[0], cfg.mu_range[1], cfg.golden_iters, |mu| {
        Ok(sc.loss_cases(fit_idx, Params { mu, ..p0 })?.0)
    })?;
    let dof_rec: usize = fit_idx
        .iter()
        .map(|&c| (0..NF).filter(|&j| sc.rec[c].values[j].is_finite() && sc.sd[c][j].is_finite()).count())
        .sum::<usize>();
    let (mu_g, _, mu_interval) = best_and_interval(evals, cfg.interval_delta_chi2, dof_rec.saturating_sub(1) as f64);
    if cfg.stiffness_evals > 0 {
        joint_stiffness(sc, fit_idx, p0, mu_g)
    } else {
        Ok(Base { params: Params { mu: mu_g, ..p0 }, mu_interval, stiffness: None })
    }
}

/// Joint (μ, stiffness) calibration: Nelder–Mead in (μ, ln s) from the golden-section μ `mu_g`,
/// kn and ks scaled together by s. Its intervals on μ and s are the ranges of the evaluated points
/// whose loss is within the profile threshold (a lower bound of the profile interval: the points
/// are few).
fn joint_stiffness(sc: &Scorer, fit_idx: &[usize], p0: Params, mu_g: f64) -> Result<Base, DiagnoseError> {
    let cfg = sc.eng.cfg;
    let clamp = |x: &[f64]| Params {
        mu: x[0].clamp(cfg.mu_range[0], cfg.mu_range[1]),
        stiffness_scale: x[1].clamp(-STIFFNESS_LN_RANGE, STIFFNESS_LN_RANGE).exp(),
        ..p0
    };
    let ev = nelder_mead(&[mu_g, 0.0], &[0.1 * mu_g, 0.2], cfg.stiffness_evals.max(3), |x| {
        Ok(sc.loss_cases(fit_idx, clamp(x))?.0)
    })?;
    let (xb, lb) = ev.iter().min_by(|a, b| a.1.total_cmp(&b.1)).map(|e| (e.0.clone(), e.1)).expect("evaluations");
    let nfit0 = fit_idx.len() * NF;
    let thr = lb + cfg.interval_delta_chi2 * (lb / nfit0.saturating_sub(2).max(1) as f64).max(1.0);
    let inside: Vec<Params> = ev.iter().filter(|e| e.1 <= thr).map(|e| clamp(&e.0)).collect();
    let pbest = clamp(&xb);
    let range = |g: fn(&Params) -> f64| {
        let v = g(&pbest);
        [inside.iter().map(g).fold(v, f64::min), inside.iter().map(g).fold(v, f64::max)]
    };
    Ok(Base {
        params: pbest,
        mu_interval: range(|p| p.mu),
        stiffness: Some((pbest.stiffness_scale, range(|p| p.stiffness_scale))),
    })
}
