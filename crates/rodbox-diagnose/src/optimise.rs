//! The optimisers and intervals of the diagnosis: golden section, Nelder–Mead, the μ parabola,
//! profile-loss intervals and the realisation interval.
//!
//! Why they are kept apart from the stages that call them: each is a small deterministic
//! algorithm with a contract of its own (every evaluated point is returned, a NaN loss is a worst
//! point, an interval is never narrower than the search's resolution), tested here against a
//! brute-force grid oracle, and shared by the direct shear and the wall diagnoses.

use crate::error::DiagnoseError;
use crate::features::mean_var;

/// Golden-section minimisation on [a, b]; returns every evaluated (x, f).
pub fn golden<F>(mut a: f64, mut b: f64, iters: usize, mut f: F) -> Result<Vec<(f64, f64)>, DiagnoseError>
where
    F: FnMut(f64) -> Result<f64, DiagnoseError>,
{
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let mut evals = Vec::new();
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let mut fc = f(c)?;
    let mut fd = f(d)?;
    evals.push((c, fc));
    evals.push((d, fd));
    for _ in 0..iters {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c)?;
            evals.push((c, fc));
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d)?;
            evals.push((d, fd));
        }
    }
    Ok(evals)
}

/// Nelder–Mead minimisation of `f` from `x0`, with an initial simplex of `x0` and `x0` moved by
/// `step[i]` along each axis i, for at most `max_evals` evaluations (reflection 1, expansion 2,
/// contraction 1/2, shrink 1/2). Returns every evaluated (point, f); a NaN f is +∞ (a failed
/// simulation is a worst point). Deterministic: the same f gives the same sequence.
pub fn nelder_mead<F>(
    x0: &[f64],
    step: &[f64],
    max_evals: usize,
    mut f: F,
) -> Result<Vec<(Vec<f64>, f64)>, DiagnoseError>
where
    F: FnMut(&[f64]) -> Result<f64, DiagnoseError>,
{
    let d = x0.len();
    assert_eq!(step.len(), d, "one step per coordinate");
    let mut evals: Vec<(Vec<f64>, f64)> = Vec::new();
    let mut eval = |x: Vec<f64>, evals: &mut Vec<(Vec<f64>, f64)>| -> Result<f64, DiagnoseError> {
        let v = f(&x)?;
        let v = if v.is_nan() { f64::INFINITY } else { v };
        evals.push((x, v));
        Ok(v)
    };
    if max_evals < d + 1 {
        return Ok(evals);
    }
    let mut s: Vec<(Vec<f64>, f64)> = Vec::with_capacity(d + 1);
    for i in 0..=d {
        let mut x = x0.to_vec();
        if i > 0 {
            x[i - 1] += step[i - 1];
        }
        let v = eval(x.clone(), &mut evals)?;
        s.push((x, v));
    }
    let lerp = |a: &[f64], b: &[f64], t: f64| -> Vec<f64> { a.iter().zip(b).map(|(a, b)| a + t * (b - a)).collect() };
    while evals.len() < max_evals {
        s.sort_by(|a, b| a.1.total_cmp(&b.1));
        let c: Vec<f64> = (0..d).map(|k| s[..d].iter().map(|p| p.0[k]).sum::<f64>() / d as f64).collect();
        let w = s[d].clone();
        let xr = lerp(&c, &w.0, -1.0);
        let fr = eval(xr.clone(), &mut evals)?;
        if fr < s[0].1 {
            if evals.len() < max_evals {
                let xe = lerp(&c, &w.0, -2.0);
                let fe = eval(xe.clone(), &mut evals)?;
                s[d] = if fe < fr { (xe, fe) } else { (xr, fr) };
            } else {
                s[d] = (xr, fr);
            }
        } else if fr < s[d - 1].1 {
            s[d] = (xr, fr);
        } else {
            if evals.len() >= max_evals {
                break;
            }
            // contract toward the better of the reflected and the worst point
            let xc = if fr < w.1 { lerp(&c, &xr, 0.5) } else { lerp(&c, &w.0, 0.5) };
            let fc = eval(xc.clone(), &mut evals)?;
            if fc < w.1.min(fr) {
                s[d] = (xc, fc);
            } else {
                // shrink toward the best
                for i in 1..=d {
                    if evals.len() >= max_evals {
                        break;
                    }
                    let x = lerp(&s[0].0, &s[i].0, 0.5);
                    let v = eval(x.clone(), &mut evals)?;
                    s[i] = (x, v);
                }
            }
        }
    }
    Ok(evals)
}

