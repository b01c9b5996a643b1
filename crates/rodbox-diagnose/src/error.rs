//! The error type of the diagnoses (direct shear and wall).

use rodbox_scenarios::ScenarioError;

/// Errors of a diagnosis.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DiagnoseError {
    /// The scenario (rig) cannot be run.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// Too few recordings or inconsistent inputs.
    #[error("diagnose: {0}")]
    Input(String),
    /// Cancelled by the caller.
    #[error("diagnose: cancelled")]
    Cancelled,
}
