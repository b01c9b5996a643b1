//! The retaining-wall test (paper §3-4). (Being written.)

use crate::common::{Control, ScenarioError};
use serde::{Deserialize, Serialize};

/// Wall test description.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct WallTestSpec {}

/// Wall test result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct WallTestResult {}

impl WallTestSpec {
    /// Checks the spec.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        Ok(())
    }
}

/// Runs the test.
pub fn run(_spec: &WallTestSpec, _ctl: &Control) -> Result<WallTestResult, ScenarioError> {
    Ok(WallTestResult {})
}
