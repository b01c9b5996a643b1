//! # rodbox-theory
//!
//! Pure formulas and statistics shared by rodbox scenarios, studies and
//! diagnosis. No I/O, no simulation state: just functions of numbers.
//!
//! ## Why this crate exists
//!
//! * **Theory beside every simulated number.** A DEM wall test is only
//!   interpretable next to what classical plasticity predicts: a simulated
//!   `K_h` at large wall displacement is compared with Rankine/Coulomb `Ka`
//!   and `Kp`, the at-rest state with Jaky's `K0`, and the shear-box
//!   envelope (`tau = sigma tan phi + c`) supplies the `phi` they need. The
//!   inertial number says whether the run was quasi-static enough for that
//!   comparison to be fair.
//! * **One tested implementation instead of copies.** Earth-pressure
//!   formulas, least-squares fits and t-based confidence intervals are easy to
//!   get subtly wrong (degrees vs radians, `n` vs `n - 1`, `1.96` instead of
//!   the t quantile for five seeds). They live here once, checked against
//!   independent oracles: brute-force limit-equilibrium wedges, textbook
//!   tables, closed-form t quantiles and exactly solvable data sets.
//!
//! ## Conventions
//!
//! * Angles are in **degrees** wherever the name ends in `_deg`
//!   (`phi_deg`, `delta_deg`, `wall_angle_deg`, ...), and in radians
//!   otherwise. Nothing in the public API takes radians today.
//! * Invalid input (NaN, infinities, angles outside the formula's domain, too
//!   few points) returns a typed [`TheoryError`] whose message names the
//!   argument, its value and the allowed range. Quantities that exist but
//!   cannot be estimated (a confidence interval from one sample, standard
//!   errors from an exact two-point fit) are reported as `NaN` and documented
//!   on each field.
//! * Fits and statistics are unit-agnostic: results carry the caller's units.
//!
//! ## Contents
//!
//! * Earth pressure: [`rankine_ka`], [`rankine_kp`], [`jaky_k0`],
//!   [`coulomb_ka`], [`coulomb_kp`], [`coulomb_ka_general`], [`coulomb_kp_general`].
//! * Mohr-Coulomb envelopes: [`fit_mohr_coulomb`], [`fit_through_origin`].
//! * Statistics: [`mean`], [`sample_std`], [`mean_ci95`], [`linear_fit`],
//!   [`slope_sign_significant`], [`student_t_quantile`], [`student_t_cdf`],
//!   [`t_critical_95`].
//! * Granular flow: [`inertial_number`].

mod earth_pressure;
mod error;
mod granular;
mod mohr_coulomb;
mod stats;
mod student_t;

pub use earth_pressure::{
    coulomb_ka, coulomb_ka_general, coulomb_kp, coulomb_kp_general, jaky_k0, rankine_ka, rankine_kp,
};
pub use error::{AllowedRange, Result, TheoryError};
pub use granular::inertial_number;
pub use mohr_coulomb::{fit_mohr_coulomb, fit_through_origin, MohrCoulombFit, OriginFit};
pub use stats::{
    linear_fit, mean, mean_ci95, moving_average, sample_std, slope_sign_significant, Interval, LinearFit, Sign,
};
pub use student_t::{student_t_cdf, student_t_quantile, t_critical_95};
