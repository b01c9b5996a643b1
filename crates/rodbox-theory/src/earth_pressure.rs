//! Classical lateral earth-pressure coefficients (Rankine, Coulomb, Jaky).
//!
//! All angles are in **degrees** (every argument name ends in `_deg`).
//! The coefficients are dimensionless ratios of horizontal to vertical
//! effective stress (Rankine, Jaky), or `K = 2 P / (gamma H^2)` for the total
//! thrust `P` per unit wall length on a wall of vertical height `H` (Coulomb).
//!
//! Domain checks are strict: the friction angle `phi_deg` must lie in the open
//! interval `(0, 90)`, the wall friction angle `delta_deg` in `[0, phi_deg]`,
//! and NaN or infinite arguments are rejected with
//! [`TheoryError::NotFinite`](crate::TheoryError::NotFinite).

use crate::error::{check_range_deg, AllowedRange, Result, TheoryError};

const PHI_RANGE: AllowedRange = AllowedRange::open(0.0, 90.0);

fn check_phi(phi_deg: f64) -> Result<()> {
    check_range_deg("phi_deg", phi_deg, PHI_RANGE)
}

fn check_delta(phi_deg: f64, delta_deg: f64) -> Result<()> {
    check_range_deg("delta_deg", delta_deg, AllowedRange::closed(0.0, phi_deg))
}

/// Rankine active coefficient `Ka = tan^2(45 deg - phi/2) = (1 - sin phi) / (1 + sin phi)`.
///
/// Smooth vertical wall, level cohesionless backfill. `phi_deg` is the
/// macroscopic friction angle in degrees, allowed in `(0, 90)`.
///
/// ```
/// let ka = rodbox_theory::rankine_ka(30.0).unwrap();
/// assert!((ka - 1.0 / 3.0).abs() < 1e-12);
/// ```
pub fn rankine_ka(phi_deg: f64) -> Result<f64> {
    check_phi(phi_deg)?;
    let s = phi_deg.to_radians().sin();
    Ok((1.0 - s) / (1.0 + s))
}

/// Rankine passive coefficient `Kp = tan^2(45 deg + phi/2) = (1 + sin phi) / (1 - sin phi) = 1 / Ka`.
///
/// `phi_deg` in degrees, allowed in `(0, 90)`.
///
/// ```
/// let kp = rodbox_theory::rankine_kp(30.0).unwrap();
/// assert!((kp - 3.0).abs() < 1e-12);
/// ```
pub fn rankine_kp(phi_deg: f64) -> Result<f64> {
    check_phi(phi_deg)?;
    let s = phi_deg.to_radians().sin();
    Ok((1.0 + s) / (1.0 - s))
}

/// Jaky's at-rest coefficient for normally consolidated soil, `K0 = 1 - sin phi`.
///
/// `phi_deg` in degrees, allowed in `(0, 90)`.
///
/// ```
/// let k0 = rodbox_theory::jaky_k0(30.0).unwrap();
/// assert!((k0 - 0.5).abs() < 1e-12);
/// ```
pub fn jaky_k0(phi_deg: f64) -> Result<f64> {
    check_phi(phi_deg)?;
    Ok(1.0 - phi_deg.to_radians().sin())
}

