//! Student's t distribution: CDF and quantile, computed from the regularised
//! incomplete beta function (no tables, so any `df > 0` works, including
//! fractional values).

use crate::error::{check_finite, check_range, AllowedRange, Result, TheoryError};

/// Natural log of the gamma function for `x > 0` (Lanczos, g = 7, n = 9;
/// relative error around 1e-15).
fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const COEF: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection formula.
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = COEF[0];
    let t = x + G + 0.5;
    for (i, c) in COEF.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Continued fraction for the incomplete beta function (modified Lentz).
fn beta_cf(a: f64, b: f64, x: f64) -> f64 {
    const MAX_IT: usize = 100_000;
    const EPS: f64 = 1e-16;
    const TINY: f64 = 1e-300;
    let qab = a + b;
    let qap = a + 1.0;
    let qam = a - 1.0;
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..=MAX_IT {
        let m = m as f64;
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < EPS {
            break;
        }
    }
    h
}

/// Regularised incomplete beta function `I_x(a, b)` for `a, b > 0`, `x` in `[0, 1]`.
fn inc_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_bt = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    let bt = ln_bt.exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        bt * beta_cf(a, b, x) / a
    } else {
        1.0 - bt * beta_cf(b, a, 1.0 - x) / b
    }
}

/// Upper tail `P(T > t)` for `t >= 0`, computed directly for accuracy.
fn upper_tail(t: f64, df: f64) -> f64 {
    0.5 * inc_beta(0.5 * df, 0.5, df / (df + t * t))
}

fn check_df(df: f64) -> Result<()> {
    check_finite("df", df)?;
    if df > 0.0 {
        Ok(())
    } else {
        Err(TheoryError::OutOfRange {
            name: "df",
            value: df,
            allowed: AllowedRange { lo: 0.0, hi: f64::INFINITY, lo_inclusive: false, hi_inclusive: false },
            unit: "",
        })
    }
}

/// Cumulative distribution function `P(T <= t)` of Student's t with `df`
/// degrees of freedom (`df > 0`, finite; need not be an integer).
pub fn student_t_cdf(t: f64, df: f64) -> Result<f64> {
    check_df(df)?;
    if t.is_nan() {
        return Err(TheoryError::NotFinite { name: "t", value: t });
    }
    if t == f64::INFINITY {
        return Ok(1.0);
    }
    if t == f64::NEG_INFINITY {
        return Ok(0.0);
    }
    let tail = upper_tail(t.abs(), df);
    Ok(if t >= 0.0 { 1.0 - tail } else { tail })
}

/// Quantile (inverse CDF) of Student's t: the `t` with `P(T <= t) = p`.
///
/// `p` must lie in the open interval `(0, 1)`, `df > 0` and finite. Solved by
/// bisection on the upper tail to full double precision, so it is exact to
/// about 1e-13 relative. For example the two-sided 95 % critical values
/// (`p = 0.975`) are 12.706 (df = 1), 4.303 (df = 2), 2.776 (df = 4),
/// tending to 1.960 as `df` grows.
pub fn student_t_quantile(p: f64, df: f64) -> Result<f64> {
    check_range("p", p, AllowedRange::open(0.0, 1.0))?;
    check_df(df)?;
    if p == 0.5 {
        return Ok(0.0);
    }
    let (target, sign) = if p > 0.5 { (1.0 - p, 1.0) } else { (p, -1.0) };
    // Bracket: upper_tail is decreasing in t from 0.5 at t = 0.
    let mut lo = 0.0_f64;
    let mut hi = 1.0_f64;
    while upper_tail(hi, df) > target {
        lo = hi;
        hi *= 2.0;
        if !hi.is_finite() {
            return Ok(sign * f64::INFINITY);
        }
    }
    for _ in 0..2000 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if upper_tail(mid, df) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(sign * 0.5 * (lo + hi))
}

