//! # rodbox-core
//!
//! The foundation every other rodbox crate stands on, and deliberately nothing more:
//!
//! * [`math`]: one place that fixes the scalar and vector types (`Real = f64`, `Vec2 = glam::DVec2`),
//!   so a later change of precision or vector library stays local. glam's `fast-math` is never
//!   enabled: it would break bitwise determinism across machines and thread counts.
//! * [`particles`]: the particle store, one `Vec` per field (structure of arrays). The solver's hot
//!   loops stream through these arrays; users see [`particles::Disk`] values instead.
//! * [`grid`]: the cell-list neighbour search that builds the candidate pair list, together with the
//!   naive O(N²) oracle it is tested against ([`grid::naive_pairs`]).
//! * [`error`]: the typed validation error shared by all input checks, which always names the field,
//!   the offending value and the allowed range.
//!
//! Nothing here knows about files, command lines or scenarios.
#![warn(missing_docs)]

pub mod error;
pub mod grid;
pub mod math;
pub mod particles;

pub use error::{check_positive, check_range, InputError};
pub use math::{Real, Vec2};
pub use particles::{Disk, Particles};
