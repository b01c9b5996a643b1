//! Typed input errors with the field, the value and the allowed range.

use crate::Real;

/// An input value that rodbox refuses, with everything a user needs to fix it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum InputError {
    /// A number outside its allowed range (or not finite).
    #[error("`{field}` = {value} is out of range: allowed {allowed}")]
    OutOfRange {
        /// Dotted path of the field, e.g. `material.kn`.
        field: String,
        /// The value given.
        value: Real,
        /// Human-readable allowed range, e.g. `> 0 N/m` or `[0, 10]`.
        allowed: String,
    },
    /// Two particles overlap more than the tolerance at the start of a run.
    #[error(
        "rods {} and {} (1-based, in input order: the data rows of a packing CSV) overlap by {overlap:.3e} m at start (tolerance {tolerance:.3e} m)",
        i + 1,
        j + 1
    )]
    InitialOverlap {
        /// First particle index (0-based; messages print it 1-based).
        i: usize,
        /// Second particle index (0-based).
        j: usize,
        /// Overlap (m).
        overlap: Real,
        /// Allowed overlap (m).
        tolerance: Real,
    },
    /// A particle overlaps a wall more than the tolerance at the start of a run.
    #[error(
        "rod {} (1-based, in input order: the data rows of a packing CSV) overlaps wall `{wall}` by {overlap:.3e} m at start (tolerance {tolerance:.3e} m)",
        particle + 1
    )]
    WallOverlap {
        /// Particle index (0-based; messages print it 1-based).
        particle: usize,
        /// Wall name.
        wall: String,
        /// Overlap (m).
        overlap: Real,
        /// Allowed overlap (m).
        tolerance: Real,
    },
    /// The requested time step exceeds the stability limit.
    #[error("time step dt = {dt:.4e} s exceeds the stable limit {limit:.4e} s (estimated from masses and stiffnesses); use dt <= {limit:.4e} s or leave dt unset")]
    UnstableTimeStep {
        /// Requested time step (s).
        dt: Real,
        /// Estimated critical time step (s).
        limit: Real,
    },
    /// Anything else that is structurally wrong with the input.
    #[error("invalid input `{field}`: {message}")]
    Invalid {
        /// Field path.
        field: String,
        /// What is wrong.
        message: String,
    },
}

/// Refuses a value that is not finite or not strictly positive.
pub fn check_positive(field: &str, value: Real, unit: &str) -> Result<(), InputError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(InputError::OutOfRange {
            field: field.to_string(),
            value,
            allowed: format!("> 0 {unit} (finite)").trim_end().to_string(),
        })
    }
}

/// Refuses a value that is not finite or outside `[lo, hi]`.
pub fn check_range(field: &str, value: Real, lo: Real, hi: Real, unit: &str) -> Result<(), InputError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(InputError::OutOfRange {
            field: field.to_string(),
            value,
            allowed: format!("[{lo}, {hi}] {unit}").trim_end().to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn particle_numbers_in_messages_are_1_based() {
        let e = InputError::InitialOverlap { i: 0, j: 4, overlap: 1e-3, tolerance: 1e-4 };
        assert!(e.to_string().starts_with("rods 1 and 5 (1-based"), "{e}");
        let e = InputError::WallOverlap { particle: 2, wall: "floor".into(), overlap: 1e-3, tolerance: 1e-4 };
        assert!(e.to_string().starts_with("rod 3 (1-based"), "{e}");
    }

    #[test]
    fn messages_name_field_value_and_range() {
        let e = check_positive("material.kn", -1.0, "N/m").unwrap_err();
        let s = e.to_string();
        assert!(s.contains("material.kn") && s.contains("-1") && s.contains("> 0 N/m"), "{s}");
        let e = check_range("material.mu", 11.0, 0.0, 10.0, "").unwrap_err();
        assert!(e.to_string().contains("[0, 10]"));
        assert!(check_positive("x", Real::NAN, "m").is_err());
        assert!(check_range("x", Real::NAN, 0.0, 1.0, "").is_err());
        assert!(check_range("x", 1.0, 0.0, 1.0, "").is_ok());
    }
}
