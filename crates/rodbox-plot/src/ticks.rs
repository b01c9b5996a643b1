//! Axis tick generation and compact tick-label formatting.
//!
//! Linear axes use "nice" 1-2-5 steps (Heckbert's rule); logarithmic axes put
//! their labelled ticks at decades, falling back to 1-2-5 multiples of a
//! decade when the range is narrower than one decade.

/// Relative tolerance used when deciding whether a tick lies inside a range.
const EPS: f64 = 1e-9;

/// Never generate more ticks than this, whatever the input.
const MAX_TICKS: i64 = 1000;

/// Exact power of ten for integer exponents (division for negative ones keeps
/// `0.1`, `0.01`, ... as close to the decimal value as a double allows).
pub(crate) fn pow10(k: i32) -> f64 {
    if k >= 0 {
        10f64.powi(k)
    } else {
        1.0 / 10f64.powi(-k)
    }
}

/// A "nice" step (1, 2 or 5 times a power of ten) that splits `lo..hi` into
/// roughly `target` intervals.
///
/// Returns `1.0` for a degenerate or non-finite range so callers never loop
/// forever.
///
/// ```
/// assert_eq!(rodbox_plot::nice_step(0.0, 1.0, 5), 0.2);
/// assert_eq!(rodbox_plot::nice_step(0.0, 100.0, 5), 20.0);
/// ```
pub fn nice_step(lo: f64, hi: f64, target: usize) -> f64 {
    let span = (hi - lo).abs();
    if !span.is_finite() || span <= 0.0 {
        return 1.0;
    }
    let raw = span / target.max(1) as f64;
    let exp = raw.log10().floor() as i32;
    let norm = raw / pow10(exp);
    let (mult, exp) = if norm < 1.5 {
        (1.0, exp)
    } else if norm < 3.0 {
        (2.0, exp)
    } else if norm < 7.0 {
        (5.0, exp)
    } else {
        (1.0, exp + 1)
    };
    if exp >= 0 {
        mult * pow10(exp)
    } else {
        mult / pow10(-exp)
    }
}

/// Number of decimals needed to print multiples of `step` exactly
/// (`0.2` -> 1, `2.5` -> 1, `50` -> 0, `5e-5` -> 5).
pub(crate) fn decimals_for_step(step: f64) -> usize {
    if !step.is_finite() || step <= 0.0 {
        return 0;
    }
    for d in 0..15 {
        let scaled = step * pow10(d as i32);
        if (scaled - scaled.round()).abs() <= 1e-6 * scaled.max(1.0) {
            return d;
        }
    }
    15
}

/// Round `v` to `decimals` decimal places (removes `0.30000000000000004`-style
/// noise from `i * step`).
fn clean(v: f64, decimals: usize) -> f64 {
    if decimals == 0 {
        return v.round();
    }
    let scale = pow10(decimals as i32);
    let r = (v * scale).round() / scale;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

/// Multiples of `step` inside `lo..=hi` (with a small tolerance at both ends).
pub(crate) fn ticks_with_step(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite() && step.is_finite()) || step <= 0.0 || hi < lo {
        return Vec::new();
    }
    let i0 = (lo / step - EPS).ceil();
    let i1 = (hi / step + EPS).floor();
    if !(i0.is_finite() && i1.is_finite()) || i1 - i0 > MAX_TICKS as f64 {
        return Vec::new();
    }
    let decimals = decimals_for_step(step);
    let (i0, i1) = (i0 as i64, i1 as i64);
    (i0..=i1).map(|i| clean(i as f64 * step, decimals)).collect()
}

/// Round a range outwards to multiples of `step`.
pub(crate) fn expand_to_step(lo: f64, hi: f64, step: f64) -> (f64, f64) {
    let decimals = decimals_for_step(step);
    let a = clean((lo / step + EPS).floor() * step, decimals);
    let b = clean((hi / step - EPS).ceil() * step, decimals);
    (a, b)
}

