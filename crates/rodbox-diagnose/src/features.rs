//! Region features of a direct shear curve and their noise.
//!
//! With `L` the last shear displacement of the curve (6 mm for the paper) the regions are:
//!
//! | feature | definition | unit |
//! |---|---|---|
//! | `initial_slope` | least-squares slope of τ − τ(0) over u ∈ [0, s0], s0 = min(0.2 mm, L/10) (the secant, made robust to noise) | kPa/mm |
//! | `peak` | largest value of the 5-sample running mean of τ | kPa |
//! | `peak_displacement` | the first u at which the running mean reaches 99 % of its peak | mm |
//! | `softening` | peak − mean τ over [L/4, L/2] (1.5–3 mm for L = 6 mm) | kPa |
//! | `residual` | mean τ over the last third [2L/3, L] | kPa |
//! | `max_dilation` | largest 5-sample running mean of the platen rise | mm |
//! | `late_dilation` | mean platen rise over the last third [2L/3, L] | mm |
//! | `early_slope` | least-squares slope of τ − τ(0) over u ∈ [0, se], se = min(0.05 mm, s0/2), at least 3 samples | kPa/mm |
//!
//! Post-peak features are means over displacement windows, not end values, and the peak's
//! position is where the curve first comes within 1 % of its peak, not the argmax: after the rows
//! of a crystal re-register every code (and time step, and summation order) follows its own
//! chaotic path, so an end value (the platen rise at 6 mm: 0.40 / 1.35 / 1.35 / 0.19 mm in
//! LAMMPS against 0.35 / 0.80 / 0.26 / 0.14 mm in YADE for the same rig, issue 19) and the argmax
//! of two nearly equal peaks (a 1.94 mm jump) carry the path, not the physics.
//!
//! A window [0, x] takes the samples with u ≤ x + half the median sample spacing, so that a
//! simulated curve (u = 0.05001 mm) and a recording quantised to 0.01 mm (u = 0.05) use the same
//! samples.
//!
//! `early_slope` is the stiffness of the first few recorded samples, which the contact law sets
//! (the contacts' stiffness, before sliding mobilises the peak): a Hertz-type law, whose
//! stiffness grows as F^(1/3), changes it at every normal stress (measured in the full proof's rig,
//! probe `hertz_visibility_probe`: F_ref = 52 N gives 403 instead of 488 kPa/mm at 27 kPa and
//! 788 instead of 717 at 218 kPa, with 1 % noise and the quantisation; the 0.2 mm
//! `initial_slope` stays at 157 at 27 kPa because the peak is reached by 0.07 mm there).
//! The noise of a recording is the robust (MAD) scatter of each signal about its 5-sample running
//! mean; each feature's standard deviation follows from it by the number of samples it averages.
//!
//! **Like with like** ([`Instrument`]): a recording is what an instrument made of the test — records
//! at its own abscissae, each a mean over an averaging window, quantised at its resolution. A
//! simulated curve is turned into the same thing before any feature is computed (sampled at the
//! recording's abscissae, averaged over each record's window, quantised at the recording's quantum),
//! so that a feature means the same on both sides whatever the recording's sampling density.

use rodbox_theory::moving_average;
use serde::{Deserialize, Serialize};

/// Names of the features, in the order of [`Features::values`].
pub const FEATURE_NAMES: [&str; NF] = [
    "initial_slope",
    "peak",
    "peak_displacement",
    "softening",
    "residual",
    "max_dilation",
    "late_dilation",
    "early_slope",
];

/// Number of features.
pub const NF: usize = 8;

/// Units of the features, in the same order.
pub const FEATURE_UNITS: [&str; NF] = ["kPa/mm", "kPa", "mm", "kPa", "kPa", "mm", "mm", "kPa/mm"];

/// The region features of one curve (see the module docs); NaN where not defined (no dilation column).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Features {
    /// Values in the order of [`FEATURE_NAMES`].
    pub values: [f64; NF],
}

/// Mean (0 for no values) and sample variance (n − 1; NaN for fewer than two values) of `v`: the
/// scatter of a feature over packing realisations, wherever the diagnoses need it.
pub fn mean_var(v: &[f64]) -> (f64, f64) {
    let m = v.iter().sum::<f64>() / v.len().max(1) as f64;
    let var =
        if v.len() >= 2 { v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64 } else { f64::NAN };
    (m, var)
}

fn mean_where(u: &[f64], x: &[f64], lo: f64, hi: f64) -> (f64, usize) {
    let sel: Vec<f64> =
        u.iter().zip(x).filter(|(&ui, _)| ui >= lo - 1e-9 && ui <= hi + 1e-9).map(|(_, &v)| v).collect();
    if sel.is_empty() {
        (f64::NAN, 0)
    } else {
        (sel.iter().sum::<f64>() / sel.len() as f64, sel.len())
    }
}

