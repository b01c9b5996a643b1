//! Candidate physics fitted to retaining-wall recordings: steps 3–6 of the diagnosis on the wall
//! test, after [`crate::wall_diagnose`] has located the mismatch.
//!
//! Why a module of its own: the direct shear diagnosis ([`crate::diagnose()`]) fits candidates to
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
//! * **Scatter at each fit**: every candidate's fitted point is run on every scatter seed, and
//!   where its realisations scatter more than the base model's, that variance replaces the base's
//!   in *its own* sd; it is then scored again on that sd, with the Gaussian deviance relative to
//!   the base's, `Σ z² + Σ ln(sd_c²/sd0²)`, so that a candidate which makes the rig more chaotic
//!   pays for the wider sd instead of being rewarded by it. The base model keeps its own sd. (A
//!   concealed cohesion made adhesive rods pull the wall, a regime that scatters far more than the
//!   base model: with the base's sd its fit had a loss of 999 on 4 regions and an interval over the
//!   whole grid. Scoring every candidate with the best one's sd instead hid a wall friction: a
//!   jamming passive crystal at μ_w 0.36 scatters its wall friction ratio ×46, and that sd made
//!   the base model's z of −36 on that region −0.8.)
//! * **Acceptance**: [`CandidateResult::passes_acceptance`], the direct shear rule: the held-out
//!   loss improves by more than 2 SE and the BIC agrees; otherwise `none`.

pub use crate::wall_model::{wall_spec_with, wall_supports};

use crate::accept::{
    also_consistent, bic, paired_gain, AlsoConsistent, CandidateResult, Errors, FittedParameter, Indistinguishable,
};
use crate::candidate::{Candidate, Params};
use crate::error::DiagnoseError;
use crate::features::mean_var;
use crate::optimise::{golden, profile_interval};
use crate::wall_model::{
    realisation_spec, recorded_features, simulate, Target, WallCurve, WallDiagnoseConfig, WallHoldout,
};
use crate::wall_recording::WALL_NF;
use rayon::prelude::*;
use rodbox_scenarios::{Control, ScenarioError};
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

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
    /// The sd of each recording's regions the verdict used (see [`fit_wall`]).
    pub sd: Vec<[f64; WALL_NF]>,
    pub simulations: usize,
    pub notes: Vec<String>,
}

/// (key, packing seed, [`Params::bits`]).
type Key = (usize, u64, Vec<u64>);

struct Evaluator<'a> {
    cfg: &'a WallDiagnoseConfig,
    keys: &'a [(bool, f64)],
    targets: &'a [Target],
    ctl: &'a Control,
    memo: Mutex<HashMap<Key, WallCurve>>,
    count: AtomicUsize,
}

