//! Candidate physics fitted to retaining-wall recordings: steps 3–6 of the diagnosis on the wall
//! test, after [`crate::wall_diagnose`] has located the mismatch.
//!
//! Why a module of its own: the direct shear diagnosis ([`crate::diagnose`]) fits candidates to
//! shear curves at several normal stresses and holds one stress out; a wall recording has no
//! normal stress to hold out, but two branches (active, passive) that load the backfill along
//! different stress paths, so the held-out test is a branch. The conventions are the direct shear
//! diagnosis's, so a verdict means the same in both:
//!
//! * **Held out**: the recordings of one branch (`WallDiagnoseConfig::holdout`, passive by
//!   default) are held out; the others are fitted. Recordings on one branch only cannot validate
//!   a fit, and the diagnosis then stays `not_diagnosed` and says why.
//! * **Base model**: μ is the scenario's by default (calibrated on direct shear, as the paper did
//!   before running its walls): on the active branch a higher μ and a wall friction both lower K,
//!   so a μ fitted to that branch absorbs a missing wall friction. `calibrate_mu` fits μ by golden
//!   section on the fitted branch instead, and the candidates are then fitted at μ factors around
//!   it.
//! * **Evaluation**: one packing realisation per recording (the first scatter seed, the same for
//!   every parameter point: common random numbers). `z = (sim − rec)/sd` per region, with
//!   `sd² = 2·sd_sim² + sd_rec² + (tol·|rec|)² + q²/12` (sd_sim the base realisations' scatter; 2
//!   because the evaluated realisation and the recording are one realisation each). Loss Σ z².
//! * **Candidates** ([`Candidate`]): each on its plausible grid, then golden section in ln
//!   magnitude between the best grid point's neighbours; interval from [`profile_interval`]
//!   (Δχ² scaled by the reduced chi-square, at least the grid's resolution). End friction is not in
//!   the wall rig's model; size dispersion only where the backfill has a dispersion parameter
//!   (random or deposited packings).
//! * **Acceptance**: [`CandidateResult::passes_acceptance`], the direct shear rule: the held-out
//!   loss improves by more than 2 SE and the BIC agrees; otherwise `none`.

use crate::diagnose::{
    also_consistent, apply_contact, golden, paired_gain, profile_interval, AlsoConsistent, Candidate, CandidateResult,
    DiagnoseError, Errors, FittedParameter, Indistinguishable, Params,
};
use crate::wall_diagnose::{branch_features, realisation_spec, simulate, WallCurve, WallDiagnoseConfig, WallHoldout};
use rayon::prelude::*;
use rodbox_scenarios::wall::{BackfillPacking, WallTestSpec};
use rodbox_scenarios::{Control, ScenarioError};
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// One recording as the fit sees it.
#[derive(Debug, Clone)]
pub(crate) struct Target {
    /// Index of its (branch, travel) key.
    pub key: usize,
    /// Active branch.
    pub active: bool,
    /// Recorded region values.
    pub features: [f64; 5],
    /// sd of one evaluation's residual per region (NaN: the region is not compared).
    pub sd: [f64; 5],
}

/// What the fit adds to a wall diagnosis.
#[derive(Debug, Clone)]
pub(crate) struct WallFit {
    pub heldout: Vec<usize>,
    pub base_mu: FittedParameter,
    pub candidates: Vec<CandidateResult>,
    pub also_consistent_with: Vec<AlsoConsistent>,
    pub missing_physics: String,
    pub fitted: Vec<FittedParameter>,
    pub errors: Errors,
    /// The final model's curve per key (one realisation).
    pub final_curves: Vec<WallCurve>,
    pub simulations: usize,
    pub notes: Vec<String>,
}

