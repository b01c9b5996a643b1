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
//! * **Evaluation**: the mean of `fit_realisations` packing realisations per recording (the first
//!   scatter seeds, the same for every parameter point: common random numbers). `z = (sim −
//!   rec)/sd` per region, with `sd² = (1 + 1/n)·sd_sim² + sd_rec² + (tol·|rec|)² + q²/12` (the
//!   mean of n realisations against the recording, itself one realisation).
//! * **Each point's own scatter**: `sd_sim` is the base model's realisation scatter where the
//!   point's own n realisations scatter less, and theirs where they scatter more. The loss is the
//!   Gaussian deviance relative to the base's sd, `Σ z² + Σ ln(sd²/sd0²)`: a point that makes the
//!   rig more chaotic pays for its wider sd instead of being rewarded by it. The base model keeps
//!   its own sd. The fit, the refinement, the profile interval, the held-out loss and the BIC all
//!   use that deviance. Why: a lattice backfill's wall friction ratio is chaotic in μ_w. On
//!   LAMMPS's case 2 (μ_w 0.140, active ratio 0.112), the mean of 3 rodbox realisations gives
//!   0.109 ± 0.003 at 0.14 but 0.138 ± 0.020, 0.077 ± 0.035 and 0.109 ± 0.018 at 0.19, 0.24 and
//!   0.30. A fit on one realisation found 0.238; a fit on the mean of 3 against the base's sd
//!   found 0.30, where the ratio matched by chance. (A concealed cohesion makes adhesive rods pull
//!   the wall, a regime that scatters far more than the base model: with the base's sd its fit had
//!   a loss of 999 on 4 regions. Scoring every candidate with the best one's sd instead hid a
//!   wall friction: a jamming passive crystal at μ_w 0.36 scatters its wall friction ratio ×46,
//!   and that sd made the base model's z of −36 on that region −0.8.)
//! * **Candidates** ([`Candidate`]): each on its plausible grid, then golden section in ln
//!   magnitude between the best grid point's neighbours; interval from [`profile_interval`]
//!   (Δχ² scaled by the reduced chi-square, at least the grid's resolution). End friction is not in
//!   the wall rig's model; size dispersion only where the backfill has a dispersion parameter
//!   (random or deposited packings).
//! * **Realisation error**: an accepted magnitude is refitted on `interval_seeds` other sets of
//!   realisations, and their spread widens its profile interval, as in the direct shear
//!   diagnosis ([`realisation_interval`]).
//! * **Acceptance**: [`CandidateResult::passes_acceptance`], the direct shear rule: the held-out
//!   loss improves by more than 2 SE and the BIC agrees; otherwise `none`.

pub use crate::wall_model::{wall_spec_with, wall_supports};

use crate::accept::{
    also_consistent, bic, paired_gain, refit_magnitudes, AlsoConsistent, CandidateResult, Errors, FittedParameter,
    Indistinguishable,
};
use crate::candidate::{Candidate, Params};
use crate::error::DiagnoseError;
use crate::features::mean_var;
use crate::optimise::{golden, parabola_min, profile_interval, realisation_interval};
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
    /// The final model's curve per key (the first realisation).
    pub final_curves: Vec<WallCurve>,
    /// The final model's region values per recording (the evaluation's mean, see [`fit_wall`]).
    pub final_features: Vec<[f64; WALL_NF]>,
    /// The sd of each recording's regions the verdict used (see [`fit_wall`]).
    pub sd: Vec<[f64; WALL_NF]>,
    pub simulations: usize,
    pub notes: Vec<String>,
}

/// (key, packing seed, [`Params::bits`]).
type Key = (usize, u64, Vec<u64>);

