//! The direct shear diagnosis, stage by stage: read the recordings' features, measure the
//! simulation's own scatter and calibrate the base model (module `calibrate`), fit each
//! candidate (module `fit`), judge them on the held-out curve ([`crate::accept`]), check the
//! loading rate ([`crate::rate`]) and report residuals, mismatches and rig notes.
//!
//! [`diagnose()`] is only the order of the stages; each stage is a function of its own, and the
//! types that the wall diagnosis shares live in the modules below this one (so `wall_*` never
//! depends on this module). The paths of those types under `diagnose::` are re-exports.

pub use crate::accept::{
    also_consistent, paired_gain, AlsoConsistent, CandidateResult, Errors, FittedParameter, Indistinguishable,
};
pub use crate::candidate::{apply_contact, Candidate, Params};
pub use crate::config::{CaseInput, DiagnoseConfig};
pub use crate::error::DiagnoseError;
pub use crate::evaluate::{perturbed_spec, run_curve, Rig, SimCurve};
pub use crate::optimise::{nelder_mead, parabola_min, profile_interval, realisation_interval};
pub use crate::rate::RateCheck;

use crate::accept::{add_realisation_error, mark_indistinguishable};
use crate::calibrate::{self, Base, Scatter};
use crate::evaluate::{loss_of, z_vec, Engine, Scorer};
use crate::features::{feature_sd, features, quantum, Features, Instrument, FEATURE_NAMES, FEATURE_UNITS, NF};
use crate::fit::{base_score, BaseScore, Fit, Fitter};
use rodbox_scenarios::Control;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// Stages reported through the progress callback.
const STEPS: f64 = 4.0;

/// The residual of one region of one curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RegionResidual {
    /// Recording name.
    pub curve: String,
    /// Normal stress (kPa).
    pub normal_stress_kpa: f64,
    /// Whether the curve was fitted (false: held out).
    pub fitted: bool,
    /// Region / feature name.
    pub region: String,
    /// Unit of the values.
    pub unit: String,
    /// Value in the recording.
    pub recording: f64,
    /// Value in the simulation (mean over the seeds).
    pub simulation: f64,
    /// simulation − recording.
    pub difference: f64,
    /// Combined standard deviation (simulation scatter, recording noise, model tolerance).
    pub sd: f64,
    /// Standardised residual (difference / sd).
    pub z: f64,
}

/// A region where the base model misses the recording (|z| > 2 on some curve).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mismatch {
    /// Region / feature name.
    pub region: String,
    /// Unit of the sizes.
    pub unit: String,
    /// (normal stress kPa, simulation − recording, z) per curve.
    pub by_normal_stress: Vec<(f64, f64, f64)>,
    /// "grows with normal stress", "shrinks with normal stress" or "roughly constant".
    pub trend: String,
}

/// How far the base calibration moved one of the scenario's parameters, with the calibration's
/// interval: on a recording of the scenario's own model (another code's null) the scenario's value
/// should lie inside it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParameterShift {
    /// Name (`mu`, `kn`, `ks`).
    pub name: String,
    /// The scenario's value.
    pub scenario: f64,
    /// The calibrated value.
    pub calibrated: f64,
    /// calibrated − scenario.
    pub shift: f64,
    /// shift / scenario.
    pub relative: f64,
    /// The calibration's interval (see [`Diagnosis::base_fitted`]).
    pub interval: [f64; 2],
    /// Whether the scenario's value lies inside that interval.
    pub scenario_within: bool,
    /// Unit.
    pub unit: String,
}

/// Physics on the list that the engine does not model yet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NotModelled {
    /// Name.
    pub name: String,
    /// Why it was not tested.
    pub reason: String,
}

/// Curves of one recording for the plots.
#[derive(Debug, Clone, Default)]
pub struct CurveSet {
    /// Name.
    pub name: String,
    /// Normal stress (kPa).
    pub normal_stress_kpa: f64,
    /// The recording.
    pub recording: SimCurve,
    /// Base model (seed 1).
    pub base: SimCurve,
    /// Final model (seed 1), equal to base when nothing was accepted.
    pub improved: SimCurve,
}

