//! Stage 3 of the direct shear diagnosis: each candidate fitted to the fitted curves.
//!
//! Each candidate is fitted on its plausible grid × factors on the base μ, because the base μ
//! has absorbed part of the missing effect: a parabola through the losses at the factors gives μ
//! at each magnitude (its vertex is run too), a magnitude whose best μ sits at an edge of the
//! evaluated μ gets that side extended, and the best magnitude is refined by golden section in
//! log space. The best `refine2d_top` candidates then get a joint Nelder–Mead refinement of
//! (ln magnitude, μ[, ln stiffness]). Each fit is scored on the fitted and the held-out curves
//! with its profile interval ([`profile_interval`]).

use crate::accept::{bic, paired_gain, CandidateResult, Judged};
use crate::calibrate::STIFFNESS_LN_RANGE;
use crate::candidate::{Candidate, Params};
use crate::config::DiagnoseConfig;
use crate::error::DiagnoseError;
use crate::evaluate::{loss_of, Scorer};
use crate::features::NF;
use crate::optimise::{golden, interp, nelder_mead, parabola_min, profile_interval};

/// One candidate's fit.
#[derive(Debug, Clone)]
pub(crate) struct Fit {
    /// The result, not yet judged.
    pub(crate) result: CandidateResult,
    /// The fitted point.
    pub(crate) params: Params,
    /// The candidate.
    pub(crate) cand: Candidate,
    /// z of every curve: the fitted ones, then the held-out one.
    pub(crate) z: Vec<[f64; NF]>,
    /// The μ profile (ln magnitude, μ).
    pub(crate) mu_at: Vec<(f64, f64)>,
    /// The profile (magnitude, loss).
    prof: Vec<(f64, f64)>,
    /// Upper bounds of the profile (magnitude, loss) from the joint refinement.
    bounds: Vec<(f64, f64)>,
}

impl Judged for Fit {
    fn result(&mut self) -> &mut CandidateResult {
        &mut self.result
    }
    fn candidate(&self) -> Candidate {
        self.cand
    }
    fn z(&self) -> &[[f64; NF]] {
        &self.z
    }
}

/// The base model's losses that every candidate is compared with.
pub(crate) struct BaseScore {
    /// z of every case.
    pub(crate) z_all: Vec<[f64; NF]>,
    /// Fitted-set loss.
    pub(crate) fitted_loss: f64,
    /// Defined residuals of the fitted set.
    pub(crate) n_fitted: usize,
}

/// What the fits share.
pub(crate) struct Fitter<'a> {
    pub(crate) sc: &'a Scorer<'a>,
    pub(crate) cfg: &'a DiagnoseConfig,
    pub(crate) fit_idx: &'a [usize],
    pub(crate) holdout: usize,
    pub(crate) base: &'a BaseScore,
}