/// The best of the evaluated points `(x, loss)` and the range of x where the loss, interpolated
/// linearly between them, is below `min + delta·max(1, min/dof)` (the candidates' profile
/// threshold: Δχ² scaled by the reduced chi-square).
pub(crate) fn best_and_interval(mut pts: Vec<(f64, f64)>, delta: f64, dof: f64) -> (f64, f64, [f64; 2]) {
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    pts.dedup_by(|a, b| (a.0 - b.0).abs() < 1e-12);
    let (ib, &(xb, fb)) = pts.iter().enumerate().min_by(|a, b| a.1 .1.total_cmp(&b.1 .1)).expect("points");
    let thr = fb + delta * (fb / dof.max(1.0)).max(1.0);
    let mut lo = xb;
    let mut i = ib;
    while i > 0 {
        let (x0, f0) = pts[i - 1];
        let (x1, f1) = pts[i];
        if f0 > thr {
            lo = x1 - (x1 - x0) * (thr - f1) / (f0 - f1).max(1e-12);
            break;
        }
        lo = x0;
        i -= 1;
    }
    let mut hi = xb;
    let mut i = ib;
    while i + 1 < pts.len() {
        let (x0, f0) = pts[i];
        let (x1, f1) = pts[i + 1];
        if f1 > thr {
            hi = x0 + (x1 - x0) * (thr - f0) / (f1 - f0).max(1e-12);
            break;
        }
        hi = x1;
        i += 1;
    }
    (xb, fb, [lo, hi])
}

/// Minimum over x of a least-squares parabola through `(x, loss)` points (x = μ): `(x*, loss*)`,
/// x* clamped to the evaluated range and loss* to [0, the smallest evaluated loss]. With fewer than
/// 3 points, or a parabola that is not convex, the best evaluated point.
pub fn parabola_min(pts: &[(f64, f64)]) -> (f64, f64) {
    let finite: Vec<(f64, f64)> = pts.iter().cloned().filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
    let pts = &finite[..];
    let best = pts.iter().cloned().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap_or((f64::NAN, f64::NAN));
    if pts.len() < 3 {
        return best;
    }
    let n = pts.len() as f64;
    let xm = pts.iter().map(|p| p.0).sum::<f64>() / n;
    // normal equations of y = a + b·t + c·t², t = x − x̄
    let (mut s1, mut s2, mut s3, mut s4, mut y0, mut y1, mut y2) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for &(x, y) in pts {
        let t = x - xm;
        s1 += t;
        s2 += t * t;
        s3 += t * t * t;
        s4 += t * t * t * t;
        y0 += y;
        y1 += y * t;
        y2 += y * t * t;
    }
    let m = [[n, s1, s2], [s1, s2, s3], [s2, s3, s4]];
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(&m);
    if d.abs() < 1e-300 {
        return best;
    }
    let col = |k: usize| {
        let mut q = m;
        for (r, v) in [y0, y1, y2].iter().enumerate() {
            q[r][k] = *v;
        }
        det(&q) / d
    };
    let (a, b, c) = (col(0), col(1), col(2));
    if c <= 0.0 {
        return best;
    }
    let lo = pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
    let hi = pts.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
    let t = (-b / (2.0 * c)).clamp(lo - xm, hi - xm);
    let y = (a + b * t + c * t * t).clamp(0.0, best.1);
    (xm + t, y)
}

/// Linear interpolation in sorted-or-not nodes `(x, y)`, constant beyond the ends.
pub(crate) fn interp(nodes: &[(f64, f64)], x: f64) -> f64 {
    let mut v: Vec<(f64, f64)> = nodes.to_vec();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    match v.iter().position(|p| p.0 >= x) {
        None => v.last().map(|p| p.1).unwrap_or(f64::NAN),
        Some(0) => v[0].1,
        Some(k) => {
            let (a, b) = (v[k - 1], v[k]);
            a.1 + (b.1 - a.1) * (x - a.0) / (b.0 - a.0).max(1e-300)
        }
    }
}

