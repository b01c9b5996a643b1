//! Scalar and vector aliases used across rodbox.
//!
//! All physics is done in SI units (m, kg, s, N, Pa) and double precision.

/// The scalar type of every physical quantity.
pub type Real = f64;
/// A 2D vector of [`Real`].
pub type Vec2 = glam::DVec2;

/// The vector rotated by +90 degrees: `perp(x, y) = (-y, x)`.
///
/// For a contact normal `n` this gives the contact tangent `t = perp(n)`, so that `n × t = +1`.
#[inline(always)]
pub fn perp(v: Vec2) -> Vec2 {
    Vec2::new(-v.y, v.x)
}

/// Area of a disk of radius `r` (m²).
#[inline]
pub fn disk_area(r: Real) -> Real {
    std::f64::consts::PI * r * r
}
