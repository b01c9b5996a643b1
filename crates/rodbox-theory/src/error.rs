//! Typed errors shared by every function in the crate.

use std::fmt;

/// An interval of allowed values for an argument, used in error messages.
///
/// `lo_inclusive`/`hi_inclusive` select between `[`/`(` and `]`/`)` when
/// the range is displayed, e.g. `(0, 90)` or `[0, 30]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AllowedRange {
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Whether `lo` itself is allowed.
    pub lo_inclusive: bool,
    /// Whether `hi` itself is allowed.
    pub hi_inclusive: bool,
}

impl AllowedRange {
    /// The open interval `(lo, hi)`.
    pub const fn open(lo: f64, hi: f64) -> Self {
        Self { lo, hi, lo_inclusive: false, hi_inclusive: false }
    }

    /// The closed interval `[lo, hi]`.
    pub const fn closed(lo: f64, hi: f64) -> Self {
        Self { lo, hi, lo_inclusive: true, hi_inclusive: true }
    }

    /// Whether `x` lies in the interval (NaN never does).
    pub fn contains(&self, x: f64) -> bool {
        let above = if self.lo_inclusive { x >= self.lo } else { x > self.lo };
        let below = if self.hi_inclusive { x <= self.hi } else { x < self.hi };
        above && below
    }
}

impl fmt::Display for AllowedRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let open = if self.lo_inclusive { '[' } else { '(' };
        let close = if self.hi_inclusive { ']' } else { ')' };
        write!(f, "{open}{}, {}{close}", self.lo, self.hi)
    }
}

/// Everything that can go wrong in `rodbox-theory`.
///
/// Messages always name the offending argument and, where one exists, its
/// value and the allowed range, so a failing study says *which* input was bad.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TheoryError {
    /// An argument is a NaN or an infinity.
    #[error("{name} = {value} is not a finite number")]
    NotFinite {
        /// Argument name, e.g. `"phi_deg"` or `"points[3].sigma"`-style text.
        name: &'static str,
        /// The offending value.
        value: f64,
    },
    /// An argument is finite but outside the range where the formula holds.
    #[error("{name} = {value} is outside the allowed range {allowed}{unit}")]
    OutOfRange {
        /// Argument name, e.g. `"delta_deg"`.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// The allowed range (it may depend on other arguments, e.g. `[0, phi]`).
        allowed: AllowedRange,
        /// Unit suffix for the message (`" deg"` or `""`).
        unit: &'static str,
    },
    /// Fewer data points than the computation needs.
    #[error("{what} needs at least {needed} point(s), got {got}")]
    TooFewPoints {
        /// Which computation complained.
        what: &'static str,
        /// Minimum number of points.
        needed: usize,
        /// Number of points supplied.
        got: usize,
    },
    /// Two slices that must pair up element by element have different lengths.
    #[error("x has {x_len} values but y has {y_len}")]
    LengthMismatch {
        /// Length of the abscissa slice.
        x_len: usize,
        /// Length of the ordinate slice.
        y_len: usize,
    },
    /// The abscissa carries no information (all equal, or all zero for a
    /// fit through the origin), so no slope can be determined.
    #[error("{what}: all {name} values are {detail}; the slope is undetermined")]
    DegenerateAbscissa {
        /// Which computation complained.
        what: &'static str,
        /// Name of the abscissa (e.g. `"sigma"` or `"x"`).
        name: &'static str,
        /// `"equal"` or `"zero"`.
        detail: &'static str,
    },
    /// The closed-form expression has no finite, positive value for this
    /// combination of (individually valid) arguments.
    #[error("{formula} has no finite positive value here: {reason}")]
    FormulaBreakdown {
        /// Which formula.
        formula: &'static str,
        /// Why, in words, including the argument values.
        reason: String,
    },
}

/// Result alias used throughout the crate.
pub type Result<T> = std::result::Result<T, TheoryError>;

/// Rejects NaN and infinities.
pub(crate) fn check_finite(name: &'static str, value: f64) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(TheoryError::NotFinite { name, value })
    }
}

/// Rejects non-finite values and values outside `allowed` (angles in degrees).
pub(crate) fn check_range_deg(name: &'static str, value: f64, allowed: AllowedRange) -> Result<()> {
    check_finite(name, value)?;
    if allowed.contains(value) {
        Ok(())
    } else {
        Err(TheoryError::OutOfRange { name, value, allowed, unit: " deg" })
    }
}

/// Rejects non-finite values and values outside `allowed` (dimensionless).
pub(crate) fn check_range(name: &'static str, value: f64, allowed: AllowedRange) -> Result<()> {
    check_finite(name, value)?;
    if allowed.contains(value) {
        Ok(())
    } else {
        Err(TheoryError::OutOfRange { name, value, allowed, unit: "" })
    }
}