/// Best point of a profile and its interval. `pts` are profile points `(x > 0, loss)`, the loss
/// minimised over μ at x (evaluated, never predicted); `bounds` are points evaluated at whatever μ
/// a search visited (the joint refinement's), upper bounds of the profile at their x. The
/// threshold is `min + Δ·max(1, min/dof)` over both (Δ = `delta_chi2`: 1 for 1 sd, 4 for 2 sd;
/// scaled by the reduced chi-square, so that a fit whose residuals exceed their sd gets a
/// proportionally wider interval). The interval spans every point, profile or bound, below the
/// threshold, and on each side extends by linear interpolation in ln x towards the nearest
/// profile point beyond it (which is above the threshold); with none beyond, it ends at the
/// outermost point below. A bound above the threshold ends nothing: a better μ may exist at its x
/// (a full proof's end-friction case, 0.179: refinement points at poor μ next to the fit 0.168 cut the
/// interval to [0.160, 0.176]). Finally the interval is widened to at least the search's
/// resolution: the log-midpoints from the best point to its profile neighbours (a grid cannot
/// locate a minimum better than that).
pub fn profile_interval(
    pts: Vec<(f64, f64)>,
    bounds: &[(f64, f64)],
    dof: f64,
    delta_chi2: f64,
) -> (f64, f64, [f64; 2]) {
    let ok = |p: &(f64, f64)| p.0 > 0.0 && p.1.is_finite();
    let mut prof: Vec<(f64, f64)> = pts.into_iter().filter(ok).collect();
    // equal magnitudes keep their lowest loss
    prof.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    prof.dedup_by(|a, b| (a.0 - b.0).abs() < 1e-12 * a.0.abs().max(1.0));
    let all: Vec<(f64, f64)> = prof.iter().cloned().chain(bounds.iter().cloned().filter(ok)).collect();
    let Some(&(xb, fb)) = all.iter().min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.total_cmp(&b.0))) else {
        return (f64::NAN, f64::NAN, [f64::NAN, f64::NAN]);
    };
    let thr = fb + delta_chi2 * (fb / dof.max(1.0)).max(1.0);
    let inside = all.iter().filter(|p| p.1 <= thr);
    let first = inside.clone().min_by(|a, b| a.0.total_cmp(&b.0)).copied().unwrap_or((xb, fb));
    let last = inside.max_by(|a, b| a.0.total_cmp(&b.0)).copied().unwrap_or((xb, fb));
    let cross = |(xi, fi): (f64, f64), (xo, fo): (f64, f64)| {
        let (li, lo) = (xi.ln(), xo.ln());
        li + (lo - li) * ((thr - fi) / (fo - fi).max(1e-12)).clamp(0.0, 1.0)
    };
    let below = |x: f64| prof.iter().rev().find(|p| p.0 < x * (1.0 - 1e-12)).copied();
    let above = |x: f64| prof.iter().find(|p| p.0 > x * (1.0 + 1e-12)).copied();
    let lo = below(first.0).map_or(first.0.ln(), |o| cross(first, o));
    let hi = above(last.0).map_or(last.0.ln(), |o| cross(last, o));
    // resolution of the search
    let lb = xb.ln();
    let res_lo = below(xb).map_or(lb, |o| 0.5 * (lb + o.0.ln()));
    let res_hi = above(xb).map_or(lb, |o| 0.5 * (lb + o.0.ln()));
    (xb, fb, [lo.min(res_lo).exp(), hi.max(res_hi).exp()])
}