/// The result of a diagnosis.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Diagnosis {
    /// Recording names, in order of increasing normal stress.
    pub recordings: Vec<String>,
    /// Their normal stresses (kPa).
    pub normal_stresses_kpa: Vec<f64>,
    /// Names of the held-out recordings.
    pub heldout: Vec<String>,
    /// Base calibration: μ and its interval.
    pub base_mu: FittedParameter,
    /// Base calibration: every fitted parameter (μ, and kn, ks when the stiffness is fitted) with
    /// its interval.
    #[serde(default)]
    pub base_fitted: Vec<FittedParameter>,
    /// How far the base calibration moved μ (and kn, ks when fitted) from the scenario's values,
    /// with its interval.
    #[serde(default)]
    pub base_shift: Vec<ParameterShift>,
    /// Regions where the base model misses (|z| > 2), sizes in the recording's units.
    pub mismatch: Vec<Mismatch>,
    /// Residuals of the base model.
    pub residuals_before: Vec<RegionResidual>,
    /// Residuals of the final model.
    pub residuals_after: Vec<RegionResidual>,
    /// Candidates, ranked by fitted-set improvement (best first).
    pub candidates: Vec<CandidateResult>,
    /// Candidates of the list not modelled yet.
    pub not_modelled: Vec<NotModelled>,
    /// Rate check, when run.
    pub rate: Option<RateCheck>,
    /// Mohr-Coulomb intercept of the peaks: recording and base simulation (kPa).
    pub intercept_kpa: [f64; 2],
    /// Notes on the rig (mismatches that the rig, not the particles, likely causes).
    pub rig_notes: Vec<String>,
    /// `none`, the accepted candidate's name ([`Candidate::name`]) or `rate`.
    pub missing_physics: String,
    /// Other candidates that the data cannot tell from `missing_physics` (total loss within 2 SE of
    /// its, see [`CandidateResult::indistinguishable_from`]) and that pass the acceptance rule
    /// themselves (held-out gain > 2 SE, BIC better): the verdict is then "one of these", and the
    /// named one is only the one with the lower fitted loss. Empty when the verdict is unique.
    #[serde(default)]
    pub also_consistent_with: Vec<AlsoConsistent>,
    /// Parameters of the final model with intervals.
    pub fitted: Vec<FittedParameter>,
    /// Errors before and after.
    pub errors: Errors,
    /// Simulations run.
    pub simulations: usize,
    /// Simulations that stopped (lost rod, non-finite state), counted as infinitely bad fits.
    #[serde(default)]
    pub failed_simulations: usize,
    /// Wall time (s).
    pub wall_s: f64,
    /// Curves for the plots (not serialised).
    #[serde(skip)]
    pub curves: Vec<CurveSet>,
}

/// The recordings as the stages read them.
struct Recorded {
    /// Index of the held-out case (cases in order of increasing normal stress).
    holdout: usize,
    /// Indices of the fitted cases.
    fit_idx: Vec<usize>,
    /// Per case: the recording's features on the common displacement range.
    features: Vec<Features>,
    /// Per case: the recording's noise sd of each feature.
    sd: Vec<[f64; NF]>,
    /// Per case: the recording cut to the common range (for the plots).
    curves: Vec<SimCurve>,
}

/// Runs the diagnosis of direct shear recordings (one per normal stress, at least 2).
pub fn diagnose(cfg: &DiagnoseConfig, inputs: &[CaseInput], ctl: &Control) -> Result<Diagnosis, DiagnoseError> {
    let t0 = Instant::now();
    let (eng, rec) = prepare(cfg, inputs, ctl)?;
    let p0 = Params::base(cfg.scenario.model.material.contact.mu(), cfg.scenario.wall_friction);
    ctl.report(0.0, "simulation scatter");
    let scatter = calibrate::scatter(&eng, &rec.features, &rec.sd, &p0)?;
    let sc = Scorer { eng: &eng, rec: &rec.features, sd: &scatter.sd };
    ctl.report(1.0 / STEPS, "base calibration");
    let base = calibrate::base(&sc, &rec.fit_idx, p0)?;
    let (bs, base_curves) = base_score(&sc, &rec.fit_idx, base.params)?;
    ctl.report(2.0 / STEPS, "candidates");
    let fitter = Fitter { sc: &sc, cfg, fit_idx: &rec.fit_idx, holdout: rec.holdout, base: &bs };
    let mut ranked = fitter.fit_all(base.params)?;
    mark_indistinguishable(&mut ranked);
    let mut verdict = judge(&sc, &rec, &base, &mut ranked, ctl)?;
    ctl.report(3.0 / STEPS, "rate check");
    let rate = if cfg.rate_check { Some(rate_check(&sc, &rec, &scatter, base.params, &base_curves)?) } else { None };
    // `rate` only where no candidate is accepted and the slower run both changes the simulation
    // beyond its realisation scatter and moves it toward the recording (see `crate::rate`)
    if verdict.missing == "none" && rate.map(|r| r.sensitive).unwrap_or(false) {
        verdict.missing = "rate".into();
    }
    let d = report(&sc, &rec, &base, &bs, base_curves, ranked, verdict, rate)?;
    ctl.report(1.0, "done");
    Ok(Diagnosis { wall_s: t0.elapsed().as_secs_f64(), ..d })
}