/// Nice 1-2-5 ticks covering `lo..=hi` with roughly `target` intervals.
///
/// Tick values are rounded to the step's decimals, so `0..1` gives exactly
/// `[0.0, 0.2, 0.4, 0.6, 0.8, 1.0]`. Only ticks inside the range are returned.
///
/// ```
/// assert_eq!(rodbox_plot::nice_ticks(0.0, 1.0, 5), vec![0.0, 0.2, 0.4, 0.6, 0.8, 1.0]);
/// ```
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    let (lo, hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
    ticks_with_step(lo, hi, nice_step(lo, hi, target))
}

/// Ticks for a log10 axis over `lo..=hi` (both must be positive).
///
/// Decades (`0.1, 1, 10, 100`, ...) when the range holds at least three;
/// otherwise 1-2-5 multiples of decades, otherwise every integer multiple.
/// Returns an empty vector for non-positive or non-finite input.
///
/// ```
/// assert_eq!(rodbox_plot::log_ticks(0.1, 100.0), vec![0.1, 1.0, 10.0, 100.0]);
/// ```
pub fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let (lo, hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
    if !(lo > 0.0 && hi.is_finite()) {
        return Vec::new();
    }
    let decades = log_multiples(lo, hi, &[1.0]);
    if decades.len() >= 3 {
        return decades;
    }
    let one_two_five = log_multiples(lo, hi, &[1.0, 2.0, 5.0]);
    if one_two_five.len() >= 2 {
        return one_two_five;
    }
    log_multiples(lo, hi, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0])
}

/// Minor (unlabelled) ticks for a log axis: 2..9 times each decade, only when
/// the labelled ticks are the decades themselves.
pub(crate) fn log_minor_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let major = log_ticks(lo, hi);
    let decades_only = major.windows(2).all(|w| (w[1] / w[0] - 10.0).abs() < 1e-6);
    if major.len() < 2 || !decades_only {
        return Vec::new();
    }
    log_multiples(lo, hi, &[2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0])
}

/// `m * 10^k` for every `m` in `mults` and every decade `k`, inside `lo..=hi`.
fn log_multiples(lo: f64, hi: f64, mults: &[f64]) -> Vec<f64> {
    let k0 = lo.log10().floor() as i32;
    let k1 = hi.log10().ceil() as i32;
    if k1 - k0 > 600 {
        return Vec::new();
    }
    let mut out = Vec::new();
    for k in k0..=k1 {
        for &m in mults {
            let v = if k >= 0 { m * pow10(k) } else { m / pow10(-k) };
            if v >= lo * (1.0 - EPS) && v <= hi * (1.0 + EPS) {
                out.push(v);
            }
        }
    }
    out
}

/// Compact label for a tick value on an axis with the given `step`.
///
/// Uses just enough decimals for the step (`0.2` not `0.20000000000000001`),
/// prints `0.0` rather than `-0.0`, and switches to `1e-5` / `2.5e6` notation for
/// very small or very large magnitudes.
///
/// ```
/// assert_eq!(rodbox_plot::format_tick(0.30000000000000004, 0.1), "0.3");
/// assert_eq!(rodbox_plot::format_tick(-0.0, 0.5), "0.0");
/// assert_eq!(rodbox_plot::format_tick(2000.0, 500.0), "2000");
/// ```
pub fn format_tick(v: f64, step: f64) -> String {
    if !v.is_finite() {
        return String::new();
    }
    let decimals = decimals_for_step(step);
    let v = clean(v, decimals);
    let a = v.abs();
    if a == 0.0 {
        return format!("{:.decimals$}", 0.0);
    }
    if !(1e-4..1e6).contains(&a) {
        // Shortest round-trip scientific form of the cleaned value.
        return format!("{v:e}");
    }
    format!("{v:.decimals$}")
}

