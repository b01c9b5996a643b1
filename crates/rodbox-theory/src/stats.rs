//! Small-sample statistics: means with Student-t confidence intervals and
//! ordinary least-squares lines with a t-based slope interval.
//!
//! Studies in rodbox typically have a handful of seeds per parameter value,
//! so intervals use the exact Student t quantile, never the normal `1.96`.
//! All inputs must be finite; NaN or infinity is an error, not a silent NaN.

use serde::{Deserialize, Serialize};

use crate::error::{Result, TheoryError};
use crate::student_t::t_critical_95;

pub(crate) fn check_all_finite(name: &'static str, values: &[f64]) -> Result<()> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(&value) => Err(TheoryError::NotFinite { name, value }),
        None => Ok(()),
    }
}

fn need(what: &'static str, needed: usize, got: usize) -> Result<()> {
    if got < needed {
        Err(TheoryError::TooFewPoints { what, needed, got })
    } else {
        Ok(())
    }
}

fn mean_unchecked(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// Arithmetic mean. Errors on an empty slice or non-finite values.
pub fn mean(values: &[f64]) -> Result<f64> {
    need("mean", 1, values.len())?;
    check_all_finite("values", values)?;
    Ok(mean_unchecked(values))
}

/// Centred moving average over `half` samples each side, the window shrunk at the ends (so the
/// output has the input's length and its first and last points are means of fewer samples).
/// Used to smooth a recorded curve before taking its extreme; non-finite samples propagate.
pub fn moving_average(values: &[f64], half: usize) -> Vec<f64> {
    (0..values.len())
        .map(|i| {
            let lo = i.saturating_sub(half);
            let hi = (i + half + 1).min(values.len());
            mean_unchecked(&values[lo..hi])
        })
        .collect()
}

/// Sample standard deviation (Bessel-corrected, divisor `n - 1`).
/// Errors for fewer than 2 values or non-finite values.
pub fn sample_std(values: &[f64]) -> Result<f64> {
    need("sample_std", 2, values.len())?;
    check_all_finite("values", values)?;
    let m = mean_unchecked(values);
    let ss: f64 = values.iter().map(|v| (v - m).powi(2)).sum();
    Ok((ss / (values.len() - 1) as f64).sqrt())
}

/// A mean with its two-sided 95 % confidence interval `[lo, hi]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// Sample mean.
    pub mean: f64,
    /// Lower end of the 95 % interval (NaN when `n == 1`).
    pub lo: f64,
    /// Upper end of the 95 % interval (NaN when `n == 1`).
    pub hi: f64,
    /// Number of values.
    pub n: usize,
}

impl Interval {
    /// Half-width `(hi - lo) / 2` (NaN when `n == 1`).
    pub fn half_width(&self) -> f64 {
        0.5 * (self.hi - self.lo)
    }

    /// Whether an interval was actually estimated (`n >= 2`).
    pub fn is_defined(&self) -> bool {
        self.lo.is_finite() && self.hi.is_finite()
    }

    /// Whether `x` lies in `[lo, hi]` (false when undefined).
    pub fn contains(&self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }
}

/// Mean with a 95 % Student-t confidence interval,
/// `mean +- t_{0.975, n-1} * s / sqrt(n)`.
///
/// With a single value the spread is unknown: `mean` is that value and
/// `lo = hi = NaN` (so [`Interval::half_width`] is NaN and
/// [`Interval::is_defined`] is false) rather than a misleading zero-width
/// interval. Errors on an empty slice or non-finite values.
///
/// ```
/// let ci = rodbox_theory::mean_ci95(&[1.0, 2.0, 3.0]).unwrap();
/// // s = 1, t_{0.975,2} = 4.303 => half-width 4.303 / sqrt(3)
/// assert!((ci.half_width() - 4.302_652_73 / 3f64.sqrt()).abs() < 1e-8);
/// ```
pub fn mean_ci95(values: &[f64]) -> Result<Interval> {
    let m = mean(values)?;
    let n = values.len();
    if n == 1 {
        return Ok(Interval { mean: m, lo: f64::NAN, hi: f64::NAN, n });
    }
    let s = sample_std(values)?;
    let h = t_critical_95(n - 1)? * s / (n as f64).sqrt();
    Ok(Interval { mean: m, lo: m - h, hi: m + h, n })
}