/// Robust scatter (standard deviation) of a signal about its 5-sample running mean.
pub fn noise_sd(x: &[f64]) -> f64 {
    if x.len() < 6 {
        return 0.0;
    }
    let m = moving_average(x, 2);
    let mut d: Vec<f64> = x.iter().zip(&m).map(|(a, b)| (a - b).abs()).collect();
    d.sort_by(|a, b| a.total_cmp(b));
    let mad = d[d.len() / 2];
    // MAD -> sd for a Gaussian, and the running mean removes 1/5 of the variance of the sample.
    1.4826 * mad / (0.8f64).sqrt()
}

/// The quantum of a recorded signal: the smallest gap between its distinct values when every
/// value is a whole multiple of it (a quantised recording, or the last digit the file was written
/// with), else 0 (not quantised).
pub fn quantum(x: &[f64]) -> f64 {
    let mut v: Vec<f64> = x.iter().copied().filter(|a| a.is_finite()).collect();
    v.sort_by(|a, b| a.total_cmp(b));
    let scale = v.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    if scale == 0.0 {
        return 0.0;
    }
    let q = v.windows(2).map(|w| w[1] - w[0]).filter(|&d| d > 1e-12 * scale).fold(f64::INFINITY, f64::min);
    if !q.is_finite() {
        return 0.0;
    }
    let whole = v.iter().all(|a| {
        let r = a / q;
        (r - r.round()).abs() < 1e-6 * r.abs().max(1.0)
    });
    if whole {
        q
    } else {
        0.0
    }
}

/// How a recording's instrument saw the test: the abscissae of its records (mm of displacement,
/// increasing) and the averaging window of each record (mm): record j is the mean of the signal
/// over the displacement interval `[at[j] − window[j], at[j]]` (a load cell or logger that
/// averages over the time since its previous record; at a constant loading speed time and
/// displacement windows are the same). A simulated curve is turned into what this instrument would
/// have recorded by [`Instrument::record`].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Instrument {
    /// Abscissae of the records (mm).
    pub at_mm: Vec<f64>,
    /// Averaging window of each record (mm).
    pub window_mm: Vec<f64>,
}

impl Instrument {
    /// The instrument of a recording with abscissae `at` (mm): each record averaged over
    /// `window_mm` where given, else over the record spacing — the interval since the previous
    /// record where the abscissae increase strictly, or the mean spacing where they repeat
    /// (abscissae quantised coarser than the sampling: 0.01 mm for records every 5 µm). The
    /// leading records at the first abscissa (the state before the test moves, logged once or
    /// several times) have no window: they are that state.
    pub fn of(at: &[f64], window_mm: Option<f64>) -> Self {
        let n = at.len();
        let rest = at.iter().take_while(|&&x| x == at[0]).count();
        let moving = &at[rest.min(n)..];
        let mean = if n >= 2 { (at[n - 1] - at[0]) / (n - rest).max(1) as f64 } else { 0.0 };
        let strict = moving.windows(2).all(|w| w[1] > w[0]);
        let window_mm = (0..n)
            .map(|j| match window_mm {
                _ if j < rest => 0.0,
                Some(w) => w,
                None if strict => at[j] - at[j - 1],
                None => mean,
            })
            .collect();
        Self { at_mm: at.to_vec(), window_mm }
    }

    /// What this instrument would have recorded of a simulated signal `y` at abscissae `u`
    /// (increasing; each sample the mean over the interval since the previous one, the first the
    /// state at `u[0]`, as rodbox's direct shear and wall tests record), quantised at `q` (0: not
    /// quantised). Before `u[0]` the signal is its first sample, beyond the last its last one.
    pub fn record(&self, u: &[f64], y: &[f64], q: f64) -> Vec<f64> {
        let n = u.len().min(y.len());
        if n == 0 {
            return vec![f64::NAN; self.at_mm.len()];
        }
        let (u, y) = (&u[..n], &y[..n]);
        // the sample whose interval (u[i-1], u[i]] holds x
        let at = |x: f64| y[u.partition_point(|&a| a < x).min(n - 1)];
        self.at_mm
            .iter()
            .zip(&self.window_mm)
            .map(|(&b, &w)| {
                let a = b - w;
                let v = if w <= 0.0 || !w.is_finite() {
                    at(b)
                } else {
                    let mut acc = 0.0;
                    if a < u[0] {
                        acc += y[0] * (b.min(u[0]) - a);
                    }
                    let mut i = u.partition_point(|&x| x <= a).max(1);
                    while i < n && u[i - 1] < b {
                        let (lo, hi) = (u[i - 1].max(a), u[i].min(b));
                        if hi > lo {
                            acc += y[i] * (hi - lo);
                        }
                        i += 1;
                    }
                    if b > u[n - 1] {
                        acc += y[n - 1] * (b - u[n - 1].max(a));
                    }
                    acc / w
                };
                if q > 0.0 {
                    (v / q).round() * q
                } else {
                    v
                }
            })
            .collect()
    }
}

fn s0(l: f64) -> f64 {
    (0.2f64).min(l / 10.0)
}

