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
//! Every scenario has one shape, [`Scenario`] (its spec: validate, run, at another speed,
//! jittered) and [`Outcome`] (its result: headline, numbers, certified quantities, curves,
//! report files), so the command line, the one [`certify`] and the studies handle any scenario
//! alike. The registry below (`scenarios!`) turns the list of scenarios into [`ScenarioSpec`] and
//! [`ScenarioResult`], the tagged enums of scenario files and `result.json`; adding a scenario is
//! one module and one line there.
//!
//! Drivers know nothing of files: they take a spec, report progress through [`RunControl`],
//! honour its cancel flag (a cancelled run returns its partial result marked `partial`), show the
//! world to its observer hook at every sample, and return curves and headline numbers. Every
//! result carries its inertial number and a quasi-static flag.
#![warn(missing_docs)]

pub mod biaxial;
pub mod common;
pub mod direct_shear;
pub mod input;
pub mod limits;
pub mod report;
pub mod scenario;
pub mod wall;

/// The name rodbox-diagnose uses for [`RunControl`].
pub use common::RunControl as Control;
pub use common::{Curve, QuasiStatic, RunControl, ScenarioError};
pub use scenario::{certify, Certification, Outcome, Quantity, ReportFile, Scenario};

use rodbox_core::{InputError, Real};
use serde::{Deserialize, Serialize};

/// The registry: one line per scenario, `Variant = "tag" => SpecType`. It makes [`ScenarioSpec`]
/// (a scenario file, tagged by `"scenario": "tag"`), [`ScenarioResult`] (its result, tagged
/// alike in `result.json`), [`SCENARIO_NAMES`], and implements [`Scenario`] and [`Outcome`] for
/// them by dispatching to the variant, so nothing else lists the scenarios.
macro_rules! scenarios {
    ($( $(#[$doc:meta])* $variant:ident = $tag:literal => $spec:ty ),+ $(,)?) => {
        /// Any scenario, as read from a scenario file (`"scenario": "<tag>"`, [`SCENARIO_NAMES`]).
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[serde(tag = "scenario")]
        pub enum ScenarioSpec {
            $( $(#[$doc])* #[serde(rename = $tag)] $variant($spec), )+
        }

        /// Any scenario's result.
        #[allow(clippy::large_enum_variant)] // one result per run; boxing buys nothing
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[serde(tag = "scenario")]
        pub enum ScenarioResult {
            $( $(#[$doc])* #[serde(rename = $tag)] $variant(<$spec as Scenario>::Outcome), )+
        }

        /// The scenario names a file may give in `"scenario"`.
        pub const SCENARIO_NAMES: &[&str] = &[$($tag),+];

        impl ScenarioSpec {
            /// The scenario's name (its tag in a scenario file).
            pub fn name(&self) -> &'static str {
                match self { $( Self::$variant(_) => $tag, )+ }
            }
            /// The spec of the scenario named `tag` from the rest of its file (`None`: no such
            /// scenario), naming the JSON path of a wrong field.
            fn from_tagged(tag: &str, v: serde_json::Value) -> Option<Result<Self, InputError>> {
                match tag {
                    $( $tag => Some(input::from_value_at::<$spec>(v, "").map(Self::$variant)), )+
                    _ => None,
                }
            }
            /// The spec alone as JSON (without the `scenario` tag).
            pub fn spec_json(&self) -> Result<String, serde_json::Error> {
                match self { $( Self::$variant(s) => serde_json::to_string_pretty(s), )+ }
            }
        }

        impl Scenario for ScenarioSpec {
            type Outcome = ScenarioResult;
            fn validate(&self) -> Result<(), ScenarioError> {
                match self { $( Self::$variant(s) => Scenario::validate(s), )+ }
            }
            fn run(&self, ctl: &RunControl) -> Result<ScenarioResult, ScenarioError> {
                match self { $( Self::$variant(s) => s.run(ctl).map(ScenarioResult::$variant), )+ }
            }
            fn at_speed(&self, factor: Real) -> Self {
                match self { $( Self::$variant(s) => Self::$variant(s.at_speed(factor)), )+ }
            }
            fn jittered(&self, k: u64) -> Option<Self> {
                match self { $( Self::$variant(s) => s.jittered(k).map(Self::$variant), )+ }
            }
        }

        impl Outcome for ScenarioResult {
            fn partial(&self) -> bool {
                match self { $( Self::$variant(r) => r.partial(), )+ }
            }
            fn headline(&self) -> String {
                match self { $( Self::$variant(r) => r.headline(), )+ }
            }
            fn numbers(&self) -> Vec<Quantity> {
                match self { $( Self::$variant(r) => r.numbers(), )+ }
            }
            fn certified(&self) -> Vec<Quantity> {
                match self { $( Self::$variant(r) => r.certified(), )+ }
            }
            fn curves(&self) -> Vec<&Curve> {
                match self { $( Self::$variant(r) => r.curves(), )+ }
            }
            fn report(&self) -> Vec<ReportFile> {
                match self { $( Self::$variant(r) => r.report(), )+ }
            }
        }
    };
}

scenarios! {
    /// The direct shear test.
    DirectShear = "direct_shear" => direct_shear::DirectShearSpec,
    /// The retaining-wall test.
    RetainingWall = "retaining_wall" => wall::WallTestSpec,
    /// The biaxial element test.
    Biaxial = "biaxial" => biaxial::BiaxialSpec,
}