/// Ordinary least-squares line `y = slope * x + intercept`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LinearFit {
    /// Fitted slope.
    pub slope: f64,
    /// Fitted intercept.
    pub intercept: f64,
    /// Two-sided 95 % interval `(lo, hi)` for the slope, from Student's t with
    /// `n - 2` degrees of freedom; `(NaN, NaN)` when `n == 2`.
    pub slope_ci95: (f64, f64),
    /// Standard error of the slope (NaN when `n == 2`).
    pub slope_std_err: f64,
    /// Standard error of the intercept (NaN when `n == 2`).
    pub intercept_std_err: f64,
    /// Coefficient of determination `1 - SS_res / SS_tot`; NaN when all `y`
    /// are equal (`SS_tot = 0`).
    pub r_squared: f64,
    /// Number of points.
    pub n: usize,
}

/// Fits `y = slope * x + intercept` by least squares.
///
/// Needs at least 2 points (with exactly 2 the line is exact and the
/// uncertainties are NaN), equal-length slices, finite values and not all
/// `x` equal.
///
/// ```
/// let fit = rodbox_theory::linear_fit(&[0.0, 1.0, 2.0, 3.0], &[1.0, 3.0, 5.0, 7.0]).unwrap();
/// assert_eq!((fit.slope, fit.intercept), (2.0, 1.0));
/// assert_eq!(fit.slope_ci95, (2.0, 2.0)); // noise-free: zero-width interval
/// ```
pub fn linear_fit(x: &[f64], y: &[f64]) -> Result<LinearFit> {
    let o = ols("linear_fit", ("x", "y"), x, y)?;
    let (slope_ci95, slope_std_err, intercept_std_err) = if o.n > 2 {
        let t = t_critical_95(o.n - 2)?;
        ((o.slope - t * o.se_slope, o.slope + t * o.se_slope), o.se_slope, o.se_intercept)
    } else {
        ((f64::NAN, f64::NAN), f64::NAN, f64::NAN)
    };
    Ok(LinearFit {
        slope: o.slope,
        intercept: o.intercept,
        slope_ci95,
        slope_std_err,
        intercept_std_err,
        r_squared: o.r_squared,
        n: o.n,
    })
}

/// Sign of a trend.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Sign {
    /// Increasing.
    Positive,
    /// Decreasing.
    Negative,
}

/// `Some(Positive)` / `Some(Negative)` if the slope's 95 % interval lies
/// strictly above / below zero, `None` if it contains zero or is undefined
/// (`n == 2`, NaN bounds).
///
/// This is how studies turn "K_a decreases with phi" into a checkable claim.
pub fn slope_sign_significant(fit: &LinearFit) -> Option<Sign> {
    let (lo, hi) = fit.slope_ci95;
    if lo > 0.0 && hi > 0.0 {
        Some(Sign::Positive)
    } else if lo < 0.0 && hi < 0.0 {
        Some(Sign::Negative)
    } else {
        None
    }
}

/// Internal OLS result shared with the Mohr-Coulomb fit.
pub(crate) struct Ols {
    pub slope: f64,
    pub intercept: f64,
    /// NaN when n == 2.
    pub se_slope: f64,
    /// NaN when n == 2.
    pub se_intercept: f64,
    pub r_squared: f64,
    pub n: usize,
}