/// Coulomb active coefficient for a **vertical** wall and **level** backfill
/// with wall friction angle `delta_deg`:
///
/// ```text
/// Ka = cos^2(phi) / ( cos(delta) * [1 + sqrt( sin(phi + delta) sin(phi) / cos(delta) )]^2 )
/// ```
///
/// This is [`coulomb_ka_general`] with `wall_angle_deg = 0` and
/// `backfill_slope_deg = 0`; for `delta_deg = 0` it equals [`rankine_ka`].
/// Angles in degrees: `phi_deg` in `(0, 90)`, `delta_deg` in `[0, phi_deg]`.
///
/// The value is the *maximum* over planar failure wedges of the wall thrust
/// (checked in the tests by brute-force limit equilibrium).
///
/// # Example: the paper's dense rod packing, phi = 45.9 deg
///
/// ```
/// use rodbox_theory::{coulomb_ka, coulomb_kp, rankine_ka, rankine_kp};
/// let phi = 45.9;
/// let ka_r = rankine_ka(phi).unwrap();
/// let kp_r = rankine_kp(phi).unwrap();
/// let ka_c = coulomb_ka(phi, 2.0 / 3.0 * phi).unwrap();
/// let kp_c = coulomb_kp(phi, 2.0 / 3.0 * phi).unwrap();
/// println!("phi = {phi}: Rankine Ka = {ka_r:.4}, Kp = {kp_r:.3}");
/// println!("Coulomb (delta = 2/3 phi): Ka = {ka_c:.4}, Kp = {kp_c:.2}");
/// // Rankine Ka = 0.1641, Kp = 6.095; Coulomb Ka = 0.1557, Kp = 57.06
/// assert!((ka_r - 0.1641).abs() < 1e-4);
/// assert!((kp_r - 6.095).abs() < 1e-3);
/// assert!((ka_c - 0.1557).abs() < 1e-4);
/// assert!((kp_c - 57.06).abs() < 1e-2);
/// ```
pub fn coulomb_ka(phi_deg: f64, delta_deg: f64) -> Result<f64> {
    coulomb_ka_general(phi_deg, delta_deg, 0.0, 0.0)
}

/// Coulomb passive coefficient for a **vertical** wall and **level** backfill
/// with wall friction angle `delta_deg`:
///
/// ```text
/// Kp = cos^2(phi) / ( cos(delta) * [1 - sqrt( sin(phi + delta) sin(phi) / cos(delta) )]^2 )
/// ```
///
/// This is [`coulomb_kp_general`] with `wall_angle_deg = 0` and
/// `backfill_slope_deg = 0`; for `delta_deg = 0` it equals [`rankine_kp`].
/// Angles in degrees: `phi_deg` in `(0, 90)`, `delta_deg` in `[0, phi_deg]`.
///
/// The value is the *minimum* over planar failure wedges. For passive
/// pressure the planar-wedge assumption is unconservative (it overestimates
/// `Kp`) once `delta` is more than about `phi / 2`, and the classical formula
/// is only meaningful for `delta <= phi`, which is why larger `delta_deg` is
/// rejected. Use a log-spiral solution if accuracy matters there.
///
/// Even inside that domain the planar-wedge thrust is unbounded when
/// `sin(phi + delta) sin(phi) >= cos(delta)` (e.g. `phi = delta = 45.9`);
/// then [`TheoryError::FormulaBreakdown`] is returned.
pub fn coulomb_kp(phi_deg: f64, delta_deg: f64) -> Result<f64> {
    coulomb_kp_general(phi_deg, delta_deg, 0.0, 0.0)
}

fn check_general(phi_deg: f64, delta_deg: f64, wall_angle_deg: f64, backfill_slope_deg: f64) -> Result<()> {
    check_phi(phi_deg)?;
    check_delta(phi_deg, delta_deg)?;
    check_range_deg("wall_angle_deg", wall_angle_deg, AllowedRange::open(-90.0, 90.0))?;
    check_range_deg("backfill_slope_deg", backfill_slope_deg, AllowedRange::closed(-phi_deg, phi_deg))
}