impl Fitter<'_> {
    /// Degrees of freedom of a candidate's fit (μ and the magnitude).
    fn dof(&self) -> f64 {
        self.base.n_fitted.saturating_sub(2).max(1) as f64
    }

    /// Fits every candidate of the configuration at the base model `pb`, refines the best jointly
    /// and returns them ranked by fitted loss.
    pub(crate) fn fit_all(&self, pb: Params) -> Result<Vec<Fit>, DiagnoseError> {
        let mut results = Vec::new();
        for &cand in &self.cfg.candidates {
            results.push(self.fit(cand, pb)?);
        }
        results.sort_by(|a, b| a.result.fitted_loss.total_cmp(&b.result.fitted_loss));
        for k in 0..self.cfg.refine2d_top.min(results.len()) {
            if let Some(f) = self.refine_joint(&results[k])? {
                results[k] = f;
            }
        }
        results.sort_by(|a, b| a.result.fitted_loss.total_cmp(&b.result.fitted_loss));
        Ok(results)
    }

    /// The result of `cand` at its fitted point `pc`, with the profile `prof` and the bounds
    /// `bounds` (magnitude, loss; see [`profile_interval`]) for its interval and the μ profile
    /// `mu_at` (ln magnitude, μ) for the refits.
    fn score(
        &self,
        cand: Candidate,
        pc: Params,
        prof: Vec<(f64, f64)>,
        bounds: Vec<(f64, f64)>,
        mu_at: Vec<(f64, f64)>,
    ) -> Result<Fit, DiagnoseError> {
        let mbest = cand.magnitude(&pc);
        let (lfit, zfit_c, _) = self.sc.loss_cases(self.fit_idx, pc)?;
        // `pc` is the fit, the best point evaluated: no point counts as better than its loss
        // (the runs are deterministic, so this only guards the interval's invariant).
        let mut prof: Vec<(f64, f64)> = prof.into_iter().map(|(m, l)| (m, l.max(lfit))).collect();
        prof.push((mbest, lfit));
        let bounds: Vec<(f64, f64)> = bounds.into_iter().map(|(m, l)| (m, l.max(lfit))).collect();
        let (_, _, interval) = profile_interval(prof.clone(), &bounds, self.dof(), self.cfg.interval_delta_chi2);
        debug_assert!(
            !lfit.is_finite() || (interval[0] <= mbest * (1.0 + 1e-9) && mbest <= interval[1] * (1.0 + 1e-9)),
            "{}: interval {interval:?} leaves out the fit {mbest}",
            cand.name()
        );
        let (lho, zho, _) = self.sc.loss_cases(&[self.holdout], pc)?;
        let gain = paired_gain(&self.base.z_all[self.holdout], &zho[0]);
        let bic = bic(self.base.fitted_loss, lfit, 1.0, self.base.n_fitted);
        Ok(Fit {
            result: CandidateResult::new(cand, &pc, interval, lfit, lho, gain, bic),
            params: pc,
            cand,
            z: zfit_c.into_iter().chain(zho).collect(),
            mu_at,
            prof,
            bounds,
        })
    }

    /// One candidate: grid × μ factors, μ extended at the edges, the μ parabolas' vertices, the
    /// profile, golden section on the best magnitude between its grid neighbours.
    fn fit(&self, cand: Candidate, pb: Params) -> Result<Fit, DiagnoseError> {
        let cfg = self.cfg;
        let mu_b = pb.mu;
        // a magnitude that is one parameter with the stiffness is fitted at the scenario's kn
        // (see `Candidate::HertzContact`)
        let pb = if cand.def().with_stiffness { pb } else { Params { stiffness_scale: 1.0, ..pb } };
        let grid = cand.default_grid();
        let pts: Vec<Params> = grid
            .iter()
            .flat_map(|&m| {
                cfg.mu_factors.iter().map(move |&f| Params { mu: (mu_b * f).clamp(0.01, 2.0), ..pb }.with(cand, m))
            })
            .collect();
        let mut evals = self.sc.losses(self.fit_idx, &pts)?;
        if let Some(step) = mu_step(&cfg.mu_factors) {
            for _ in 0..cfg.mu_extend {
                if !self.run_at_magnitudes(cand, pb, &grid, &mut evals, |at| edge_mu(at, step, cfg.mu_range))? {
                    break;
                }
            }
        }
        self.run_at_magnitudes(cand, pb, &grid, &mut evals, vertex_mu)?;
        let mut prof: Vec<(f64, f64)> = Vec::new();
        let mut mu_at: Vec<(f64, f64)> = Vec::new();
        for &m in &grid {
            let (mu_s, l_s) = at_magnitude(cand, &evals, m)
                .into_iter()
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or((f64::NAN, f64::INFINITY));
            prof.push((m, l_s));
            mu_at.push((m.ln(), mu_s));
        }
        let mu_of = |m: f64| interp(&mu_at, m.ln());
        let gi = prof.iter().enumerate().min_by(|a, b| a.1 .1.total_cmp(&b.1 .1)).map(|(i, _)| i).unwrap_or(0);
        let lo = grid[gi.saturating_sub(1)];
        let hi = grid[(gi + 1).min(grid.len() - 1)];
        if cfg.refine_iters > 0 && hi > lo {
            let ev = golden(lo.ln(), hi.ln(), cfg.refine_iters.saturating_sub(2), |x| {
                let m = x.exp();
                Ok(self.sc.loss_cases(self.fit_idx, Params { mu: mu_of(m), ..pb }.with(cand, m))?.0)
            })?;
            for (x, l) in ev {
                prof.push((x.exp(), l));
            }
        }
        let (mbest, _, _) = profile_interval(prof.clone(), &[], self.dof(), cfg.interval_delta_chi2);
        let pc = Params { mu: mu_of(mbest), ..pb }.with(cand, mbest);
        self.score(cand, pc, prof, Vec::new(), mu_at)
    }

    /// Runs, at each magnitude `m` of `grid` in order, the μ that `propose` picks from the
    /// (μ, loss) pairs already evaluated at `m` (None: nothing to run there), all in one batch,
    /// and adds the losses to `evals`. False where nothing was proposed.
    fn run_at_magnitudes(
        &self,
        cand: Candidate,
        pb: Params,
        grid: &[f64],
        evals: &mut Vec<(Params, f64)>,
        propose: impl Fn(&[(f64, f64)]) -> Option<f64>,
    ) -> Result<bool, DiagnoseError> {
        let more: Vec<Params> = grid
            .iter()
            .filter_map(|&m| propose(&at_magnitude(cand, evals, m)).map(|mu| Params { mu, ..pb }.with(cand, m)))
            .collect();
        if more.is_empty() {
            return Ok(false);
        }
        evals.extend(self.sc.losses(self.fit_idx, &more)?);
        Ok(true)
    }

    /// Joint refinement of a fit: Nelder–Mead in (ln magnitude, μ, ln stiffness scale) from the
    /// profile's best point (without the stiffness where the candidate is one parameter with it,
    /// or the base calibration does not fit it). The profile's μ at a magnitude is a parabola
    /// through a few μ factors, which can sit well off the joint optimum where the loss is not a
    /// parabola in μ (a full proof's end friction 0.2 at μ 0.317, loss 149, where the truth 0.179
    /// at μ 0.382 fits within the noise), and the base calibration's stiffness may have absorbed
    /// part of the effect. Each evaluated point bounds the profile at its magnitude from above, so
    /// the points join the interval as bounds (see [`profile_interval`]). None where the
    /// refinement found nothing better.
    fn refine_joint(&self, fit: &Fit) -> Result<Option<Fit>, DiagnoseError> {
        let cfg = self.cfg;
        let (r, p, cand) = (&fit.result, fit.params, fit.cand);
        let grid = cand.def().grid;
        let (g0, g1) = (grid[0], grid[grid.len() - 1]);
        let with_s = cfg.stiffness_evals > 0 && cand.def().with_stiffness;
        let at = |x: &[f64]| {
            let mut q =
                Params { mu: x[1].clamp(cfg.mu_range[0], cfg.mu_range[1]), ..p }.with(cand, x[0].exp().clamp(g0, g1));
            if with_s {
                q.stiffness_scale = x[2].clamp(-STIFFNESS_LN_RANGE, STIFFNESS_LN_RANGE).exp();
            }
            q
        };
        let (x0, step) = if with_s {
            (vec![r.value.ln(), p.mu, p.stiffness_scale.ln()], vec![0.35, 0.1 * p.mu, 0.15])
        } else {
            (vec![r.value.ln(), p.mu], vec![0.35, 0.1 * p.mu])
        };
        let evals = nelder_mead(&x0, &step, cfg.refine2d_evals, |x| Ok(self.sc.loss_cases(self.fit_idx, at(x))?.0))?;
        let Some((xb, lb)) = evals.iter().min_by(|a, b| a.1.total_cmp(&b.1)).map(|e| (e.0.clone(), e.1)) else {
            return Ok(None);
        };
        // only a better loss replaces the profile's fit (never a NaN one)
        if lb.partial_cmp(&r.fitted_loss) != Some(std::cmp::Ordering::Less) {
            return Ok(None);
        }
        let pc = at(&xb);
        let mb = cand.magnitude(&pc);
        let mut bounds = fit.bounds.clone();
        bounds.extend(evals.iter().map(|(x, l)| (cand.magnitude(&at(x)), *l)));
        // the μ that goes with a magnitude near the refined point: the profile's, shifted by what
        // the refinement moved it at the best magnitude
        let shift = pc.mu - interp(&fit.mu_at, mb.ln());
        let mu_at: Vec<(f64, f64)> = fit.mu_at.iter().map(|&(x, m)| (x, m + shift)).collect();
        let mut refined = self.score(cand, pc, fit.prof.clone(), bounds, mu_at)?;
        refined.result.refined_2d = true;
        Ok(Some(refined))
    }
}