/// The base model's realisations the locating step ran: `curves` key-major, one per seed of
/// `seeds`. The fit reuses them instead of running them again.
pub(crate) struct BaseRuns<'a> {
    pub seeds: &'a [u64],
    pub curves: &'a [WallCurve],
}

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

    /// Puts the base model's realisations `base` in the memo, where the scenario is the base
    /// model's spec as the fit builds it (the scenario's μ and wall friction).
    fn remember(&self, base: &BaseRuns) -> Result<(), DiagnoseError> {
        let sc = &self.cfg.scenario;
        let p0 = Params::base(sc.model.material.contact.mu(), sc.wall_friction);
        if wall_spec_with(sc, &p0)? != *sc || base.curves.len() != self.keys.len() * base.seeds.len() {
            return Ok(());
        }
        let mut memo = self.memo.lock().expect("memo");
        for (j, c) in base.curves.iter().enumerate() {
            memo.insert((j / base.seeds.len(), base.seeds[j % base.seeds.len()], p0.bits()), c.clone());
        }
        Ok(())
    }

    /// Region values of recording `i` at `p` on packing seed `seed`: its key's curve as its
    /// instrument would have recorded it (+∞ where the run failed).
    fn features(&self, i: usize, p: &Params, seed: u64) -> Result<[f64; WALL_NF], DiagnoseError> {
        let t = &self.targets[i];
        let c = self.curve(t.key, p, seed)?;
        Ok(recorded_features(&c, &t.inst, t.q, t.active))
    }

    /// The packing seeds of one evaluation: the first [`WallDiagnoseConfig::fit_realisations`]
    /// scatter seeds for replica 0; for replica k > 0 (a realisation refit), as many from
    /// `seed + 1000·k`.
    fn eval_seeds(&self, rep: u64) -> std::ops::Range<u64> {
        let n = self.cfg.fit_realisations.clamp(1, self.cfg.scatter_seeds.max(2)) as u64;
        let first = self.cfg.seed + 1000 * rep;
        first..first + n
    }

    /// Recording `i` at `p` over the evaluation's realisations ([`Self::eval_seeds`]): the mean
    /// of each region's values defined there (NaN where none is; +∞ where a run failed), and the
    /// region's own sd, the base's `sd0` widened where these realisations scatter more than the
    /// base model's: `sd² = sd0² + (1 + 1/n)·(var − var_base)` (NaN where the region is not
    /// compared; `sd0` with one realisation).
    fn at(&self, i: usize, p: &Params, rep: u64) -> Result<([f64; WALL_NF], [f64; WALL_NF]), DiagnoseError> {
        let t = &self.targets[i];
        let fs: Vec<[f64; WALL_NF]> = self.eval_seeds(rep).map(|s| self.features(i, p, s)).collect::<Result<_, _>>()?;
        let n = fs.len() as f64;
        let mut mean = [f64::NAN; WALL_NF];
        let mut sd = t.sd;
        for j in 0..WALL_NF {
            let v: Vec<f64> = fs.iter().map(|f| f[j]).filter(|x| !x.is_nan()).collect();
            if !v.is_empty() {
                mean[j] = v.iter().sum::<f64>() / v.len() as f64;
            }
            let finite: Vec<f64> = v.into_iter().filter(|x| x.is_finite()).collect();
            let (_, var) = mean_var(&finite);
            let vb = if t.var_sim[j].is_finite() { t.var_sim[j] } else { 0.0 };
            if sd[j].is_finite() && var > vb {
                sd[j] = (sd[j].powi(2) + (1.0 + 1.0 / n) * (var - vb)).sqrt();
            }
        }
        Ok((mean, sd))
    }

    /// Runs (in parallel, memoised) every curve the recordings `set` need at `points` in replica
    /// `rep`: one per key, point and realisation (recordings of one key share it).
    fn run(&self, set: &[usize], points: &[Params], rep: u64) -> Result<(), DiagnoseError> {
        let mut ks: Vec<usize> = set.iter().map(|&i| self.targets[i].key).collect();
        ks.sort_unstable();
        ks.dedup();
        let jobs: Vec<(usize, Params, u64)> = points
            .iter()
            .flat_map(|p| ks.iter().flat_map(move |&k| self.eval_seeds(rep).map(move |s| (k, *p, s))))
            .collect();
        jobs.par_iter().map(|(k, p, s)| self.curve(*k, p, *s).map(|_| ())).collect()
    }

    /// Each of `points` on the recordings `set`: the z of every compared region (on the mean of
    /// the evaluation's realisations) and the deviance term Σ ln(sd²/sd0²), on each point's own sd
    /// ([`Self::at`]) with `own`, else on the base's `sd0` (term 0).
    fn dev(&self, set: &[usize], points: &[Params], own: bool) -> Result<Vec<Dev>, DiagnoseError> {
        self.dev_on(set, points, own, 0)
    }

    /// [`Self::dev`] on replica `rep`'s realisations ([`Self::eval_seeds`]).
    fn dev_on(&self, set: &[usize], points: &[Params], own: bool, rep: u64) -> Result<Vec<Dev>, DiagnoseError> {
        self.run(set, points, rep)?;
        points
            .iter()
            .map(|p| {
                let (mut z, mut pen) = (Vec::new(), 0.0);
                for &i in set {
                    let (t, (f, sd_p)) = (&self.targets[i], self.at(i, p, rep)?);
                    for j in (0..WALL_NF).filter(|&j| t.sd[j].is_finite()) {
                        let s = if own { sd_p[j] } else { t.sd[j] };
                        z.push((f[j] - t.features[j]) / s);
                        pen += (s / t.sd[j]).powi(2).ln();
                    }
                }
                Ok(Dev { z, pen })
            })
            .collect()
    }

    /// The own sd of every recording at `p` ([`Self::at`]).
    fn own_sd(&self, p: &Params) -> Result<Vec<[f64; WALL_NF]>, DiagnoseError> {
        self.run(&(0..self.targets.len()).collect::<Vec<_>>(), &[*p], 0)?;
        (0..self.targets.len()).map(|i| self.at(i, p, 0).map(|a| a.1)).collect()
    }
}