/// The scenario with the parameters `p` (contact law, wall friction, speeds, dispersion).
pub fn wall_spec_with(base: &WallTestSpec, p: &Params) -> Result<WallTestSpec, DiagnoseError> {
    let mut s = base.clone();
    if p.end_friction > 0.0 {
        return Err(DiagnoseError::Input(
            "end_friction: the wall rig has no model of the rods' ends on its side plates".into(),
        ));
    }
    apply_contact(&mut s.model.material.contact, p);
    s.wall_friction = p.wall_friction;
    s.active_speed_m_per_s *= p.speed_factor;
    s.passive_speed_m_per_s *= p.speed_factor;
    if p.dispersion > 0.0 {
        match &mut s.packing {
            BackfillPacking::Random { dispersion, .. } | BackfillPacking::Deposited { dispersion, .. } => {
                *dispersion = p.dispersion
            }
            _ => {
                return Err(DiagnoseError::Input(
                    "size_dispersion: only a random or deposited backfill has a dispersion parameter".into(),
                ))
            }
        }
    }
    Ok(s)
}

/// Whether the wall rig models candidate `c` on this scenario.
pub fn wall_supports(spec: &WallTestSpec, c: Candidate) -> Result<(), &'static str> {
    match c {
        Candidate::EndFriction => Err("the wall rig has no model of the rods' ends on its side plates"),
        Candidate::SizeDispersion
            if !matches!(spec.packing, BackfillPacking::Random { .. } | BackfillPacking::Deposited { .. }) =>
        {
            Err("only a random or deposited backfill has a dispersion parameter")
        }
        _ => Ok(()),
    }
}

type Key = (usize, [u64; 9]);

struct Evaluator<'a> {
    cfg: &'a WallDiagnoseConfig,
    keys: &'a [(bool, f64)],
    targets: &'a [Target],
    ctl: &'a Control,
    memo: Mutex<HashMap<Key, WallCurve>>,
    count: AtomicUsize,
}

impl Evaluator<'_> {
    /// The curve of key `k` at `p` (one realisation; an empty curve where the rig lost a rod or
    /// blew up: an infinitely bad fit, not a reason to stop).
    fn curve(&self, k: usize, p: &Params) -> Result<WallCurve, DiagnoseError> {
        let id = (k, p.bits());
        if let Some(c) = self.memo.lock().expect("memo").get(&id) {
            return Ok(c.clone());
        }
        let (active, umax) = self.keys[k];
        let spec = realisation_spec(&wall_spec_with(&self.cfg.scenario, p)?, active, umax, self.cfg.seed)?;
        let c = match simulate(&spec, umax, self.ctl) {
            Ok((c, _)) => c,
            Err(DiagnoseError::Scenario(ScenarioError::Sim(
                rodbox_sim::SimError::Lost { .. } | rodbox_sim::SimError::NonFinite { .. },
            ))) => WallCurve::default(),
            Err(e) => return Err(e),
        };
        self.count.fetch_add(1, Ordering::Relaxed);
        self.memo.lock().expect("memo").insert(id, c.clone());
        Ok(c)
    }

    /// z of every region of the recordings `set` at each of `points` (parallel over points and
    /// keys, collected in order).
    fn z(&self, set: &[usize], points: &[Params]) -> Result<Vec<Vec<f64>>, DiagnoseError> {
        let mut ks: Vec<usize> = set.iter().map(|&i| self.targets[i].key).collect();
        ks.sort_unstable();
        ks.dedup();
        let jobs: Vec<(usize, Params)> = points.iter().flat_map(|p| ks.iter().map(move |&k| (k, *p))).collect();
        let curves: Vec<WallCurve> = jobs.par_iter().map(|(k, p)| self.curve(*k, p)).collect::<Result<_, _>>()?;
        Ok((0..points.len())
            .map(|pi| {
                set.iter()
                    .flat_map(|&i| {
                        let t = &self.targets[i];
                        let c = &curves[pi * ks.len() + ks.iter().position(|&k| k == t.key).expect("key")];
                        let f = if c.u_mm.is_empty() {
                            [f64::INFINITY; 5]
                        } else {
                            branch_features(&c.u_mm, &c.k, t.active)
                        };
                        (0..5).filter(|&j| t.sd[j].is_finite()).map(move |j| (f[j] - t.features[j]) / t.sd[j])
                    })
                    .collect()
            })
            .collect())
    }
}

/// Σ z² over the defined residuals (NaN: a region the simulation does not have).
fn loss(z: &[f64]) -> f64 {
    z.iter().filter(|v| !v.is_nan()).map(|v| v * v).sum()
}