/// Half the median sample spacing (the tolerance of a window's end), 1e-9 for fewer than 2 samples.
fn half_spacing(u: &[f64]) -> f64 {
    let mut d: Vec<f64> = u.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    if d.is_empty() {
        return 1e-9;
    }
    d.sort_by(|a, b| a.total_cmp(b));
    (0.5 * d[d.len() / 2]).max(1e-9)
}

/// End of the early-slope window: min(0.05 mm, s0/2), widened to hold at least 3 samples past u = 0.
fn se(u: &[f64], l: f64) -> f64 {
    let x = 0.05f64.min(0.5 * s0(l));
    let third = u.get(3).copied().unwrap_or(x);
    x.max(third)
}

/// Least-squares slope of τ − τ(0) through the origin over u ∈ [0, x]; the number of samples used.
fn slope_over(u: &[f64], tau: &[f64], x: f64, tol: f64) -> (f64, usize) {
    let tau0 = tau.first().copied().unwrap_or(0.0);
    let (mut sxy, mut sxx, mut k) = (0.0, 0.0, 0);
    for i in 0..u.len().min(tau.len()) {
        if u[i] <= x + tol {
            sxy += u[i] * (tau[i] - tau0);
            sxx += u[i] * u[i];
            k += 1;
        }
    }
    (if sxx > 0.0 { sxy / sxx } else { f64::NAN }, k)
}

/// Index of the peak's position: the first sample of the running mean `sm` within 1 % of its
/// peak (stable where two peaks are nearly equal; the argmax would jump between them).
fn peak_index(sm: &[f64], peak: f64) -> usize {
    let thr = peak - 0.01 * peak.abs();
    sm.iter().position(|&t| t >= thr).unwrap_or(0)
}

/// Features of one curve: u (mm), τ (kPa), v (mm, may be empty).
pub fn features(u: &[f64], tau: &[f64], v: &[f64]) -> Features {
    let n = u.len().min(tau.len());
    let (u, tau) = (&u[..n], &tau[..n]);
    let l = u.last().copied().unwrap_or(0.0);
    let tol = half_spacing(u);
    let (slope, _) = slope_over(u, tau, s0(l), tol);
    let (early, _) = slope_over(u, tau, se(u, l), tol);
    let sm = moving_average(tau, 2);
    let peak = sm.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let ip = peak_index(&sm, peak);
    let (soft_mean, _) = mean_where(u, tau, 0.25 * l, 0.5 * l);
    let (resid, _) = mean_where(u, tau, 2.0 * l / 3.0, l);
    let (maxd, endd) = if v.len() >= n && n > 0 {
        let vm = moving_average(&v[..n], 2);
        let maxd = vm.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (maxd, mean_where(u, &v[..n], 2.0 * l / 3.0, l).0)
    } else {
        (f64::NAN, f64::NAN)
    };
    Features {
        values: [slope, peak, u.get(ip).copied().unwrap_or(f64::NAN), peak - soft_mean, resid, maxd, endd, early],
    }
}

/// Standard deviations of the features of a noisy recording, from its own scatter.
pub fn feature_sd(u: &[f64], tau: &[f64], v: &[f64]) -> [f64; NF] {
    let n = u.len().min(tau.len());
    let (u, tau) = (&u[..n], &tau[..n]);
    let l = u.last().copied().unwrap_or(0.0);
    let st = noise_sd(tau);
    let sv = if v.len() >= n { noise_sd(&v[..n]) } else { f64::NAN };
    let s0 = s0(l);
    let tol = half_spacing(u);
    let count = |lo: f64, hi: f64| u.iter().filter(|&&x| x >= lo - 1e-9 && x <= hi + 1e-9).count().max(1) as f64;
    let n0 = count(0.0, s0 + tol);
    let slope_sd = st * (12.0 / n0).sqrt() / s0.max(1e-9);
    let s_e = se(u, l);
    let early_sd = st * (12.0 / count(0.0, s_e + tol)).sqrt() / s_e.max(1e-9);
    let peak_sd = st / 5f64.sqrt();
    // Peak location: half the width of the plateau within 2 sd of the peak.
    let sm = moving_average(tau, 2);
    let f = features(u, tau, v);
    let ip = u.iter().position(|&x| x == f.values[2]).unwrap_or(0);
    let thr = f.values[1] - 2.0 * peak_sd;
    let (mut a, mut b) = (ip, ip);
    while a > 0 && sm[a - 1] >= thr {
        a -= 1;
    }
    while b + 1 < n && sm[b + 1] >= thr {
        b += 1;
    }
    let du = if n > 1 { (l / (n - 1) as f64).max(1e-6) } else { 0.01 };
    let pu_sd = (0.5 * (u[b] - u[a])).max(du);
    let soft_sd = (peak_sd * peak_sd + st * st / count(0.25 * l, 0.5 * l)).sqrt();
    let res_sd = st / count(2.0 * l / 3.0, l).sqrt();
    let maxd_sd = sv / 5f64.sqrt();
    let endd_sd = sv / count(2.0 * l / 3.0, l).sqrt();
    [slope_sd, peak_sd, pu_sd, soft_sd, res_sd, maxd_sd, endd_sd, early_sd]
}