/// One point on a set of recordings: z per compared region and the deviance term
/// Σ ln(sd²/sd0²) of its sd against the base's.
struct Dev {
    z: Vec<f64>,
    pen: f64,
}

impl Dev {
    /// The Gaussian deviance relative to the base's sd: Σ z² + Σ ln(sd²/sd0²).
    fn loss(&self) -> f64 {
        loss(&self.z) + self.pen
    }
}

/// Σ z² over the defined residuals (NaN: a region the simulation does not have).
fn loss(z: &[f64]) -> f64 {
    z.iter().filter(|v| !v.is_nan()).map(|v| v * v).sum()
}

/// One candidate's fit.
type Scored = (CandidateResult, Params, Candidate, Vec<f64>);

/// Every candidate's fit beside its own sd, and the base model's z (fitted, held out).
type ScoredAll = (Vec<(Scored, Vec<[f64; WALL_NF]>)>, [Vec<f64>; 2]);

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
    base: BaseRuns,
    ctl: &Control,
) -> Result<WallFit, DiagnoseError> {
    let held_active = cfg.holdout == WallHoldout::Active;
    let heldout: Vec<usize> = (0..targets.len()).filter(|&i| targets[i].active == held_active).collect();
    let fitted: Vec<usize> = (0..targets.len()).filter(|&i| targets[i].active != held_active).collect();
    let ev = Evaluator { cfg, keys, targets, ctl, memo: Mutex::new(HashMap::new()), count: AtomicUsize::new(0) };
    ev.remember(&base)?;
    let sd0: Vec<[f64; WALL_NF]> = targets.iter().map(|t| t.sd).collect();
    let mut notes: Vec<String> = Vec::new();
    ctl.report(0.3, "wall fit: base model");
    let mut f = WallFitter { cfg, ev, fitted, heldout, pb: Params::base(0.0, 0.0), k_base: 0.0 };
    let base_mu = f.base_model(&mut notes)?;
    let evaluated = f.candidates(&mut notes)?;
    ctl.report(0.85, "wall fit: scoring");
    let (scored, zb) = f.score(&evaluated, &sd0, &mut notes)?;
    let (mut results, own_sd): (Vec<Scored>, Vec<_>) = scored.into_iter().unzip();
    let [zb_fit, zb_ho] = zb;
    mark_indistinguishable(&mut results);
    let (missing, pfinal, fitted_params) = f.verdict(&mut results, &base_mu)?;
    // the verdict's sd: the accepted candidate's own, else the base model's
    let accepted = results.first().is_some_and(|r| r.0.accepted);
    let sd = if accepted { own_sd[0].clone() } else { sd0.clone() };
    let candidates: Vec<CandidateResult> = results.iter().map(|r| r.0.clone()).collect();
    let also = also_consistent(&candidates);
    let zf_fit = f.ev.dev(&f.fitted, &[pfinal], accepted)?.remove(0).z;
    let zf_ho = f.ev.dev(&f.heldout, &[pfinal], accepted)?.remove(0).z;
    let final_curves = (0..keys.len()).map(|k| f.ev.curve(k, &pfinal, cfg.seed)).collect::<Result<Vec<_>, _>>()?;
    let final_features =
        (0..targets.len()).map(|i| f.ev.at(i, &pfinal, 0).map(|a| a.0)).collect::<Result<Vec<_>, _>>()?;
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
        final_features,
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

/// Where candidate `r`'s own sd `sd_c` at its fit exceeds the base's `sd0`: a note naming the
/// regions whose sd rose by more than half (None where it did not change).
fn scatter_note(
    r: &CandidateResult,
    targets: &[Target],
    sd_c: &[[f64; WALL_NF]],
    sd0: &[[f64; WALL_NF]],
) -> Option<String> {
    let same = |a: f64, b: f64| a == b || (a.is_nan() && b.is_nan());
    if sd_c.iter().flatten().zip(sd0.iter().flatten()).all(|(&a, &b)| same(a, b)) {
        return None;
    }
    let mut raised = Vec::new();
    for (i, t) in targets.iter().enumerate() {
        for j in (0..WALL_NF).filter(|&j| sd_c[i][j] > 1.5 * sd0[i][j]) {
            raised.push(format!(
                "{} {} ×{:.1}",
                if t.active { "active" } else { "passive" },
                crate::wall_recording::WALL_FEATURE_NAMES[j],
                sd_c[i][j] / sd0[i][j]
            ));
        }
    }
    Some(format!(
        "{} {:.4} scatters more between packing realisations than the base model; it is scored with its own variance \
         where larger, and pays ln(sd²/sd_base²) per region for it{}",
        r.name,
        r.value,
        if raised.is_empty() { String::new() } else { format!(" (sd raised: {})", raised.join(", ")) }
    ))
}

impl WallFitter<'_> {
    /// Deviance of the fitted recordings at `p` on its own sd ([`Evaluator::dev`]).
    fn fitted_loss(&self, p: Params) -> Result<f64, DiagnoseError> {
        Ok(self.ev.dev(&self.fitted, &[p], true)?[0].loss())
    }

    /// Stage 1, the base model: the scenario's μ, or μ by golden section on the fitted branch
    /// with `calibrate_mu`. Sets `pb` and `k_base`; returns μ as a fitted parameter.
    fn base_model(&mut self, notes: &mut Vec<String>) -> Result<FittedParameter, DiagnoseError> {
        let cfg = self.cfg;
        let mu0 = cfg.scenario.model.material.contact.mu();
        let p0 = Params::base(mu0, cfg.scenario.wall_friction);
        self.k_base = if cfg.calibrate_mu { 1.0 } else { 0.0 };
        if cfg.calibrate_mu {
            let evals =
                golden(cfg.mu_range[0], cfg.mu_range[1], cfg.golden_iters, |mu| self.fitted_loss(Params { mu, ..p0 }))?;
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
    /// magnitude (each point on its own sd). Returns every candidate's evaluated points.
    fn candidates(&self, notes: &mut Vec<String>) -> Result<Vec<(Candidate, Vec<Params>)>, DiagnoseError> {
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
            let ls: Vec<f64> = self.ev.dev(&self.fitted, &pts, true)?.iter().map(Dev::loss).collect();
            let bi = (0..pts.len()).min_by(|&a, &b| ls[a].total_cmp(&ls[b])).unwrap_or(0);
            let gi = bi / factors.len();
            let (lo, hi) = (grid[gi.saturating_sub(1)], grid[(gi + 1).min(grid.len() - 1)]);
            let mu_g = pts[bi].mu;
            if cfg.refine_iters > 0 && hi > lo {
                let more = golden(lo.ln(), hi.ln(), cfg.refine_iters.saturating_sub(2), |x| {
                    self.fitted_loss(Params { mu: mu_g, ..pb }.with(cand, x.exp()))
                })?;
                pts.extend(more.into_iter().map(|(x, _)| Params { mu: mu_g, ..pb }.with(cand, x.exp())));
            }
            evaluated.push((cand, pts));
        }
        Ok(evaluated)
    }

    /// Stage 3: scores every candidate at the best of its evaluated points (no new runs:
    /// memoised), on its own sd there, ranked by fitted loss, each beside that sd (one per
    /// recording); with the base model's z on the fitted and held-out sets, on the base's `sd0`.
    /// Each loss is the Gaussian deviance relative to the base's sd, Σ z² + Σ ln(sd_c²/sd0²), so a
    /// candidate is not rewarded for making the rig more chaotic; the held-out gain is the base's
    /// Σ z² less that. A note per candidate says where its sd rose.
    fn score(
        &self,
        evaluated: &[(Candidate, Vec<Params>)],
        sd0: &[[f64; WALL_NF]],
        notes: &mut Vec<String>,
    ) -> Result<ScoredAll, DiagnoseError> {
        let zb = [
            self.ev.dev(&self.fitted, &[self.pb], false)?.remove(0).z,
            self.ev.dev(&self.heldout, &[self.pb], false)?.remove(0).z,
        ];
        let nfit = zb[0].iter().filter(|v| v.is_finite()).count();
        let mut out = Vec::new();
        for (cand, pts) in evaluated {
            let (pc, lfit, interval) = self.profile(*cand, pts, nfit)?;
            let ho = self.ev.dev(&self.heldout, &[pc], true)?.remove(0);
            let zc_fit = self.ev.dev(&self.fitted, &[pc], true)?.remove(0).z;
            let (md, se) = paired_gain(&zb[1], &ho.z);
            let bic = bic(loss(&zb[0]), lfit, self.k_base, nfit);
            let r = CandidateResult::new(*cand, &pc, interval, lfit, ho.loss(), (md - ho.pen, se), bic);
            let sd_c = self.ev.own_sd(&pc)?;
            notes.extend(scatter_note(&r, self.ev.targets, &sd_c, sd0));
            out.push(((r, pc, *cand, zc_fit.into_iter().chain(ho.z).collect()), sd_c));
        }
        out.sort_by(|a, b| a.0 .0.fitted_loss.total_cmp(&b.0 .0.fitted_loss));
        Ok((out, zb))
    }

    /// The profile of candidate `cand` over its evaluated points `pts` (`nfit` fitted residuals),
    /// each point's deviance on its own sd: the best point at each magnitude; returns the best
    /// point, its fitted loss and the magnitude's interval ([`profile_interval`]).
    fn profile(&self, cand: Candidate, pts: &[Params], nfit: usize) -> Result<(Params, f64, [f64; 2]), DiagnoseError> {
        let dof = (nfit as f64 - self.k_base - 1.0).max(1.0);
        let ls: Vec<f64> = self.ev.dev(&self.fitted, pts, true)?.iter().map(Dev::loss).collect();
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

    /// Stage 5, the verdict: the best candidate if it passes the acceptance rule, its interval
    /// widened by its realisation error ([`Self::realisation_error`]). Returns `missing_physics`,
    /// the final model and its parameters.
    fn verdict(
        &self,
        results: &mut [Scored],
        base_mu: &FittedParameter,
    ) -> Result<(String, Params, Vec<FittedParameter>), DiagnoseError> {
        let mut fitted_params = vec![base_mu.clone()];
        let Some((r, p, cand, _)) = results.first_mut().filter(|r| r.0.passes_acceptance()) else {
            return Ok(("none".into(), self.pb, fitted_params));
        };
        r.accepted = true;
        self.realisation_error(r, p, *cand)?;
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
        Ok((r.name.clone(), *p, fitted_params))
    }

    /// Stage 6, the realisation error of the accepted fit `r` (candidate `cand` at `p`): the
    /// magnitude refitted on `interval_seeds` other sets of packing realisations (replicas
    /// 1, 2, …: seeds `seed + 1000·k` on), each the minimum of a parabola through the deviances at
    /// the best magnitude, its grid neighbours and the log-midpoints between them
    /// ([`refit_magnitudes`]); their spread widens the profile interval
    /// ([`realisation_interval`]). Sets `r.interval` and `r.interval_seed_estimates`. Why: the
    /// profile measures the noise of one set of realisations' deviance, and where the response
    /// is rugged (a lattice backfill's wall friction ratio in μ_w) another set puts the best
    /// magnitude elsewhere.
    fn realisation_error(&self, r: &mut CandidateResult, p: &Params, cand: Candidate) -> Result<(), DiagnoseError> {
        let mags = refit_magnitudes(cand, r.value);
        let pts: Vec<Params> = mags.iter().map(|&m| p.with(cand, m)).collect();
        let mut estimates = Vec::new();
        for rep in 1..=self.cfg.interval_seeds as u64 {
            let ls = self.ev.dev_on(&self.fitted, &pts, true, rep)?;
            let prof: Vec<(f64, f64)> = mags.iter().zip(&ls).map(|(m, d)| (m.ln(), d.loss())).collect();
            estimates.push(parabola_min(&prof).0.exp());
        }
        r.interval = realisation_interval(r.value, r.interval_profile, &estimates);
        r.interval_seed_estimates = estimates;
        Ok(())
    }
}
