//! Mohr-Coulomb failure-envelope fits, `tau = sigma tan(phi) + c`.
//!
//! Used to turn shear-box peak (or critical-state) points into the
//! macroscopic friction angle that feeds the earth-pressure formulas, as the
//! paper does for its rod assembly (`tau_f = sigma tan 45.9 deg`, eq. 4).
//! Units are whatever the caller passes: `sigma` and `tau` must share a unit
//! and `c` comes out in that unit. Angles are returned in degrees.

use serde::{Deserialize, Serialize};

use crate::error::{Result, TheoryError};
use crate::stats::{check_all_finite, ols};

/// Least-squares envelope `tau = sigma tan(phi) + c`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MohrCoulombFit {
    /// Friction angle `atan(slope)` in degrees (negative if `tau` falls with `sigma`).
    pub phi_deg: f64,
    /// Cohesive intercept, in the units of `tau`.
    pub c: f64,
    /// Coefficient of determination `1 - SS_res / SS_tot` (NaN if all `tau` equal).
    pub r_squared: f64,
    /// Standard error of `phi_deg` in degrees (delta method:
    /// `se(slope) / (1 + slope^2)`, converted); NaN when `n == 2`.
    pub phi_std_err_deg: f64,
    /// Standard error of `c`, in the units of `tau`; NaN when `n == 2`.
    pub c_std_err: f64,
    /// Number of points.
    pub n: usize,
}

/// Fits `tau = sigma tan(phi) + c` to `(sigma, tau)` points by ordinary least
/// squares on `tau`.
///
/// Errors: fewer than 2 points, non-finite values, all `sigma` equal.
/// With exactly 2 points the line is exact and the standard errors are NaN.
///
/// ```
/// use rodbox_theory::fit_mohr_coulomb;
/// let t = 30f64.to_radians().tan();
/// let pts: Vec<(f64, f64)> = [10.0, 20.0, 40.0].iter().map(|&s| (s, s * t + 5.0)).collect();
/// let fit = fit_mohr_coulomb(&pts).unwrap();
/// assert!((fit.phi_deg - 30.0).abs() < 1e-12 && (fit.c - 5.0).abs() < 1e-12);
/// ```
pub fn fit_mohr_coulomb(points: &[(f64, f64)]) -> Result<MohrCoulombFit> {
    let (sigma, tau): (Vec<f64>, Vec<f64>) = points.iter().copied().unzip();
    let o = ols("fit_mohr_coulomb", ("sigma", "tau"), &sigma, &tau)?;
    Ok(MohrCoulombFit {
        phi_deg: o.slope.atan().to_degrees(),
        c: o.intercept,
        r_squared: o.r_squared,
        phi_std_err_deg: (o.se_slope / (1.0 + o.slope * o.slope)).to_degrees(),
        c_std_err: o.se_intercept,
        n: o.n,
    })
}

/// Least-squares envelope through the origin, `tau = sigma tan(phi)` (`c = 0`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OriginFit {
    /// Friction angle in degrees.
    pub phi_deg: f64,
    /// **Uncentred** coefficient of determination `1 - SS_res / sum(tau^2)`,
    /// the appropriate measure for a model without intercept. It is not
    /// comparable with the centred `r_squared` of [`MohrCoulombFit`] (it is
    /// usually larger). NaN if all `tau` are zero.
    pub r_squared: f64,
    /// Standard error of `phi_deg` in degrees (delta method), from
    /// `n - 1` degrees of freedom; NaN when `n == 1`.
    pub phi_std_err_deg: f64,
    /// Number of points.
    pub n: usize,
}