pub(crate) fn ols(
    what: &'static str,
    (x_name, y_name): (&'static str, &'static str),
    x: &[f64],
    y: &[f64],
) -> Result<Ols> {
    if x.len() != y.len() {
        return Err(TheoryError::LengthMismatch { x_len: x.len(), y_len: y.len() });
    }
    let n = x.len();
    need(what, 2, n)?;
    check_all_finite(x_name, x)?;
    check_all_finite(y_name, y)?;
    let mx = mean_unchecked(x);
    let my = mean_unchecked(y);
    let sxx: f64 = x.iter().map(|xi| (xi - mx).powi(2)).sum();
    if sxx == 0.0 {
        return Err(TheoryError::DegenerateAbscissa { what, name: x_name, detail: "equal" });
    }
    let sxy: f64 = x.iter().zip(y).map(|(xi, yi)| (xi - mx) * (yi - my)).sum();
    let syy: f64 = y.iter().map(|yi| (yi - my).powi(2)).sum();
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let ssr: f64 = x.iter().zip(y).map(|(xi, yi)| (yi - (slope * xi + intercept)).powi(2)).sum();
    let r_squared = if syy == 0.0 { f64::NAN } else { 1.0 - ssr / syy };
    let (se_slope, se_intercept) = if n > 2 {
        let s2 = ssr / (n - 2) as f64;
        ((s2 / sxx).sqrt(), (s2 * (1.0 / n as f64 + mx * mx / sxx)).sqrt())
    } else {
        (f64::NAN, f64::NAN)
    };
    Ok(Ols { slope, intercept, se_slope, se_intercept, r_squared, n })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moving_average_is_the_mean_of_the_clipped_window() {
        let v = [1.0, 2.0, 4.0, 8.0, 16.0];
        let m = moving_average(&v, 1);
        let want = [1.5, 7.0 / 3.0, 14.0 / 3.0, 28.0 / 3.0, 12.0];
        for (a, b) in m.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{m:?}");
        }
        assert_eq!(moving_average(&v, 0), v.to_vec());
        assert_eq!(moving_average(&[3.0; 7], 10), vec![3.0; 7]);
        assert!(moving_average(&[], 2).is_empty());
    }

    #[test]
    fn mean_and_std_known() {
        let v = [2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0];
        assert_eq!(mean(&v).unwrap(), 5.0);
        // Sum of squares 32, n - 1 = 7.
        assert!((sample_std(&v).unwrap() - (32.0f64 / 7.0).sqrt()).abs() < 1e-15);
        assert_eq!(sample_std(&[3.0, 3.0, 3.0]).unwrap(), 0.0);
    }

    #[test]
    fn mean_std_errors() {
        assert!(matches!(mean(&[]), Err(TheoryError::TooFewPoints { needed: 1, got: 0, .. })));
        assert!(matches!(sample_std(&[1.0]), Err(TheoryError::TooFewPoints { needed: 2, got: 1, .. })));
        assert!(matches!(mean(&[1.0, f64::NAN]), Err(TheoryError::NotFinite { .. })));
        assert!(mean_ci95(&[1.0, f64::INFINITY]).is_err());
        assert!(mean_ci95(&[]).is_err());
    }

    #[test]
    fn ci_uses_student_t() {
        // n = 2: df = 1, t = 12.706; values 0, 2 => mean 1, s = sqrt(2).
        let ci = mean_ci95(&[0.0, 2.0]).unwrap();
        let h = 12.706_204_736_174_7 * 2f64.sqrt() / 2f64.sqrt();
        assert!((ci.mean - 1.0).abs() < 1e-15);
        assert!((ci.hi - (1.0 + h)).abs() < 1e-9 && (ci.lo - (1.0 - h)).abs() < 1e-9);
        // n = 5: df = 4, t = 2.776.
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        let ci = mean_ci95(&v).unwrap();
        let s = 2.5f64.sqrt();
        assert!((ci.half_width() - 2.776_445_105 * s / 5f64.sqrt()).abs() < 1e-8);
        assert!(ci.contains(3.0) && !ci.contains(0.0) && ci.is_defined());
        assert_eq!(ci.n, 5);
        // Symmetric about the mean.
        assert!(((ci.hi - ci.mean) - (ci.mean - ci.lo)).abs() < 1e-14);
    }

    #[test]
    fn ci_single_value_is_flagged_undefined() {
        let ci = mean_ci95(&[4.2]).unwrap();
        assert_eq!(ci.mean, 4.2);
        assert_eq!(ci.n, 1);
        assert!(ci.lo.is_nan() && ci.hi.is_nan() && ci.half_width().is_nan());
        assert!(!ci.is_defined() && !ci.contains(4.2));
    }

    #[test]
    fn ci_constant_data_zero_width() {
        let ci = mean_ci95(&[0.5; 4]).unwrap();
        assert_eq!((ci.lo, ci.mean, ci.hi), (0.5, 0.5, 0.5));
    }

    #[test]
    fn noise_free_line_is_exact() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let y: Vec<f64> = x.iter().map(|v| -3.0 * v + 7.0).collect();
        let fit = linear_fit(&x, &y).unwrap();
        assert_eq!(fit.slope, -3.0);
        assert_eq!(fit.intercept, 7.0);
        assert_eq!(fit.slope_ci95, (-3.0, -3.0));
        assert_eq!(fit.slope_std_err, 0.0);
        assert_eq!(fit.r_squared, 1.0);
        assert_eq!(fit.n, 6);
        assert_eq!(slope_sign_significant(&fit), Some(Sign::Negative));
    }

    #[test]
    fn symmetric_noise_known_fit() {
        // y = 2x + 1 plus residuals (+1, -1, -1, +1) which are orthogonal to
        // both 1 and (x - mean x), so the OLS line is exactly 2x + 1.
        let x = [0.0, 1.0, 2.0, 3.0];
        let e = [1.0, -1.0, -1.0, 1.0];
        let y: Vec<f64> = x.iter().zip(e).map(|(xi, ei)| 2.0 * xi + 1.0 + ei).collect();
        let fit = linear_fit(&x, &y).unwrap();
        assert!((fit.slope - 2.0).abs() < 1e-14);
        assert!((fit.intercept - 1.0).abs() < 1e-14);
        // SSR = 4, df = 2, s^2 = 2, Sxx = 5 => se = sqrt(0.4); t(2) = 4.3027.
        let se = 0.4f64.sqrt();
        assert!((fit.slope_std_err - se).abs() < 1e-14);
        let t = 4.302_652_729_749_464;
        assert!((fit.slope_ci95.0 - (2.0 - t * se)).abs() < 1e-9);
        assert!((fit.slope_ci95.1 - (2.0 + t * se)).abs() < 1e-9);
        // y = (2, 2, 4, 8), mean 4: SST = 4 + 4 + 0 + 16 = 24.
        assert!((fit.r_squared - (1.0 - 4.0 / 24.0)).abs() < 1e-14);
        // se_intercept = sqrt(s^2 (1/n + xbar^2 / Sxx)) = sqrt(2 (0.25 + 2.25 / 5)).
        assert!((fit.intercept_std_err - (2.0f64 * (0.25 + 0.45)).sqrt()).abs() < 1e-14);
        // 2 - 4.30 * 0.632 = -0.72 < 0: the interval contains zero, not significant.
        assert!(fit.slope_ci95.0 < 0.0);
        assert_eq!(slope_sign_significant(&fit), None);
    }

    #[test]
    fn significance_positive_and_flat() {
        let x: Vec<f64> = (0..10).map(f64::from).collect();
        let y: Vec<f64> = x.iter().enumerate().map(|(i, v)| 0.5 * v + if i % 2 == 0 { 0.1 } else { -0.1 }).collect();
        let fit = linear_fit(&x, &y).unwrap();
        assert_eq!(slope_sign_significant(&fit), Some(Sign::Positive));
        // Pure alternating noise around a flat line: slope CI contains zero.
        let y2: Vec<f64> = (0..10).map(|i| if i % 2 == 0 { 1.0 } else { -1.0 }).collect();
        let fit2 = linear_fit(&x, &y2).unwrap();
        assert!(fit2.slope_ci95.0 < 0.0 && fit2.slope_ci95.1 > 0.0);
        assert_eq!(slope_sign_significant(&fit2), None);
    }

    #[test]
    fn two_points_exact_but_no_interval() {
        let fit = linear_fit(&[1.0, 3.0], &[2.0, 6.0]).unwrap();
        assert_eq!((fit.slope, fit.intercept), (2.0, 0.0));
        assert!(fit.slope_ci95.0.is_nan() && fit.slope_ci95.1.is_nan());
        assert_eq!(slope_sign_significant(&fit), None);
    }

    #[test]
    fn constant_y_gives_nan_r_squared_and_zero_slope() {
        let fit = linear_fit(&[1.0, 2.0, 3.0], &[5.0, 5.0, 5.0]).unwrap();
        assert_eq!(fit.slope, 0.0);
        assert!(fit.r_squared.is_nan());
        assert_eq!(slope_sign_significant(&fit), None);
    }

    #[test]
    fn linear_fit_errors() {
        assert!(matches!(linear_fit(&[1.0, 2.0], &[1.0]), Err(TheoryError::LengthMismatch { x_len: 2, y_len: 1 })));
        assert!(matches!(linear_fit(&[1.0], &[1.0]), Err(TheoryError::TooFewPoints { needed: 2, got: 1, .. })));
        assert!(matches!(linear_fit(&[2.0, 2.0, 2.0], &[1.0, 2.0, 3.0]), Err(TheoryError::DegenerateAbscissa { .. })));
        assert!(matches!(
            linear_fit(&[1.0, 2.0, 3.0], &[1.0, f64::NAN, 3.0]),
            Err(TheoryError::NotFinite { name: "y", .. })
        ));
        assert!(matches!(
            linear_fit(&[1.0, f64::NEG_INFINITY], &[1.0, 2.0]),
            Err(TheoryError::NotFinite { name: "x", .. })
        ));
    }
}
