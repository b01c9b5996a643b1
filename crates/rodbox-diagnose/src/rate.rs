//! The rate verdict: is the loading rate the missing physics?
//!
//! The rate is diagnosed by rerunning the base model at half the shear speed, not by fitting. A
//! single feature moving by more than 2 sd happens by chance when there are 7 features × several
//! curves (a per-feature rule named `rate` on a rolling-resistance case that way), so the rule is a
//! multiple-comparison-aware test of the whole feature vector plus a check that the slower run
//! actually fits the recording better:
//!
//! 1. **The slower run changes the simulation beyond its own realisation scatter.** With
//!    `d = f_slow − f_base` per feature and curve, and `s` the realisation sd of that feature
//!    (from the packing-seed scatter runs, pooled over the curves in units of the feature's
//!    magnitude so each feature's variance has `n·(seeds − 1)` degrees of freedom, floored at the
//!    recording's quantum q/√12), the statistic is `T = Σ d² / (2 s²)` (two realisations differ by
//!    √2 s). Its null distribution is not χ² because `s²` is itself estimated from a few seeds:
//!    per feature `Σ_c d²/(2 s²) ~ n·F(n, ν)`; the 99 % quantile of the sum over features is
//!    computed by Monte Carlo (seeded, deterministic). `changed = T > q99`.
//! 2. **The change moves the simulation toward the recording**: the held-out loss improves,
//!    `ΔL = Σ (z²_base − z²_slow) > 2 SE`, `SE = 2·sqrt(Σ (z_base − z_slow)²)` (the same rule as
//!    for the candidates).
//!
//! `rate` is *indicated* only when both hold; otherwise it is "not indicated" and the candidates
//! are judged as usual.

use crate::features::NF;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

/// The rate check (rerun at half the shear speed) and its verdict.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RateCheck {
    /// Largest change of one feature, in units of √2 times its realisation sd (for the report;
    /// not the verdict).
    pub max_change_sd: f64,
    /// The change statistic T = Σ d² / (2 s²) over every feature and curve.
    pub chi2: f64,
    /// Number of terms in T.
    pub terms: usize,
    /// 99 % quantile of T under "the rate changes nothing" (Monte Carlo, see the module docs).
    pub chi2_q99: f64,
    /// T > its 99 % quantile: the slower run changes the simulation beyond its realisation scatter.
    pub changed: bool,
    /// Held-out improvement of the slower run, Σ (z²_base − z²_slow).
    pub heldout_improvement: f64,
    /// Its standard error, 2·sqrt(Σ (z_base − z_slow)²).
    pub heldout_se: f64,
    /// The held-out improvement exceeds 2 SE: the slower run moves toward the recording.
    pub toward_recording: bool,
    /// Both: the rate is indicated.
    pub sensitive: bool,
}

/// Realisation sd of each feature on each curve, from the scatter runs: `means[c][j]` and
/// `vars[c][j]` (sample variance over `seeds` runs). The relative variance `var/mean²` is pooled
/// over the curves per feature (features scale with the normal stress), giving
/// `n·(seeds − 1)` degrees of freedom per feature, and the sd is floored at `floor[j]` (the
/// recording's quantum/√12: a change the recording cannot resolve is not a change). Returns the
/// sd per curve and feature and the degrees of freedom of each feature's pooled variance.
pub fn pooled_realisation_sd(
    means: &[[f64; NF]],
    vars: &[[f64; NF]],
    seeds: usize,
    floor: &[f64; NF],
) -> (Vec<[f64; NF]>, usize) {
    let n = means.len();
    let mut out = vec![[f64::NAN; NF]; n];
    for j in 0..NF {
        let cells: Vec<(f64, f64)> =
            (0..n).map(|c| (means[c][j].abs(), vars[c][j])).filter(|(m, v)| m.is_finite() && v.is_finite()).collect();
        if cells.is_empty() {
            continue;
        }
        // where a mean is ~0 its relative variance is undefined: pool the absolute variance of
        // those cells with the mean magnitude of the others as their scale
        let mref = cells.iter().map(|c| c.0).sum::<f64>() / cells.len() as f64;
        let a = |m: f64| m.max(0.05 * mref).max(1e-300);
        let rel = cells.iter().map(|&(m, v)| v / a(m).powi(2)).sum::<f64>() / cells.len() as f64;
        for c in 0..n {
            let m = means[c][j].abs();
            if m.is_finite() {
                out[c][j] = (rel.sqrt() * a(m)).max(floor[j]);
            }
        }
    }
    (out, n * seeds.saturating_sub(1).max(1))
}

/// 99 % quantile of `T = Σ_features Σ_curves d²/(2 s²)` when the slower run is just another
/// realisation: per feature, `curves[j]` independent χ²₁ terms divided by one pooled variance
/// estimate `χ²_ν/ν`; Monte Carlo with `draws` samples (seeded).
pub fn change_quantile_99(curves: &[usize], nu: usize, draws: usize) -> f64 {
    let mut rng = Pcg64::seed_from_u64(0x5EED_0099);
    let mut gauss = move || {
        let (u1, u2): (f64, f64) = (rng.gen::<f64>().max(1e-300), rng.gen());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    };
    let nu = nu.max(1);
    let mut t: Vec<f64> = (0..draws.max(100))
        .map(|_| {
            curves
                .iter()
                .filter(|&&k| k > 0)
                .map(|&k| {
                    let num: f64 = (0..k).map(|_| gauss().powi(2)).sum();
                    let den: f64 = (0..nu).map(|_| gauss().powi(2)).sum::<f64>() / nu as f64;
                    num / den.max(1e-12)
                })
                .sum()
        })
        .collect();
    t.sort_by(|a, b| a.total_cmp(b));
    t[((0.99 * t.len() as f64) as usize).min(t.len() - 1)]
}

/// The rate verdict from the features of the base run and the slower run (per curve), the
/// realisation sd per curve and feature (see [`pooled_realisation_sd`]) with its degrees of
/// freedom, and the held-out z of the base and the slower run.
pub fn rate_verdict(
    base: &[[f64; NF]],
    slow: &[[f64; NF]],
    sd_real: &[[f64; NF]],
    nu: usize,
    z_base_heldout: &[f64; NF],
    z_slow_heldout: &[f64; NF],
) -> RateCheck {
    let mut chi2 = 0.0;
    let mut terms = 0;
    let mut worst: f64 = 0.0;
    let mut per_feature = [0usize; NF];
    for c in 0..base.len().min(slow.len()).min(sd_real.len()) {
        for j in 0..NF {
            let s = std::f64::consts::SQRT_2 * sd_real[c][j];
            let x = (slow[c][j] - base[c][j]) / s;
            if x.is_finite() && s > 0.0 {
                chi2 += x * x;
                terms += 1;
                per_feature[j] += 1;
                worst = worst.max(x.abs());
            }
        }
    }
    let q99 = change_quantile_99(&per_feature, nu, 20_000);
    let pairs: Vec<(f64, f64)> = z_base_heldout
        .iter()
        .zip(z_slow_heldout)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| (*a, *b))
        .collect();
    let gain: f64 = pairs.iter().map(|(a, b)| a * a - b * b).sum();
    let se = 2.0 * pairs.iter().map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
    let changed = terms > 0 && chi2 > q99;
    let toward = gain > 0.0 && gain > 2.0 * se;
    RateCheck {
        max_change_sd: worst,
        chi2,
        terms,
        chi2_q99: q99,
        changed,
        heldout_improvement: gain,
        heldout_se: se,
        toward_recording: toward,
        sensitive: changed && toward,
    }
}
