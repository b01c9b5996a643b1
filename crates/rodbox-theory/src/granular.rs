//! Dimensionless numbers of granular flow.

/// Inertial number of a sheared granular material (GDR MiDi 2004),
///
/// ```text
/// I = shear_rate * d / sqrt(pressure / density)
/// ```
///
/// the ratio of the microscopic rearrangement time `d / sqrt(P / rho)` to the
/// macroscopic shear time `1 / shear_rate`. `I < 1e-3` is the quasi-static
/// regime in which a DEM wall test can be compared with limit-equilibrium
/// theory. Use consistent units (SI: `shear_rate` in 1/s, `d` in m,
/// `pressure` in Pa (N/m in 2D with a unit-depth convention is fine as long as
/// `density` matches), `density` in kg/m^3). Pass the shear rate magnitude.
///
/// No validation: `pressure <= 0` or `density <= 0` yields infinity or NaN.
///
/// ```
/// // 6 mm aluminium rods, 1 kPa, shear rate 0.1 1/s.
/// let i = rodbox_theory::inertial_number(0.1, 0.006, 1000.0, 2702.0);
/// assert!((i - 0.1 * 0.006 / (1000.0f64 / 2702.0).sqrt()).abs() < 1e-15);
/// ```
pub fn inertial_number(shear_rate: f64, d: f64, pressure: f64, density: f64) -> f64 {
    shear_rate * d / (pressure / density).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inertial_number_scaling() {
        // Linear in rate and diameter, inverse square root in pressure.
        let base = inertial_number(1.0, 1.0, 1.0, 1.0);
        assert_eq!(base, 1.0);
        assert!((inertial_number(2.0, 3.0, 1.0, 1.0) - 6.0).abs() < 1e-15);
        assert!((inertial_number(1.0, 1.0, 4.0, 1.0) - 0.5).abs() < 1e-15);
        assert!((inertial_number(1.0, 1.0, 1.0, 9.0) - 3.0).abs() < 1e-15);
        assert!(inertial_number(1.0, 1.0, 0.0, 1.0).is_infinite());
    }
}