/// The magnitude interval with the realisation error of the fit: `profile` is the profile-loss
/// interval of the best magnitude `best` (noise, scaled for misfit; see [`profile_interval`]) and
/// `estimates` the magnitudes fitted on other packing seeds (the realisation of the diagnosis's
/// packing moves the fit). In ln(magnitude), with `s` the sample sd of `estimates ∪ {best}`, the
/// realisation half-width is `t₉₇.₅(ν)·√2·s` (ν = the number of estimates; √2 because the
/// recording is one realisation too, as uncertain as the diagnosis's), added in quadrature to
/// each side of the profile interval. With no estimates, or all equal, the profile interval is
/// returned unchanged, so the result is never narrower than it (and so never narrower than the
/// search's resolution).
pub fn realisation_interval(best: f64, profile: [f64; 2], estimates: &[f64]) -> [f64; 2] {
    let mut l: Vec<f64> = estimates.iter().filter(|x| **x > 0.0 && x.is_finite()).map(|x| x.ln()).collect();
    if l.is_empty() || best.is_nan() || best <= 0.0 {
        return profile;
    }
    l.push(best.ln());
    let s = mean_var(&l).1.sqrt();
    // ν ≥ 1: `l` holds the best and at least one estimate
    let w = rodbox_theory::t_critical_95(l.len() - 1).unwrap_or(f64::INFINITY) * std::f64::consts::SQRT_2 * s;
    let (lb, lo, hi) = (best.ln(), profile[0].ln(), profile[1].ln());
    let dlo = ((lb - lo).max(0.0).powi(2) + w * w).sqrt();
    let dhi = ((hi - lb).max(0.0).powi(2) + w * w).sqrt();
    [(lb - dlo).exp(), (lb + dhi).exp()]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The brute-force oracle: the minimum of `f` on a fine grid of [a, b].
    fn grid_min(a: f64, b: f64, f: impl Fn(f64) -> f64) -> (f64, f64) {
        (0..=100_000)
            .map(|i| a + (b - a) * i as f64 / 100_000.0)
            .map(|x| (x, f(x)))
            .fold((f64::NAN, f64::INFINITY), |best, p| if p.1 < best.1 { p } else { best })
    }

    #[test]
    fn golden_section_brackets_the_grid_minimum() {
        let f = |x: f64| (x - 0.37).powi(2) + 0.1 * (x - 0.37).powi(4) + 2.0;
        let (xg, fg) = grid_min(0.1, 1.0, f);
        let ev = golden(0.1, 1.0, 20, |x| Ok(f(x))).unwrap();
        assert_eq!(ev.len(), 22, "two starting points and one per iteration");
        let (x, fx) = ev.iter().cloned().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
        // 20 iterations shrink [0.1, 1] by 0.618^20 ≈ 6.6e-5
        assert!((x - xg).abs() < 1e-4 && fx - fg < 1e-8, "{x} {fx} vs the grid's {xg} {fg}");
    }

    #[test]
    fn nelder_mead_reaches_the_grid_minimum_of_a_tilted_bowl() {
        let f = |x: &[f64]| (x[0] - 0.3).powi(2) + 4.0 * (x[1] + 0.2 - 0.5 * x[0]).powi(2);
        let mut best = (f64::NAN, f64::NAN, f64::INFINITY);
        for i in 0..=400 {
            for j in 0..=400 {
                let x = [-1.0 + 2.0 * i as f64 / 400.0, -1.0 + 2.0 * j as f64 / 400.0];
                let v = f(&x);
                if v < best.2 {
                    best = (x[0], x[1], v);
                }
            }
        }
        let ev = nelder_mead(&[0.8, 0.5], &[0.1, 0.1], 200, |x| Ok(f(x))).unwrap();
        assert!(ev.len() <= 200);
        let (x, v) = ev.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
        assert!((x[0] - best.0).abs() < 0.01 && (x[1] - best.1).abs() < 0.01 && *v <= best.2 + 1e-4, "{x:?} {v}");
        // a NaN loss is a worst point, and the run is deterministic
        let again = nelder_mead(&[0.8, 0.5], &[0.1, 0.1], 200, |x| Ok(f(x))).unwrap();
        assert_eq!(ev, again);
        let nan = nelder_mead(&[0.0], &[1.0], 5, |_| Ok(f64::NAN)).unwrap();
        assert!(nan.iter().all(|e| e.1 == f64::INFINITY));
    }

    #[test]
    fn parabola_min_finds_the_grid_vertex_of_a_parabola() {
        let f = |x: f64| 3.0 + 50.0 * (x - 0.42).powi(2);
        let (xg, fg) = grid_min(0.3, 0.6, f);
        let (x, y) = parabola_min(&[(0.3, f(0.3)), (0.38, f(0.38)), (0.5, f(0.5)), (0.6, f(0.6))]);
        assert!((x - xg).abs() < 1e-5 && (y - fg).abs() < 1e-6, "{x} {y}");
        // a concave set of points gives the best evaluated one
        assert_eq!(parabola_min(&[(0.3, 1.0), (0.4, 2.0), (0.5, 1.5)]), (0.3, 1.0));
    }

    #[test]
    fn profile_interval_matches_the_grid_threshold_crossing() {
        // loss 10 + 40 (ln x − ln 5)² on a log grid: the interval is where the loss is below
        // min + 4 (dof large enough that the reduced chi-square is 1)
        let f = |x: f64| 10.0 + 40.0 * (x.ln() - 5f64.ln()).powi(2);
        let pts: Vec<(f64, f64)> = (0..=400).map(|i| 1.0 + 24.0 * i as f64 / 400.0).map(|x| (x, f(x))).collect();
        let (xb, fb, iv) = profile_interval(pts.clone(), &[], 100.0, 4.0);
        let inside: Vec<f64> =
            (0..=200_000).map(|i| 1.0 + 24.0 * i as f64 / 200_000.0).filter(|&x| f(x) <= fb + 4.0).collect();
        let (lo, hi) = (inside[0], inside[inside.len() - 1]);
        assert!((xb - 5.0).abs() < 0.06, "{xb}");
        assert!((iv[0] - lo).abs() < 1e-2 && (iv[1] - hi).abs() < 1e-2, "{iv:?} vs the grid's [{lo}, {hi}]");
    }

    #[test]
    fn realisation_interval_never_narrows_the_profile() {
        assert_eq!(realisation_interval(2.0, [1.5, 2.5], &[]), [1.5, 2.5]);
        let iv = realisation_interval(2.0, [1.5, 2.5], &[1.8, 2.3]);
        assert!(iv[0] < 1.5 && iv[1] > 2.5, "{iv:?}");
    }
}