impl Evaluator<'_> {
    /// The curve of key `k` at `p` on packing seed `seed` (an empty curve where the rig lost a rod
    /// or blew up: an infinitely bad fit, not a reason to stop).
    fn curve(&self, k: usize, p: &Params, seed: u64) -> Result<WallCurve, DiagnoseError> {
        let id = (k, seed, p.bits());
        if let Some(c) = self.memo.lock().expect("memo").get(&id) {
            return Ok(c.clone());
        }
        let (active, umax) = self.keys[k];
        let spec = realisation_spec(&wall_spec_with(&self.cfg.scenario, p)?, active, umax, seed)?;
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

    /// Region values of recording `i` at `p` on packing seed `seed`: its key's curve as its
    /// instrument would have recorded it (+∞ where the run failed).
    fn features(&self, i: usize, p: &Params, seed: u64) -> Result<[f64; WALL_NF], DiagnoseError> {
        let t = &self.targets[i];
        let c = self.curve(t.key, p, seed)?;
        Ok(recorded_features(&c, &t.inst, t.q, t.active))
    }

    /// z of every region of the recordings `set` at each of `points` against the sd `sd` (one
    /// per target), on the first scatter seed (parallel over points and keys, collected in order).
    fn z(&self, set: &[usize], points: &[Params], sd: &[[f64; WALL_NF]]) -> Result<Vec<Vec<f64>>, DiagnoseError> {
        let mut ks: Vec<usize> = set.iter().map(|&i| self.targets[i].key).collect();
        ks.sort_unstable();
        ks.dedup();
        // the curves in parallel (one per key and point; recordings of one key share it), then
        // each recording's features on its own instrument from the memo
        let jobs: Vec<(usize, Params)> = points.iter().flat_map(|p| ks.iter().map(move |&k| (k, *p))).collect();
        jobs.par_iter().map(|(k, p)| self.curve(*k, p, self.cfg.seed).map(|_| ())).collect::<Result<(), _>>()?;
        let feats: Vec<Vec<[f64; WALL_NF]>> = points
            .iter()
            .map(|p| set.iter().map(|&i| self.features(i, p, self.cfg.seed)).collect::<Result<_, _>>())
            .collect::<Result<_, _>>()?;
        Ok((0..points.len())
            .map(|pi| {
                set.iter()
                    .enumerate()
                    .flat_map(|(si, &i)| {
                        let t = &self.targets[i];
                        let f = feats[pi][si];
                        let s = sd[i];
                        (0..WALL_NF).filter(move |&j| s[j].is_finite()).map(move |j| (f[j] - t.features[j]) / s[j])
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

/// One candidate's fit.
type Scored = (CandidateResult, Params, Candidate, Vec<f64>);

/// The fit's shared state: the evaluator, the fitted and held-out recordings, the base model.
struct WallFitter<'a> {
    cfg: &'a WallDiagnoseConfig,
    ev: Evaluator<'a>,
    fitted: Vec<usize>,
    heldout: Vec<usize>,
    /// The base model.
    pb: Params,
    /// Parameters of the base model fitted to the data (1 with `calibrate_mu`, else 0).
    k_base: f64,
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
    let sd0: Vec<[f64; WALL_NF]> = targets.iter().map(|t| t.sd).collect();
    let mut notes: Vec<String> = Vec::new();
    ctl.report(0.3, "wall fit: base model");
    let mut f = WallFitter { cfg, ev, fitted, heldout, pb: Params::base(0.0, 0.0), k_base: 0.0 };
    let base_mu = f.base_model(&sd0, &mut notes)?;
    let evaluated = f.candidates(&sd0, &mut notes)?;
    let (mut results, zb) = f.score(&evaluated, &sd0)?;
    ctl.report(0.9, "wall fit: scatter at each fit");
    let mut with_sd = Vec::with_capacity(results.len());
    for mut r in results.drain(..) {
        let (sd_c, note) = f.scatter_at_fit(&r.0, &r.1, &sd0)?;
        notes.extend(note);
        let pts = evaluated.iter().find(|e| e.0 == r.2).map_or(&[][..], |e| &e.1[..]);
        f.rescore(&mut r, pts, &sd_c, &sd0, &zb)?;
        with_sd.push((r, sd_c));
    }
    with_sd.sort_by(|a, b| a.0 .0.fitted_loss.total_cmp(&b.0 .0.fitted_loss));
    let (mut results, own_sd): (Vec<Scored>, Vec<_>) = with_sd.into_iter().unzip();
    let [zb_fit, zb_ho] = zb;
    mark_indistinguishable(&mut results);
    let (missing, pfinal, fitted_params) = f.verdict(&mut results, &base_mu);
    // the verdict's sd: the accepted candidate's own, else the base model's
    let accepted = results.first().is_some_and(|r| r.0.accepted);
    let sd = if accepted { own_sd[0].clone() } else { sd0.clone() };
    let candidates: Vec<CandidateResult> = results.iter().map(|r| r.0.clone()).collect();
    let also = also_consistent(&candidates);
    let zf_fit = f.ev.z(&f.fitted, &[pfinal], &sd)?.remove(0);
    let zf_ho = f.ev.z(&f.heldout, &[pfinal], &sd)?.remove(0);
    let final_curves = (0..keys.len()).map(|k| f.ev.curve(k, &pfinal, cfg.seed)).collect::<Result<Vec<_>, _>>()?;
    ctl.report(0.95, "wall fit: done");
    Ok(WallFit {
        heldout: f.heldout,
        base_mu,
        candidates,
        also_consistent_with: also,
        missing_physics: missing,
        fitted: fitted_params,
        errors: Errors {
            fitted_before: loss(&zb_fit),
            fitted_after: loss(&zf_fit),
            heldout_before: loss(&zb_ho),
            heldout_after: loss(&zf_ho),
            n_fitted: zb_fit.iter().filter(|v| v.is_finite()).count(),
            n_heldout: zb_ho.iter().filter(|v| v.is_finite()).count(),
        },
        final_curves,
        sd,
        simulations: f.ev.count.load(Ordering::Relaxed),
        notes,
    })
}

/// Indistinguishable from the best: total losses within 2 SE.
fn mark_indistinguishable(results: &mut [Scored]) {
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
}

impl WallFitter<'_> {
    /// Loss of the fitted recordings at `p` against the sd `sd`.
    fn fitted_loss(&self, p: Params, sd: &[[f64; WALL_NF]]) -> Result<f64, DiagnoseError> {
        Ok(loss(&self.ev.z(&self.fitted, &[p], sd)?[0]))
    }

    /// Stage 1, the base model: the scenario's μ, or μ by golden section on the fitted branch
    /// with `calibrate_mu`. Sets `pb` and `k_base`; returns μ as a fitted parameter.
    fn base_model(
        &mut self,
        sd0: &[[f64; WALL_NF]],
        notes: &mut Vec<String>,
    ) -> Result<FittedParameter, DiagnoseError> {
        let cfg = self.cfg;
        let mu0 = cfg.scenario.model.material.contact.mu();
        let p0 = Params::base(mu0, cfg.scenario.wall_friction);
        self.k_base = if cfg.calibrate_mu { 1.0 } else { 0.0 };
        if cfg.calibrate_mu {
            let evals = golden(cfg.mu_range[0], cfg.mu_range[1], cfg.golden_iters, |mu| {
                self.fitted_loss(Params { mu, ..p0 }, sd0)
            })?;
            let (mu, _) = evals.iter().cloned().min_by(|a, b| a.1.total_cmp(&b.1)).expect("evaluations");
            let (_, _, iv) = profile_interval(evals.clone(), &[], 1.0, 1.0);
            self.pb = Params { mu, ..p0 };
            Ok(FittedParameter { name: "mu".into(), value: mu, interval: iv, unit: "-".into() })
        } else {
            notes.push(format!(
                "μ = {mu0:.4} is the scenario's (calibrate it on direct shear first; calibrate_mu fits it to the fitted \
                 branch, where it can absorb a missing wall friction)"
            ));
            self.pb = p0;
            Ok(FittedParameter { name: "mu".into(), value: mu0, interval: [f64::NAN, f64::NAN], unit: "-".into() })
        }
    }

    /// Stage 2, the candidates the rig supports: the grid × μ factors, then golden section on the
    /// magnitude (with the base's sd). Returns every candidate's evaluated points.
    fn candidates(
        &self,
        sd0: &[[f64; WALL_NF]],
        notes: &mut Vec<String>,
    ) -> Result<Vec<(Candidate, Vec<Params>)>, DiagnoseError> {
        let (cfg, pb) = (self.cfg, self.pb);
        let factors: Vec<f64> = if cfg.calibrate_mu { cfg.mu_factors.clone() } else { vec![1.0] };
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
        let mut evaluated: Vec<(Candidate, Vec<Params>)> = Vec::new();
        for (ci, &cand) in cands.iter().enumerate() {
            self.ev
                .ctl
                .report(0.3 + 0.55 * ci as f64 / cands.len().max(1) as f64, &format!("wall fit: {}", cand.name()));
            let grid = cand.default_grid();
            let mut pts: Vec<Params> = grid
                .iter()
                .flat_map(|&m| {
                    factors.iter().map(move |&f| Params { mu: (pb.mu * f).clamp(0.01, 2.0), ..pb }.with(cand, m))
                })
                .collect();
            let ls: Vec<f64> = self.ev.z(&self.fitted, &pts, sd0)?.iter().map(|z| loss(z)).collect();
            let bi = (0..pts.len()).min_by(|&a, &b| ls[a].total_cmp(&ls[b])).unwrap_or(0);
            let gi = bi / factors.len();
            let (lo, hi) = (grid[gi.saturating_sub(1)], grid[(gi + 1).min(grid.len() - 1)]);
            let mu_g = pts[bi].mu;
            if cfg.refine_iters > 0 && hi > lo {
                let more = golden(lo.ln(), hi.ln(), cfg.refine_iters.saturating_sub(2), |x| {
                    self.fitted_loss(Params { mu: mu_g, ..pb }.with(cand, x.exp()), sd0)
                })?;
                pts.extend(more.into_iter().map(|(x, _)| Params { mu: mu_g, ..pb }.with(cand, x.exp())));
            }
            evaluated.push((cand, pts));
        }
        Ok(evaluated)
    }

    /// Stage 3: scores every candidate from its evaluated points against the sd `sd` (no new runs:
    /// memoised), ranked by fitted loss; with the base model's z on the fitted and held-out sets.
    fn score(
        &self,
        evaluated: &[(Candidate, Vec<Params>)],
        sd: &[[f64; WALL_NF]],
    ) -> Result<(Vec<Scored>, [Vec<f64>; 2]), DiagnoseError> {
        let (pb, k_base) = (self.pb, self.k_base);
        let zb_fit = self.ev.z(&self.fitted, &[pb], sd)?.remove(0);
        let zb_ho = self.ev.z(&self.heldout, &[pb], sd)?.remove(0);
        let lb_fit = loss(&zb_fit);
        let nfit = zb_fit.iter().filter(|v| v.is_finite()).count();
        let mut out = Vec::new();
        for (cand, pts) in evaluated {
            let (pc, lfit, interval) = self.profile(*cand, pts, sd, nfit)?;
            let zc_fit = self.ev.z(&self.fitted, &[pc], sd)?.remove(0);
            let zc_ho = self.ev.z(&self.heldout, &[pc], sd)?.remove(0);
            let bic = bic(lb_fit, lfit, k_base, nfit);
            out.push((
                CandidateResult::new(*cand, &pc, interval, lfit, loss(&zc_ho), paired_gain(&zb_ho, &zc_ho), bic),
                pc,
                *cand,
                zc_fit.into_iter().chain(zc_ho).collect(),
            ));
        }
        out.sort_by(|a, b| a.0.fitted_loss.total_cmp(&b.0.fitted_loss));
        Ok((out, [zb_fit, zb_ho]))
    }

    /// The profile of candidate `cand` over its evaluated points `pts` on the sd `sd` (`nfit`
    /// fitted residuals): the best point at each magnitude; returns the best point, its fitted
    /// loss and the magnitude's interval ([`profile_interval`]).
    fn profile(
        &self,
        cand: Candidate,
        pts: &[Params],
        sd: &[[f64; WALL_NF]],
        nfit: usize,
    ) -> Result<(Params, f64, [f64; 2]), DiagnoseError> {
        let dof = (nfit as f64 - self.k_base - 1.0).max(1.0);
        let ls: Vec<f64> = self.ev.z(&self.fitted, pts, sd)?.iter().map(|z| loss(z)).collect();
        let mut best: Vec<(f64, f64, Params)> = Vec::new();
        for (p, &l) in pts.iter().zip(&ls) {
            let m = cand.magnitude(p);
            match best.iter_mut().find(|b| b.0 == m) {
                Some(b) if l < b.1 => *b = (m, l, *p),
                Some(_) => {}
                None => best.push((m, l, *p)),
            }
        }
        let prof: Vec<(f64, f64)> = best.iter().map(|b| (b.0, b.1)).collect();
        let (mbest, lfit, interval) = profile_interval(prof, &[], dof, self.cfg.interval_delta_chi2);
        Ok((best.iter().find(|b| b.0 == mbest).map_or(self.pb, |b| b.2), lfit, interval))
    }

    /// Stage 4, the scatter at a candidate's fitted point `pc`: run on every scatter seed; where
    /// its realisations scatter more than the base model's, that variance replaces the base's in
    /// a copy of `sd0`. Returns that sd and, where it changed, the note saying so.
    fn scatter_at_fit(
        &self,
        c: &CandidateResult,
        pc: &Params,
        sd0: &[[f64; WALL_NF]],
    ) -> Result<(Vec<[f64; WALL_NF]>, Option<String>), DiagnoseError> {
        let (cfg, ev) = (self.cfg, &self.ev);
        let mut sd = sd0.to_vec();
        let ns = cfg.scatter_seeds.max(2) as u64;
        let jobs: Vec<(usize, u64)> = (0..ev.keys.len()).flat_map(|k| (0..ns).map(move |s| (k, s))).collect();
        jobs.par_iter().map(|&(k, s)| ev.curve(k, pc, cfg.seed + s).map(|_| ())).collect::<Result<(), _>>()?;
        let feats: Vec<[f64; WALL_NF]> = (0..ev.targets.len())
            .flat_map(|i| (0..ns).map(move |s| (i, s)))
            .map(|(i, s)| ev.features(i, pc, cfg.seed + s))
            .collect::<Result<_, _>>()?;
        let mut raised = Vec::new();
        for (i, t) in ev.targets.iter().enumerate() {
            for j in (0..WALL_NF).filter(|&j| sd0[i][j].is_finite()) {
                let v: Vec<f64> =
                    (0..ns as usize).map(|s| feats[i * ns as usize + s][j]).filter(|x| x.is_finite()).collect();
                let (_, var) = mean_var(&v);
                let vb = if t.var_sim[j].is_finite() { t.var_sim[j] } else { 0.0 };
                if var.is_nan() || var <= vb {
                    continue;
                }
                sd[i][j] = (sd0[i][j].powi(2) + 2.0 * (var - vb)).sqrt();
                if sd[i][j] > 1.5 * sd0[i][j] {
                    raised.push(format!(
                        "{} {} ×{:.1}",
                        if t.active { "active" } else { "passive" },
                        crate::wall_recording::WALL_FEATURE_NAMES[j],
                        sd[i][j] / sd0[i][j]
                    ));
                }
            }
        }
        let note = (sd != sd0).then(|| {
            format!(
                "{} {:.4} scatters more between packing realisations than the base model; it is scored with its own \
                 variance where larger, and pays ln(sd²/sd_base²) per region for it{}",
                c.name,
                c.value,
                if raised.is_empty() { String::new() } else { format!(" (sd raised: {})", raised.join(", ")) }
            )
        });
        Ok((sd, note))
    }

    /// A candidate scored again on its own sd `sd_c` (its realisations' scatter at its fit), the
    /// base model on `sd0` (its z `zb`, fitted and held out): each loss is the Gaussian deviance
    /// relative to the base's sd, Σ z² + Σ ln(sd_c²/sd0²), so a candidate is not rewarded for
    /// making the rig more chaotic. The interval is the profile's over its evaluated points `pts`
    /// on `sd_c` (the fitted point stays the one whose scatter `sd_c` is).
    fn rescore(
        &self,
        r: &mut Scored,
        pts: &[Params],
        sd_c: &[[f64; WALL_NF]],
        sd0: &[[f64; WALL_NF]],
        zb: &[Vec<f64>; 2],
    ) -> Result<(), DiagnoseError> {
        let penalty = |set: &[usize]| -> f64 {
            set.iter()
                .flat_map(|&i| (0..WALL_NF).filter(move |&j| sd0[i][j].is_finite()).map(move |j| (i, j)))
                .map(|(i, j)| (sd_c[i][j] / sd0[i][j]).powi(2).ln())
                .sum()
        };
        let zc_fit = self.ev.z(&self.fitted, &[r.1], sd_c)?.remove(0);
        let zc_ho = self.ev.z(&self.heldout, &[r.1], sd_c)?.remove(0);
        let (lfit, pen_ho) = (loss(&zc_fit) + penalty(&self.fitted), penalty(&self.heldout));
        let (md, se) = paired_gain(&zb[1], &zc_ho);
        let nfit = zb[0].iter().filter(|v| v.is_finite()).count();
        let bic = bic(loss(&zb[0]), lfit, self.k_base, nfit);
        let (_, _, interval) = self.profile(r.2, pts, sd_c, nfit)?;
        r.0 = CandidateResult::new(r.2, &r.1, interval, lfit, loss(&zc_ho) + pen_ho, (md - pen_ho, se), bic);
        r.3 = zc_fit.into_iter().chain(zc_ho).collect();
        Ok(())
    }

    /// Stage 5, the verdict: the best candidate if it passes the acceptance rule. Returns
    /// `missing_physics`, the final model and its parameters.
    fn verdict(&self, results: &mut [Scored], base_mu: &FittedParameter) -> (String, Params, Vec<FittedParameter>) {
        let mut fitted_params = vec![base_mu.clone()];
        let Some((r, p, _, _)) = results.first_mut().filter(|r| r.0.passes_acceptance()) else {
            return ("none".into(), self.pb, fitted_params);
        };
        r.accepted = true;
        if self.cfg.calibrate_mu {
            fitted_params[0] =
                FittedParameter { name: "mu".into(), value: p.mu, interval: [f64::NAN, f64::NAN], unit: "-".into() };
        }
        fitted_params.push(FittedParameter {
            name: r.parameter.clone(),
            value: r.value,
            interval: r.interval,
            unit: r.unit.clone(),
        });
        (r.name.clone(), *p, fitted_params)
    }
}