/// General Coulomb active coefficient (Das, *Principles of Foundation
/// Engineering*, notation `theta` = wall angle, `alpha` = backfill slope):
///
/// ```text
///                          cos^2(phi - theta)
/// Ka = ------------------------------------------------------------------------------
///      cos^2(theta) cos(delta + theta) [1 + sqrt( sin(delta + phi) sin(phi - alpha)
///                                                / (cos(delta + theta) cos(theta - alpha)) )]^2
/// ```
///
/// Arguments, all in degrees:
/// * `phi_deg`: soil friction angle, in `(0, 90)`;
/// * `delta_deg`: wall-soil friction angle, in `[0, phi_deg]`;
/// * `wall_angle_deg` (`theta`): inclination of the wall's back face from the
///   vertical, in `(-90, 90)`. **Positive** when the back face leans *away
///   from* the backfill going up (the soil overhangs the heel, enlarging the
///   wedge and the thrust); negative when the wall leans back *onto* the soil;
/// * `backfill_slope_deg` (`alpha`): slope of the backfill surface above the
///   horizontal, positive rising away from the wall, in `[-phi_deg, phi_deg]`.
///
/// `K` is normalised by the wall's **vertical** height: `Pa = Ka gamma H^2 / 2`,
/// and the thrust acts at `delta` to the wall normal.
/// Returns [`TheoryError::FormulaBreakdown`] if a denominator is not positive.
pub fn coulomb_ka_general(phi_deg: f64, delta_deg: f64, wall_angle_deg: f64, backfill_slope_deg: f64) -> Result<f64> {
    check_general(phi_deg, delta_deg, wall_angle_deg, backfill_slope_deg)?;
    let (phi, delta, theta, alpha) =
        (phi_deg.to_radians(), delta_deg.to_radians(), wall_angle_deg.to_radians(), backfill_slope_deg.to_radians());
    let c_dt = (delta + theta).cos();
    let c_ta = (theta - alpha).cos();
    if c_dt <= 0.0 || c_ta <= 0.0 {
        return Err(breakdown(
            "Coulomb Ka",
            "a denominator cosine is not positive",
            phi_deg,
            delta_deg,
            wall_angle_deg,
            backfill_slope_deg,
        ));
    }
    let root = ((delta + phi).sin() * (phi - alpha).sin() / (c_dt * c_ta)).max(0.0).sqrt();
    let num = (phi - theta).cos().powi(2);
    Ok(num / (theta.cos().powi(2) * c_dt * (1.0 + root).powi(2)))
}

/// General Coulomb passive coefficient (same notation and argument
/// conventions as [`coulomb_ka_general`], all angles in degrees):
///
/// ```text
///                          cos^2(phi + theta)
/// Kp = ------------------------------------------------------------------------------
///      cos^2(theta) cos(delta - theta) [1 - sqrt( sin(phi + delta) sin(phi + alpha)
///                                                / (cos(delta - theta) cos(alpha - theta)) )]^2
/// ```
///
/// `Pp = Kp gamma H^2 / 2` with `H` the vertical wall height. The planar-wedge
/// minimum it represents overestimates the true passive resistance for large
/// `delta` (see [`coulomb_kp`]); `delta_deg > phi_deg` is rejected. Returns
/// [`TheoryError::FormulaBreakdown`] when the square-root term reaches 1 (no
/// planar wedge is critical) or a denominator is not positive.
pub fn coulomb_kp_general(phi_deg: f64, delta_deg: f64, wall_angle_deg: f64, backfill_slope_deg: f64) -> Result<f64> {
    check_general(phi_deg, delta_deg, wall_angle_deg, backfill_slope_deg)?;
    let (phi, delta, theta, alpha) =
        (phi_deg.to_radians(), delta_deg.to_radians(), wall_angle_deg.to_radians(), backfill_slope_deg.to_radians());
    let c_dt = (delta - theta).cos();
    let c_at = (alpha - theta).cos();
    let err = |why| breakdown("Coulomb Kp", why, phi_deg, delta_deg, wall_angle_deg, backfill_slope_deg);
    if c_dt <= 0.0 || c_at <= 0.0 {
        return Err(err("a denominator cosine is not positive"));
    }
    let root = ((phi + delta).sin() * (phi + alpha).sin() / (c_dt * c_at)).max(0.0).sqrt();
    if root >= 1.0 - 1e-12 {
        return Err(err("the square-root term reaches 1, so every planar wedge needs an unbounded thrust"));
    }
    let num = (phi + theta).cos().powi(2);
    Ok(num / (theta.cos().powi(2) * c_dt * (1.0 - root).powi(2)))
}