/// The cases in order of increasing normal stress, the held-out one, the recordings' features on
/// the common displacement range, and the engine that simulates them.
fn prepare<'a>(
    cfg: &'a DiagnoseConfig,
    inputs: &[CaseInput],
    ctl: &'a Control,
) -> Result<(Engine<'a>, Recorded), DiagnoseError> {
    if inputs.len() < 2 {
        return Err(DiagnoseError::Input("need recordings at two normal stresses at least (one is held out)".into()));
    }
    let mut cases: Vec<CaseInput> = inputs.to_vec();
    cases.sort_by(|a, b| a.recording.normal_stress_kpa.total_cmp(&b.recording.normal_stress_kpa));
    let n = cases.len();
    let holdout = cfg.holdout.unwrap_or(n.saturating_sub(2)).min(n - 1);
    let fit_idx: Vec<usize> = (0..n).filter(|&i| i != holdout).collect();
    let (_, width, split) = cfg.scenario.geometry()?;
    let shear_mm = cases.iter().map(|c| c.recording.u_mm.last().copied().unwrap_or(0.0)).fold(f64::INFINITY, f64::min);
    if shear_mm.is_nan() || shear_mm <= 0.05 {
        return Err(DiagnoseError::Input(format!("recordings too short: last shear displacement {shear_mm} mm")));
    }
    let mut rec = Recorded { holdout, fit_idx, features: Vec::new(), sd: Vec::new(), curves: Vec::new() };
    for c in &cases {
        let r = &c.recording;
        let k = r.u_mm.iter().position(|&u| u > shear_mm + 1e-9).unwrap_or(r.u_mm.len());
        let v: &[f64] = if r.v_mm.len() >= k { &r.v_mm[..k] } else { &[] };
        let curve =
            SimCurve { u_mm: r.u_mm[..k].to_vec(), tau_kpa: r.tau_kpa[..k].to_vec(), v_mm: v.to_vec(), failed: false };
        rec.features.push(features(&curve.u_mm, &curve.tau_kpa, v));
        rec.sd.push(feature_sd(&curve.u_mm, &curve.tau_kpa, v));
        rec.curves.push(curve);
    }
    let inst = rec
        .curves
        .iter()
        .map(|c| (Instrument::of(&c.u_mm, cfg.window_mm), quantum(&c.tau_kpa), quantum(&c.v_mm)))
        .collect();
    let eng = Engine {
        cfg,
        cases,
        width,
        split,
        shear_mm,
        ctl,
        count: AtomicUsize::new(0),
        failed: AtomicUsize::new(0),
        memo: Mutex::new(HashMap::new()),
        inst,
    };
    Ok((eng, rec))
}

/// The verdict of the candidates' stage.
struct Verdict {
    /// `missing_physics`.
    missing: String,
    /// The final model.
    params: Params,
    /// Its parameters.
    fitted: Vec<FittedParameter>,
}

/// The base calibration's parameters: μ, and kn, ks where the stiffness was fitted (scale `sc`,
/// its interval `iv`; NaN intervals where none).
fn calibrated(cfg: &DiagnoseConfig, mu: (f64, [f64; 2]), stiffness: Option<(f64, [f64; 2])>) -> Vec<FittedParameter> {
    let c = &cfg.scenario.model.material.contact;
    let mut out = vec![FittedParameter { name: "mu".into(), value: mu.0, interval: mu.1, unit: "-".into() }];
    if let Some((sc, iv)) = stiffness {
        for (name, k0) in [("kn", c.kn()), ("ks", c.ks())] {
            out.push(FittedParameter {
                name: name.into(),
                value: k0 * sc,
                interval: [k0 * iv[0], k0 * iv[1]],
                unit: "N/m".into(),
            });
        }
    }
    out
}

