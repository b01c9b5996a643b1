//! # rodbox-scenarios
//!
//! Drivers of the paper's two numerical experiments, end to end, with theory beside every
//! simulated number, and of an element test of the backfill material:
//!
//! * [`direct_shear`]: the split-box direct shear test of the rod assembly (paper §2), giving
//!   shear stress and platen displacement against shear displacement, peaks, residuals and the
//!   Mohr-Coulomb envelope;
//! * [`wall`]: the retaining-wall test (paper §3-4): settle a backfill, report K0, then move the
//!   wall away from (active) or into (passive) the soil and record K_h against dH/H, with Coulomb
//!   and Rankine coefficients;
//! * [`biaxial`]: a biaxial compression test of the wall test's backfill (same packing generator,
//!   law and damping conventions): consolidate under σ3 by four wall servos, compress axially at
//!   constant σ3, and report the mobilised friction angle (peak, residual), dilatancy and the
//!   Rankine/Jaky coefficients they imply — the material strength the wall test should show.
//!
//! Drivers know nothing of files: they take a spec, report progress through [`Control`], honour
//! its cancel flag (a cancelled run returns its partial result marked `partial`), and return
//! curves and headline numbers. Every result carries its inertial number and a quasi-static flag.
#![warn(missing_docs)]

pub mod biaxial;
pub mod common;
pub mod direct_shear;
pub mod input;
pub mod limits;
pub mod wall;

pub use common::{Control, Curve, QuasiStatic, ScenarioError};

use serde::{Deserialize, Serialize};

/// Any scenario, as read from a scenario file (`"scenario": "direct_shear" | "retaining_wall" |
/// "biaxial"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "scenario", rename_all = "snake_case")]
pub enum ScenarioSpec {
    /// The direct shear test.
    DirectShear(direct_shear::DirectShearSpec),
    /// The retaining-wall test.
    RetainingWall(wall::WallTestSpec),
    /// The biaxial element test.
    Biaxial(biaxial::BiaxialSpec),
}

/// Any scenario's result.
#[allow(clippy::large_enum_variant)] // one result per run; boxing buys nothing
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "scenario", rename_all = "snake_case")]
pub enum ScenarioResult {
    /// Direct shear result.
    DirectShear(direct_shear::DirectShearResult),
    /// Retaining-wall result.
    RetainingWall(wall::WallTestResult),
    /// Biaxial result.
    Biaxial(biaxial::BiaxialResult),
}

impl ScenarioResult {
    /// True when the run was interrupted and the result holds only what was recorded so far.
    pub fn partial(&self) -> bool {
        match self {
            ScenarioResult::DirectShear(r) => r.partial,
            ScenarioResult::RetainingWall(r) => r.partial,
            ScenarioResult::Biaxial(r) => r.partial,
        }
    }
}

impl ScenarioSpec {
    /// Checks the whole spec, naming the field on error.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        match self {
            ScenarioSpec::DirectShear(s) => s.validate(),
            ScenarioSpec::RetainingWall(s) => s.validate(),
            ScenarioSpec::Biaxial(s) => s.validate(),
        }
    }

    /// Runs it.
    pub fn run(&self, ctl: &Control) -> Result<ScenarioResult, ScenarioError> {
        Ok(match self {
            ScenarioSpec::DirectShear(s) => ScenarioResult::DirectShear(direct_shear::run(s, ctl)?),
            ScenarioSpec::RetainingWall(s) => ScenarioResult::RetainingWall(wall::run(s, ctl)?),
            ScenarioSpec::Biaxial(s) => ScenarioResult::Biaxial(biaxial::run(s, ctl)?),
        })
    }
}