fn breakdown(
    formula: &'static str,
    why: &'static str,
    phi_deg: f64,
    delta_deg: f64,
    wall_angle_deg: f64,
    backfill_slope_deg: f64,
) -> TheoryError {
    TheoryError::FormulaBreakdown {
        formula,
        reason: format!(
            "phi_deg = {phi_deg}, delta_deg = {delta_deg}, wall_angle_deg = {wall_angle_deg}, \
             backfill_slope_deg = {backfill_slope_deg}: {why}"
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute-force planar-wedge limit equilibrium, independent of the closed form.
    ///
    /// Wall of vertical height 1, heel at the origin, soil on the +x side,
    /// unit weight 1. `lean_deg` > 0 tilts the wall top towards +x (over the
    /// soil). Returns `2 P` maximised (active) or minimised (passive) over the
    /// failure-plane angle `rho` measured from the horizontal.
    /// `None` if no planar wedge has a finite positive thrust.
    fn wedge_k(phi_deg: f64, delta_deg: f64, lean_deg: f64, slope_deg: f64, passive: bool) -> Option<f64> {
        let phi = phi_deg.to_radians();
        let delta = delta_deg.to_radians();
        let lean = lean_deg.to_radians();
        let slope = slope_deg.to_radians();
        let b = (lean.tan(), 1.0);
        let w_dir = (lean.sin(), lean.cos()); // along wall, upwards
        let n_w = (lean.cos(), -lean.sin()); // wall normal pointing into soil
        let s = if passive { -1.0 } else { 1.0 };
        // Force of wall on wedge: normal push + friction opposing relative slip.
        let p_hat = (delta.cos() * n_w.0 + s * delta.sin() * w_dir.0, delta.cos() * n_w.1 + s * delta.sin() * w_dir.1);
        let force = |rho: f64| -> Option<f64> {
            let f = (rho.cos(), rho.sin());
            let n_f = (-rho.sin(), rho.cos());
            let r_hat = (phi.cos() * n_f.0 + s * phi.sin() * f.0, phi.cos() * n_f.1 + s * phi.sin() * f.1);
            // Intersection C = t f = B + u (cos slope, sin slope).
            let d = (slope.cos(), slope.sin());
            let den = f.0 * d.1 - f.1 * d.0;
            if den.abs() < 1e-14 {
                return None;
            }
            let t = (b.0 * d.1 - b.1 * d.0) / den;
            let c = (t * f.0, t * f.1);
            let u = if d.0.abs() > 0.5 { (c.0 - b.0) / d.0 } else { (c.1 - b.1) / d.1 };
            if t <= 0.0 || u <= 0.0 {
                return None;
            }
            let weight = 0.5 * (b.0 * c.1 - b.1 * c.0).abs();
            // P p_hat + R r_hat + (0, -W) = 0
            let det = p_hat.0 * r_hat.1 - p_hat.1 * r_hat.0;
            if det.abs() < 1e-12 {
                return None;
            }
            let p = -weight * r_hat.0 / det;
            let r = weight * p_hat.0 / det;
            if !(p.is_finite() && r > 0.0) {
                return None;
            }
            if passive && p <= 0.0 {
                return None;
            }
            Some(p)
        };
        let better = |a: f64, b: f64| if passive { a < b } else { a > b };
        let lo = slope + 1e-9;
        let hi = std::f64::consts::FRAC_PI_2 - lean - 1e-9;
        let n = 20_000;
        let h = (hi - lo) / n as f64;
        let mut best: Option<(usize, f64)> = None;
        for k in 0..=n {
            if let Some(p) = force(lo + k as f64 * h) {
                let improves = match best {
                    None => true,
                    Some((_, bp)) => better(p, bp),
                };
                if improves {
                    best = Some((k, p));
                }
            }
        }
        let (k, _) = best?;
        // Golden-section refinement on the bracketing cell pair.
        let (mut a, mut c) = (lo + (k as f64 - 1.0) * h, lo + (k as f64 + 1.0) * h);
        let val = |rho: f64| force(rho).unwrap_or(if passive { f64::INFINITY } else { f64::NEG_INFINITY });
        let g = (5f64.sqrt() - 1.0) / 2.0;
        for _ in 0..200 {
            let x1 = c - g * (c - a);
            let x2 = a + g * (c - a);
            if better(val(x1), val(x2)) {
                c = x2;
            } else {
                a = x1;
            }
        }
        Some(2.0 * val(0.5 * (a + c)))
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs().max(1.0)
    }

    #[test]
    fn rankine_textbook_phi30() {
        assert!(close(rankine_ka(30.0).unwrap(), 1.0 / 3.0, 1e-14));
        assert!(close(rankine_kp(30.0).unwrap(), 3.0, 1e-14));
    }

    #[test]
    fn rankine_tan_squared_identity_and_reciprocal() {
        for i in 1..90 {
            let phi = i as f64;
            let ka = rankine_ka(phi).unwrap();
            let kp = rankine_kp(phi).unwrap();
            let t = (45.0 - phi / 2.0).to_radians().tan().powi(2);
            assert!(close(ka, t, 1e-12), "phi {phi}");
            assert!(close(ka * kp, 1.0, 1e-12), "phi {phi}");
        }
    }

    #[test]
    fn jaky_values() {
        assert!(close(jaky_k0(30.0).unwrap(), 0.5, 1e-14));
        assert!(close(jaky_k0(45.9).unwrap(), 1.0 - 45.9f64.to_radians().sin(), 1e-14));
        // K0 lies between Ka and 1 for all phi.
        for i in 1..90 {
            let phi = i as f64;
            let k0 = jaky_k0(phi).unwrap();
            assert!(k0 > rankine_ka(phi).unwrap() && k0 < 1.0);
        }
    }

    #[test]
    fn coulomb_reduces_to_rankine_for_zero_wall_friction() {
        for i in 1..90 {
            let phi = i as f64;
            assert!(close(coulomb_ka(phi, 0.0).unwrap(), rankine_ka(phi).unwrap(), 1e-12));
            assert!(close(coulomb_kp(phi, 0.0).unwrap(), rankine_kp(phi).unwrap(), 1e-12));
        }
    }

    #[test]
    fn coulomb_das_table_phi30_delta20() {
        // Das, Principles of Foundation Engineering: Ka = 0.2973, Kp = 6.105.
        let ka = coulomb_ka(30.0, 20.0).unwrap();
        let kp = coulomb_kp(30.0, 20.0).unwrap();
        assert!((ka - 0.2973).abs() < 5e-5, "ka {ka}");
        assert!((kp - 6.105).abs() < 5e-4, "kp {kp}");
    }

    /// Compares closed form and wedge oracle; returns whether a finite value
    /// was checked (false when both agree that the passive thrust is unbounded).
    fn check_against_wedge(phi: f64, delta: f64, theta: f64, alpha: f64) -> bool {
        let ka = coulomb_ka_general(phi, delta, theta, alpha).unwrap();
        // Positive wall_angle_deg in the closed form = wall leaning away
        // from the soil, i.e. lean = -theta in the wedge geometry.
        let ka_w = wedge_k(phi, delta, -theta, alpha, false).expect("active wedge");
        assert!(close(ka, ka_w, 1e-6), "Ka phi {phi} delta {delta} theta {theta} alpha {alpha}: {ka} vs {ka_w}");
        let kp_w = wedge_k(phi, delta, -theta, alpha, true);
        match (coulomb_kp_general(phi, delta, theta, alpha), kp_w) {
            (Ok(kp), Some(kp_w)) => {
                assert!(
                    close(kp, kp_w, 1e-6),
                    "Kp phi {phi} delta {delta} theta {theta} alpha {alpha}: {kp} vs {kp_w}"
                );
                true
            }
            (Err(TheoryError::FormulaBreakdown { .. }), None) => false,
            (kp, kp_w) => {
                panic!("Kp phi {phi} delta {delta} theta {theta} alpha {alpha}: {kp:?} vs {kp_w:?}")
            }
        }
    }

    #[test]
    fn coulomb_matches_brute_force_wedge_vertical_wall() {
        let mut checked = 0;
        for &phi in &[15.8, 20.9, 30.0, 35.0, 40.8, 45.9] {
            for frac in [0.0, 0.25, 0.5, 2.0 / 3.0, 1.0] {
                if check_against_wedge(phi, frac * phi, 0.0, 0.0) {
                    checked += 1;
                }
            }
        }
        // Only phi = delta = 45.9 has an unbounded planar passive wedge.
        assert_eq!(checked, 29);
    }

    #[test]
    fn passive_breakdown_is_reported_not_infinite() {
        let e = coulomb_kp(45.9, 45.9).unwrap_err();
        assert!(matches!(e, TheoryError::FormulaBreakdown { .. }));
        assert!(e.to_string().contains("delta_deg = 45.9"), "{e}");
        assert!(wedge_k(45.9, 45.9, 0.0, 0.0, true).is_none());
    }

    #[test]
    fn coulomb_general_matches_brute_force_wedge() {
        let (mut total, mut checked) = (0, 0);
        for &phi in &[25.0, 35.0, 45.9] {
            for &delta in &[0.0, 0.5 * phi, phi] {
                for &theta in &[-20.0, -10.0, 0.0, 10.0, 20.0] {
                    for &alpha in &[-10.0, 0.0, 10.0, 0.8 * phi] {
                        total += 1;
                        if check_against_wedge(phi, delta, theta, alpha) {
                            checked += 1;
                        }
                    }
                }
            }
        }
        // The finite passive comparison must cover most of the grid.
        assert!(checked * 4 > total * 3, "{checked} of {total}");
    }

    #[test]
    fn coulomb_monotone_in_phi_like_the_paper() {
        // Paper section 5.1: larger phi lowers Ka and raises Kp.
        let mut prev = (f64::INFINITY, 0.0);
        for i in 10..=45 {
            let phi = i as f64;
            let ka = coulomb_ka(phi, 2.0 / 3.0 * phi).unwrap();
            let kp = coulomb_kp(phi, 2.0 / 3.0 * phi).unwrap();
            assert!(ka < prev.0 && kp > prev.1, "phi {phi}");
            prev = (ka, kp);
        }
    }

    #[test]
    fn rejects_bad_phi_and_delta() {
        for bad in [0.0, -1.0, 90.0, 120.0] {
            assert!(matches!(rankine_ka(bad), Err(TheoryError::OutOfRange { name: "phi_deg", .. })));
            assert!(rankine_kp(bad).is_err());
            assert!(jaky_k0(bad).is_err());
            assert!(coulomb_ka(bad, 0.0).is_err());
        }
        assert!(matches!(coulomb_kp(f64::NAN, 0.0), Err(TheoryError::NotFinite { name: "phi_deg", .. })));
        assert!(matches!(coulomb_ka(30.0, f64::INFINITY), Err(TheoryError::NotFinite { name: "delta_deg", .. })));
        assert!(matches!(coulomb_kp(30.0, 31.0), Err(TheoryError::OutOfRange { name: "delta_deg", .. })));
        assert!(matches!(coulomb_ka(30.0, -1.0), Err(TheoryError::OutOfRange { name: "delta_deg", .. })));
        // delta == phi is allowed.
        assert!(coulomb_kp(30.0, 30.0).is_ok());
        assert!(matches!(
            coulomb_ka_general(30.0, 10.0, 0.0, 31.0),
            Err(TheoryError::OutOfRange { name: "backfill_slope_deg", .. })
        ));
        assert!(matches!(
            coulomb_ka_general(30.0, 10.0, 90.0, 0.0),
            Err(TheoryError::OutOfRange { name: "wall_angle_deg", .. })
        ));
    }

    #[test]
    fn error_message_names_argument_value_and_range() {
        let msg = coulomb_kp(30.0, 35.0).unwrap_err().to_string();
        assert_eq!(msg, "delta_deg = 35 is outside the allowed range [0, 30] deg");
        let msg = rankine_ka(95.0).unwrap_err().to_string();
        assert_eq!(msg, "phi_deg = 95 is outside the allowed range (0, 90) deg");
        let msg = jaky_k0(f64::NAN).unwrap_err().to_string();
        assert_eq!(msg, "phi_deg = NaN is not a finite number");
    }
}