/// Stage 4: the best of `ranked` is accepted if it passes the held-out rule
/// ([`CandidateResult::passes_acceptance`]); its interval then carries the realisation error
/// (refits on `interval_seeds` other packing seeds).
fn judge(
    sc: &Scorer,
    rec: &Recorded,
    base: &Base,
    ranked: &mut [Fit],
    ctl: &Control,
) -> Result<Verdict, DiagnoseError> {
    let cfg = sc.eng.cfg;
    let mut v = Verdict {
        missing: "none".into(),
        params: base.params,
        fitted: calibrated(cfg, (base.params.mu, base.mu_interval), base.stiffness),
    };
    let Some(best) = ranked.first_mut().filter(|b| b.result.passes_acceptance()) else { return Ok(v) };
    if cfg.interval_seeds > 0 {
        ctl.report(2.9 / STEPS, "interval: refit on other packing seeds");
        add_realisation_error(sc, cfg, &rec.fit_idx, (&mut best.result, &best.params, best.cand, &best.mu_at))?;
    }
    let (r, p) = (&mut best.result, best.params);
    r.accepted = true;
    v.missing = r.name.clone();
    v.params = p;
    let nan2 = [f64::NAN, f64::NAN];
    v.fitted = calibrated(cfg, (p.mu, nan2), base.stiffness.map(|_| (p.stiffness_scale, nan2)));
    v.fitted.push(FittedParameter {
        name: r.parameter.clone(),
        value: r.value,
        interval: r.interval,
        unit: r.unit.clone(),
    });
    Ok(v)
}

/// The rate check: the base model rerun at half the shear speed ([`crate::rate::rate_verdict`]).
fn rate_check(
    sc: &Scorer,
    rec: &Recorded,
    scatter: &Scatter,
    pb: Params,
    base_curves: &[SimCurve],
) -> Result<RateCheck, DiagnoseError> {
    let (eng, cfg, ho) = (sc.eng, sc.eng.cfg, rec.holdout);
    let jobs: Vec<(usize, Params, u64)> =
        (0..eng.cases.len()).map(|c| (c, Params { speed_factor: 0.5, ..pb }, cfg.seed)).collect();
    let slow = eng.batch(&jobs)?;
    let fv = |c: usize, x: &SimCurve| eng.feat(c, x);
    let f_base: Vec<[f64; NF]> = base_curves.iter().enumerate().map(|(c, x)| fv(c, x).values).collect();
    let f_slow: Vec<[f64; NF]> = slow.iter().enumerate().map(|(c, x)| fv(c, x).values).collect();
    let floor: [f64; NF] = std::array::from_fn(|j| if FEATURE_UNITS[j] == "mm" { 0.01 } else { 0.3 } / 12f64.sqrt());
    let (sd_real, nu) =
        crate::rate::pooled_realisation_sd(&scatter.real_mean, &scatter.real_var, scatter.per_case, &floor);
    let zb_ho = z_vec(&fv(ho, &base_curves[ho]), &sc.rec[ho], &sc.sd[ho]);
    let zs_ho = z_vec(&fv(ho, &slow[ho]), &sc.rec[ho], &sc.sd[ho]);
    Ok(crate::rate::rate_verdict(&f_base, &f_slow, &sd_real, nu, &zb_ho, &zs_ho))
}

/// How far the base calibration moved each of the scenario's parameters.
fn shifts(cfg: &DiagnoseConfig, base_fitted: &[FittedParameter]) -> Vec<ParameterShift> {
    let c = &cfg.scenario.model.material.contact;
    base_fitted
        .iter()
        .map(|f| {
            let scenario = match f.name.as_str() {
                "kn" => c.kn(),
                "ks" => c.ks(),
                _ => c.mu(),
            };
            ParameterShift {
                name: f.name.clone(),
                scenario,
                calibrated: f.value,
                shift: f.value - scenario,
                relative: (f.value - scenario) / scenario,
                interval: f.interval,
                scenario_within: f.interval[0] <= scenario && scenario <= f.interval[1],
                unit: f.unit.clone(),
            }
        })
        .collect()
}