/// Two-sided 95 % critical value `t_{0.975, df}` for integer degrees of
/// freedom (`df >= 1`). `t_critical_95(1) = 12.706`, `t_critical_95(2) = 4.303`,
/// `t_critical_95(4) = 2.776`.
pub fn t_critical_95(df: usize) -> Result<f64> {
    if df == 0 {
        return Err(TheoryError::OutOfRange {
            name: "df",
            value: 0.0,
            allowed: AllowedRange { lo: 1.0, hi: f64::INFINITY, lo_inclusive: true, hi_inclusive: false },
            unit: "",
        });
    }
    student_t_quantile(0.975, df as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ln_gamma_known_values() {
        assert!((ln_gamma(1.0)).abs() < 1e-14);
        assert!((ln_gamma(2.0)).abs() < 1e-14);
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-13);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-14);
        assert!((ln_gamma(100.5) - 361.435_540_467_777_6).abs() < 1e-9);
    }

    #[test]
    fn cauchy_df1_closed_form() {
        // df = 1 is the Cauchy distribution: F(t) = 1/2 + atan(t)/pi.
        for &p in &[0.6, 0.9, 0.975, 0.995, 0.1] {
            let exact = (std::f64::consts::PI * (p - 0.5)).tan();
            let q = student_t_quantile(p, 1.0).unwrap();
            assert!((q - exact).abs() < 1e-10 * exact.abs().max(1.0), "p {p}: {q} vs {exact}");
        }
        assert!((t_critical_95(1).unwrap() - 12.706_204_736).abs() < 1e-8);
    }

    #[test]
    fn df2_closed_form() {
        // df = 2: t = (2p - 1) / sqrt(2 p (1 - p)).
        for &p in &[0.7f64, 0.95, 0.975, 0.999] {
            let exact = (2.0 * p - 1.0) / (2.0 * p * (1.0 - p)).sqrt();
            let q = student_t_quantile(p, 2.0).unwrap();
            assert!((q - exact).abs() < 1e-11 * exact, "p {p}: {q} vs {exact}");
        }
        assert!((t_critical_95(2).unwrap() - 4.302_652_73).abs() < 1e-8);
    }

    #[test]
    fn textbook_table_values() {
        // Standard two-sided 95 % t table.
        let table = [
            (3, 3.182_446_305),
            (4, 2.776_445_105),
            (5, 2.570_581_836),
            (10, 2.228_138_852),
            (20, 2.085_963_447),
            (30, 2.042_272_456),
            (100, 1.983_971_519),
        ];
        for (df, t) in table {
            let q = t_critical_95(df).unwrap();
            assert!((q - t).abs() < 1e-8, "df {df}: {q} vs {t}");
        }
    }

    #[test]
    fn large_df_tends_to_normal() {
        let z = 1.959_963_984_540_054;
        let q = student_t_quantile(0.975, 1e8).unwrap();
        assert!((q - z).abs() < 1e-6, "{q}");
        // Cornish-Fisher: t ~ z + (z^3 + z) / (4 df).
        let df = 1e4;
        let cf = z + (z.powi(3) + z) / (4.0 * df);
        assert!((student_t_quantile(0.975, df).unwrap() - cf).abs() < 1e-7);
    }

    #[test]
    fn cdf_inverts_quantile_and_is_symmetric() {
        for &df in &[0.5, 1.0, 3.0, 7.5, 29.0, 300.0] {
            for &p in &[0.001, 0.05, 0.3, 0.5, 0.8, 0.975, 0.9999] {
                let q = student_t_quantile(p, df).unwrap();
                let back = student_t_cdf(q, df).unwrap();
                assert!((back - p).abs() < 1e-12, "df {df} p {p}");
                let qm = student_t_quantile(1.0 - p, df).unwrap();
                assert!((q + qm).abs() < 1e-9 * q.abs().max(1.0));
            }
        }
    }

    #[test]
    fn rejects_bad_arguments() {
        assert!(student_t_quantile(0.0, 3.0).is_err());
        assert!(student_t_quantile(1.0, 3.0).is_err());
        assert!(student_t_quantile(f64::NAN, 3.0).is_err());
        assert!(student_t_quantile(0.9, 0.0).is_err());
        assert!(student_t_quantile(0.9, f64::INFINITY).is_err());
        assert!(t_critical_95(0).is_err());
        assert!(student_t_cdf(f64::NAN, 2.0).is_err());
        assert_eq!(student_t_cdf(f64::INFINITY, 2.0).unwrap(), 1.0);
    }
}