/// The evaluated (μ, loss) of `cand` at magnitude `m`.
/// The factor between neighbouring μ factors (their geometric step); None for fewer than two.
fn mu_step(mu_factors: &[f64]) -> Option<f64> {
    if mu_factors.len() < 2 {
        return None;
    }
    let hi = mu_factors.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let lo = mu_factors.iter().cloned().fold(f64::INFINITY, f64::min);
    Some((hi / lo).powf(1.0 / (mu_factors.len() - 1) as f64))
}

/// The base μ absorbed part of the missing effect, so the μ that goes with a magnitude may lie
/// outside the factors around it: where the best μ of a magnitude's evaluated (μ, loss) pairs
/// `at` is at an edge of them, that side is extended by the factor `step` (within `mu_range`;
/// `fit` runs up to `mu_extend` rounds), so the profile brackets its μ instead of clamping to the
/// edge. None where the best μ is inside, or the next one outside `mu_range`.
fn edge_mu(at: &[(f64, f64)], step: f64, mu_range: [f64; 2]) -> Option<f64> {
    let best = at.iter().cloned().min_by(|a, b| a.1.total_cmp(&b.1)).expect("grid");
    let lo = at.iter().map(|a| a.0).fold(f64::INFINITY, f64::min);
    let hi = at.iter().map(|a| a.0).fold(f64::NEG_INFINITY, f64::max);
    let next = if best.0 >= hi {
        hi * step
    } else if best.0 <= lo {
        lo / step
    } else {
        return None;
    };
    (next >= mu_range[0] && next <= mu_range[1]).then_some(next)
}