/// The residual rows of every region of every case for the z `zs`.
fn residual_rows(sc: &Scorer, rec: &Recorded, zs: &[[f64; NF]]) -> Vec<RegionResidual> {
    let mut out = Vec::new();
    for (c, case) in sc.eng.cases.iter().enumerate() {
        for j in 0..NF {
            let r = sc.rec[c].values[j];
            let z = zs[c][j];
            let diff = z * sc.sd[c][j];
            out.push(RegionResidual {
                curve: case.recording.name.clone(),
                normal_stress_kpa: case.recording.normal_stress_kpa,
                fitted: c != rec.holdout,
                region: FEATURE_NAMES[j].into(),
                unit: FEATURE_UNITS[j].into(),
                recording: r,
                simulation: r + diff,
                difference: diff,
                sd: sc.sd[c][j],
                z,
            });
        }
    }
    out
}

/// The regions where the base model (z `zb`) misses some curve by more than 2 sd, with the trend
/// of the miss over the normal stress.
fn mismatches(sc: &Scorer, zb: &[[f64; NF]]) -> Vec<Mismatch> {
    let cases = &sc.eng.cases;
    let mut mismatch = Vec::new();
    for j in 0..NF {
        let rows: Vec<(f64, f64, f64)> = (0..cases.len())
            .map(|c| (cases[c].recording.normal_stress_kpa, zb[c][j] * sc.sd[c][j], zb[c][j]))
            .filter(|r| r.2.is_finite())
            .collect();
        if rows.iter().any(|r| r.2.abs() > 2.0) {
            let (a, b) =
                (rows.first().map(|r| r.1.abs()).unwrap_or(0.0), rows.last().map(|r| r.1.abs()).unwrap_or(0.0));
            let trend = if b > 2.0 * a {
                "grows with normal stress"
            } else if a > 2.0 * b {
                "shrinks with normal stress"
            } else {
                "roughly constant"
            };
            mismatch.push(Mismatch {
                region: FEATURE_NAMES[j].into(),
                unit: FEATURE_UNITS[j].into(),
                by_normal_stress: rows,
                trend: trend.into(),
            });
        }
    }
    mismatch
}

/// Rig notes: an intercept shared by the base simulation of the same rig is the rig's; stopped
/// simulations; a peak position that stays wrong in the final model (z `zf`). Also returns the
/// peaks' Mohr-Coulomb intercepts of the recording and of the base simulation.
fn rig_notes(sc: &Scorer, base_curves: &[SimCurve], zf: &[[f64; NF]]) -> (Vec<String>, [f64; 2]) {
    let (eng, n) = (sc.eng, sc.eng.cases.len());
    let sig: Vec<f64> = eng.cases.iter().map(|c| c.recording.normal_stress_kpa).collect();
    let peaks_rec: Vec<f64> = sc.rec.iter().map(|r| r.values[1]).collect();
    let peaks_sim: Vec<f64> = base_curves.iter().enumerate().map(|(c, x)| eng.feat(c, x).values[1]).collect();
    let c_rec = rodbox_theory::linear_fit(&sig, &peaks_rec).map(|f| f.intercept).unwrap_or(f64::NAN);
    let c_sim = rodbox_theory::linear_fit(&sig, &peaks_sim).map(|f| f.intercept).unwrap_or(f64::NAN);
    let mut notes = Vec::new();
    let mean_peak = peaks_rec.iter().sum::<f64>() / n as f64;
    if c_rec > 0.05 * mean_peak && c_sim > 0.3 * c_rec {
        notes.push(format!(
            "the peaks' Mohr-Coulomb intercept of the recording, {c_rec:.1} kPa, appears in the base simulation of the \
             same rig too ({c_sim:.1} kPa, no particle cohesion): that share is the rig's (e.g. wedging of rods at the \
             split edges), not the particles'; only the excess {:.1} kPa could be cohesion",
            c_rec - c_sim
        ));
    }
    let n_failed = eng.failed.load(Ordering::Relaxed);
    if n_failed > 0 {
        notes.push(format!(
            "{n_failed} simulation(s) stopped (a rod left the box or the state went non-finite); each counts as an \
             infinitely bad fit of its parameters (a magnitude the rig cannot carry), not as an error"
        ));
    }
    let pu_bad = zf.iter().filter(|z| z[2].abs() > 3.0).count();
    if pu_bad * 2 >= n {
        notes.push(format!(
            "the peak displacement misses by more than 3 sd on {pu_bad} of {n} curves in the final model: where the peak \
             occurs is set by the rig (gap between the halves, shape of the split edges, platen freedom) more than by \
             contact physics; check the rig description against the recording's"
        ));
    }
    (notes, [c_rec, c_sim])
}