/// Label for a tick on a log axis: the decimals the value itself needs.
pub(crate) fn format_log_tick(v: f64) -> String {
    if !(v.is_finite() && v > 0.0) {
        return String::new();
    }
    let k = (v.log10() + EPS).floor() as i32;
    format_tick(v, pow10(k))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_range_gives_fifths() {
        assert_eq!(nice_ticks(0.0, 1.0, 5), vec![0.0, 0.2, 0.4, 0.6, 0.8, 1.0]);
        let labels: Vec<String> = nice_ticks(0.0, 1.0, 5).iter().map(|&v| format_tick(v, 0.2)).collect();
        assert_eq!(labels, ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
    }

    #[test]
    fn awkward_range_gives_half_steps() {
        assert_eq!(nice_step(0.37, 2.9, 5), 0.5);
        assert_eq!(nice_ticks(0.37, 2.9, 5), vec![0.5, 1.0, 1.5, 2.0, 2.5]);
        assert_eq!(expand_to_step(0.37, 2.9, 0.5), (0.0, 3.0));
    }

    #[test]
    fn steps_are_one_two_five() {
        for &(lo, hi) in &[(0.0, 7.3), (-3.0, 45.0), (1e-6, 3e-6), (100.0, 1e5), (-1.0, -0.2)] {
            let s = nice_step(lo, hi, 5);
            let e = s.log10().floor();
            let m = s / 10f64.powf(e);
            assert!([1.0, 2.0, 5.0].iter().any(|&n| (m - n).abs() < 1e-9), "step {s} for {lo}..{hi}");
            let t = nice_ticks(lo, hi, 5);
            assert!((3..=12).contains(&t.len()), "{t:?}");
        }
    }

    #[test]
    fn no_float_noise_in_ticks() {
        for v in nice_ticks(0.0, 0.9, 9) {
            let s = format!("{v}");
            assert!(s.len() <= 3, "{s}");
        }
        assert_eq!(format_tick(0.1 + 0.2, 0.1), "0.3");
        assert_eq!(format_tick(-0.0, 1.0), "0");
        assert_eq!(format_tick(-1e-17, 0.2), "0.0");
        assert_eq!(format_tick(12.5, 2.5), "12.5");
    }

    #[test]
    fn extreme_magnitudes_use_exponents() {
        assert_eq!(format_tick(3e-5, 1e-5), "3e-5");
        assert_eq!(format_tick(2.5e7, 5e6), "2.5e7");
    }

    #[test]
    fn negative_ranges() {
        assert_eq!(nice_ticks(-1.0, 1.0, 4), vec![-1.0, -0.5, 0.0, 0.5, 1.0]);
        assert_eq!(nice_ticks(1.0, -1.0, 4), vec![-1.0, -0.5, 0.0, 0.5, 1.0]);
    }

    #[test]
    fn degenerate_input_does_not_hang() {
        assert_eq!(nice_step(1.0, 1.0, 5), 1.0);
        assert!(nice_ticks(f64::NAN, 1.0, 5).is_empty());
        assert!(nice_ticks(0.0, f64::INFINITY, 5).is_empty());
        assert!(nice_ticks(0.0, 1e300, 0).len() <= 1001);
    }

    #[test]
    fn log_decades() {
        assert_eq!(log_ticks(0.1, 100.0), vec![0.1, 1.0, 10.0, 100.0]);
        assert_eq!(log_ticks(0.05, 300.0), vec![0.1, 1.0, 10.0, 100.0]);
        let labels: Vec<String> = log_ticks(0.001, 1000.0).into_iter().map(format_log_tick).collect();
        assert_eq!(labels, ["0.001", "0.01", "0.1", "1", "10", "100", "1000"]);
        let minor = log_minor_ticks(1.0, 100.0);
        assert_eq!(minor.len(), 16);
        assert_eq!(minor[0], 2.0);
    }

    #[test]
    fn narrow_log_range_falls_back_to_1_2_5() {
        assert_eq!(log_ticks(1.0, 10.0), vec![1.0, 2.0, 5.0, 10.0]);
        assert!(log_minor_ticks(1.0, 10.0).is_empty());
        assert_eq!(log_ticks(1.5, 8.0), vec![2.0, 5.0]);
        assert_eq!(log_ticks(2.5, 4.5), vec![3.0, 4.0]);
        assert!(log_minor_ticks(1.5, 8.0).is_empty());
        assert!(log_ticks(0.0, 10.0).is_empty());
        assert!(log_ticks(-1.0, 10.0).is_empty());
    }
}