/// Profile over μ: at each magnitude, the vertex of a parabola through the losses at the μ
/// factors (`at`) is run too (where it is not one of them), so that μ does not stay pinned to a
/// factor grid that may miss the truth; the profile is the best evaluated point at each
/// magnitude. The vertex is only a proposal: the loss is rugged in μ (a peak that moves jumps the
/// features), and a full proof's rolling-resistance case had a vertex of loss 0 predicted at μ_r
/// 0.1 where every run there was above 450, which sent the refinement to a compensating pair at
/// loss 62 while the truth (loss 3.8) sat next to a grid point of loss 35.
fn vertex_mu(at: &[(f64, f64)]) -> Option<f64> {
    let (mu_s, _) = parabola_min(at);
    let known = at.iter().any(|(mu, _)| (mu - mu_s).abs() <= 1e-3 * mu.abs());
    (mu_s.is_finite() && !known).then_some(mu_s)
}

fn at_magnitude(cand: Candidate, evals: &[(Params, f64)], m: f64) -> Vec<(f64, f64)> {
    evals.iter().filter(|(p, _)| (cand.magnitude(p) - m).abs() < 1e-12).map(|(p, l)| (p.mu, *l)).collect()
}

/// The base model's score on every case.
pub(crate) fn base_score(
    sc: &Scorer,
    fit_idx: &[usize],
    pb: Params,
) -> Result<(BaseScore, Vec<crate::evaluate::SimCurve>), DiagnoseError> {
    let all: Vec<usize> = (0..sc.eng.cases.len()).collect();
    let (_, z_all, curves) = sc.loss_cases(&all, pb)?;
    let n_fitted: usize = fit_idx.iter().map(|&c| crate::evaluate::count_of(&z_all[c])).sum();
    let fitted_loss: f64 = fit_idx.iter().map(|&c| loss_of(&z_all[c])).sum();
    Ok((BaseScore { z_all, fitted_loss, n_fitted }, curves))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mu_is_extended_at_the_edge_it_is_best_at() {
        assert_eq!(mu_step(&[0.8]), None);
        let step = mu_step(&[0.75, 0.95, 1.15]).unwrap();
        assert_eq!(step, (1.15f64 / 0.75).powf(0.5));
        let range = [0.1, 1.0];
        // best at the upper edge, at the lower edge, inside
        assert_eq!(edge_mu(&[(0.3, 5.0), (0.4, 1.0)], step, range), Some(0.4 * step));
        assert_eq!(edge_mu(&[(0.3, 1.0), (0.4, 5.0)], step, range), Some(0.3 / step));
        assert_eq!(edge_mu(&[(0.3, 5.0), (0.35, 1.0), (0.4, 5.0)], step, range), None);
        // not beyond the search range
        assert_eq!(edge_mu(&[(0.8, 5.0), (0.9, 1.0)], step, range), None);
    }

    #[test]
    fn a_vertex_is_proposed_only_where_it_is_new() {
        let at = [(0.3, 2.0), (0.4, 1.0), (0.5, 2.0)];
        assert_eq!(vertex_mu(&at), None, "the vertex is an evaluated μ");
        let v = vertex_mu(&[(0.3, 3.0), (0.4, 1.0), (0.5, 2.0)]).unwrap();
        assert!(v > 0.4 && v < 0.5, "{v}");
    }
}