/// Fits the candidates of `cfg` to the recordings `targets` (see the module docs).
pub(crate) fn fit_wall(
    cfg: &WallDiagnoseConfig,
    keys: &[(bool, f64)],
    targets: &[Target],
    ctl: &Control,
) -> Result<WallFit, DiagnoseError> {
    let held_active = cfg.holdout == WallHoldout::Active;
    let heldout: Vec<usize> = (0..targets.len()).filter(|&i| targets[i].active == held_active).collect();
    let fitted: Vec<usize> = (0..targets.len()).filter(|&i| targets[i].active != held_active).collect();
    let ev = Evaluator { cfg, keys, targets, ctl, memo: Mutex::new(HashMap::new()), count: AtomicUsize::new(0) };
    let mut notes = Vec::new();
    let mu0 = cfg.scenario.model.material.contact.mu();
    let p0 = Params::base(mu0, cfg.scenario.wall_friction);
    let lf = |p: Params| -> Result<f64, DiagnoseError> { Ok(loss(&ev.z(&fitted, &[p])?[0])) };
    // 1. base model
    ctl.report(0.3, "wall fit: base model");
    let (pb, base_mu) = if cfg.calibrate_mu {
        let evals = golden(cfg.mu_range[0], cfg.mu_range[1], cfg.golden_iters, |mu| lf(Params { mu, ..p0 }))?;
        let (mu, _) = evals.iter().cloned().min_by(|a, b| a.1.total_cmp(&b.1)).expect("evaluations");
        let (_, _, iv) = profile_interval(evals.clone(), &[], 1.0, 1.0);
        (Params { mu, ..p0 }, FittedParameter { name: "mu".into(), value: mu, interval: iv, unit: "-".into() })
    } else {
        notes.push(format!(
            "μ = {mu0:.4} is the scenario's (calibrate it on direct shear first; calibrate_mu fits it to the fitted \
             branch, where it can absorb a missing wall friction)"
        ));
        (p0, FittedParameter { name: "mu".into(), value: mu0, interval: [f64::NAN, f64::NAN], unit: "-".into() })
    };
    let zb_fit = ev.z(&fitted, &[pb])?.remove(0);
    let zb_ho = ev.z(&heldout, &[pb])?.remove(0);
    let (lb_fit, lb_ho) = (loss(&zb_fit), loss(&zb_ho));
    let nfit = zb_fit.iter().filter(|v| v.is_finite()).count();
    let k_base = if cfg.calibrate_mu { 1.0 } else { 0.0 };
    let ln_n = (nfit.max(1) as f64).ln();
    let dof = (nfit as f64 - k_base - 1.0).max(1.0);
    let factors: Vec<f64> = if cfg.calibrate_mu { cfg.mu_factors.clone() } else { vec![1.0] };
    // 2. candidates
    let cands: Vec<Candidate> = cfg
        .candidates
        .iter()
        .copied()
        .filter(|&c| match wall_supports(&cfg.scenario, c) {
            Ok(()) => true,
            Err(why) => {
                notes.push(format!("{}: not fitted ({why})", c.name()));
                false
            }
        })
        .collect();
    // (result, parameters, z fitted + held out)
    let mut results: Vec<(CandidateResult, Params, Candidate, Vec<f64>)> = Vec::new();
    for (ci, &cand) in cands.iter().enumerate() {
        ctl.report(0.3 + 0.6 * ci as f64 / cands.len().max(1) as f64, &format!("wall fit: {}", cand.name()));
        let grid = cand.default_grid();
        let pts: Vec<Params> = grid
            .iter()
            .flat_map(|&m| {
                factors.iter().map(move |&f| Params { mu: (pb.mu * f).clamp(0.01, 2.0), ..pb }.with(cand, m))
            })
            .collect();
        let zs = ev.z(&fitted, &pts)?;
        // profile: the best evaluated μ at each magnitude
        let mut prof: Vec<(f64, f64)> = Vec::new();
        let mut mu_at: Vec<f64> = Vec::new();
        for (gi, &m) in grid.iter().enumerate() {
            let (k, l) = (0..factors.len())
                .map(|k| (k, loss(&zs[gi * factors.len() + k])))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .expect("factors");
            prof.push((m, l));
            mu_at.push(pts[gi * factors.len() + k].mu);
        }
        let gi = prof.iter().enumerate().min_by(|a, b| a.1 .1.total_cmp(&b.1 .1)).map(|(i, _)| i).unwrap_or(0);
        let (lo, hi) = (grid[gi.saturating_sub(1)], grid[(gi + 1).min(grid.len() - 1)]);
        let mu_g = mu_at[gi];
        if cfg.refine_iters > 0 && hi > lo {
            let more = golden(lo.ln(), hi.ln(), cfg.refine_iters.saturating_sub(2), |x| {
                lf(Params { mu: mu_g, ..pb }.with(cand, x.exp()))
            })?;
            prof.extend(more.into_iter().map(|(x, l)| (x.exp(), l)));
        }
        let (mbest, lfit, interval) = profile_interval(prof.clone(), &[], dof, cfg.interval_delta_chi2);
        let mu_best = grid.iter().position(|&g| g == mbest).map_or(mu_g, |i| mu_at[i]);
        let pc = Params { mu: mu_best, ..pb }.with(cand, mbest);
        let zc_fit = ev.z(&fitted, &[pc])?.remove(0);
        let zc_ho = ev.z(&heldout, &[pc])?.remove(0);
        let bic = [lb_fit + k_base * ln_n, lfit + (k_base + 1.0) * ln_n];
        results.push((
            CandidateResult::new(cand, &pc, interval, lfit, loss(&zc_ho), paired_gain(&zb_ho, &zc_ho), bic),
            pc,
            cand,
            zc_fit.into_iter().chain(zc_ho).collect(),
        ));
    }
    results.sort_by(|a, b| a.0.fitted_loss.total_cmp(&b.0.fitted_loss));
    // 3. indistinguishable from the best: total losses within 2 SE
    if let Some(((best, _, cb, zb), rest)) = results.split_first_mut() {
        for (r, _, c, z) in rest.iter() {
            let (diff, se) = paired_gain(z, zb);
            if diff < 2.0 * se {
                best.indistinguishable_from.push(Indistinguishable {
                    name: r.name.clone(),
                    loss_difference: diff,
                    se,
                    separating_test: cb.separating_test(*c).into(),
                });
            }
        }
    }
    // 4. verdict
    let mut missing = "none".to_string();
    let mut pfinal = pb;
    let mut fitted_params = vec![base_mu.clone()];
    if let Some((r, p, _, _)) = results.first_mut() {
        if r.passes_acceptance() {
            r.accepted = true;
            missing = r.name.clone();
            pfinal = *p;
            if cfg.calibrate_mu {
                fitted_params[0] = FittedParameter {
                    name: "mu".into(),
                    value: p.mu,
                    interval: [f64::NAN, f64::NAN],
                    unit: "-".into(),
                };
            }
            fitted_params.push(FittedParameter {
                name: r.parameter.clone(),
                value: r.value,
                interval: r.interval,
                unit: r.unit.clone(),
            });
        }
    }
    let candidates: Vec<CandidateResult> = results.iter().map(|r| r.0.clone()).collect();
    let also = also_consistent(&candidates);
    let zf_fit = ev.z(&fitted, &[pfinal])?.remove(0);
    let zf_ho = ev.z(&heldout, &[pfinal])?.remove(0);
    let final_curves = (0..keys.len()).map(|k| ev.curve(k, &pfinal)).collect::<Result<Vec<_>, _>>()?;
    ctl.report(0.95, "wall fit: done");
    Ok(WallFit {
        heldout,
        base_mu,
        candidates,
        also_consistent_with: also,
        missing_physics: missing,
        fitted: fitted_params,
        errors: Errors {
            fitted_before: lb_fit,
            fitted_after: loss(&zf_fit),
            heldout_before: lb_ho,
            heldout_after: loss(&zf_ho),
            n_fitted: nfit,
            n_heldout: zb_ho.iter().filter(|v| v.is_finite()).count(),
        },
        final_curves,
        simulations: ev.count.load(Ordering::Relaxed),
        notes,
    })
}
