//! The direct shear test (paper §2). (Being written.)

use crate::common::{Control, ScenarioError};
use serde::{Deserialize, Serialize};

/// Direct shear test description.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct DirectShearSpec {}

/// Direct shear result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct DirectShearResult {}

impl DirectShearSpec {
    /// Checks the spec.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        Ok(())
    }
}

/// Runs the test.
pub fn run(_spec: &DirectShearSpec, _ctl: &Control) -> Result<DirectShearResult, ScenarioError> {
    Ok(DirectShearResult {})
}