/// Stage 5: the final model's residuals beside the base model's, and the report.
fn report(
    sc: &Scorer,
    rec: &Recorded,
    base: &Base,
    bs: &BaseScore,
    base_curves: Vec<SimCurve>,
    ranked: Vec<Fit>,
    verdict: Verdict,
    rate: Option<RateCheck>,
) -> Result<Diagnosis, DiagnoseError> {
    let (eng, cfg, ho) = (sc.eng, sc.eng.cfg, rec.holdout);
    let cases = &eng.cases;
    let all: Vec<usize> = (0..cases.len()).collect();
    let (_, zf_all, final_curves) = if verdict.params == base.params {
        (0.0, bs.z_all.clone(), base_curves.clone())
    } else {
        sc.loss_cases(&all, verdict.params)?
    };
    let (rig_notes, intercept_kpa) = rig_notes(sc, &base_curves, &zf_all);
    // every candidate on the list is modelled; those left out of `cfg.candidates` are listed
    let not_modelled = Candidate::all()
        .into_iter()
        .filter(|c| !cfg.candidates.contains(c))
        .map(|c| NotModelled { name: c.name().into(), reason: "not in this run's candidate list: not tested".into() })
        .collect();
    let errors = Errors {
        fitted_before: bs.fitted_loss,
        fitted_after: rec.fit_idx.iter().map(|&c| loss_of(&zf_all[c])).sum(),
        heldout_before: loss_of(&bs.z_all[ho]),
        heldout_after: loss_of(&zf_all[ho]),
        n_fitted: bs.n_fitted,
        n_heldout: crate::evaluate::count_of(&bs.z_all[ho]),
    };
    let curves = (0..cases.len())
        .map(|c| CurveSet {
            name: cases[c].recording.name.clone(),
            normal_stress_kpa: cases[c].recording.normal_stress_kpa,
            recording: rec.curves[c].clone(),
            base: base_curves[c].clone(),
            improved: final_curves[c].clone(),
        })
        .collect();
    let base_fitted = calibrated(cfg, (base.params.mu, base.mu_interval), base.stiffness);
    let candidates: Vec<CandidateResult> = ranked.into_iter().map(|f| f.result).collect();
    Ok(Diagnosis {
        recordings: cases.iter().map(|c| c.recording.name.clone()).collect(),
        normal_stresses_kpa: cases.iter().map(|c| c.recording.normal_stress_kpa).collect(),
        heldout: vec![cases[ho].recording.name.clone()],
        base_mu: base_fitted[0].clone(),
        base_shift: shifts(cfg, &base_fitted),
        base_fitted,
        mismatch: mismatches(sc, &bs.z_all),
        residuals_before: residual_rows(sc, rec, &bs.z_all),
        residuals_after: residual_rows(sc, rec, &zf_all),
        also_consistent_with: also_consistent(&candidates),
        candidates,
        not_modelled,
        rate,
        intercept_kpa,
        rig_notes,
        missing_physics: verdict.missing,
        fitted: verdict.fitted,
        errors,
        simulations: eng.count.load(Ordering::Relaxed),
        failed_simulations: eng.failed.load(Ordering::Relaxed),
        wall_s: 0.0,
        curves,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluate::{feat, loss_of, z_vec};

    /// A simulation that stopped (lost rod) is an infinitely bad fit, not a perfect one: its loss is
    /// +∞ (aborting would lose the whole diagnosis; dropping the non-finite z would have scored
    /// it 0), and the μ parabola ignores it.
    #[test]
    fn a_failed_simulation_is_an_infinitely_bad_fit() {
        let rec = Features { values: [1.0; NF] };
        let sd = [0.5; NF];
        let failed = SimCurve { failed: true, ..SimCurve::default() };
        let z = z_vec(&feat(&failed), &rec, &sd);
        assert_eq!(loss_of(&z), f64::INFINITY);
        // a feature the curve does not have (NaN) is still left out
        let mut ok = Features { values: [1.5; NF] };
        ok.values[5] = f64::NAN;
        assert!((loss_of(&z_vec(&ok, &rec, &sd)) - (NF - 1) as f64).abs() < 1e-12);
        let f = |x: f64| 4.0 + 300.0 * (x - 0.41).powi(2);
        let (x, y) = parabola_min(&[(0.3, f(0.3)), (0.38, f(0.38)), (0.46, f(0.46)), (0.55, f64::INFINITY)]);
        assert!((x - 0.41).abs() < 1e-9 && (y - 4.0).abs() < 1e-9, "{x} {y}");
    }
}