/// Fits `tau = sigma tan(phi)` through the origin: `tan(phi) = sum(sigma tau) / sum(sigma^2)`.
///
/// Errors: no points, non-finite values, all `sigma` zero.
/// With one point the fit is exact and the standard error is NaN.
pub fn fit_through_origin(points: &[(f64, f64)]) -> Result<OriginFit> {
    let n = points.len();
    if n < 1 {
        return Err(TheoryError::TooFewPoints { what: "fit_through_origin", needed: 1, got: n });
    }
    let (sigma, tau): (Vec<f64>, Vec<f64>) = points.iter().copied().unzip();
    check_all_finite("sigma", &sigma)?;
    check_all_finite("tau", &tau)?;
    let sxx: f64 = sigma.iter().map(|s| s * s).sum();
    if sxx == 0.0 {
        return Err(TheoryError::DegenerateAbscissa { what: "fit_through_origin", name: "sigma", detail: "zero" });
    }
    let sxy: f64 = sigma.iter().zip(&tau).map(|(s, t)| s * t).sum();
    let slope = sxy / sxx;
    let ssr: f64 = sigma.iter().zip(&tau).map(|(s, t)| (t - slope * s).powi(2)).sum();
    let syy: f64 = tau.iter().map(|t| t * t).sum();
    let r_squared = if syy == 0.0 { f64::NAN } else { 1.0 - ssr / syy };
    let phi_std_err_deg = if n > 1 {
        let se = (ssr / (n - 1) as f64 / sxx).sqrt();
        (se / (1.0 + slope * slope)).to_degrees()
    } else {
        f64::NAN
    };
    Ok(OriginFit { phi_deg: slope.atan().to_degrees(), r_squared, phi_std_err_deg, n })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's normal stresses (kg/cm^2) on the 45.9 deg envelope.
    fn paper_points(c: f64) -> Vec<(f64, f64)> {
        let t = 45.9f64.to_radians().tan();
        [27.24, 54.48, 108.96, 217.93].iter().map(|&s| (s, s * t + c)).collect()
    }

    #[test]
    fn exact_envelope_recovered() {
        let fit = fit_mohr_coulomb(&paper_points(0.0)).unwrap();
        assert!((fit.phi_deg - 45.9).abs() < 1e-10);
        assert!(fit.c.abs() < 1e-10);
        assert!((fit.r_squared - 1.0).abs() < 1e-14);
        assert!(fit.phi_std_err_deg < 1e-8 && fit.c_std_err < 1e-8);
        assert_eq!(fit.n, 4);
        let fit = fit_mohr_coulomb(&paper_points(3.5)).unwrap();
        assert!((fit.phi_deg - 45.9).abs() < 1e-10 && (fit.c - 3.5).abs() < 1e-10);
        let o = fit_through_origin(&paper_points(0.0)).unwrap();
        assert!((o.phi_deg - 45.9).abs() < 1e-10);
        assert!((o.r_squared - 1.0).abs() < 1e-14);
        assert!(o.phi_std_err_deg < 1e-8);
    }

    #[test]
    fn symmetric_scatter_known_fit_and_errors() {
        // tau = sigma + 2 with residuals (+1, -1, -1, +1) at sigma = 1..4:
        // orthogonal to 1 and to (sigma - 2.5), so slope 1 (phi = 45), c = 2.
        let e = [1.0, -1.0, -1.0, 1.0];
        let pts: Vec<(f64, f64)> = (1..=4).zip(e).map(|(s, ei)| (f64::from(s), f64::from(s) + 2.0 + ei)).collect();
        let fit = fit_mohr_coulomb(&pts).unwrap();
        assert!((fit.phi_deg - 45.0).abs() < 1e-12);
        assert!((fit.c - 2.0).abs() < 1e-12);
        // s^2 = 4 / 2 = 2, Sxx = 5: se(slope) = sqrt(0.4); d phi / d slope = 1/2 at slope 1.
        let se_phi = (0.4f64.sqrt() / 2.0).to_degrees();
        assert!((fit.phi_std_err_deg - se_phi).abs() < 1e-12);
        // se(c) = sqrt(2 (1/4 + 2.5^2 / 5)) = sqrt(3).
        assert!((fit.c_std_err - 3f64.sqrt()).abs() < 1e-12);
        // SST: tau = (4, 3, 4, 7), mean 4.5 => 0.25 + 2.25 + 0.25 + 6.25 = 9.
        assert!((fit.r_squared - (1.0 - 4.0 / 9.0)).abs() < 1e-14);
    }

    #[test]
    fn origin_fit_known_values() {
        // tau = (1, 3) at sigma = (1, 1): slope = 4/2 = 2, SSR = 2, sum tau^2 = 10.
        let o = fit_through_origin(&[(1.0, 1.0), (1.0, 3.0)]).unwrap();
        assert!((o.phi_deg - 2f64.atan().to_degrees()).abs() < 1e-12);
        assert!((o.r_squared - 0.8).abs() < 1e-14);
        // se(slope) = sqrt(SSR / (n-1) / Sxx) = 1; d phi = 1 / (1 + 4).
        assert!((o.phi_std_err_deg - 0.2f64.to_degrees()).abs() < 1e-12);
        // Single point is exact, std err undefined.
        let o1 = fit_through_origin(&[(2.0, 2.0)]).unwrap();
        assert!((o1.phi_deg - 45.0).abs() < 1e-12);
        assert!(o1.phi_std_err_deg.is_nan());
        assert_eq!(o1.n, 1);
    }

    #[test]
    fn origin_fit_allows_equal_sigma_but_general_fit_does_not() {
        let pts = [(2.0, 1.0), (2.0, 1.2)];
        assert!(fit_through_origin(&pts).is_ok());
        assert!(matches!(fit_mohr_coulomb(&pts), Err(TheoryError::DegenerateAbscissa { name: "sigma", .. })));
    }

    #[test]
    fn two_points_exact_with_nan_errors() {
        let fit = fit_mohr_coulomb(&[(0.0, 1.0), (1.0, 2.0)]).unwrap();
        assert!((fit.phi_deg - 45.0).abs() < 1e-12 && (fit.c - 1.0).abs() < 1e-12);
        assert!(fit.phi_std_err_deg.is_nan() && fit.c_std_err.is_nan());
    }

    #[test]
    fn fit_errors() {
        assert!(matches!(fit_mohr_coulomb(&[(1.0, 1.0)]), Err(TheoryError::TooFewPoints { needed: 2, got: 1, .. })));
        assert!(matches!(fit_through_origin(&[]), Err(TheoryError::TooFewPoints { needed: 1, got: 0, .. })));
        assert!(matches!(
            fit_through_origin(&[(0.0, 1.0), (0.0, 2.0)]),
            Err(TheoryError::DegenerateAbscissa { detail: "zero", .. })
        ));
        assert!(matches!(
            fit_mohr_coulomb(&[(1.0, 1.0), (f64::NAN, 2.0)]),
            Err(TheoryError::NotFinite { name: "sigma", .. })
        ));
        assert!(matches!(
            fit_mohr_coulomb(&[(1.0, 1.0), (2.0, f64::INFINITY)]),
            Err(TheoryError::NotFinite { name: "tau", .. })
        ));
        assert!(matches!(fit_through_origin(&[(1.0, f64::NAN)]), Err(TheoryError::NotFinite { name: "tau", .. })));
    }
}
